"""What holds a heart in the body: the pericardium and anchors (docs/algorithm.md, "Supports").

A real heart is held by the pericardium, the diaphragm and the great vessels: the epicardium
slides along the pericardial sac, the apex rests on the diaphragm, the venous inlets and the
great vessels tether the base of the atria. `Supports` says which vertices of a model slide
on which rest surface and which are anchored to their rest positions, with stiffnesses (the
fraction of the way to the support the goal takes per frame, in [0, 1]);
`Supports.pericardium(model)` chooses them from a heart model:

- **pericardial surface**: the model's rest "epicardium" surface;
- **sliding**: the epicardial vertices of the ventricles (labels LV, RV, septum; every
  epicardial vertex where the model has none of them) that are not anchored. The atria and
  the atrioventricular plane stay free, so the base can descend while the atria stretch;
- **stiffness profile** (`STIFFNESS_PROFILES`): "apex-to-base" (the default) holds the
  apex hardest and lets go towards the base, k_i = stiffness · (1 − h_i)² with h_i the
  height of vertex i along the long axis from the LV apex (0) to the mitral plane (1,
  clipped to [0, 1]); "uniform" gives every sliding vertex `stiffness`. Models without the
  LV apex and mitral ring get the uniform one;
- **anchors** (`ANCHOR_RULES`): "venous-inlets" (the model's "venous_inlets" vertex group,
  else the roof of each atrium: its epicardial vertices in the top `ROOF_FRACTION` of the
  atrium's height along the long axis, where the pulmonary veins and venae cavae enter),
  "great-vessels" (the "great_vessels" vertex group, where the model has one) and "apex"
  (epicardial vertices within `APEX_FRACTION` of the apex–mitral distance of the LV apex,
  where the pericardium meets the diaphragm). A name that is a vertex group of the model
  anchors that group.

Units: mm. The defaults live here and nowhere else.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from cardiokin.errors import InputError
from cardiokin.labels import ATRIAL_LABELS, HEART_LABEL_NAMES, VENTRICULAR_LABELS
from cardiokin.model import Model
from cardiokin.params import (
    ANCHOR_RULES,
    ANCHOR_STIFFNESS,
    APEX_FRACTION,
    DEFAULT_ANCHORS,
    DEFAULT_PROFILE,
    PERICARDIUM_STIFFNESS,
    PLACING_ANCHORS,
    ROOF_FRACTION,
    STIFFNESS_PROFILES,
)

__all__ = ["ANCHOR_RULES", "ANCHOR_STIFFNESS", "APEX_FRACTION", "DEFAULT_ANCHORS",
           "DEFAULT_PROFILE", "PERICARDIUM_STIFFNESS", "ROOF_FRACTION", "STIFFNESS_PROFILES",
           "Supports"]

IntArray = npt.NDArray[np.int64]



@dataclass(frozen=True, eq=False)
class Supports:
    """The pericardium (`surface` triangles at rest, `sliding` vertices, `stiffness`) and the
    `anchored` vertices (`anchor_stiffness`); `anchors` counts what the anchors are and
    `profile` says how the stiffness was chosen."""

    surface: IntArray
    sliding: IntArray
    anchored: IntArray
    #: A number, or one per sliding vertex.
    stiffness: npt.ArrayLike = PERICARDIUM_STIFFNESS
    anchor_stiffness: float = ANCHOR_STIFFNESS
    anchors: dict[str, int] = field(default_factory=dict)
    profile: str = "given"
    #: Anchored vertices that place the heart (their centroid kept at rest by a rigid motion
    #: of the whole goal each frame, turned to align the other anchors); empty: the heart's
    #: centre of mass places it.
    placing: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))

    def __post_init__(self) -> None:
        object.__setattr__(self, "surface", _indices("surface", self.surface, (-1, 3)))
        object.__setattr__(self, "sliding", _indices("sliding", self.sliding, (-1,)))
        object.__setattr__(self, "anchored", _indices("anchored", self.anchored, (-1,)))
        object.__setattr__(self, "placing", _indices("placing", self.placing, (-1,)))
        if not np.isin(self.placing, self.anchored).all():
            raise InputError("supports: placing vertices must be anchored vertices")
        object.__setattr__(self, "stiffness", _per_vertex_stiffness(self.stiffness,
                                                                    len(self.sliding)))
        _check_stiffness("anchor_stiffness", self.anchor_stiffness)
        if len(self.sliding) and not len(self.surface):
            raise InputError("sliding vertices need a pericardial surface (no triangles given)")

    @classmethod
    def pericardium(cls, model: Model, *, stiffness: float = PERICARDIUM_STIFFNESS,
                    profile: str = DEFAULT_PROFILE, anchor_stiffness: float = ANCHOR_STIFFNESS,
                    anchors: Sequence[str] = DEFAULT_ANCHORS) -> Supports:
        """The supports of a heart model (module docstring); `anchors` are rule names or
        vertex groups of the model."""
        surface = model.surfaces.get("epicardium")
        if surface is None or not len(surface):
            raise InputError(f"model {model.name!r} has no 'epicardium' surface, which the "
                             "pericardium slides on; give the model one or switch the "
                             "pericardium off")
        if profile not in STIFFNESS_PROFILES:
            raise InputError(f"stiffness profile must be one of {', '.join(STIFFNESS_PROFILES)}; "
                             f"got {profile!r}")
        _check_stiffness("stiffness", stiffness)
        epicardium = np.unique(surface)
        chosen = {name: _anchor_vertices(model, epicardium, name) for name in anchors}
        anchored = np.unique(np.concatenate([np.zeros(0, np.int64), *chosen.values()]))
        sliding = np.setdiff1d(_ventricular(model, epicardium), anchored)
        placing = np.unique(np.concatenate([np.zeros(0, np.int64), *(
            chosen[name] for name in PLACING_ANCHORS if name in chosen)]))
        counts = {name: len(v) for name, v in chosen.items()}
        height = _apex_to_base(model, sliding) if profile == "apex-to-base" else None
        if height is None:
            return cls(surface, sliding, anchored, stiffness, anchor_stiffness, counts,
                       "uniform", placing)
        return cls(surface, sliding, anchored, stiffness * (1.0 - height) ** 2,
                   anchor_stiffness, counts, profile, placing)

    @property
    def sliding_stiffness(self) -> npt.NDArray[np.float64]:
        """k of each sliding vertex."""
        return np.asarray(self.stiffness, dtype=np.float64)

    def validate_for(self, model: Model) -> None:
        """Raises InputError where an index lies outside the model."""
        n = model.n_vertices
        for name in ("surface", "sliding", "anchored", "placing"):
            bad = np.flatnonzero(getattr(self, name).ravel() >= n)
            if bad.size:
                raise InputError(f"supports: {name} entry {bad[0]} is vertex "
                                 f"{getattr(self, name).ravel()[bad[0]]}, but the model has "
                                 f"{n} vertices")

    def describe(self) -> dict[str, Any]:
        """What holds the model, for run.json and summary.json."""
        k = self.sliding_stiffness
        return {"pericardium": bool(len(self.sliding)), "sliding_vertices": len(self.sliding),
                "anchored_vertices": len(self.anchored),
                "stiffness": float(k.max()) if k.size else 0.0,
                "mean_stiffness": float(k.mean()) if k.size else 0.0,
                "stiffness_profile": self.profile, "anchor_stiffness": self.anchor_stiffness,
                "anchors": dict(self.anchors), "placing_vertices": len(self.placing)}


def _indices(name: str, value: Any, shape: tuple[int, ...]) -> IntArray:
    arr = np.asarray(value)
    if arr.size == 0:
        return np.zeros((0, *shape[1:]), dtype=np.int64)
    if arr.dtype.kind not in "iu":
        raise InputError(f"supports: {name} must hold vertex indices (integers), got dtype "
                         f"{arr.dtype}")
    if arr.ndim != len(shape) or (len(shape) == 2 and arr.shape[1] != shape[1]):
        what = "(k, 3)" if len(shape) == 2 else "(k,)"
        raise InputError(f"supports: {name} must have shape {what}, got {arr.shape}")
    if arr.min() < 0:
        raise InputError(f"supports: {name} holds the negative vertex index {arr.min()}")
    return np.array(arr, dtype=np.int64)


def _per_vertex_stiffness(value: npt.ArrayLike, n: int) -> npt.NDArray[np.float64]:
    k = np.asarray(value)
    if k.dtype.kind not in "iuf" or k.ndim > 1:
        raise InputError(f"supports: stiffness must be a number or one per sliding vertex, "
                         f"got {value!r}")
    k = np.broadcast_to(k.astype(np.float64), (n,)).copy() if k.ndim == 0 else k.astype(float)
    if k.shape != (n,):
        raise InputError(f"supports: stiffness has {k.size} values, expected one per sliding "
                         f"vertex ({n})")
    bad = np.flatnonzero(~((k >= 0.0) & (k <= 1.0)))
    if bad.size:
        raise InputError(f"supports: stiffness must be in [0, 1] (the fraction of the way to the "
                         f"support taken per frame); sliding vertex {bad[0]} has {k[bad[0]]}")
    return k


def _check_stiffness(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
        raise InputError(f"supports: {name} must be a number in [0, 1] (the fraction of the way "
                         f"to the support taken per frame), got {value!r}")


def _label_ids(model: Model, wanted: Sequence[int]) -> list[int]:
    """The ids among `wanted` (heart label ids) that the model names as heart labels."""
    return [k for k in wanted if model.label_names.get(k) == HEART_LABEL_NAMES[k]]


def _ventricular(model: Model, epicardium: IntArray) -> IntArray:
    ids = _label_ids(model, VENTRICULAR_LABELS)
    ventricular = epicardium[np.isin(model.labels[epicardium], ids)]
    return ventricular if len(ventricular) else epicardium


def _anchor_vertices(model: Model, epicardium: IntArray, name: str) -> IntArray:
    group = {"venous-inlets": "venous_inlets", "great-vessels": "great_vessels"}.get(name, name)
    if group in model.vertex_groups:
        return np.unique(model.vertex_groups[group])
    if name == "venous-inlets":
        return _atrial_roofs(model, epicardium)
    if name == "great-vessels":
        return np.zeros(0, np.int64)
    if name == "apex":
        return _apical_cap(model, epicardium)
    raise InputError(f"anchor {name!r} is neither a rule ({', '.join(ANCHOR_RULES)}) nor a "
                     f"vertex group of model {model.name!r} "
                     f"(its groups: {sorted(model.vertex_groups) or 'none'})")


def _long_axis(model: Model) -> npt.NDArray[np.float64]:
    return model.axis if model.axis is not None else np.array([0.0, 0.0, 1.0])


def _atrial_roofs(model: Model, epicardium: IntArray) -> IntArray:
    height = model.points @ _long_axis(model)
    roofs = [np.zeros(0, np.int64)]
    for label in _label_ids(model, ATRIAL_LABELS):
        v = epicardium[model.labels[epicardium] == label]
        if len(v):
            top, bottom = height[v].max(), height[v].min()
            roofs.append(v[height[v] >= top - ROOF_FRACTION * (top - bottom)])
    return np.unique(np.concatenate(roofs))


def _apex_and_mitral_plane(model: Model) -> tuple[npt.NDArray[np.float64], float] | None:
    """The LV apex and its distance to the mitral plane along the long axis (mm)."""
    apex = model.vertex_groups.get("lv_apex")
    ring = model.vertex_groups.get("mitral_ring")
    if apex is None or not len(apex) or ring is None or not len(ring):
        return None
    x = model.points
    tip = x[int(apex[0])]
    length = float((x[ring].mean(axis=0) - tip) @ _long_axis(model))
    return (tip, length) if length > 0 else None


def _apical_cap(model: Model, epicardium: IntArray) -> IntArray:
    landmarks = _apex_and_mitral_plane(model)
    if landmarks is None:
        return np.zeros(0, np.int64)
    tip, length = landmarks
    near = np.linalg.norm(model.points[epicardium] - tip, axis=1) <= APEX_FRACTION * length
    return np.asarray(epicardium[near], dtype=np.int64)


def _apex_to_base(model: Model, vertices: IntArray) -> npt.NDArray[np.float64] | None:
    """Height of each vertex from the LV apex (0) to the mitral plane (1), clipped."""
    landmarks = _apex_and_mitral_plane(model)
    if landmarks is None:
        return None
    tip, length = landmarks
    height = (model.points[vertices] - tip) @ _long_axis(model) / length
    return np.asarray(np.clip(height, 0.0, 1.0), dtype=np.float64)
