"""Measures cardiologists read, beside those of `cardiokin.measures.lv`: TAPSE, LV apex
displacement, radial strain (GRS), the AHA 17-segment strains and the peak twist rate.

Like the LV measures they follow material points chosen on the rest shape, and a beat's
value compares each frame with end-diastole (ED, the frame of largest volume of the
chamber concerned); definitions, references and healthy ranges are in
docs/clinical-measures.md.

- TAPSE (tricuspid annular plane systolic excursion), where the guidelines read it: at the
  lateral tricuspid annulus, along the M-mode line from it to the RV apex (Lang et al.
  2015). The lateral annulus is the sixth of the ring's vertices farthest from the LV long
  axis (the free-wall side, opposite the septal leaflet); the RV apex is the RV endocardial
  vertex lowest along the LV long axis; the value is the largest advance of the lateral
  vertices' centroid along the rest direction to the RV apex, after the RV's ED. The ring
  is vertex group "tricuspid_ring", else the RV endocardium's largest valve loop
  (`cardiokin.landmarks.tricuspid_ring`).
- Tricuspid ring excursion: the same for the whole ring's centroid (towards the RV apex
  from it), the annular plane's mean motion, which the septal side drags with the LV.
- Apex displacement: the largest distance of the LV epicardial apex (group "lv_apex") from
  its position at the LV's ED; in the model's frame, like MAPSE.
- Peak twist rate: the time derivative of the LV twist series (central differences), its
  extreme in the sense of the peak twist (so positive for a normal counter-clockwise
  twist), deg/s.
- GRS and the 17 segments' GLS, GCS and GRS between the LV's ED and ES (smallest LV
  volume) shapes: `cardiokin.measures.aha`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cardiokin.errors import InputError
from cardiokin.landmarks import tricuspid_ring
from cardiokin.measures.aha import SEGMENT_NAMES, SegmentStrains
from cardiokin.measures.lv import LVMeasures

__all__ = ["SERIES", "ClinicalMeasures", "peak_twist_rate"]

FloatArray = NDArray[np.float64]

#: Series names of `ClinicalMeasures.measures()` (Simulation measures / CSV columns); the
#: RV series only where the model has a tricuspid ring.
APEX_SERIES = ("lv_apex_x_mm", "lv_apex_y_mm", "lv_apex_z_mm")
TRICUSPID_SERIES = "rv_tricuspid_advance_mm"
RING_SERIES = "rv_tricuspid_ring_advance_mm"
SERIES = (*APEX_SERIES, TRICUSPID_SERIES, RING_SERIES)
#: The lateral tricuspid annulus: this fraction of the ring's vertices, those farthest from
#: the LV long axis (about a 60° arc of the ring's free-wall side).
LATERAL_FRACTION = 1.0 / 6.0


class ClinicalMeasures:
    """The clinical measures of one model with LV landmarks (see the module docstring)."""

    def __init__(self, lv: LVMeasures) -> None:
        self.lv = lv
        self.segments = SegmentStrains(lv)
        model = lv.model
        self.tricuspid = tricuspid_ring(model)
        self.lateral: NDArray[np.int64] | None = None
        self.rv_direction: FloatArray | None = None  # lateral annulus → RV apex
        self.ring_direction: FloatArray | None = None  # ring centroid → RV apex
        rv = model.surfaces.get("rv_endocardium")
        if self.tricuspid is not None and rv is not None:
            x = model.points
            candidates = np.unique(rv)
            # The RV apex is the RV endocardium's lowest point along the LV long axis (the
            # apex of the apical four-chamber view TAPSE is read in), not the point farthest
            # from the ring: on a real RV that is the outflow tract, across the axis.
            apex = x[candidates[np.argmin(x[candidates] @ lv.axis)]]
            self.lateral = _lateral_annulus(x, self.tricuspid, x[lv.apex], lv.axis)
            self.rv_direction = _unit(apex - x[self.lateral].mean(axis=0))
            self.ring_direction = _unit(apex - x[self.tricuspid].mean(axis=0))

    def tricuspid_advance_mm(self, x: FloatArray) -> float:
        """The lateral tricuspid annulus' position along its line to the RV apex (mm)."""
        return self._advance(x, self.lateral, self.rv_direction, "TAPSE")

    def ring_advance_mm(self, x: FloatArray) -> float:
        """The tricuspid ring centroid's position along its line to the RV apex (mm)."""
        return self._advance(x, self.tricuspid, self.ring_direction, "tricuspid ring excursion")

    def _advance(self, x: FloatArray, vertices: NDArray[np.int64] | None,
                 direction: FloatArray | None, what: str) -> float:
        """The centroid of `vertices` along `direction` (mm)."""
        if vertices is None or direction is None:
            raise InputError(f"model {self.lv.model.name!r} has no tricuspid ring and RV "
                             f"endocardium, so no {what}")
        return float(x[vertices].mean(axis=0) @ direction)

    def measures(self) -> dict[str, Callable[[FloatArray], float]]:
        """{name: per-frame measure} for `Simulation.add_measure` (names in `SERIES`)."""
        apex = self.lv.apex

        def coordinate(k: int) -> Callable[[FloatArray], float]:
            return lambda x: float(x[apex, k])

        out = {name: coordinate(k) for k, name in enumerate(APEX_SERIES)}
        if self.rv_direction is not None:
            out[TRICUSPID_SERIES] = self.tricuspid_advance_mm
            out[RING_SERIES] = self.ring_advance_mm
        return out

    def summary(self, series: Mapping[str, ArrayLike], times: ArrayLike,
                lv_ed: int, rv_ed: int | None, ed_shape: ArrayLike, es_shape: ArrayLike
                ) -> dict[str, dict[str, Any]]:
        """{"lv": {apex_displacement_mm, twist_rate_deg_per_s, grs, aha},
        "rv": {tapse_mm, tricuspid_ring_excursion_mm}}.

        series: this class's series and "lv_twist_deg" over a beat; lv_ed / rv_ed: the ED
        frames of the LV and RV; ed_shape / es_shape: the LV's ED and ES positions (n, 3).
        """
        s = {k: np.asarray(v, dtype=np.float64) for k, v in series.items()}
        apex = np.stack([s[k] for k in APEX_SERIES], axis=1)
        lv: dict[str, Any] = {
            "apex_displacement_mm": float(np.linalg.norm(apex - apex[lv_ed], axis=1).max())}
        if "lv_twist_deg" in s:
            lv["twist_rate_deg_per_s"] = peak_twist_rate(times, s["lv_twist_deg"] -
                                                         s["lv_twist_deg"][lv_ed])
        lv["grs"] = self.segments.global_radial_strain(ed_shape, es_shape)
        strains = self.segments.segment_strains(ed_shape, es_shape)
        lv["aha"] = {"segments": list(SEGMENT_NAMES),
                     **{k: [_finite_or_none(v) for v in strains[k]] for k in ("gls", "gcs",
                                                                              "grs")}}
        out: dict[str, dict[str, Any]] = {"lv": lv}
        if TRICUSPID_SERIES in s and rv_ed is not None:
            p = s[TRICUSPID_SERIES]
            out["rv"] = {"tapse_mm": float(p.max() - p[rv_ed])}
            if RING_SERIES in s:
                q = s[RING_SERIES]
                out["rv"]["tricuspid_ring_excursion_mm"] = float(q.max() - q[rv_ed])
        return out


def peak_twist_rate(times: ArrayLike, twist_deg: ArrayLike) -> float:
    """Peak rate (deg/s) of a twist series in the sense of its largest twist."""
    t = np.asarray(times, dtype=np.float64)
    twist = np.asarray(twist_deg, dtype=np.float64)
    if t.shape != twist.shape or t.size < 2 or not np.all(np.diff(t) > 0):
        raise InputError(f"twist rate needs at least 2 frames of strictly increasing times "
                         f"and one twist per time, got {t.size} times and {twist.size} "
                         "twists")
    rate = np.gradient(twist, t)
    sense = 1.0 if twist[int(np.argmax(np.abs(twist)))] >= 0 else -1.0
    return float(sense * (sense * rate).max())


def _lateral_annulus(x: FloatArray, ring: NDArray[np.int64], lv_apex: FloatArray,
                     axis: FloatArray) -> NDArray[np.int64]:
    """The `LATERAL_FRACTION` of the ring's vertices farthest from the LV long axis (the
    line through the LV apex along `axis`), at least one; ties in ring order."""
    r = x[ring] - lv_apex
    off_axis = np.linalg.norm(r - np.outer(r @ axis, axis), axis=1)
    count = max(1, round(LATERAL_FRACTION * len(ring)))
    return np.asarray(ring)[np.argsort(-off_axis, kind="stable")[:count]]


def _unit(v: FloatArray) -> FloatArray:
    return v / np.linalg.norm(v)


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None
