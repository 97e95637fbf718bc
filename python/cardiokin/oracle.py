"""A slow, obviously correct NumPy transcription of docs/algorithm.md.

This is the reference the Rust core is tested against (and that users can run on their
own small meshes to check it). It favours clarity over speed:
plain Python loops over regions and their members, one equation per line, and the
paper's symbols (Ijiri et al. 2012) in the comments. Do not optimise it; if it must
change, change docs/algorithm.md first.

Units: mm, s, g (forces in µN = g·mm/s²).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

# Constants fixed by docs/algorithm.md.
CENTRE_RELATIVE_TOLERANCE = 1e-9  # |v_i| ≤ this · max_k |v_k| → direction undefined
MEAN_SQUARED_COSINE = 1.0 / 3.0  # mean of (d·u)² over unit directions u
WEIGHT_FLOOR = 0.01  # the +0.01 of the anisotropic weight
VOLUME_NEWTON_STEPS = 4
VOLUME_RELATIVE_TOLERANCE = 1e-12
SINGULAR_INERTIA = 1e-12  # det I ≤ this · (tr I / 2)³: all on a line, keep the rotation

# Outward faces of a positively oriented tet (a, b, c, d), as local corner indices.
TET_FACES = ((1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1))


# ---------------------------------------------------------------------------- mesh
def tet_volume(p0: Array, p1: Array, p2: Array, p3: Array) -> float:
    """Signed volume det[p1-p0, p2-p0, p3-p0] / 6."""
    return float(np.linalg.det(np.array([p1 - p0, p2 - p0, p3 - p0]))) / 6.0


def tissue_volume(y: Array, tets: IntArray) -> float:
    """V(y) = Σ_tets det[y1−y0, y2−y0, y3−y0] / 6."""
    total = 0.0
    for a, b, c, d in tets:
        total += tet_volume(y[a], y[b], y[c], y[d])
    return total


def lumped_masses(x0: Array, tets: IntArray, density: float) -> Array:
    """m_i = density · Σ_{tets ∋ i} V_tet / 4."""
    m = np.zeros(len(x0))
    for tet in tets:
        volume = tet_volume(*(x0[i] for i in tet))
        for i in tet:
            m[i] += density * volume / 4.0
    return m


def boundary_faces(tets: IntArray) -> IntArray:
    """Outward tet faces that belong to exactly one tet, in tet order then face order."""
    count: dict[tuple[int, ...], int] = {}
    for tet in tets:
        for face in TET_FACES:
            key = tuple(sorted(int(tet[k]) for k in face))
            count[key] = count.get(key, 0) + 1
    faces = []
    for tet in tets:
        for face in TET_FACES:
            tri = tuple(int(tet[k]) for k in face)
            if count[tuple(sorted(tri))] == 1:
                faces.append(tri)
    return np.array(faces, dtype=np.int64).reshape(-1, 3)


def enclosed_volume(y: Array, faces: IntArray) -> float:
    """Volume enclosed by the outward surface: Σ_faces y_i · (y_j × y_k) / 6."""
    total = 0.0
    for i, j, k in faces:
        total += float(np.dot(y[i], np.cross(y[j], y[k]))) / 6.0
    return total


def enclosed_volume_gradient(y: Array, faces: IntArray) -> Array:
    """u_i = ∂V/∂y_i: each face (i,j,k) gives (y_j × y_k)/6 to i, and cyclically to j, k."""
    u = np.zeros_like(y)
    for i, j, k in faces:
        u[i] += np.cross(y[j], y[k]) / 6.0
        u[j] += np.cross(y[k], y[i]) / 6.0
        u[k] += np.cross(y[i], y[j]) / 6.0
    return u


# ------------------------------------------------------------------------- regions
def regions(tets: IntArray, n: int, rings: int = 1) -> list[IntArray]:
    """N_r = {r} ∪ {vertices sharing a tet edge with r}, sorted ascending; with `rings`
    > 1, the union of the members' regions, rings − 1 times.

    Every pair of corners of a tet is joined by an edge, so N_r is r plus every vertex
    of every tet containing r.
    """
    members: list[set[int]] = [{r} for r in range(n)]
    for tet in tets:
        for a in tet:
            for b in tet:
                members[int(a)].add(int(b))
    grown = members
    for _ in range(1, rings):
        grown = [set().union(*(members[m] for m in region)) for region in grown]
    return [np.array(sorted(s), dtype=np.int64) for s in grown]


def anisotropic_region_weights(x0: Array, region: IntArray, fiber: Array,
                               masses: Array) -> Array:
    """w_i^r = m_i ((d_r · v_i/|v_i|)² + 0.01), v_i = x0_i − (mass centre of N_r)."""
    m = masses[region]
    centre = sum(masses[k] * x0[k] for k in region) / sum(masses[k] for k in region)
    v = [x0[i] - centre for i in region]
    lengths = [float(np.linalg.norm(vi)) for vi in v]
    longest = max(lengths)
    w = np.zeros(len(region))
    for a in range(len(region)):
        if len(region) == 1 or lengths[a] <= CENTRE_RELATIVE_TOLERANCE * longest:
            cos2 = MEAN_SQUARED_COSINE  # direction undefined: its mean over the sphere
        else:
            cos2 = float(np.dot(fiber, v[a] / lengths[a])) ** 2
        w[a] = m[a] * (cos2 + WEIGHT_FLOOR)
    return w


def weights(x0: Array, region_list: list[IntArray], fibers: Array, masses: Array,
            model: str = "anisotropic") -> list[Array]:
    """w^r for every region, aligned with region_list[r]."""
    if model == "anisotropic":
        return [anisotropic_region_weights(x0, reg, fibers[r], masses)
                for r, reg in enumerate(region_list)]
    if model == "isotropic":
        # w_i^r = m_i / |N_i|: vertex i is in |N_i| regions, so its mass is shared out.
        return [np.array([masses[i] / len(region_list[i]) for i in reg])
                for reg in region_list]
    raise ValueError(f"unknown weight model {model!r}")


compute_weights = weights  # OracleSolver's `weights` argument shadows the function name


def rest_frame(x0: Array, region: IntArray, w: Array) -> tuple[Array, Array]:
    """c0_r = Σ w_i x0_i / Σ w_i and the rest offsets q_i^r = x0_i − c0_r (rows)."""
    c0 = w @ x0[region] / w.sum()
    return c0, x0[region] - c0


# ------------------------------------------------------------------ local shape match
def contraction_tensor(d: npt.ArrayLike, s: float) -> Array:
    """T = s d dᵀ + s^{-1/2} (I − d dᵀ) (eq. 1–2): shrink by s along d, widen across."""
    d = np.asarray(d, dtype=np.float64)
    ddt = np.outer(d, d)
    return s * ddt + s ** -0.5 * (np.eye(3) - ddt)


def orthotropic_tensor(d: npt.ArrayLike, n: npt.ArrayLike, s: float, share: float) -> Array:
    """T = s d dᵀ + s^{−(1−β)} c cᵀ + s^{−β} n nᵀ, c = n × d: the fibre's expansion split
    between the wall normal n (⊥ d; share β) and the wall's plane; β = 1/2 is eq. 2."""
    d, n = np.asarray(d, dtype=np.float64), np.asarray(n, dtype=np.float64)
    c = np.cross(n, d)
    return (s * np.outer(d, d) + s ** (share - 1.0) * np.outer(c, c)
            + s ** -share * np.outer(n, n))


def nearest_rotation(a: npt.ArrayLike) -> Array:
    """Proper rotation maximising tr(Rᵀ A): R = U diag(1, 1, det(U Vᵀ)) Vᵀ."""
    u, _, vt = np.linalg.svd(np.asarray(a, dtype=np.float64))
    sign = np.sign(np.linalg.det(u @ vt))
    return np.asarray(u @ np.diag([1.0, 1.0, sign]) @ vt, dtype=np.float64)


def shape_matching_pass(y: Array, x0: Array, region_list: list[IntArray],
                        weight_list: list[Array], tensors: list[Array]) -> Array:
    """One pass of eq. 3–7: from shape y to the blended goal g."""
    numerator = np.zeros_like(y)
    denominator = np.zeros(len(y))
    for r, region in enumerate(region_list):
        w = weight_list[r]
        t = tensors[r]
        _, q = rest_frame(x0, region, w)
        tq = q @ t.T  # row a is T_r q_a^r
        c = w @ y[region] / w.sum()  # eq. 4
        moment = (w[:, None] * (y[region] - c)).T @ tq  # Σ_a w_a (y_a − c)(T q_a)ᵀ, eq. 5
        rotation = nearest_rotation(moment)
        goals = tq @ rotation.T + c  # row a is R T q_a + c, eq. 6
        numerator[region] += w[:, None] * goals  # eq. 7 (members of a region are distinct)
        denominator[region] += w
    return np.asarray(numerator / denominator[:, None], dtype=np.float64)


# ------------------------------------------------------------------------- momentum
def inertia_tensor(r: Array, m: Array) -> Array:
    """I = Σ m (|r|² E − r rᵀ) of offsets r (n, 3) and masses m."""
    return np.asarray(sum(m[i] * (np.dot(r[i], r[i]) * np.eye(3) - np.outer(r[i], r[i]))
                          for i in range(len(r))), dtype=np.float64)


def fixes_a_turn(inertia: Array) -> bool:
    """False where the points all lie on one line through the centre (I singular:
    det I ≤ SINGULAR_INERTIA (tr I / 2)³)."""
    return bool(np.linalg.det(inertia) > SINGULAR_INERTIA * (0.5 * np.trace(inertia)) ** 3)


def remove_rigid(x: Array, masses: Array, field: Array) -> Array:
    """Π(f)_i = f_i − a − ω × (x_i − c): f without its linear and angular momentum.

    c = Σ m x / Σ m, a = Σ m f / Σ m, ω = I⁻¹ Σ m (x − c) × f with the inertia
    I = Σ m (|r|² E − r rᵀ), r = x − c (ω = 0 where I is singular).
    """
    m = masses
    c = sum(m[i] * x[i] for i in range(len(x))) / m.sum()
    r = x - c
    inertia = inertia_tensor(r, m)
    a = sum(m[i] * field[i] for i in range(len(x))) / m.sum()
    angular = sum(m[i] * np.cross(r[i], field[i]) for i in range(len(x)))
    omega = np.linalg.solve(inertia, angular) if fixes_a_turn(inertia) else np.zeros(3)
    return np.asarray(field - a - np.cross(omega, r), dtype=np.float64)


# ----------------------------------------------------------------- volume correction
def volume_correction(g: Array, x0_volume: float, faces: IntArray, fixed: np.ndarray,
                      x: Array, masses: Array) -> Array:
    """Move g along Π(u), u the boundary normal field, until V(g + α Π(u)) = V0 (Newton
    on α); Π about the current positions x, then zero on fixed axes."""
    u = remove_rigid(x, masses, enclosed_volume_gradient(g, faces))
    u[fixed] = 0.0
    alpha = 0.0
    for _ in range(VOLUME_NEWTON_STEPS):
        y = g + alpha * u
        residual = enclosed_volume(y, faces) - x0_volume
        if abs(residual) <= VOLUME_RELATIVE_TOLERANCE * x0_volume:
            break
        slope = float(np.sum(enclosed_volume_gradient(y, faces) * u))
        if slope == 0.0:  # every boundary axis fixed: nothing can move
            break
        alpha -= residual / slope
    return np.asarray(g + alpha * u, dtype=np.float64)


# ------------------------------------------------------------------------- supports
def closest_point_on_segment(p: Array, a: Array, b: Array) -> Array:
    t = float(np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0))
    return np.asarray(a + t * (b - a), dtype=np.float64)


def closest_point_on_triangle(p: Array, a: Array, b: Array, c: Array) -> Array:
    """The projection of p onto the triangle's plane where it falls inside, else the closest
    point of the three edges."""
    n = np.cross(b - a, c - a)
    q = p - np.dot(p - a, n) / np.dot(n, n) * n
    # q − a = s (b − a) + t (c − a): least squares on the two edge vectors (exact in-plane).
    s, t = np.linalg.lstsq(np.array([b - a, c - a]).T, q - a, rcond=None)[0]
    if s >= 0 and t >= 0 and s + t <= 1:
        return np.asarray(q, dtype=np.float64)
    edges = [closest_point_on_segment(p, u, v) for u, v in ((a, b), (b, c), (c, a))]
    return min(edges, key=lambda e: float(np.linalg.norm(e - p)))


class OracleSupports:
    """The pericardium (sliding on rest surface triangles, k per sliding vertex) and anchors
    of docs/algorithm.md.

    Each sliding vertex tracks its nearest rest surface vertex: from the last one, step to
    the closest strictly nearer surface neighbour until none is nearer; the support point is
    the closest point on the triangles around it (the first of equals, in triangle order).
    """

    def __init__(self, x0: Array, surface: IntArray, sliding: IntArray, stiffness: Array,
                 anchored: IntArray, anchor_stiffness: float,
                 placing: IntArray | None = None) -> None:
        self.x0 = x0
        self.surface = np.asarray(surface, dtype=np.int64).reshape(-1, 3)
        self.sliding = [int(v) for v in sliding]
        self.anchored = [int(v) for v in anchored]
        self.stiffness = np.broadcast_to(np.asarray(stiffness, dtype=np.float64),
                                         (len(self.sliding),))  # k per sliding vertex
        self.anchor_stiffness = anchor_stiffness
        self.placing = [] if placing is None else [int(v) for v in placing]
        pivot = x0[self.placing].mean(axis=0) if self.placing else np.zeros(3)
        others = [v for v in self.anchored if v not in self.placing] if self.placing else []
        q = x0[others] - pivot
        turns = bool(others) and fixes_a_turn(inertia_tensor(q, np.ones(len(others))))
        self.orienting = others if turns else []
        self.orienting_offsets = x0[self.orienting] - pivot
        self.neighbours: dict[int, list[int]] = {}
        self.fans: dict[int, list[int]] = {}
        for t, tri in enumerate(self.surface):
            for k in range(3):
                a, b = int(tri[k]), int(tri[(k + 1) % 3])
                self.neighbours.setdefault(a, []).append(b)
                self.neighbours.setdefault(b, []).append(a)
                self.fans.setdefault(a, []).append(t)
        self.neighbours = {v: sorted(set(n)) for v, n in self.neighbours.items()}
        self.home = {v: v for v in self.sliding}  # sliding vertices are surface vertices
        self.held = set(self.sliding) | set(self.anchored)

    def nearest_vertex(self, start: int, p: Array) -> int:
        at = start
        while True:
            best, best_d = at, float(np.sum((self.x0[at] - p) ** 2))
            for k in self.neighbours[at]:
                d = float(np.sum((self.x0[k] - p) ** 2))
                if d < best_d:
                    best, best_d = k, d
            if best == at:
                return at
            at = best

    def support_point(self, vertex: int, p: Array) -> Array:
        candidates = [closest_point_on_triangle(p, *self.x0[self.surface[t]])
                      for t in self.fans[vertex]]
        return min(candidates, key=lambda q: float(np.linalg.norm(q - p)))

    def apply(self, g: Array) -> tuple[Array, dict[int, int]]:
        """The placement (g moved rigidly: the placing vertices' centroid to rest, turned to
        align the other anchors' offsets from it with their rest ones; none: unmoved); then
        g ← g + k (P(g) − g) on sliding vertices, g + k_a (x0 − g) on anchored ones; and the
        homes found (kept by the caller once the step succeeds)."""
        g = g.copy()
        if self.placing:  # g ← x0_p + R (g − p), p the placing centroid, R the best turn
            pivot = g[self.placing].mean(axis=0)
            a = g[self.orienting] - pivot
            turn = nearest_rotation(self.orienting_offsets.T @ a) if self.orienting else np.eye(3)
            g = self.x0[self.placing].mean(axis=0) + (g - pivot) @ turn.T
        homes = {}
        for v, k in zip(self.sliding, self.stiffness, strict=True):
            homes[v] = self.nearest_vertex(self.home[v], g[v])
            g[v] = g[v] + k * (self.support_point(homes[v], g[v]) - g[v])
        for v in self.anchored:
            g[v] = g[v] + self.anchor_stiffness * (self.x0[v] - g[v])
        return g, homes


# -------------------------------------------------------------------------- solver
class OracleSolver:
    """The kinematic beating step of docs/algorithm.md, for small meshes."""

    def __init__(self, x0: npt.ArrayLike, tets: npt.ArrayLike, fibers: npt.ArrayLike,
                 masses: npt.ArrayLike, weights: str = "anisotropic",
                 region_rings: int = 1) -> None:
        self.x0 = np.array(x0, dtype=np.float64)
        self.tets = np.array(tets, dtype=np.int64)
        self.fibers = np.array(fibers, dtype=np.float64)
        self.masses = np.array(masses, dtype=np.float64)
        n = len(self.x0)
        self.regions = regions(self.tets, n, region_rings)
        self.weights = compute_weights(self.x0, self.regions, self.fibers, self.masses,
                                       weights)
        self.faces = boundary_faces(self.tets)
        self.rest_volume = tissue_volume(self.x0, self.tets)
        self.positions = self.x0.copy()
        self.velocities = np.zeros((n, 3))
        self.fixed = np.zeros((n, 3), dtype=bool)
        self.forces = np.zeros((n, 3))
        self.supports: OracleSupports | None = None
        self._homes: dict[int, int] = {}
        self.share = 0.5
        self.normals: Array | None = None

    def set_transmural_share(self, share: float, normals: npt.ArrayLike) -> None:
        """Wall normals made unit and ⊥ the fibres, as the core makes them."""
        f, n = self.fibers / np.linalg.norm(self.fibers, axis=1)[:, None], np.asarray(normals)
        across = n - np.sum(n * f, axis=1)[:, None] * f
        self.share, self.normals = share, across / np.linalg.norm(across, axis=1)[:, None]

    def _tensor(self, r: int, s: float) -> Array:
        if self.normals is None or self.share == 0.5:
            return contraction_tensor(self.fibers[r], s)
        return orthotropic_tensor(self.fibers[r], self.normals[r], s, self.share)

    def set_supports(self, surface: npt.ArrayLike, sliding: npt.ArrayLike,
                     stiffness: npt.ArrayLike, anchored: npt.ArrayLike,
                     anchor_stiffness: float, placing: npt.ArrayLike | None = None) -> None:
        self.supports = OracleSupports(self.x0, np.asarray(surface), np.asarray(sliding),
                                       np.asarray(stiffness, dtype=np.float64),
                                       np.asarray(anchored), anchor_stiffness,
                                       None if placing is None else np.asarray(placing))

    def goal(self, contraction: Array, max_contraction: float, stiffness_iterations: int,
             volume_preservation: bool) -> Array:
        """g^M from the current positions, its change made momentum-free, held by the supports,
        volume-corrected (elsewhere) when asked."""
        tensors = [self._tensor(r, 1.0 - contraction[r] * max_contraction)
                   for r in range(len(self.x0))]
        g = self.positions.copy()  # g^0 = x
        for _ in range(stiffness_iterations):
            g = shape_matching_pass(g, self.x0, self.regions, self.weights, tensors)
        x = self.positions
        g = x + remove_rigid(x, self.masses, g - x)  # no momentum from nowhere
        held = self.fixed.copy()
        if self.supports is not None:
            g, self._homes = self.supports.apply(g)
            held[list(self.supports.held)] = True  # the volume correction leaves them alone
        if volume_preservation:
            g = volume_correction(g, self.rest_volume, self.faces, held, x, self.masses)
        return g

    def step(self, contraction: npt.ArrayLike, max_contraction: float,
             stiffness_iterations: int, dt: float, damping: float,
             gravity: tuple[float, float, float], volume_preservation: bool) -> None:
        """Advance one frame (eq. 8 with damping ζ)."""
        c = np.asarray(contraction, dtype=np.float64)
        assert c.shape == (len(self.x0),), "one contraction value per region"
        x = self.positions
        v = self.velocities
        g = self.goal(c, max_contraction, stiffness_iterations, volume_preservation)
        acceleration = self.forces / self.masses[:, None] + np.asarray(gravity, dtype=float)
        v_new = (1.0 - damping) * v + (g - x) / dt + dt * acceleration
        x_new = x + dt * v_new
        x_new[self.fixed] = x[self.fixed]
        v_new[self.fixed] = 0.0
        self.positions = x_new
        self.velocities = v_new
        if self.supports is not None:
            self.supports.home.update(self._homes)
