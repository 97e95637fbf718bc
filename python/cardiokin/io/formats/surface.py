"""Closed triangle surfaces (STL, OBJ, PLY via meshio; VTP decoded in `vtp`) → tet models.

The surface must pass `cardiokin.geometry.closed_surface.check_surface` (closed, manifold,
free of self-intersections; errors number triangles from 0 in file order, of the chosen
region when one is chosen); only the vertices the triangles use are kept (a surface file
may list others); `cardiokin.geometry.tetrahedralize` fills the solid with gmsh
(``edge_length`` remeshes the surface first). ``region``/``region_array`` pick one region of
a multi-region surface, e.g. the LV myocardium (``RegionId`` 1) of a whole-heart template.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from cardiokin.documents import meshio_read
from cardiokin.errors import InputError, MeshError
from cardiokin.geometry.closed_surface import check_surface
from cardiokin.geometry.tetrahedralize import name_boundary, tetrahedralize
from cardiokin.io.formats.common import (
    FloatArray,
    Imported,
    IntArray,
    check_scale,
    integer_labels,
    make_model,
    names_list,
)
from cardiokin.io.formats.vtp import read_vtp
from cardiokin.model import Model

__all__ = ["read", "read_surface_arrays", "read_triangles", "volume_from_surface"]


# -- reading -----------------------------------------------------------------------------

def _read_meshio(path: Path) -> tuple[FloatArray, IntArray, dict[str, np.ndarray],
                                      dict[str, np.ndarray]]:
    if path.suffix.lower() == ".ply":
        with path.open("rb") as f:
            head = f.read(1 << 20)
        # meshio loops forever on a PLY header without its end.
        if head.startswith(b"ply") and b"end_header" not in head:
            raise InputError(f"{path.name}: truncated: the PLY header has no end_header")
    mesh = meshio_read(path, None, path.suffix.lstrip(".").upper())
    other = [f"{len(b.data)} {b.type}" for b in mesh.cells if b.type != "triangle"]
    if other:
        raise MeshError(f"{path.name}: has {', '.join(other)} cells; only triangles")
    blocks = [i for i, b in enumerate(mesh.cells) if b.type == "triangle"]
    if not blocks:
        raise MeshError(f"{path.name}: has no triangles")
    tris = np.concatenate([mesh.cells[i].data for i in blocks]).astype(np.int64)
    cells = {k: np.concatenate([np.asarray(v[i]) for i in blocks])
             for k, v in mesh.cell_data.items()}
    return np.asarray(mesh.points, dtype=np.float64)[:, :3], tris, dict(mesh.point_data), cells


def read_surface_arrays(path: Path) -> tuple[FloatArray, IntArray, dict[str, np.ndarray],
                                             dict[str, np.ndarray]]:
    """Points, triangles, point arrays and cell arrays of a triangle surface file."""
    return (read_vtp if path.suffix.lower() == ".vtp" else _read_meshio)(path)


def read_triangles(path: Path, scale: float = 1.0, region: int | None = None,
                   region_array: str = "RegionId") -> tuple[FloatArray, IntArray, list[str]]:
    """Points (scaled; the file's numbering) and triangles of a surface file, with notes."""
    factor = check_scale(scale)
    points, tris, point_arrays, cell_arrays = read_surface_arrays(path)
    if len(tris) == 0:
        raise MeshError(f"{path.name}: has no triangles")
    bad = np.flatnonzero(np.any((tris < 0) | (tris >= len(points)), axis=1))
    if bad.size:
        raise MeshError(f"{path.name}: triangle {bad[0]} references vertex "
                        f"{tris[bad[0]].tolist()}, but there are {len(points)} vertices")
    notes = []
    values = _region_values(point_arrays, cell_arrays, region_array)
    if region is None and len(values) > 1:
        notes.append(f"{path.name} has {len(values)} regions in {region_array} "
                     f"{values[:10]}; region (--region) picks one")
    if region is not None:
        tris = _select_region(tris, point_arrays, cell_arrays, region, region_array, path.name)
        notes.append(f"region {region_array} = {region}: {len(tris)} triangles")
    used = np.zeros(len(points), dtype=bool)
    used[tris.ravel()] = True
    if not used.all():
        notes.append(f"{np.count_nonzero(~used)} vertices of {path.name} are on no triangle "
                     "(not used)")
    pts = points * factor
    bad = np.flatnonzero(used & ~np.all(np.isfinite(pts), axis=1))
    if bad.size:
        raise MeshError(f"{path.name}: vertex {bad[0]} has a non-finite coordinate "
                        f"{pts[bad[0]].tolist()} ({bad.size} such vertices on triangles)")
    return pts, tris, notes


def _compact(points: FloatArray, tris: IntArray) -> tuple[FloatArray, IntArray]:
    """Only the vertices the triangles use, renumbered in order."""
    used = np.unique(tris)
    table = np.full(len(points), -1, dtype=np.int64)
    table[used] = np.arange(len(used))
    return points[used], table[tris]


def _region_values(point_arrays: Mapping[str, np.ndarray],
                   cell_arrays: Mapping[str, np.ndarray], name: str) -> list[int]:
    values = cell_arrays.get(name, point_arrays.get(name))
    if values is None or np.asarray(values).dtype.kind not in "iuf":
        return []
    finite = np.asarray(values)[np.isfinite(values)]
    return [int(v) for v in np.unique(finite)] if np.all(finite == np.round(finite)) else []


def _select_region(tris: IntArray, point_arrays: Mapping[str, np.ndarray],
                   cell_arrays: Mapping[str, np.ndarray], region: int, name: str,
                   source: str) -> IntArray:
    if name in cell_arrays:
        keep = integer_labels(cell_arrays[name], name, source) == region
    elif name in point_arrays:
        per_vertex = integer_labels(point_arrays[name], name, source)[tris] == region
        mixed = np.flatnonzero(per_vertex.any(axis=1) & ~per_vertex.all(axis=1))
        if mixed.size:
            raise MeshError(f"{source}: triangle {mixed[0]} has vertices inside and outside "
                            f"region {name} = {region}")
        keep = per_vertex.all(axis=1)
    else:
        raise InputError(f"{source}: region array {name!r} not found; point arrays: "
                         f"{names_list(sorted(point_arrays))}, cell arrays: "
                         f"{names_list(sorted(cell_arrays))}")
    if not keep.any():
        raise MeshError(f"{source}: no triangle has {name} = {region}")
    return tris[keep]


# -- the reader --------------------------------------------------------------------------

def volume_from_surface(points: FloatArray, tris: IntArray, source: str,
                        edge_length: float | None = None,
                        tri_names: list[str] | None = None, name: str = "",
                        checked: bool = False) -> tuple[Model, list[str]]:
    """Check (unless ``checked``), tetrahedralize and (with ``tri_names``) name the
    boundary."""
    if not checked:
        check_surface(points, tris, source)
    points, tris = _compact(points, tris)
    vol_points, tets, same = tetrahedralize(points, tris, edge_length, source)
    surfaces: dict[str, IntArray] = {}
    notes = [f"tetrahedralized with gmsh: {len(vol_points)} vertices, {len(tets)} tets"
             + (f" (surface remeshed at {edge_length:g} mm)" if edge_length else "")]
    if tri_names is not None:
        surfaces, worst = name_boundary(vol_points, tets, points, tris, tri_names, same)
        if worst > 0:
            notes.append(f"surface names carried to the remeshed boundary by the nearest "
                         f"input triangle (largest distance {worst:.3g} mm)")
    model = make_model(source, points=vol_points, tets=tets, surfaces=surfaces,
                       name=name)
    return model, notes


def read(path: Path, edge_length: float | None = None, scale: float = 1.0,
         region: int | None = None, region_array: str = "RegionId") -> Imported:
    """Read a closed surface file and tetrahedralize the solid it bounds."""
    points, tris, notes = read_triangles(path, scale, region, region_array)
    try:
        model, more = volume_from_surface(points, tris, path.name, edge_length, name=path.stem)
    except MeshError as exc:
        hint = [n for n in notes if "picks one" in n]  # several regions, none chosen
        if hint:
            raise MeshError(f"{exc}; {hint[0]}") from None
        raise
    return Imported(model, notes + more)
