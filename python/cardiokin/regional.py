"""Regional contraction: A^mc per ventricle, per LV AHA segment and per RV region, and each
ventricle's onset and peak-time shift, as `Simulation` keyword arguments.

The one source of both a scenario's `[contraction]` (`cardiokin run`, through
`cardiokin.assembly.build_timing`) and a fit's candidate beats (`cardiokin.fit`), so a
fitted scenario replays the fitted beat.

Regions (rest positions):

- LV: labels LV and septum (`cardiokin.measures.aha.lv_tissue`); its AHA segments 1–17
  (`AHASegments`, from the long axis and the septal direction);
- RV: label RV; its regions along the LV's long axis a (apex → base, the RV shares it) and
  about it: ``apex`` the third of the RV's extent along a nearest the apex; above it
  ``outflow`` on the anterior side of the septal direction (AHA angle < 90°, towards the
  pulmonary valve) and ``inflow`` on the inferior side (the tricuspid side).

A^mc: a ventricle's value applies to all its tissue, a segment's or region's to its part
(over the ventricle's); vertices of no given region keep `solver.max_contraction`. Any
region value makes A^mc per vertex (`Simulation(vertex_max_contraction=...)`).
Onset: the ventricle's activation delay grows by it (s). Peak: the curve of the ventricle's
labels keeps its onset knot (the last zero before the peak) and its end, and moves its peak
knot later by the shift; the knots between them stretch or shrink linearly in phase.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from cardiokin.curves import MIN_PHASE_GAP, ContractionCurve
from cardiokin.errors import InputError
from cardiokin.labels import RV
from cardiokin.measures.aha import AHASegments, lv_tissue
from cardiokin.measures.lv import LVMeasures
from cardiokin.model import Model
from cardiokin.scenario import RV_REGIONS, VENTRICLES, ContractionSpec

__all__ = ["RV_APEX_FRACTION", "RegionalContraction", "parameter_key", "shift_peak",
           "spec_from_parameters"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: The RV's apical region: this fraction of its extent along the long axis, from the apex.
RV_APEX_FRACTION = 1.0 / 3.0
#: AHA angle of the septal direction (degrees): less is anterior (outflow), more inferior.
_SEPTAL_DEG = 90.0


def parameter_key(name: str) -> tuple[str, str]:
    """The [contraction] table and key of a fit parameter: ``amc.LV`` → (amc, LV),
    ``amc.LV.3`` → (segments, 3), ``amc.RV.apex`` → (rv_regions, apex), ``onset.RV`` →
    (onset, RV), ``peak.LV`` → (peak, LV)."""
    kind, chamber, *part = name.split(".")
    if kind == "amc" and part:
        return ("segments" if chamber == "LV" else "rv_regions"), part[0]
    return kind, chamber


def spec_from_parameters(values: Mapping[str, float]) -> ContractionSpec:
    """The [contraction] of fit parameters {name: value}."""
    spec = ContractionSpec()
    for name, value in values.items():
        table, key = parameter_key(name)
        getattr(spec, table)[key] = float(value)
    return spec


@dataclass(frozen=True)
class RegionalContraction:
    """The regions of a model (module doc), found once, and the keyword arguments of any
    [contraction] on them."""

    chamber_vertices: dict[str, IntArray]
    chamber_labels: dict[str, list[int]]
    segment: IntArray  # per vertex: AHA segment 1–17 of LV tissue, 0 elsewhere
    rv_region: npt.NDArray[np.str_]  # per vertex: RV region name, "" elsewhere
    #: Why the model has no segments or RV regions (no LV landmarks), None where it has.
    no_regions: str | None = None

    @classmethod
    def of(cls, model: Model, chambers: Sequence[str] = VENTRICLES) -> RegionalContraction:
        vertices: dict[str, IntArray] = {}
        labels: dict[str, list[int]] = {}
        segment = np.zeros(model.n_vertices, dtype=np.int64)
        region = np.full(model.n_vertices, "", dtype="<U8")
        for chamber in chambers:
            rows = lv_tissue(model)[0] if chamber == "LV" else np.flatnonzero(model.labels == RV)
            vertices[chamber] = rows
            labels[chamber] = sorted({int(k) for k in model.labels[rows]})
        try:
            frame = AHASegments.from_lv(LVMeasures(model))
        except InputError as exc:  # no LV landmarks: A^mc and timing per ventricle only
            return cls(vertices, labels, segment, region, str(exc))
        if "LV" in chambers:
            segment[vertices["LV"]] = frame.segment_of(model.points[vertices["LV"]])
        if "RV" in chambers:
            region[vertices["RV"]] = _rv_regions(frame, model.points[vertices["RV"]])
        return cls(vertices, labels, segment, region)

    def rows(self, table: str, key: str) -> IntArray:
        """The vertices a [contraction] entry acts on (all of the chamber for amc, onset,
        peak)."""
        if table in ("segments", "rv_regions") and self.no_regions is not None:
            raise InputError(f"contraction.{table}.{key}: the model has no regions: "
                             f"{self.no_regions}")
        if table in ("segments", "rv_regions"):
            where = f"contraction.{table}.{key}"
            if table == "segments":
                lv = self._chamber("LV", where)
                part = lv[self.segment[lv] == int(key)]
            else:
                rv = self._chamber("RV", where)
                part = rv[self.rv_region[rv] == key]
            if not part.size:
                raise InputError(f"{where}: no vertex of the model lies in it (too coarse)")
            return part
        if table not in ("amc", "onset", "peak"):
            raise InputError(f"contraction.{table}: no such table; known: amc, segments, "
                             "rv_regions, onset, peak")
        return self._chamber(key, f"contraction.{table}.{key}")

    def _chamber(self, chamber: str, where: str) -> IntArray:
        rows = self.chamber_vertices.get(chamber)
        if rows is None or not rows.size:
            raise InputError(f"{where}: the model has no tissue of the {chamber}")
        return rows

    def simulation_kwargs(self, base: Mapping[str, Any], max_contraction: float,
                          spec: ContractionSpec, cycle: float) -> dict[str, Any]:
        """`base` (the timing's Simulation keywords) with `spec` applied (module doc); the
        same dict where `spec` is empty, so a scenario without [contraction] is unchanged."""
        out = dict(base)
        if spec.is_empty():
            return out
        n = len(self.segment)
        regional = [(t, k, v) for t in ("amc", "segments", "rv_regions")
                    for k, v in getattr(spec, t).items()]
        if regional:
            amc = np.full(n, float(max_contraction))
            for table, key, value in regional:
                amc[self.rows(table, key)] = value
            out["vertex_max_contraction"] = amc
        if spec.onset:
            delay = np.array(out.get("activation_delay", np.zeros(n)), dtype=np.float64)
            for chamber, value in spec.onset.items():
                delay[self.rows("onset", chamber)] += value
            out["activation_delay"] = delay
        if spec.peak:
            out["curves"] = self._shifted_curves(out, spec.peak, cycle)
        return out

    def _shifted_curves(self, kwargs: Mapping[str, Any], peaks: Mapping[str, float],
                        cycle: float) -> dict[int, ContractionCurve]:
        curves = dict(kwargs.get("curves", {}))
        for chamber, shift in peaks.items():
            self.rows("peak", chamber)  # the chamber exists
            for label in self.chamber_labels[chamber]:
                curve = curves.get(label, kwargs["curve"])
                curves[label] = shift_peak(curve, shift / cycle,
                                           f"contraction.peak.{chamber}")
        return curves


def _rv_regions(frame: AHASegments, points: FloatArray) -> npt.NDArray[np.str_]:
    height = points @ frame.axis
    level = (height - height.min()) / max(float(np.ptp(height)), 1e-12)
    anterior = frame.angle_deg(points) < _SEPTAL_DEG
    names = np.where(anterior, RV_REGIONS[2], RV_REGIONS[0])
    return np.where(level < RV_APEX_FRACTION, RV_REGIONS[1], names)


def shift_peak(curve: ContractionCurve, shift: float, where: str = "peak") -> ContractionCurve:
    """`curve` with its peak knot moved by `shift` (phase), its onset knot (the last knot
    before the peak at the curve's lowest value) and its last knot kept, the knots between
    mapped linearly (module doc)."""
    q, v = curve.phases, curve.values
    top = int(np.argmax(v))
    lowest = np.flatnonzero(v[:top + 1] == v[:top + 1].min())
    start, end = int(lowest[-1]), len(q) - 1
    peak = q[top] + shift
    if top in (start, end) or not (q[start] + MIN_PHASE_GAP * (top - start) < peak
                                   < q[end] - MIN_PHASE_GAP * (end - top)):
        raise InputError(f"{where}: a peak shift of {shift:.4g} of the cycle moves the "
                         f"curve's peak (phase {q[top]:.4g}) outside its onset "
                         f"({q[start]:.4g}) and end ({q[end]:.4g})")
    p = q.copy()
    rise, fall = slice(start, top + 1), slice(top, end + 1)
    p[rise] = q[start] + (q[rise] - q[start]) * (peak - q[start]) / (q[top] - q[start])
    p[fall] = peak + (q[fall] - q[top]) * (q[end] - peak) / (q[end] - q[top])
    return ContractionCurve(p, v, curve.kind)
