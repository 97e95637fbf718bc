"""Landmarks of an imported ventricle: the long axis, the LV apex, the base and the mitral
ring.

Imported meshes seldom carry them, but rule-based fibres and the LV measures need them.
The LV endocardium of a real mesh is open where the valves are: its boundary loops are the
valve rings. The base is their centroid; the apex is the epicardial vertex farthest from
it; the long axis points from the apex to the base; the mitral ring is the loop of a
surface named "mitral" when there is one, else the largest loop. Nothing already on the
model is replaced, and every inference is reported.
"""

from __future__ import annotations

import numpy as np

from cardiokin.errors import InputError
from cardiokin.measures.volume import boundary_loops
from cardiokin.model import Model


def with_landmarks(model: Model) -> tuple[Model, list[str]]:
    """The model with axis, vertex_groups 'lv_apex' and 'mitral_ring' filled in where
    missing (positions in mm), and notes saying what was inferred."""
    if "lv_endocardium" not in model.surfaces:
        return model, []
    need_axis = model.axis is None
    need_apex = "lv_apex" not in model.vertex_groups
    need_ring = "mitral_ring" not in model.vertex_groups
    need_base = not ({"base"} & (set(model.vertex_groups) | set(model.surfaces))
                     or "excluded" in model.label_names.values())
    if not (need_axis or need_apex or need_ring or need_base):
        return model, []
    loops = boundary_loops(model.surfaces["lv_endocardium"])
    if not loops:
        raise InputError(f"{model.name or 'model'}: lv_endocardium is closed, so the valve "
                         "rings (and the base) cannot be found; give Model.axis and "
                         "vertex_groups 'lv_apex' and 'mitral_ring'")
    ring_vertices = np.unique(np.concatenate(loops))
    base = model.points[ring_vertices].mean(axis=0)
    groups = dict(model.vertex_groups)
    notes = []
    if need_apex:
        candidates = np.unique(model.surfaces.get("epicardium", model.surfaces["lv_endocardium"]))
        far = candidates[np.argmax(np.linalg.norm(model.points[candidates] - base, axis=1))]
        groups["lv_apex"] = np.array([far])
        notes.append(f"lv_apex inferred: vertex {far}, the epicardial vertex farthest from the "
                     "valve rings' centroid")
    if need_base:
        groups["base"] = ring_vertices
        notes.append(f"base inferred: the {len(ring_vertices)} vertices of the LV endocardium's "
                     f"{len(loops)} valve rings")
    if need_ring:
        groups["mitral_ring"] = _mitral_loop(model, loops)
        notes.append(f"mitral_ring inferred: {len(groups['mitral_ring'])} vertices")
    axis = model.axis
    if need_axis:
        apex = model.points[groups["lv_apex"][0]]
        axis = (base - apex) / np.linalg.norm(base - apex)
        notes.append(f"long axis inferred from the apex to the valve rings: {np.round(axis, 4)}")
    return Model(model.points, model.tets, fibers=model.fibers, labels=model.labels,
                 label_names=model.label_names, masses=model.masses, density=model.density,
                 surfaces=model.surfaces, vertex_groups=groups, point_data=model.point_data,
                 axis=axis, name=model.name, cell_labels=model.cell_labels), notes


def _mitral_loop(model: Model, loops: list[np.ndarray]) -> np.ndarray:
    mitral = [tris for name, tris in model.surfaces.items() if "mitral" in name.lower()]
    if mitral:
        on_mitral = np.unique(np.concatenate(mitral))
        touching = [loop for loop in loops if np.isin(loop, on_mitral).any()]
        if touching:
            return np.asarray(max(touching, key=len), dtype=np.int64)
    return np.asarray(max(loops, key=len), dtype=np.int64)
