"""The solid a checked closed surface bounds, as positively oriented tets (gmsh), and the
input surface's names carried to the tet boundary.

``edge_length`` (mm) remeshes the surface with gmsh to that target size first (gmsh
classifies the triangles into smooth patches at a 40° feature angle and reparametrizes
them); without it the input triangles are kept as the boundary and only the interior is
filled. The tissue lies between even and odd shell nesting depths (a hollow sphere is one
volume with a hole).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

import gmsh
import numpy as np
from scipy.spatial import cKDTree

from cardiokin.errors import InputError, MeshError
from cardiokin.geometry.closed_surface import (
    FloatArray,
    IntArray,
    find_self_intersections,
    shell_depths,
    shells,
    signed_volume,
)
from cardiokin.limits import check_vertex_count
from cardiokin.mesh import boundary_triangles, tet_volumes

__all__ = ["FEATURE_ANGLE_DEG", "name_boundary", "tetrahedralize"]

#: Triangles meeting at more than this angle stay on separate patches when remeshing.
FEATURE_ANGLE_DEG = 40.0
#: Local refinement of a remeshed surface that crosses itself: the size is halved within
#: this many edge lengths of the crossing triangles, and blends back over one edge length.
REFINE_RADIUS = 0.5
#: With a size function, elements are no smaller than this fraction of edge_length.
MIN_SIZE_FRACTION = 0.1


@contextlib.contextmanager
def _gmsh_model() -> Iterator[None]:
    """A fresh gmsh model, quiet; gmsh is finalized afterwards if this started it."""
    started = not gmsh.isInitialized()
    if started:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("cardiokin-import")
        yield
    finally:
        gmsh.model.remove()
        if started:
            gmsh.finalize()


def _remesh(edge_length: float, shell_of_node: Callable[[FloatArray], IntArray],
            count: int, feature_angle_deg: float) -> list[list[int]]:
    """Reparametrize and size the surface; the new gmsh surfaces of each shell."""
    gmsh.model.mesh.classifySurfaces(np.radians(feature_angle_deg), True, True, np.pi)
    gmsh.model.mesh.createGeometry()
    for name in ("Mesh.MeshSizeMin", "Mesh.MeshSizeMax"):
        gmsh.option.setNumber(name, edge_length)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    per_shell: list[list[int]] = [[] for _ in range(count)]
    for _, tag in gmsh.model.getEntities(2):
        coords = gmsh.model.mesh.getNodes(2, tag, includeBoundary=True)[1].reshape(-1, 3)
        per_shell[int(np.bincount(shell_of_node(coords)).argmax())].append(tag)
    return per_shell


def _refine_crossings(edge_length: float, rounds: int, source: str) -> list[str]:
    """Mesh the remeshed surface and, while its triangles cross each other, mesh it again
    with the size halved within `REFINE_RADIUS` edge lengths of the crossings (at most
    `rounds` times). Returns notes on what was refined."""
    balls: list[tuple[FloatArray, float]] = []
    notes: list[str] = []
    for round_ in range(rounds + 1):
        gmsh.model.mesh.generate(2)  # meshes the surfaces anew (clear() would drop the
        # triangulations the reparametrized surfaces stand on)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        xyz = np.zeros((int(tags.max()) + 1, 3))
        xyz[tags] = np.asarray(coords).reshape(-1, 3)
        tris = np.asarray(gmsh.model.mesh.getElementsByType(2)[1], dtype=np.int64)
        tris = tris.reshape(-1, 3)
        crossing = find_self_intersections(xyz, tris)
        if len(crossing) == 0:
            return notes
        if round_ == rounds:
            break
        centres = xyz[tris[np.unique(crossing)]].mean(axis=1)
        size = edge_length * 0.5 ** (round_ + 1)
        balls += [(c, size) for c in centres]
        notes.append(f"remeshed surface crossed itself at {len(centres)} triangles; size "
                     f"{size:.3g} mm around them")
        _set_ball_sizes(balls, edge_length)
    raise MeshError(f"{source}: the remeshed surface still crosses itself after {rounds} "
                    f"local refinements (try a smaller edge_length)")


def _set_ball_sizes(balls: list[tuple[FloatArray, float]], edge_length: float) -> None:
    """Background size: `edge_length`, and each ball's size within REFINE_RADIUS edge
    lengths of its centre (blending back over one edge length)."""
    fields = []
    for centre, size in balls:
        f = gmsh.model.mesh.field.add("Ball")
        for key, value in (("Radius", REFINE_RADIUS * edge_length),
                           ("Thickness", edge_length), ("VIn", size),
                           ("VOut", edge_length), ("XCenter", centre[0]),
                           ("YCenter", centre[1]), ("ZCenter", centre[2])):
            gmsh.model.mesh.field.setNumber(f, key, float(value))
        fields.append(f)
    smallest = gmsh.model.mesh.field.add("Min")
    gmsh.model.mesh.field.setNumbers(smallest, "FieldsList", fields)
    gmsh.model.mesh.field.setAsBackgroundMesh(smallest)
    gmsh.option.setNumber("Mesh.MeshSizeMin", min(min(size for _, size in balls),
                                                   gmsh.option.getNumber("Mesh.MeshSizeMin")))


def tetrahedralize(points: FloatArray, tris: IntArray, edge_length: float | None = None,
                   source: str = "surface", *, feature_angle_deg: float = FEATURE_ANGLE_DEG,
                   refinements: int = 0, notes: list[str] | None = None,
                   size_at: Callable[[float, float, float], float] | None = None
                   ) -> tuple[FloatArray, IntArray, bool]:
    """Tet mesh of the solid a checked closed surface bounds (positive tets).

    Returns points, tets and whether the input vertices kept their indices 0..n−1 (so the
    input triangles are the boundary; always so without ``edge_length``, new interior
    vertices following them). With ``edge_length``: triangles meeting at more than
    ``feature_angle_deg`` stay on separate patches, and up to ``refinements`` times a
    remeshed surface that crosses itself (thin walls, sharp bends) is meshed again finer
    where it does (what was done is appended to ``notes``); ``size_at(x, y, z)`` (mm), if
    given, caps the element size there.
    """
    if edge_length is not None and not (np.isfinite(edge_length) and edge_length > 0):
        raise InputError(f"edge_length must be positive and finite (mm), got {edge_length}")
    if edge_length is not None:
        check_vertex_count(_vertex_estimate(points, tris, edge_length),
                           f"{source} remeshed at edge_length {edge_length:g} mm")
    count, ids = shells(tris)
    depth, parent = shell_depths(points, tris, ids, count)
    with _gmsh_model():
        per_shell = _add_shells(points, tris, ids, count)
        if edge_length is not None:
            vertex_shell = np.zeros(len(points), dtype=np.int64)
            vertex_shell[tris.ravel()] = np.repeat(ids, 3)
            tree = cKDTree(points)
            per_shell = _remesh(edge_length, lambda xyz: vertex_shell[tree.query(xyz)[1]],
                                count, feature_angle_deg)
            if size_at is not None:
                for option in ("Mesh.MeshSizeFromPoints", "Mesh.MeshSizeExtendFromBoundary"):
                    gmsh.option.setNumber(option, 0)  # sizes come from size_at alone
                gmsh.option.setNumber("Mesh.MeshSizeMin", MIN_SIZE_FRACTION * edge_length)
                gmsh.model.mesh.setSizeCallback(
                    lambda dim, tag, x, y, z, lc: min(lc, size_at(x, y, z)))
        loops = [gmsh.model.geo.addSurfaceLoop(tags) for tags in per_shell]
        for s in np.flatnonzero(depth % 2 == 0):
            holes = [loops[c] for c in np.flatnonzero(parent == s)]
            gmsh.model.geo.addVolume([loops[s], *holes])
        gmsh.model.geo.synchronize()
        try:
            if edge_length is not None and refinements > 0:
                found = _refine_crossings(edge_length, refinements, source)
                if notes is not None:
                    notes.extend(found)
            gmsh.model.mesh.generate(3)
        except MeshError:
            raise
        except Exception as exc:  # gmsh reports every meshing failure as a bare Exception
            hint = " (try a smaller edge_length)" if edge_length is not None else ""
            raise MeshError(f"{source}: gmsh could not tetrahedralize the surface: "
                            f"{exc}{hint}") from None
        return _collect(len(points))


def _vertex_estimate(points: FloatArray, tris: IntArray, edge_length: float) -> float:
    """About how many vertices a mesh of this edge length has: one per h³ of the enclosed
    volume, or per h² of the surface where that is more (an estimate on the low side)."""
    p = points[tris]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    volume = abs(signed_volume(points, tris))
    return float(max(volume / edge_length**3, area / edge_length**2))


def _add_shells(points: FloatArray, tris: IntArray, ids: IntArray, count: int
                ) -> list[list[int]]:
    """One discrete gmsh surface per shell; node tag = vertex index + 1."""
    out = []
    for s in range(count):
        tag = gmsh.model.addDiscreteEntity(2)
        mine = tris[ids == s]
        verts = np.unique(mine)
        gmsh.model.mesh.addNodes(2, tag, verts + 1, points[verts].ravel())
        gmsh.model.mesh.addElementsByType(tag, 2, [], (mine + 1).ravel())
        out.append([tag])
    return out


def _collect(n_input: int) -> tuple[FloatArray, IntArray, bool]:
    """Points, positive tets, and whether vertex i < n_input is still input vertex i."""
    tags, coords, _ = gmsh.model.mesh.getNodes()
    order = np.argsort(tags)
    tags = np.asarray(tags, dtype=np.int64)[order]
    points = np.asarray(coords).reshape(-1, 3)[order]
    _, conn = gmsh.model.mesh.getElementsByType(4)
    if len(conn) == 0:
        raise MeshError("gmsh produced no tetrahedra")
    index = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    index[tags] = np.arange(len(tags))
    tets = index[np.asarray(conn, dtype=np.int64).reshape(-1, 4)]
    # Node tag = input index + 1, so sorted by tag the input vertices come first.
    same = len(tags) >= n_input and n_input > 0 and tags[n_input - 1] == n_input
    used = np.zeros(len(points), dtype=bool)
    used[tets.ravel()] = True
    if not used.all():  # remeshing replaces the input vertices; keep only what tets use
        same = same and bool(used[:n_input].all())
        points, tets = points[used], (np.cumsum(used) - 1)[tets]
    negative = tet_volumes(points, tets) < 0
    tets[negative, 2], tets[negative, 3] = tets[negative, 3], tets[negative, 2]
    return points, tets, bool(same)


# -- names on the volume boundary --------------------------------------------------------

def _point_triangle_distance(x: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray
                             ) -> FloatArray:
    """Distance from each point to its triangle (rows match)."""
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    h = np.einsum("ij,ij->i", x - a, n)
    y = x - h[:, None] * n
    inside = np.ones(len(x), dtype=bool)
    for p, q in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ij,ij->i", np.cross(q - p, y - p), n) >= 0
    best = np.where(inside, np.abs(h), np.inf)
    for p, q in ((a, b), (b, c), (c, a)):
        t = np.clip(np.einsum("ij,ij->i", x - p, q - p) / np.einsum("ij,ij->i", q - p, q - p),
                    0, 1)
        best = np.minimum(best, np.linalg.norm(x - (p + t[:, None] * (q - p)), axis=1))
    return np.asarray(best)


def name_boundary(points: FloatArray, tets: IntArray, surf_points: FloatArray,
                  surf_tris: IntArray, tri_names: list[str], same_vertices: bool
                  ) -> tuple[dict[str, IntArray], float]:
    """Named, outward surfaces on the tet boundary: each boundary triangle takes the name
    of the input triangle it lies on.

    With ``same_vertices`` (no remeshing) the match is exact by vertex indices; otherwise a
    boundary triangle takes the name of the input triangle nearest its centroid. Returns
    the surfaces and the largest centroid distance (mm) of a geometric match.
    """
    boundary = boundary_triangles(tets)
    owner = np.full(len(boundary), -1, dtype=np.int64)
    if same_vertices:
        index = {tuple(sorted(t)): i for i, t in enumerate(surf_tris.tolist())}
        owner = np.array([index.get(tuple(sorted(t)), -1) for t in boundary.tolist()],
                         dtype=np.int64)
    worst = 0.0
    missing = np.flatnonzero(owner < 0)
    if missing.size:
        centre = points[boundary[missing]].mean(axis=1)
        k = min(8, len(surf_tris))
        _, near = cKDTree(surf_points[surf_tris].mean(axis=1)).query(centre, k=k)
        near = near.reshape(len(missing), k)
        dist = np.stack([_point_triangle_distance(centre, *(surf_points[surf_tris[near[:, j],
                                                                                   m]]
                                                            for m in range(3)))
                         for j in range(k)], axis=1)
        pick = np.argmin(dist, axis=1)
        owner[missing] = near[np.arange(len(missing)), pick]
        worst = float(dist[np.arange(len(missing)), pick].max())
    names = np.array(tri_names, dtype=object)[owner]
    surfaces = {name: boundary[names == name] for name in dict.fromkeys(tri_names)}
    return {k: v for k, v in surfaces.items() if len(v)}, worst
