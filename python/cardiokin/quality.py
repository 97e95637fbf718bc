"""What a model holds and how good its mesh is: :func:`mesh_report` and its text form.

The report (a JSON-ready dict) gives counts, labels, named surfaces, fibres, the tissue
volume, edge lengths, dihedral angles, inverted and degenerate tets, connected components
and unreferenced vertices. A valid :class:`~cardiokin.model.Model` has no inverted,
degenerate or unreferenced ones (it refuses them), so those counts say that the checks ran.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from cardiokin.mesh import tet_volumes
from cardiokin.model import DEGENERATE_TET_TOLERANCE, Model
from cardiokin.units import MM3_PER_ML

__all__ = ["dihedral_angles", "format_report", "mesh_report"]

_EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


def dihedral_angles(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """The six interior dihedral angles of every tet, (m, 6) in degrees.

    The angle at edge (i, j) lies between the two faces through it, the faces opposite
    the other two corners k, l; with outward face normals it is π − angle(n_k, n_l).
    """
    p = points[tets]
    normals = []
    for k in range(4):  # outward normal of the face opposite corner k
        a, b, c = (p[:, m] for m in range(4) if m != k)
        n = np.cross(b - a, c - a)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        side = np.einsum("ij,ij->i", n, p[:, k] - a)
        normals.append(np.where(side[:, None] > 0, -n, n))
    out = np.empty((len(tets), 6))
    for e, (i, j) in enumerate(_EDGES):
        k, m = (c for c in range(4) if c not in (i, j))
        cos = np.clip(np.einsum("ij,ij->i", normals[k], normals[m]), -1.0, 1.0)
        out[:, e] = 180.0 - np.degrees(np.arccos(cos))
    return out


def _components(n: int, tets: np.ndarray) -> int:
    rows = np.repeat(tets[:, 0], 3)
    cols = tets[:, 1:].ravel()
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    used = np.zeros(n, dtype=bool)
    used[tets.ravel()] = True
    _, ids = connected_components(graph, directed=False)
    return int(len(np.unique(ids[used])))


def _labels(model: Model) -> dict[str, dict[str, int]]:
    out: dict[str, dict[str, int]] = {}
    present = set(np.unique(model.labels).tolist())
    if model.cell_labels is not None:
        present |= set(np.unique(model.cell_labels).tolist())
    for label in sorted(present):
        entry = {"label": int(label), "vertices": int(np.count_nonzero(model.labels == label))}
        if model.cell_labels is not None:
            entry["tets"] = int(np.count_nonzero(model.cell_labels == label))
        out[model.label_names.get(label, f"label_{label}")] = entry
    return out


def mesh_report(model: Model) -> dict[str, Any]:
    """Counts, labels, surfaces, fibres and mesh quality of ``model`` (mm, mm³, degrees)."""
    vol = tet_volumes(model.points, model.tets)
    p = model.points[model.tets]
    lengths = np.stack([np.linalg.norm(p[:, a] - p[:, b], axis=1) for a, b in _EDGES], axis=1)
    flat = np.abs(vol) <= DEGENERATE_TET_TOLERANCE * lengths.max(axis=1) ** 3
    angles = dihedral_angles(model.points, model.tets)
    used = np.zeros(model.n_vertices, dtype=bool)
    used[model.tets.ravel()] = True
    low, high = model.points.min(axis=0), model.points.max(axis=0)
    return {
        "name": model.name,
        "vertices": model.n_vertices,
        "tets": model.n_tets,
        "boundary_triangles": int(len(model.boundary_triangles())),
        "labels": _labels(model),
        "cell_labels": model.cell_labels is not None,
        "surfaces": {k: int(len(v)) for k, v in model.surfaces.items()},
        "vertex_groups": {k: int(len(v)) for k, v in model.vertex_groups.items()},
        "point_data": sorted(model.point_data),
        "fibers": model.fibers is not None,
        "axis": None if model.axis is None else model.axis.tolist(),
        "volume_mm3": float(vol.sum()),
        "volume_ml": float(vol.sum() / MM3_PER_ML),
        "bounding_box_mm": {"min": low.tolist(), "max": high.tolist(),
                            "size": (high - low).tolist()},
        "edge_length_mm": {"min": float(lengths.min()), "mean": float(lengths.mean()),
                           "max": float(lengths.max())},
        "dihedral_angle_deg": {"min": float(angles.min()), "max": float(angles.max())},
        "inverted_tets": int(np.count_nonzero((vol < 0) & ~flat)),
        "degenerate_tets": int(np.count_nonzero(flat)),
        "connected_components": _components(model.n_vertices, model.tets),
        "unreferenced_vertices": int(np.count_nonzero(~used)),
    }


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def format_report(report: dict[str, Any], notes: list[str] | None = None) -> str:
    """The report as aligned text lines (and the import notes, when given)."""
    r = report
    size = " × ".join(_fmt(s) for s in r["bounding_box_mm"]["size"])
    edge, dihedral = r["edge_length_mm"], r["dihedral_angle_deg"]
    lines = [
        f"model:        {r['name'] or '(unnamed)'}",
        f"vertices:     {r['vertices']}",
        f"tets:         {r['tets']} ({r['boundary_triangles']} boundary triangles)",
        f"volume:       {_fmt(r['volume_mm3'])} mm³ = {_fmt(r['volume_ml'])} mL",
        f"extent:       {size} mm",
        f"edge length:  {_fmt(edge['min'])} … {_fmt(edge['max'])} mm "
        f"(mean {_fmt(edge['mean'])})",
        f"dihedral:     {_fmt(dihedral['min'])}° … {_fmt(dihedral['max'])}°",
        f"inverted:     {r['inverted_tets']} tets, degenerate: {r['degenerate_tets']} tets",
        f"components:   {r['connected_components']}, unreferenced vertices: "
        f"{r['unreferenced_vertices']}",
        f"fibres:       {'yes' if r['fibers'] else 'no'}",
        "labels:       " + (", ".join(
            f"{name} ({v['label']}): {v['vertices']} vertices"
            + (f", {v['tets']} tets" if "tets" in v else "")
            for name, v in r["labels"].items()) or "(none)"),
        "surfaces:     " + (", ".join(f"{k}: {v} triangles" for k, v in r["surfaces"].items())
                            or "(none)"),
    ]
    if r["vertex_groups"]:
        lines.append("groups:       " + ", ".join(f"{k}: {v}" for k, v in
                                                   r["vertex_groups"].items()))
    if r["point_data"]:
        lines.append("point data:   " + ", ".join(r["point_data"]))
    if r["axis"] is not None:
        lines.append("axis:         " + ", ".join(_fmt(a) for a in r["axis"]))
    for note in notes or []:
        lines.append(f"note:         {note}")
    return "\n".join(lines)
