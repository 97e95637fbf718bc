"""Shape measures of the simplified LV cylinder (the paper's Fig. 4A and Fig. 5B-E).

All take deformed positions `points` (n, 3) in mm and the `Model` built by
`cardiokin.geometry.lv_cylinder` (its vertex groups, endocardium surface and axis).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cardiokin.errors import InputError
from cardiokin.measures.volume import closed_cavity_volume

if TYPE_CHECKING:
    from cardiokin.model import Model


def wall_thickness(points: ArrayLike, model: Model) -> float:
    """W (mm): mean over (theta, z) grid positions of |outer - inner| vertex distance."""
    pts = _points(points, model)
    inner, outer = _group(model, "inner_grid"), _group(model, "outer_grid")
    return float(np.linalg.norm(pts[outer] - pts[inner], axis=-1).mean())


def length(points: ArrayLike, model: Model) -> float:
    """L (mm): mean height of the "top" vertices minus that of the "bottom" ones."""
    pts = _points(points, model)
    height = pts @ _axis(model)
    return float(height[_group(model, "top")].mean() - height[_group(model, "bottom")].mean())


def cavity_volume(points: ArrayLike, model: Model) -> float:
    """V (mm^3): volume inside the endocardium, its open ends closed by flat fans."""
    return closed_cavity_volume(_points(points, model), model.surfaces["endocardium"])


def slant_angle_deg(points: ArrayLike, model: Model) -> float:
    """S_ext (degrees): mean twist angle of the outer wall's initially vertical lines.

    For each outer line, d runs from its bottom to its top vertex; the angle is
    atan2(d . e_theta, d . axis), with e_theta the counter-clockwise (seen from +axis)
    direction at the line's midpoint about the axis through the outer wall's centroid.
    Positive = top turned counter-clockwise. This is the angle between axis and line
    whenever the line does not lean radially (e.g. a pure twist); radial lean, which
    axial shortening of a barrel-shaped wall produces, is left out so S_ext measures twist.
    """
    pts = _points(points, model)
    outer = _group(model, "outer_grid")
    e_z = _axis(model)
    bottom, top = pts[outer[:, 0]], pts[outer[:, -1]]
    centre = pts[outer].reshape(-1, 3).mean(axis=0)
    mid = 0.5 * (bottom + top) - centre
    radial = mid - np.outer(mid @ e_z, e_z)
    e_theta = np.cross(e_z, radial / np.linalg.norm(radial, axis=1, keepdims=True))
    d = top - bottom
    angle = np.arctan2(np.einsum("ij,ij->i", d, e_theta), d @ e_z)
    return float(np.degrees(angle).mean())


#: The measures of the cylinder by name: W (mm), L (mm), V (mm^3), S_ext (degrees).
CYLINDER_MEASURES: dict[str, Callable[[ArrayLike, Model], float]] = {
    "W": wall_thickness, "L": length, "V": cavity_volume, "S_ext": slant_angle_deg}


def cylinder_measures(points: ArrayLike, model: Model) -> dict[str, float]:
    """{"W": mm, "L": mm, "V": mm^3, "S_ext": degrees} for one frame of the LV cylinder."""
    return {name: measure(points, model) for name, measure in CYLINDER_MEASURES.items()}


def ejection_fraction(volumes: Sequence[float] | ArrayLike) -> float:
    """EF (unitless): 1 - min(V) / V[0], volumes (mm^3) over a beat starting at rest."""
    v = np.asarray(volumes, dtype=np.float64).reshape(-1)
    if v.size == 0 or not np.isfinite(v).all():
        raise InputError("volumes must be a non-empty sequence of finite numbers")
    if v[0] <= 0:
        raise InputError(f"the first (end-diastolic) volume must be positive, got {v[0]}")
    return float(1.0 - v.min() / v[0])


def _points(points: ArrayLike, model: Model) -> NDArray[np.float64]:
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape != (model.n_vertices, 3):
        raise InputError(f"points must have shape ({model.n_vertices}, 3), got {pts.shape}")
    return pts


def _group(model: Model, name: str) -> NDArray[np.int64]:
    if name not in model.vertex_groups:
        raise InputError(f"model {model.name!r} has no vertex group {name!r}; build it with "
                         "cardiokin.geometry.lv_cylinder")
    return model.vertex_groups[name]


def _axis(model: Model) -> NDArray[np.float64]:
    axis = np.array([0.0, 0.0, 1.0]) if model.axis is None else np.asarray(model.axis)
    return axis / np.linalg.norm(axis)
