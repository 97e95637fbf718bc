"""The heart model: a validated tetrahedral mesh with fibres, labels and named parts.

Units: mm for lengths, g for masses, g/mm³ for density. Everything is checked once,
here, so the solver, measures and writers can trust the arrays they get.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from cardiokin.axes import normalized_rows
from cardiokin.checks import check_shape as _check_shape
from cardiokin.checks import float_array as _float_array
from cardiokin.checks import index_array as _int_array
from cardiokin.checks import numeric_array as _as_numeric
from cardiokin.errors import InputError, MeshError
from cardiokin.mesh import boundary_triangles, repeated_tets, tet_volumes

__all__ = [
    "DEFAULT_DENSITY",
    "DEGENERATE_TET_TOLERANCE",
    "Model",
    "lumped_masses",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Myocardial tissue density in g/mm³ (1.06 g/mL).
DEFAULT_DENSITY = 1.06e-3

#: A tet whose volume is at most this times the cube of its longest edge is degenerate.
#: A regular tet has V ≈ 0.118 ℓ³, so this flags only (near-)flat tets.
DEGENERATE_TET_TOLERANCE = 1e-9

#: Fibres shorter than this cannot be normalised meaningfully.
_MIN_FIBER_NORM = 1e-12

def _fmt_vec(v: npt.ArrayLike) -> str:
    return np.array2string(np.asarray(v), precision=6, separator=", ")


def _check_index_range(name: str, indices: IntArray, n: int, item: str,
                       error: type[InputError]) -> None:
    """Raise naming the first entry of ``indices`` outside 0..n-1."""
    bad = np.flatnonzero((indices < 0) | (indices >= n))
    if bad.size == 0:
        return
    pos = np.unravel_index(bad[0], indices.shape)
    where = f"{item} {pos[0]}" if len(pos) <= 2 else f"{item} {tuple(int(p) for p in pos)}"
    raise error(f"{name}: {where} references vertex {indices[pos]}, but there are only "
                f"{n} vertices (valid 0..{n - 1})")


def _check_no_repeats(name: str, cells: IntArray, item: str, error: type[InputError]) -> None:
    srt = np.sort(cells, axis=1)
    rep = np.flatnonzero(np.any(srt[:, 1:] == srt[:, :-1], axis=1))
    if rep.size:
        i = int(rep[0])
        raise error(f"{name}: {item} {i} repeats a vertex: {cells[i].tolist()} "
                    f"({rep.size} such {item}s)")


def _check_no_duplicate_tets(tets: IntArray) -> None:
    """A tet listed twice would count its mass and volume twice."""
    repeated = repeated_tets(tets)
    if repeated is not None:
        i, j, count = repeated
        raise MeshError(f"tets: tet {i} repeats tet {j} (vertices {tets[i].tolist()}; "
                        f"{count} repeated tets)")


def _check_tet_volumes(points: FloatArray, tets: IntArray) -> None:
    vol = tet_volumes(points, tets)
    p = points[tets]
    pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    edges = np.stack([np.linalg.norm(p[:, a] - p[:, b], axis=1) for a, b in pairs], axis=1)
    longest = edges.max(axis=1)
    limit = DEGENERATE_TET_TOLERANCE * longest**3
    bad = np.flatnonzero(vol <= limit)
    if bad.size == 0:
        return
    i = int(bad[0])
    more = f" ({bad.size} bad tets in all)"
    if vol[i] < -limit[i]:
        raise MeshError(f"tet {i} is inverted: signed volume {vol[i]:.6g} mm³ < 0 "
                        f"(vertices {tets[i].tolist()}; order them so that "
                        f"det[x1-x0, x2-x0, x3-x0] > 0){more}")
    raise MeshError(f"tet {i} is degenerate: volume {vol[i]:.6g} mm³ ≤ "
                    f"{DEGENERATE_TET_TOLERANCE:g} × (longest edge {longest[i]:.6g} mm)³ "
                    f"(vertices {tets[i].tolist()}){more}")


def _validate_points(points: Any) -> FloatArray:
    pts = _float_array("points", points, (None, 3), "(n, 3)", MeshError)
    if len(pts) == 0:
        raise MeshError("points is empty: a model needs at least 4 vertices")
    bad = np.flatnonzero(~np.all(np.isfinite(pts), axis=1))
    if bad.size:
        raise MeshError(f"points: vertex {bad[0]} is not finite: {_fmt_vec(pts[bad[0]])} "
                        f"({bad.size} non-finite vertices)")
    return pts


def _validate_tets(tets: Any, points: FloatArray) -> IntArray:
    n = len(points)
    cells = _int_array("tets", tets, (None, 4), "(m, 4)", MeshError)
    if len(cells) == 0:
        raise MeshError("tets is empty: a model needs at least one tetrahedron")
    _check_index_range("tets", cells, n, "tet", MeshError)
    _check_no_repeats("tets", cells, "tet", MeshError)
    _check_no_duplicate_tets(cells)
    used = np.zeros(n, dtype=bool)
    used[cells.ravel()] = True
    unused = np.flatnonzero(~used)
    if unused.size:
        raise MeshError(f"{unused.size} vertices are not referenced by any tet "
                        f"(first: vertex {unused[0]}); remove them from points")
    _check_tet_volumes(points, cells)
    return cells


def _validate_fibers(fibers: Any, n: int) -> FloatArray:
    fib = _float_array("fibers", fibers, (n, 3), f"(n_vertices, 3) = ({n}, 3)")
    bad = np.flatnonzero(~np.all(np.isfinite(fib), axis=1))
    if bad.size:
        raise InputError(f"fibers: vertex {bad[0]} is not finite: {_fmt_vec(fib[bad[0]])} "
                         f"({bad.size} such vertices)")
    unit, size = normalized_rows(fib)
    short = np.flatnonzero(size <= _MIN_FIBER_NORM)
    if short.size:
        raise InputError(f"fibers: vertex {short[0]} has zero length "
                         f"({_fmt_vec(fib[short[0]])}); every vertex needs a fibre direction "
                         f"({short.size} such vertices)")
    return unit


def _validate_density(density: Any) -> float:
    if isinstance(density, bool) or not isinstance(density, (int, float, np.integer,
                                                               np.floating)):
        raise InputError(f"density must be a number (g/mm³), got {type(density).__name__}")
    try:
        value = float(density)
    except OverflowError:
        raise InputError(f"density {density} is beyond the floating-point range (g/mm³)") from None
    if not np.isfinite(value) or value <= 0:
        raise InputError(f"density must be positive and finite (g/mm³), got {value}")
    return value


#: The smallest mass a vertex may have (g): the smallest normal float. A subnormal mass makes
#: the core's weight sums overflow (1/Σw), and no heart is that light.
MIN_MASS = float(np.finfo(np.float64).tiny)


def _validate_masses(masses: Any, n: int) -> FloatArray:
    m = _float_array("masses", masses, (n,), f"(n_vertices,) = ({n},)")
    bad = np.flatnonzero(~np.isfinite(m) | ~(m >= MIN_MASS))
    if bad.size:
        raise InputError(f"masses: vertex {bad[0]} has mass {m[bad[0]]}; masses must be "
                         f"positive and finite (g), at least {MIN_MASS:.3g} (the smallest "
                         f"normal float) ({bad.size} such vertices)")
    return m


def _validate_labels(labels: Any, n: int) -> IntArray:
    if labels is None:
        return np.zeros(n, dtype=np.int64)
    return _int_array("labels", labels, (n,), f"(n_vertices,) = ({n},)")


def _validate_label_names(label_names: Any) -> dict[int, str]:
    if label_names is None:
        return {0: "myocardium"}
    if not isinstance(label_names, Mapping):
        raise InputError(f"label_names must be a dict {{int: str}}, got "
                         f"{type(label_names).__name__}")
    out: dict[int, str] = {}
    for key, value in label_names.items():
        if isinstance(key, bool) or not isinstance(key, (int, np.integer)):
            raise InputError(f"label_names: key {key!r} is not an integer label")
        if not isinstance(value, str):
            raise InputError(f"label_names[{key}] must be a str, got {type(value).__name__}")
        out[int(key)] = value
    return out


def _check_dict(name: str, value: Any) -> Mapping[Any, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise InputError(f"{name} must be a dict keyed by name, got {type(value).__name__}")
    for key in value:
        if not isinstance(key, str):
            raise InputError(f"{name}: key {key!r} is not a str")
    return value


def _validate_surfaces(surfaces: Any, n: int) -> dict[str, IntArray]:
    out: dict[str, IntArray] = {}
    for key, tris in _check_dict("surfaces", surfaces).items():
        name = f"surfaces[{key!r}]"
        arr = _int_array(name, tris, None, "", MeshError)
        if arr.size == 0:
            arr = arr.reshape(0, 3)
        _check_shape(name, arr, (None, 3), "(k, 3)", MeshError)
        _check_index_range(name, arr, n, "triangle", MeshError)
        _check_no_repeats(name, arr, "triangle", MeshError)
        out[key] = arr
    return out


def _validate_vertex_groups(groups: Any, n: int) -> dict[str, IntArray]:
    out: dict[str, IntArray] = {}
    for key, idx in _check_dict("vertex_groups", groups).items():
        name = f"vertex_groups[{key!r}]"
        arr = _int_array(name, idx, None, "")
        _check_index_range(name, arr, n, "entry", InputError)
        out[key] = arr
    return out


def _validate_point_data(point_data: Any, n: int) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for key, value in _check_dict("point_data", point_data).items():
        name = f"point_data[{key!r}]"
        arr = np.array(_as_numeric(name, value, InputError))
        if arr.ndim == 0 or arr.shape[0] != n:
            raise InputError(f"{name} must have leading dimension n_vertices = {n}, "
                             f"got shape {arr.shape}")
        out[key] = arr
    return out


def _validate_axis(axis: Any) -> FloatArray | None:
    if axis is None:
        return None
    a = _float_array("axis", axis, (3,), "(3,)")
    if not np.isfinite(a).all():
        raise InputError(f"axis must be a finite non-zero vector, got {_fmt_vec(a)}")
    unit, size = normalized_rows(a[None, :])
    if size[0] <= _MIN_FIBER_NORM:
        raise InputError(f"axis must be a finite non-zero vector, got {_fmt_vec(a)}")
    return unit[0]


def lumped_masses(points: FloatArray, tets: IntArray, density: float) -> FloatArray:
    """m_i = density · Σ_{tets ∋ i} V_tet / 4 (g), each tet's mass split over its corners."""
    with np.errstate(over="ignore"):
        share = np.abs(tet_volumes(points, tets)) * (density / 4.0)
        masses = np.zeros(len(points), dtype=np.float64)
        np.add.at(masses, tets.ravel(), np.repeat(share, 4))
    bad = np.flatnonzero(~np.isfinite(masses))
    if bad.size:
        raise InputError(f"density {density} g/mm³ gives vertex {bad[0]} an infinite mass "
                         f"({bad.size} such vertices): the masses overflow")
    in_a_tet = np.zeros(len(points), dtype=bool)
    in_a_tet[tets.ravel()] = True
    # A tet's volume is never 0 here, so a mass below MIN_MASS is an underflow.
    light = np.flatnonzero(in_a_tet & ~(masses >= MIN_MASS))
    if light.size:
        raise InputError(f"density {density} g/mm³ gives vertex {light[0]} no mass "
                         f"({light.size} such vertices): the masses underflow")
    return masses


class Model:
    """A tetrahedral heart model (mm, g).

    Attributes: ``points (n,3)``, ``tets (m,4)`` (positively oriented), ``fibers (n,3)``
    unit vectors or None, ``labels (n,)`` per-vertex integers with ``label_names``,
    ``masses (n,)`` lumped from tet volumes unless given, ``density`` (g/mm³),
    ``surfaces`` (name → (k,3) triangles), ``vertex_groups`` (name → vertex indices),
    ``point_data`` (name → per-vertex array), ``axis`` (unit long axis or None), ``name``.

    All arrays are validated and copied; a malformed input raises
    :class:`~cardiokin.errors.MeshError` or :class:`~cardiokin.errors.InputError`.
    """

    def __init__(self, points: npt.ArrayLike, tets: npt.ArrayLike,
                 fibers: npt.ArrayLike | None = None, labels: npt.ArrayLike | None = None,
                 label_names: Mapping[int, str] | None = None,
                 masses: npt.ArrayLike | None = None, density: float = DEFAULT_DENSITY,
                 surfaces: Mapping[str, npt.ArrayLike] | None = None,
                 vertex_groups: Mapping[str, npt.ArrayLike] | None = None,
                 point_data: Mapping[str, npt.ArrayLike] | None = None,
                 axis: npt.ArrayLike | None = None, name: str = "",
                 cell_labels: npt.ArrayLike | None = None) -> None:
        self.points: FloatArray = _validate_points(points)
        self.tets: IntArray = _validate_tets(tets, self.points)
        n = len(self.points)
        self.fibers: FloatArray | None = None if fibers is None else _validate_fibers(fibers, n)
        self.labels: IntArray = _validate_labels(labels, n)
        #: Per-tet labels (same name table), None where the model has only vertex labels.
        self.cell_labels: IntArray | None = (
            None if cell_labels is None
            else _int_array("cell_labels", cell_labels, (len(self.tets),),
                            f"(n_tets,) = ({len(self.tets)},)"))
        self.label_names: dict[int, str] = _validate_label_names(label_names)
        self.density: float = _validate_density(density)
        self.masses: FloatArray = (lumped_masses(self.points, self.tets, self.density)
                                   if masses is None else _validate_masses(masses, n))
        self.surfaces: dict[str, IntArray] = _validate_surfaces(surfaces, n)
        self.vertex_groups: dict[str, IntArray] = _validate_vertex_groups(vertex_groups, n)
        self.point_data: dict[str, np.ndarray] = _validate_point_data(point_data, n)
        self.axis: FloatArray | None = _validate_axis(axis)
        if not isinstance(name, str):
            raise InputError(f"name must be a str, got {type(name).__name__}")
        self.name: str = name

    @property
    def n_vertices(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_tets(self) -> int:
        return int(self.tets.shape[0])

    def tet_volumes(self) -> FloatArray:
        """Signed rest volume of every tet (mm³), all positive for a valid model."""
        return tet_volumes(self.points, self.tets)

    def total_volume(self) -> float:
        """Tissue volume at rest (mm³)."""
        return float(self.tet_volumes().sum())

    def require_fibers(self) -> FloatArray:
        """The fibre field, or an InputError saying how to get one."""
        if self.fibers is None:
            label = f"model {self.name!r}" if self.name else "this model"
            raise InputError(f"{label} has no fibers; generate a fibre field and attach it "
                             f"with Model.with_fibers(fibers)")
        return self.fibers

    def with_fibers(self, fibers: npt.ArrayLike) -> Model:
        """A copy of this model with another (validated, normalised) fibre field."""
        return Model(self.points, self.tets, fibers=fibers, labels=self.labels,
                     label_names=self.label_names, masses=self.masses, density=self.density,
                     surfaces=self.surfaces, vertex_groups=self.vertex_groups,
                     point_data=self.point_data, axis=self.axis, name=self.name,
                     cell_labels=self.cell_labels)

    def boundary_triangles(self) -> IntArray:
        """Boundary faces (k,3), oriented outward: tet faces that belong to one tet only.

        Ordered by tet index, then by face (b,c,d), (a,d,c), (a,b,d), (a,c,b).
        """
        return boundary_triangles(self.tets)

    def __repr__(self) -> str:
        fib = "with fibers" if self.fibers is not None else "no fibers"
        label = f" {self.name!r}" if self.name else ""
        return (f"<Model{label}: {self.n_vertices} vertices, {self.n_tets} tets, {fib}, "
                f"{self.total_volume():.6g} mm³>")

