"""The whole-heart template surfaces in the heart frame (mm).

The template (Kong & Shadden's HeartDeformNets whole-heart template, ``wh_template.vtp``)
holds seven closed triangle surfaces told apart by the point array ``RegionId``: the LV
myocardium and the blood pools of the LA, LV, RA, RV, aorta and pulmonary artery. Its
coordinates are normalised to the image cube; ``scale`` (mm per unit) makes them
millimetres. (Its cell array ``Face_ID``, the caps where the vessels were cut, is not
needed: the grown walls close every vessel.)

Heart frame (the idealized heart's): the LV long axis is +z, from the LV epicardial apex
(the LV-myocardium vertex farthest from the mitral orifice) to the mitral orifice's centre
(the centroid of the LV pool's vertices within ``CONTACT_MM`` of the LA pool), which is the
origin; the RV lies on the −x side (its pool's centroid has y = 0, x < 0). A rotation, so
the anatomy keeps its handedness.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from cardiokin.errors import InputError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: RegionId of each structure (the dataset's SOURCE.md, after create_template.py).
REGION_IDS = {"lv_myocardium": 1, "la": 2, "lv": 3, "ra": 4, "rv": 5, "aorta": 6,
              "pulmonary_artery": 7}
#: Pool vertices within this distance (mm) of another pool touch it (a valve orifice).
CONTACT_MM = 2.0


@dataclass(frozen=True)
class Template:
    """The template's closed surfaces in the heart frame (mm)."""

    points: FloatArray
    surfaces: dict[str, IntArray]  #: structure name → its closed triangles (into points)
    rotation: FloatArray  #: heart frame = rotation @ (scale · file coordinates − shift)
    shift: FloatArray


def read_template(path: Path, scale: float) -> Template:
    """The template at `path` in the heart frame, `scale` mm per file unit."""
    from cardiokin.io.formats.vtp import read_vtp

    points, tris, point_arrays, _ = read_vtp(path)
    if "RegionId" not in point_arrays:
        raise InputError(f"{path.name}: no point array 'RegionId'; it is not the whole-heart "
                         "template")
    region = np.asarray(point_arrays["RegionId"]).astype(np.int64)[tris[:, 0]]
    surfaces = {name: tris[region == rid] for name, rid in REGION_IDS.items()}
    missing = [name for name, t in surfaces.items() if len(t) == 0]
    if missing:
        raise InputError(f"{path.name}: no triangles with the RegionId of {missing}")
    mm = points * scale
    shift, rotation = _heart_frame(mm, surfaces)
    return Template((mm - shift) @ rotation.T, surfaces, rotation, shift)


def _heart_frame(points: FloatArray, surfaces: dict[str, IntArray]) -> tuple[FloatArray,
                                                                             FloatArray]:
    """(origin, rotation) of the heart frame (module docstring)."""
    lv = np.unique(surfaces["lv"])
    near_la, _ = cKDTree(points[np.unique(surfaces["la"])]).query(points[lv])
    orifice = lv[near_la <= CONTACT_MM]
    if orifice.size == 0:
        raise InputError("the template's LV and LA pools do not touch: no mitral orifice")
    mitral = points[orifice].mean(axis=0)
    myo = np.unique(surfaces["lv_myocardium"])
    apex = points[myo[np.argmax(np.linalg.norm(points[myo] - mitral, axis=1))]]
    e_z = (mitral - apex) / np.linalg.norm(mitral - apex)
    rv = points[np.unique(surfaces["rv"])].mean(axis=0) - points[lv].mean(axis=0)
    e_x = -(rv - (rv @ e_z) * e_z)
    e_x /= np.linalg.norm(e_x)
    return mitral, np.stack([e_x, np.cross(e_z, e_x), e_z])
