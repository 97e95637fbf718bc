"""Analytic fibre fields: a helix/transverse field for cylinder-like ventricles, constants.

Convention for the helix field (the paper's alpha_helix and alpha_trans, Fig. 4B):
at a point with cylindrical unit vectors e_r (outward from the axis), e_z (the axis) and
e_theta = e_z x e_r (counter-clockwise seen from +z),

    fibre = cos(h) [cos(t) e_theta + sin(t) e_r] + sin(h) e_z,

where the helix angle h is the inclination from the plane perpendicular to the axis,
varying linearly with depth from `helix_endo` (depth 0, endocardium) to `helix_epi`
(depth 1, epicardium), and the transverse angle t turns the fibre outward (toward e_r)
within that plane. Positive h tilts the fibre toward +z when followed counter-clockwise.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cardiokin.errors import InputError


def helix_angle(depth: ArrayLike, helix_endo: float = 60.0,
                helix_epi: float = -60.0) -> NDArray[np.float64]:
    """Helix angle (degrees) linear in depth (0 endocardium .. 1 epicardium, unitless)."""
    d = _depth(depth)
    return helix_endo + (helix_epi - helix_endo) * d


def helix_fibers(points: ArrayLike, depth: ArrayLike, helix_endo: float = 60.0,
                 helix_epi: float = -60.0, transverse: float | ArrayLike = 0.0,
                 axis: Sequence[float] = (0.0, 0.0, 1.0),
                 origin: Sequence[float] = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
    """Unit fibre directions (n, 3) for a cylinder-like ventricle (see module docstring).

    points: (n, 3) in mm; depth: (n,) in [0, 1]; angles in degrees (transverse may be
    per point); axis: direction of the long axis; origin: a point (mm) on the axis.
    Raises InputError for a point on the axis, where e_r is undefined.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d = _depth(depth)
    if d.shape != (len(pts),):
        raise InputError(f"depth has shape {d.shape}, expected ({len(pts)},)")
    e_z = _unit(axis, "axis")
    rel = pts - np.asarray(origin, dtype=np.float64)
    radial = rel - np.outer(rel @ e_z, e_z)
    r = np.linalg.norm(radial, axis=1)
    scale = max(float(np.abs(rel).max(initial=0.0)), 1.0)
    if (r <= 1e-9 * scale).any():
        bad = int(np.argmax(r <= 1e-9 * scale))
        raise InputError(f"vertex {bad} lies on the axis; its circumferential direction "
                         "is undefined")
    e_r = radial / r[:, None]
    e_theta = np.cross(e_z, e_r)
    h = np.radians(helix_angle(d, helix_endo, helix_epi))[:, None]
    t = np.radians(np.broadcast_to(np.asarray(transverse, dtype=np.float64), d.shape))[:, None]
    fib = np.cos(h) * (np.cos(t) * e_theta + np.sin(t) * e_r) + np.sin(h) * e_z
    return fib / np.linalg.norm(fib, axis=1, keepdims=True)


def constant_fibers(n: int, direction: Sequence[float]) -> NDArray[np.float64]:
    """(n, 3) copies of the unit vector along `direction` (any nonzero 3-vector)."""
    if n < 0:
        raise InputError(f"vertex count must be >= 0, got {n}")
    return np.tile(_unit(direction, "fibre direction"), (n, 1))


def _unit(vector: Sequence[float] | ArrayLike, what: str) -> NDArray[np.float64]:
    v = np.asarray(vector, dtype=np.float64)
    norm = float(np.linalg.norm(v)) if v.shape == (3,) else 0.0
    if not np.isfinite(v).all() or norm == 0.0:
        raise InputError(f"{what} must be a finite nonzero 3-vector, got {v.tolist()}")
    return v / norm


def _depth(depth: ArrayLike) -> NDArray[np.float64]:
    d = np.asarray(depth, dtype=np.float64).reshape(-1)
    bad = ~np.isfinite(d) | (d < 0.0) | (d > 1.0)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"depth of vertex {i} is {d[i]}; depths must lie in [0, 1]")
    return d


def circumferential_fibers(points: ArrayLike, axis: ArrayLike | None = None
                           ) -> NDArray[np.float64]:
    """Unit fibres running around an axis through the centroid of `points` (mm).

    A simple rule for a single chamber without tagged surfaces (an atrium, say). The axis
    defaults to the points' direction of largest extent (principal axis); points on the
    axis itself take the mean direction of the others' as a placeholder, e_x ⊥ axis.
    """
    p = np.asarray(points, dtype=np.float64)
    centre = p.mean(axis=0)
    if axis is None:
        _, _, vt = np.linalg.svd(p - centre, full_matrices=False)
        a = vt[0]
    else:
        a = _unit(axis, "axis")
    around = np.cross(a, p - centre)
    length = np.linalg.norm(around, axis=1)
    tiny = length <= 1e-9 * max(float(length.max(initial=0.0)), 1e-300)
    fallback = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    around[tiny] = fallback
    length[tiny] = np.linalg.norm(fallback)
    return np.asarray(around / length[:, None], dtype=np.float64)
