"""The viewer's preparation step: a model with its timing and activation as the arrays of
the web model format (docs/web.md), which `cardiokin.io.web_model` writes.

Beyond the model's own arrays the page gets: per-tet labels (each tet's most common corner
label where the model has vertex labels only), a transmural depth for peeling (the
model's `point_data["depth"]`, else `fallback_depth`), each chamber's endocardial
triangles and openings (their boundary loops, which the page closes by a fan as the native
cavity volume does) and the LV wall-thickness vertex pairs of the LV measures.

The model is written in the core's vertex order (reverse Cuthill–McKee,
`cardiokin.ordering`), as `Simulation` numbers it inside: the page never shows a vertex
index, so it gets the locality without a permutation to undo.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from cardiokin.errors import InputError
from cardiokin.io.web_model import DEFAULT_CURVE_LABEL, write_web_files
from cardiokin.measures.chambers import CHAMBER_SURFACES, model_chambers
from cardiokin.measures.lv import LVMeasures
from cardiokin.mesh import boundary_loops
from cardiokin.model import Model
from cardiokin.ordering import VertexOrder
from cardiokin.params import PAPER_TRANSMURAL_SHARE, SolverParams
from cardiokin.simulation import WALL_NORMAL, model_wall_normals
from cardiokin.supports import Supports
from cardiokin.timing import Timing

__all__ = ["fallback_depth", "lv_thickness_pairs", "write_web_model"]


def write_web_model(folder: str | Path, model: Model, timing: Timing,
                    simulation_kwargs: Mapping[str, Any], activation: npt.ArrayLike,
                    solver: SolverParams | None = None,
                    supports: Supports | None = None) -> Path:
    """Writes the model folder (`model.json` + `model.bin`) of `model`; returns the JSON path.

    `simulation_kwargs` is `Timing.simulation_kwargs(...)` (its "activation_delay", s per
    vertex, when present; else no delay); `activation` is the activation time of every
    vertex (s, for colouring); `solver` the parameters the page starts with (default
    `SolverParams()`); `supports` hold the page's heart as they hold `cardiokin run`'s.
    """
    model.require_fibers()
    arrays = _core_arrays(model, simulation_kwargs, activation)
    boundary = _boundary_arrays(model, supports, arrays)
    chambers = _chamber_arrays(model, arrays)
    pairs = lv_thickness_pairs(model)
    if pairs is not None:
        arrays["lv_thickness_pairs"] = pairs
    solver = solver or SolverParams()
    if solver.transmural_share != PAPER_TRANSMURAL_SHARE or WALL_NORMAL in model.point_data:
        arrays[WALL_NORMAL] = model_wall_normals(model, solver.transmural_share)  # β's slider too
    order = VertexOrder.of_mesh(model.n_vertices, model.tets)
    return write_web_files(folder, model, in_order(arrays, order), chambers, timing, solver,
                           boundary)


#: The web model's arrays with one row per vertex; NOT_VERTEX_INDEXED are per tet or per
#: sliding vertex; every other array holds vertex indices.
PER_VERTEX = ("positions", "masses", "fibers", "labels", "delay", "activation", "depth",
              "wall_normal", "vertex_max_contraction")
NOT_VERTEX_INDEXED = ("cell_labels", "sliding_stiffness")


def in_order(arrays: Mapping[str, np.ndarray], order: VertexOrder) -> dict[str, np.ndarray]:
    """The web model's arrays with the vertices numbered by `order`."""
    out = {}
    for name, arr in arrays.items():
        if name in PER_VERTEX:
            out[name] = order.to_internal(arr)
        elif name in NOT_VERTEX_INDEXED:
            out[name] = arr
        elif np.asarray(arr).dtype.kind in "iu":
            out[name] = order.renumber(arr)
        else:
            raise AssertionError(f"web model array {name!r} is neither per vertex nor indices")
    return out


def _core_arrays(model: Model, kwargs: Mapping[str, Any],
                 activation: npt.ArrayLike) -> dict[str, np.ndarray]:
    n = model.n_vertices
    _check_labels("labels", model.labels)
    cells = model.cell_labels if model.cell_labels is not None else _cell_labels(model)
    _check_labels("cell_labels", cells)
    delay = np.asarray(kwargs.get("activation_delay", np.zeros(n)), dtype=np.float64)
    act = np.asarray(activation, dtype=np.float64)
    for name, arr in (("activation_delay", delay), ("activation", act)):
        if arr.shape != (n,) or not np.isfinite(arr).all():
            raise InputError(f"{name} must hold {n} finite values (s), got shape {arr.shape}")
    depth = model.point_data.get("depth")
    depth = fallback_depth(model) if depth is None else np.asarray(depth, dtype=np.float64)
    arrays: dict[str, np.ndarray] = {
        "positions": model.points, "tets": model.tets, "masses": model.masses,
        "fibers": model.require_fibers(), "labels": model.labels.astype(np.uint8),
        "cell_labels": cells.astype(np.uint8), "boundary": model.boundary_triangles(),
        "delay": delay, "activation": act.astype(np.float32), "depth": depth.astype(np.float32)}
    if kwargs.get("vertex_max_contraction") is not None:  # a regional [contraction]
        arrays["vertex_max_contraction"] = np.asarray(kwargs["vertex_max_contraction"],
                                                      dtype=np.float64)
    return arrays


def _check_labels(name: str, labels: np.ndarray) -> None:
    bad = np.flatnonzero((labels < 0) | (labels >= DEFAULT_CURVE_LABEL))
    if bad.size:
        raise InputError(f"{name}[{bad[0]}] is {labels[bad[0]]}; the viewer needs labels in "
                         f"0..{DEFAULT_CURVE_LABEL - 1}")


def _cell_labels(model: Model) -> np.ndarray:
    """Where the model has vertex labels only: each tet takes its corners' most common
    label (the smallest among ties)."""
    corner = np.sort(model.labels[model.tets], axis=1)
    votes = (corner[:, :, None] == corner[:, None, :]).sum(axis=2)
    return np.asarray(corner[np.arange(len(corner)), np.argmax(votes, axis=1)])


def fallback_depth(model: Model) -> np.ndarray:
    """Transmural depth for a model without point_data["depth"]: d_epi / (d_epi + d_endo),
    the distances to the nearest vertex of the "epicardium" and of the LV endocardium
    ("lv_endocardium", else "endocardium"); 0 everywhere where either surface is missing."""
    epi = model.surfaces.get("epicardium")
    endo = model.surfaces.get("lv_endocardium", model.surfaces.get("endocardium"))
    if epi is None or endo is None or not len(epi) or not len(endo):
        return np.zeros(model.n_vertices)
    x = model.points
    d_epi, _ = cKDTree(x[np.unique(epi)]).query(x)
    d_endo, _ = cKDTree(x[np.unique(endo)]).query(x)
    total = d_epi + d_endo
    return np.divide(d_epi, total, out=np.zeros_like(total), where=total > 0)


def _chamber_arrays(model: Model, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Each chamber's endocardial triangles and openings (boundary loops, in order)."""
    chambers: dict[str, Any] = {}
    for chamber in model_chambers(model):
        surface = CHAMBER_SURFACES[chamber]
        tris = model.surfaces[surface]
        arrays[surface] = tris
        openings = []
        for i, loop in enumerate(boundary_loops(tris)):
            name = f"{chamber.lower()}_opening_{i}"
            arrays[name] = loop
            openings.append(name)
        chambers[chamber] = {"triangles": surface, "openings": openings}
    return chambers


def _boundary_arrays(model: Model, supports: Supports | None,
                     arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The supports' arrays (the pericardial triangles, the sliding vertices and their
    stiffness, the anchored vertices and those that place the heart) and the anchors'
    stiffness; {"pericardium": false}
    where the heart floats."""
    if supports is None:
        return {"pericardium": False}
    supports.validate_for(model)
    names = {"surface": "pericardium_triangles", "sliding": "sliding_vertices",
             "stiffness": "sliding_stiffness", "anchored": "anchored_vertices",
             "placing": "placing_vertices"}
    for field, name in names.items():
        arrays[name] = np.asarray(getattr(supports, field))
    return {"pericardium": True, **names, "anchor_stiffness": supports.anchor_stiffness,
            "stiffness_profile": supports.profile, "anchors": dict(supports.anchors)}


def lv_thickness_pairs(model: Model) -> np.ndarray | None:
    """(endocardial, epicardial) vertex pairs whose mean distance is the LV wall thickness
    of `cardiokin.measures.lv.LVMeasures` (the same pairs); None without LV landmarks."""
    try:
        lv = LVMeasures(model)
    except InputError:
        return None
    return np.stack([lv.endo_pairs, lv.epi_pairs], axis=1)
