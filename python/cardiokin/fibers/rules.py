"""Rule-based fibres from Laplace fields (in the manner of Bayer et al. 2012) and the depth.

Depth (the paper's Fig. 7B): the P1 Laplace solution φ with φ = 0 on the epicardium,
0.5 on the RV and RA endocardia and 1 on the LV and LA endocardia (surfaces the model
has; it needs the epicardium and one endocardium).

Apico-basal field: the Laplace solution ψ with ψ = 0 at the apex and 1 at the base. The
apex is ``apex`` or ``vertex_groups["lv_apex"]``; the base is ``base``, else
``vertex_groups["base"]``, else the vertices of ``surfaces["base"]``, else the vertices
labelled "excluded" (the AV plane and valve rings). Without an apex the model's ``axis``
serves as the apico-basal direction everywhere (noted in the result).

Chamber fields: φ_LV with φ_LV = 1 on the LV endocardium and 0 on the epicardium and
the other endocardia (except where they touch the LV endocardium, as the LA endocardium
does at the mitral rim), φ_RV likewise for the RV (one factorization, two right-hand
sides). Each increases toward its own cavity, including through the septum, and its
gradient on its endocardium never vanishes, so it orients the frame without the sign
change that ∇φ has on the RV endocardium (φ rises into the free wall's cavity but away
from it into the septum).

Ventricular frame at a vertex (labels LV, RV, septum, and any label without a rule of
its own, which follows the LV rule): transmural e_t = ∇φ_LV (LV), ∇φ_RV (RV) or
∇(φ_LV - φ_RV) (septum), normalized: pointing into the chamber's cavity. Longitudinal
e_l = ∇ψ made orthogonal to e_t (apex → base), circumferential e_c = e_t × e_l (on a
cylinder about +z with its cavity inside: counter-clockwise seen from the base). Fibre:

    f = cos h (cos t e_c - sin t e_t) + sin h e_l,

the convention of :mod:`cardiokin.fibers.analytic` (t turns the fibre toward the
epicardium). The helix angle h is linear in the relative depth s (0 at the wall's
epicardial side, 1 at the chamber's endocardium): h = h_epi + (h_endo - h_epi) s, by
default +60° at the endocardium and -60° at the epicardium, settable per chamber.

Relative depth, ``depth_mode="paper"`` (from φ): LV s = φ; RV s = 1 - |φ - 0.5| / 0.5
(0 → 1 from the epicardium to the RV endocardium, 1 → 0 from there through any RV tissue
toward the LV); septum s = (φ - 0.5) / 0.5 in the LV frame: the septum is LV wall whose
epicardial side is the RV endocardium, so h_epi at the RV endocardium and h_endo at the
LV endocardium. Seen from the RV (e_t and e_c reversed) h_epi = -h_endo there is the
RV's endocardial helix h_endo, so with the default ±60° the field is continuous across
the RV insertion. ``depth_mode="chamber"``: LV s = φ_LV, RV s = φ_RV, septum
s = φ_LV / (φ_LV + φ_RV). Values are clipped to [0, 1]. A septum labelled LV gets
s = φ ∈ [0.5, 1] in paper mode (h from 0° at the RV side), which breaks the continuity
at the RV endocardium: label the septum or use chamber mode.

Atria and excluded tissue (the ring rule): fibres run circumferentially about the axis
of the atrioventricular ring, f = a × (x - c) / |a × (x - c)|, with a the normal of the
plane fitted to the ring's vertices and c their centroid: the mitral ring for LA, the
tricuspid ring for RA, the nearer ring centre for excluded vertices. Why: the dominant
atrial fibres near the vestibule, and the annulus itself, run parallel to the AV orifice
(Ho & Sánchez-Quintana 2009, the paper's ref. 25), and the rule needs only the ring
landmarks the models carry. It ignores Bachmann's bundle, the crista terminalis and the
pectinate muscles. Without a ring group: a = the model axis, c = the centroid of that
region's vertices. The circle is then turned into the wall, still perpendicular to a:
f = ±a × n' with n' the part of the wall normal n = ∇φ/|∇φ| perpendicular to a (the one
direction in the wall parallel to the ring's plane). A real atrium sits off its ring's
axis, and its bare circles would cross a third of its wall at more than 60°: contracting
along them thins the wall instead of squeezing the cavity. Where n lies within 15° of a
(the wall faces along the axis, and the circle already runs within 15° of it) the circle
only loses a share of its component along n', falling linearly to zero with |n'|. On a
surface of revolution about a (the idealized heart's atria) a × n' is the circle: its
fibres move only by the tilt of the discrete ∇φ (idealized model A: median 1°).

Vertices where a frame is undefined (∇φ = 0, ∇ψ ∥ ∇φ, a point on a ring axis) take the
axis average of their neighbours' fibres; the result's ``notes`` say how many.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from cardiokin.axes import axis_tensors, principal_axes
from cardiokin.errors import InputError
from cardiokin.fibers.analytic import helix_angle
from cardiokin.fibers.laplace import (
    Conflicts,
    DirichletSolver,
    Method,
    dirichlet_values,
    stiffness_matrix,
    vertex_gradients,
)
from cardiokin.labels import VENTRICULAR_NAMES
from cardiokin.model import Model

__all__ = ["DEPTH_VALUES", "RuleFibers", "apicobasal_field", "chamber_of_vertices",
           "depth_field", "rule_fibers", "wall_normals"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
DepthMode = Literal["paper", "chamber"]

#: Dirichlet depth per named surface (the paper's Fig. 7B).
DEPTH_VALUES = {"epicardium": 0.0, "rv_endocardium": 0.5, "ra_endocardium": 0.5,
                "lv_endocardium": 1.0, "la_endocardium": 1.0}
VENTRICLES = VENTRICULAR_NAMES
#: Rule per label name (case-insensitive); any other label uses the LV rule.
_RULES = {"lv": "LV", "rv": "RV", "septum": "septum", "la": "LA", "ra": "RA",
          "excluded": "excluded"}
#: Relative size below which a frame vector counts as zero (undefined direction).
_DEGENERATE = 1e-6
#: Ring rule (degrees): a wall whose normal is within this angle of the ring axis faces
#: along it (its fibres are the circles, turned less).
_FACING_DEG = 15.0


@dataclass
class RuleFibers:
    """Result of :func:`rule_fibers`: per-vertex arrays and what was done (``notes``)."""

    fibers: FloatArray
    depth: FloatArray  #: the paper's depth (0 epicardium, 0.5 RV, 1 LV endocardium)
    relative_depth: FloatArray  #: helix input s, 0 epicardial side .. 1 own endocardium (φ
    #: at atrial and excluded vertices, which have no helix)
    apicobasal: FloatArray | None  #: ψ, 0 apex .. 1 base (None when the axis was used)
    notes: list[str] = field(default_factory=list)


def depth_field(model: Model, conflicts: Conflicts = "error",
                method: Method = "direct") -> FloatArray:
    """The paper's transmural depth φ (n,) (module docstring)."""
    return _depth(model, stiffness_matrix(model.points, model.tets), _surface_vertices(model),
                  conflicts, method, [])


def apicobasal_field(model: Model, apex: npt.ArrayLike | None = None,
                     base: npt.ArrayLike | None = None,
                     method: Method = "direct") -> FloatArray | None:
    """ψ (n,), 0 at the apex and 1 at the base, or None when the model has no apex."""
    ends = _apex_base(model, apex, base)
    if ends is None:
        return None
    return _apicobasal(stiffness_matrix(model.points, model.tets), ends, method)


def wall_normals(model: Model) -> FloatArray:
    """Unit transmural directions (n, 3) ⊥ the fibres, for the orthotropic contraction
    (`SolverParams.transmural_share`): ∇φ of the depth (`point_data["depth"]`, else
    `depth_field`), made perpendicular to the fibre. Where ∇φ vanishes or lies along the
    fibre the vertex takes the mean axis of its neighbours' normals, ring by ring, as the
    fibres' frame is filled. Needs the fibres, and the depth or its surfaces (InputError)."""
    fibers = model.require_fibers()
    depth = model.point_data.get("depth")
    phi = depth_field(model, conflicts="mean") if depth is None else np.asarray(depth, float)
    grad = vertex_gradients(model.points, model.tets, phi)
    size = np.linalg.norm(grad, axis=1)
    unit, ok = _normalize(grad - np.sum(grad * fibers, axis=1)[:, None] * fibers, size)
    normals = _fill_from_neighbours(model, unit, ok & (size > 0.0))
    normals -= np.sum(normals * fibers, axis=1)[:, None] * fibers  # the filled ones too
    return np.asarray(normals / np.linalg.norm(normals, axis=1)[:, None], dtype=np.float64)


def chamber_of_vertices(model: Model) -> npt.NDArray[np.str_]:
    """The rule each vertex follows: LV, RV, septum, LA, RA or excluded (by label name)."""
    names = {key: _RULES.get(value.strip().lower(), "LV")
             for key, value in model.label_names.items()}
    table = np.array([names.get(int(v), "LV") for v in np.unique(model.labels)])
    return np.asarray(table[np.searchsorted(np.unique(model.labels), model.labels)])


def rule_fibers(model: Model, helix_endo: float = 60.0, helix_epi: float = -60.0,
                transverse: float = 0.0,
                chamber_helix: Mapping[str, Sequence[float]] | None = None,
                depth_mode: DepthMode = "paper", apex: npt.ArrayLike | None = None,
                base: npt.ArrayLike | None = None, conflicts: Conflicts = "error",
                method: Method = "direct") -> RuleFibers:
    """Rule-based unit fibres (n, 3) and the depth field of ``model`` (module docstring).

    Angles in degrees. chamber_helix maps "LV", "RV" or "septum" to (endo, epi) helix
    angles overriding helix_endo/helix_epi there. conflicts: what to do with a vertex on
    two surfaces of different depth ("error" or "mean", reported in notes).
    """
    helix = _helix_table(helix_endo, helix_epi, chamber_helix)
    if not np.isfinite(transverse):
        raise InputError(f"transverse must be a finite angle in degrees, got {transverse}")
    if depth_mode not in ("paper", "chamber"):
        raise InputError(f"depth_mode must be 'paper' or 'chamber', got {depth_mode!r}")
    notes: list[str] = []
    surfaces = _surface_vertices(model)
    chamber = chamber_of_vertices(model)
    stiffness = stiffness_matrix(model.points, model.tets)
    depth = _depth(model, stiffness, surfaces, conflicts, method, notes)
    fibers = np.zeros((model.n_vertices, 3))
    ok = np.ones(model.n_vertices, dtype=bool)
    rel, psi = depth.copy(), None
    vent = np.isin(chamber, VENTRICLES)
    if vent.any():
        fields = _chamber_fields(model, stiffness, surfaces, set(chamber[vent]), method)
        rel[vent] = _relative_depth(depth, fields, chamber, depth_mode)[vent]
        ends = _apex_base(model, apex, base)
        psi = None if ends is None else _apicobasal(stiffness, ends, method)
        frame_fibers, frame_ok = _ventricular(model, rel, fields, psi, chamber, helix,
                                              float(transverse), notes)
        fibers[vent], ok[vent] = frame_fibers[vent], frame_ok[vent]
    ring = ~vent
    if ring.any():
        wall_normal = vertex_gradients(model.points, model.tets, depth)[ring]
        fibers[ring], ok[ring] = _ring_rule(model, chamber, ring, wall_normal, notes)
    if not ok.all():
        fibers = _fill_from_neighbours(model, fibers, ok)
        notes.append(f"{int((~ok).sum())} vertices had an undefined frame and took the "
                     f"axis average of their neighbours' fibres")
    return RuleFibers(fibers, depth, rel, psi, notes)


def _helix_table(endo: float, epi: float,
                 overrides: Mapping[str, Sequence[float]] | None) -> dict[str, tuple[
                     float, float]]:
    table = dict.fromkeys(VENTRICLES, (float(endo), float(epi)))
    for key, pair in (overrides or {}).items():
        if key not in table:
            raise InputError(f"chamber_helix: unknown chamber {key!r} (allowed: "
                             f"{', '.join(VENTRICLES)})")
        values = tuple(float(x) for x in pair)
        if len(values) != 2:
            raise InputError(f"chamber_helix[{key!r}] must be (endo, epi) degrees, got {pair}")
        table[key] = (values[0], values[1])
    for key, (a, b) in table.items():
        if not (np.isfinite(a) and np.isfinite(b)):
            raise InputError(f"helix angles of {key} must be finite degrees, got {a}, {b}")
    return table


def _surface_vertices(model: Model) -> dict[str, IntArray]:
    found = {name: np.unique(model.surfaces[name]) for name in DEPTH_VALUES
             if name in model.surfaces and len(model.surfaces[name])}
    if "epicardium" not in found or len(found) < 2:
        have = sorted(model.surfaces) or "none"
        raise InputError(f"rule-based fibres need the surfaces 'epicardium' and at least one "
                         f"of 'lv_endocardium', 'rv_endocardium', 'la_endocardium', "
                         f"'ra_endocardium' (non-empty); the model has: {have}")
    return found


def _depth(model: Model, stiffness: sp.csr_matrix, surfaces: dict[str, IntArray],
           conflicts: Conflicts, method: Method, notes: list[str]) -> FloatArray:
    conditions = {name: (idx, DEPTH_VALUES[name]) for name, idx in surfaces.items()}
    fixed, values, shared = dirichlet_values(model.n_vertices, conditions, conflicts)
    if shared.size:
        notes.append(f"{shared.size} vertices lie on surfaces of different depth (first: "
                     f"vertex {shared[0]}); they got the mean depth")
    depth = DirichletSolver(stiffness, fixed, method).solve(values)
    return np.asarray(np.clip(depth, 0.0, 1.0), dtype=np.float64)


def _chamber_fields(model: Model, stiffness: sp.csr_matrix, surfaces: dict[str, IntArray],
                    chambers: set[str], method: Method) -> dict[str, FloatArray]:
    """φ_LV and φ_RV (own endocardium 1, the other depth surfaces 0) for those needed."""
    wanted = {"LV": {"LV", "septum"}, "RV": {"RV", "septum"}}
    own = {key: f"{key.lower()}_endocardium" for key in wanted}
    for key, users in wanted.items():
        need = sorted(chambers & users)
        if need and own[key] not in surfaces:
            raise InputError(f"vertices following the {' and '.join(need)} rule need the "
                             f"surface {own[key]!r}, which the model lacks (labels without "
                             f"a rule of their own follow the LV rule)")
    keys = [key for key in wanted if chambers & wanted[key]]
    fixed = np.unique(np.concatenate(list(surfaces.values())))
    columns = []
    for key in keys:  # the same fixed vertices for every field: one factorization
        # The own endocardium wins where another surface touches it (the mitral and
        # tricuspid rims are shared with the atrial endocardia).
        columns.append(np.isin(fixed, surfaces[own[key]]).astype(np.float64))
    phi = DirichletSolver(stiffness, fixed, method).solve(np.stack(columns, axis=1))
    return {key: np.clip(phi[:, i], 0.0, 1.0) for i, key in enumerate(keys)}


def _relative_depth(depth: FloatArray, fields: dict[str, FloatArray],
                    chamber: npt.NDArray[np.str_], mode: DepthMode) -> FloatArray:
    rv, sep = chamber == "RV", chamber == "septum"
    if mode == "paper":
        rel = depth.copy()
        rel[rv] = 1.0 - np.abs(depth[rv] - 0.5) / 0.5
        rel[sep] = (depth[sep] - 0.5) / 0.5
    else:
        zero = np.zeros_like(depth)
        lv_field, rv_field = fields.get("LV", zero), fields.get("RV", zero)
        rel = lv_field.copy()
        rel[rv] = rv_field[rv]
        total = lv_field[sep] + rv_field[sep]
        rel[sep] = np.divide(lv_field[sep], total, out=np.zeros_like(total), where=total > 0)
    return np.asarray(np.clip(rel, 0.0, 1.0), dtype=np.float64)


def _apex_base(model: Model, apex: npt.ArrayLike | None,
               base: npt.ArrayLike | None) -> tuple[IntArray, IntArray] | None:
    apex_idx = (np.asarray(apex, dtype=np.int64).ravel() if apex is not None
                else model.vertex_groups.get("lv_apex"))
    if apex_idx is None or apex_idx.size == 0:
        if model.axis is None:
            raise InputError("rule-based fibres need an apex (vertex_groups['lv_apex'] or "
                             "apex=...) or a model axis for the apico-basal direction")
        return None
    if base is not None:
        base_idx = np.asarray(base, dtype=np.int64).ravel()
    elif "base" in model.vertex_groups:
        base_idx = model.vertex_groups["base"]
    elif "base" in model.surfaces:
        base_idx = np.unique(model.surfaces["base"])
    else:
        base_idx = np.flatnonzero(chamber_of_vertices(model) == "excluded")
    if base_idx.size == 0:
        raise InputError("rule-based fibres need a base: base=..., vertex_groups['base'], "
                         "surfaces['base'] or vertices labelled 'excluded'")
    return apex_idx, base_idx


def _apicobasal(stiffness: sp.csr_matrix, ends: tuple[IntArray, IntArray],
                method: Method) -> FloatArray:
    fixed, values, _ = dirichlet_values(stiffness.shape[0], {"apex": (ends[0], 0.0),
                                                             "base": (ends[1], 1.0)})
    return DirichletSolver(stiffness, fixed, method).solve(values)


def _ventricular(model: Model, rel: FloatArray, fields: dict[str, FloatArray],
                 psi: FloatArray | None, chamber: npt.NDArray[np.str_],
                 helix: dict[str, tuple[float, float]], transverse: float,
                 notes: list[str]) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Fibres of the ventricular rule at every vertex (used where the rule applies)."""
    keys = list(fields)
    grads = vertex_gradients(model.points, model.tets, np.stack([fields[k] for k in keys], 1))
    by_key = {k: grads[:, :, i] for i, k in enumerate(keys)}
    zero = np.zeros((model.n_vertices, 3))
    g_lv, g_rv = by_key.get("LV", zero), by_key.get("RV", zero)
    rv, sep = chamber == "RV", chamber == "septum"
    source = g_lv.copy()
    source[rv] = g_rv[rv]
    source[sep] = g_lv[sep] - g_rv[sep]
    if psi is None:
        assert model.axis is not None
        grad_psi = np.broadcast_to(model.axis, source.shape).copy()
        notes.append("no apex given: the model axis is the apico-basal direction")
    else:
        grad_psi = vertex_gradients(model.points, model.tets, psi)
    e_t, ok_t = _normalize(source)
    e_l, ok_l = _normalize(grad_psi - np.sum(grad_psi * e_t, axis=1)[:, None] * e_t,
                           np.linalg.norm(grad_psi, axis=1))
    e_c = np.cross(e_t, e_l)
    h = np.zeros(model.n_vertices)
    for name, (endo, epi) in helix.items():
        rows = chamber == name if name != "LV" else ~(rv | sep)
        h[rows] = helix_angle(1.0 - rel[rows], endo, epi)
    h_rad, t = np.radians(h)[:, None], np.radians(transverse)
    fib = np.cos(h_rad) * (np.cos(t) * e_c - np.sin(t) * e_t) + np.sin(h_rad) * e_l
    return fib, ok_t & ok_l


def _ring_rule(model: Model, chamber: npt.NDArray[np.str_], rows: npt.NDArray[np.bool_],
               wall_normal: FloatArray, notes: list[str]) -> tuple[FloatArray,
                                                                   npt.NDArray[np.bool_]]:
    """Ring-rule fibres at `rows` (module docstring), made tangent to the wall whose
    normal (∇φ, any length) each row gives."""
    rings = {"LA": "mitral_ring", "RA": "tricuspid_ring"}
    axes: dict[str, tuple[FloatArray, FloatArray]] = {}
    for region, group in rings.items():
        idx = model.vertex_groups.get(group)
        if idx is not None and idx.size >= 3:
            axes[region] = _plane_fit(model.points[idx], group)
    points = model.points
    out = np.zeros((int(rows.sum()), 3))
    ok = np.zeros(len(out), dtype=bool)
    sub = chamber[rows]
    for region in ("LA", "RA", "excluded"):
        mask = sub == region
        if not mask.any():
            continue
        pts = points[rows][mask]
        if region in axes:
            centre, normal = _broadcast_axis(axes[region], len(pts))
        elif region == "excluded" and axes:
            centre, normal = _nearest_axis(pts, list(axes.values()))
        else:
            if model.axis is None:
                raise InputError(f"vertices labelled {region} need vertex_groups "
                                 f"'mitral_ring'/'tricuspid_ring' or a model axis for the "
                                 f"atrial fibre rule")
            centre, normal = _broadcast_axis((pts.mean(axis=0), model.axis), len(pts))
            notes.append(f"{region}: no ring group, fibres circle the model axis through "
                         f"the region's centroid")
        out[mask], ok[mask] = _normalize(np.cross(normal, pts - centre),
                                         np.linalg.norm(pts - centre, axis=1))
        out[mask], ok[mask] = _in_the_wall(out[mask], ok[mask], normal,
                                           wall_normal[mask])
    return out, ok


def _in_the_wall(circle: FloatArray, ok: npt.NDArray[np.bool_], axis: FloatArray,
                 wall_normal: FloatArray) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Unit circle directions about unit `axis` turned into the wall, still perpendicular
    to the axis: along ±a × n', n' the part of the unit wall normal perpendicular to the
    axis (the one such direction in the wall; the sign the circle's), where
    |n'| ≥ sin `_FACING_DEG`. Below that the wall faces along the axis, the circle already
    runs within that angle of the wall, and it loses a share of its component along n'
    falling linearly to 0 with |n'| (no jump where n' turns noisy). Where ∇φ = 0 the
    circle is kept."""
    normal, has_normal = _normalize(wall_normal)
    across = normal - np.sum(normal * axis, axis=1)[:, None] * axis
    size = np.linalg.norm(across, axis=1)
    limit = np.sin(np.radians(_FACING_DEG))
    facing = size < limit
    along = np.cross(axis, across)
    along *= np.where(np.sum(along * circle, axis=1) < 0.0, -1.0, 1.0)[:, None]
    share = 1.0 / np.maximum(size * limit, 1e-300)  # of (c·n') n', over |n'|² at the limit
    tilted = circle - (np.sum(circle * across, axis=1) * share)[:, None] * across
    turned = np.where(facing[:, None], tilted, along)
    unit, defined = _normalize(turned, np.ones(len(turned)))
    keep = ~has_normal
    unit[keep], defined[keep] = circle[keep], True
    return unit, ok & defined


def _plane_fit(points: FloatArray, name: str) -> tuple[FloatArray, FloatArray]:
    centre = points.mean(axis=0)
    _, s, vt = np.linalg.svd(points - centre)
    if s[1] <= _DEGENERATE * max(s[0], 1e-300):
        raise InputError(f"vertex group {name!r} is (nearly) collinear; it defines no plane")
    return centre, vt[2]


def _broadcast_axis(axis: tuple[FloatArray, FloatArray], k: int) -> tuple[FloatArray,
                                                                           FloatArray]:
    return np.tile(axis[0], (k, 1)), np.tile(axis[1], (k, 1))


def _nearest_axis(points: FloatArray, axes: list[tuple[FloatArray, FloatArray]]) -> tuple[
        FloatArray, FloatArray]:
    centres = np.stack([c for c, _ in axes])
    normals = np.stack([n for _, n in axes])
    nearest = np.argmin(np.linalg.norm(points[:, None, :] - centres[None], axis=2), axis=1)
    return centres[nearest], normals[nearest]


def _normalize(vectors: FloatArray, scale: FloatArray | None = None) -> tuple[
        FloatArray, npt.NDArray[np.bool_]]:
    """Unit rows and whether each was defined (norm above _DEGENERATE of its scale)."""
    norm = np.linalg.norm(vectors, axis=1)
    ref = np.full_like(norm, np.median(norm)) if scale is None else scale
    ok = norm > _DEGENERATE * ref
    unit = np.divide(vectors, norm[:, None], out=np.zeros_like(vectors), where=ok[:, None])
    return unit, ok


def _fill_from_neighbours(model: Model, fibers: FloatArray,
                          ok: npt.NDArray[np.bool_]) -> FloatArray:
    """Give each undefined vertex the axis average of its defined neighbours, ring by ring."""
    edges = model.tets[:, [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]].reshape(-1, 2)
    edges = np.concatenate([edges, edges[:, ::-1]])
    out, known = fibers.copy(), ok.copy()
    while not known.all():
        src, dst = edges[known[edges[:, 0]] & ~known[edges[:, 1]]].T
        if src.size == 0:
            v = int(np.flatnonzero(~known)[0])
            raise InputError(f"vertex {v} and its whole mesh part have no defined fibre frame")
        tensors = np.zeros((model.n_vertices, 3, 3))
        np.add.at(tensors, dst, axis_tensors(out[src]))
        targets = np.unique(dst)
        out[targets] = principal_axes(tensors[targets])[0]
        known[targets] = True
    return out
