"""Default contraction timing of the whole heart: one time-contraction curve per label.

The paper (Ijiri et al. 2012, Fig. 8C) gives the atria and the ventricles their own curve
over a cycle T = 1.1 s: the atria contract in t0–t1, the ventricles contract in t1–t3
(systole) while the atria relax, and the ventricles relax in t3–t0 (diastole). Its
ventricular curve is Traill et al.'s (1978) echocardiographic LV wall-thickness time course,
normalized. We cannot reproduce that figure's data, so the default ventricular curve is
built from textbook normal cardiac-cycle timing at 55 bpm (T = 1.1 s), as knots of a
normalized wall thickness joined by a monotone cubic (PCHIP, no overshoot):

================  ======  =====  ============================================================
event             time s  value  meaning and source of the number
================  ======  =====  ============================================================
t0                0.00    0      onset of atrial contraction; ventricles fully relaxed
t1                0.16    0      end-diastole, onset of ventricular contraction: the normal
                                 PR interval (0.12–0.20 s) after the atria, taking equal
                                 electromechanical delays for atria and ventricles
t2                0.22    0.10   aortic valve opening: isovolumic contraction 0.06 s (normal
                                 0.04–0.08 s); a small thickening by shape change (assumed)
mid-ejection      0.38    0.75   ejection is front-loaded (about two thirds of the stroke
                                 volume leaves in its first half), so is thickening (assumed)
t3                0.54    1      aortic valve closure = end-systole, peak thickness: ejection
                                 0.32 s = Weissler's LVET regression 413 − 1.7·HR ms at
                                 54.5 bpm; t1–t3 = 0.38 s agrees with QS2 = 546 − 2.1·HR =
                                 431 ms minus the ≈ 0.05 s from Q to mitral closure
mitral opening    0.62    0.85   isovolumic relaxation 0.08 s (normal 0.06–0.10 s); some
                                 thinning already begins (assumed 15 % of the range)
end rapid fill    0.78    0.20   rapid filling (E wave) 0.16 s: most of the thinning
mid-diastasis     0.94    0.05   diastasis 0.78–1.10 s: slow residual thinning
next t0           1.10    0      the thinning by the atrial kick is passive filling, not
                                 relaxation, so the active curve is 0 through atrial systole
================  ======  =====  ============================================================

The numbers are standard physiology (Wiggers-diagram intervals, Weissler et al.'s systolic
time intervals); the shape of the thickening and thinning between the valve events is our
assumption, guided by the general form of echocardiographic wall-thickness curves. The
atrial curve is a smooth bump: an S-shaped rise over t0–t1 (peak at t1) and relaxation
over t1–t3, as Fig. 8C describes. Excluded tissue (valve rings, the atrioventricular plane)
never contracts. For another cycle length all times scale with it (the phases stay fixed);
a real heart shortens mostly diastasis instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from cardiokin.curves import ContractionCurve
from cardiokin.errors import InputError
from cardiokin.labels import (
    ATRIAL_LABELS,
    EXCLUDED,
    VENTRICULAR_LABELS,
)

if TYPE_CHECKING:
    from cardiokin.model import Model

__all__ = ["ATRIAL_KNOTS", "REFERENCE_CYCLE", "VENTRICULAR_KNOTS", "Timing", "atrial_curve",
           "default_timing", "ventricular_curve"]

#: Cycle length (s) at which the knot times below are given: 55 bpm, the paper's T.
REFERENCE_CYCLE = 1.1

#: Phase boundaries t0..t3 (s at the reference cycle), see the module docstring.
PHASE_BOUNDARIES = (0.0, 0.16, 0.22, 0.54)

#: (time s at T = 1.1 s, normalized LV wall thickness); PCHIP has zero slope at both ends,
#: so the curve is smooth across the cycle boundary.
VENTRICULAR_KNOTS = ((0.0, 0.0), (0.16, 0.0), (0.22, 0.10), (0.38, 0.75), (0.54, 1.0),
                     (0.62, 0.85), (0.78, 0.20), (0.94, 0.05), (1.10, 0.0))

#: (time s at T = 1.1 s, atrial contraction); the first two knots make PCHIP start with
#: zero slope, so the atrial onset is smooth too.
ATRIAL_KNOTS = ((0.0, 0.0), (0.04, 0.05), (0.10, 0.60), (0.16, 1.0), (0.28, 0.35),
                (0.40, 0.08), (0.54, 0.0), (1.10, 0.0))


def _curve(knots: tuple[tuple[float, float], ...]) -> ContractionCurve:
    times, values = np.array(knots).T
    return ContractionCurve.smooth(times / REFERENCE_CYCLE, values)


def ventricular_curve() -> ContractionCurve:
    """The default ventricular curve over the phase [0, 1] (normalized wall thickness)."""
    return _curve(VENTRICULAR_KNOTS)


def atrial_curve() -> ContractionCurve:
    """The default atrial curve over the phase [0, 1]."""
    return _curve(ATRIAL_KNOTS)


@dataclass(frozen=True, eq=False)
class Timing:
    """Per-label contraction curves over a cycle (s).

    curves: label id → curve over the phase [0, 1]; labels without one use default_curve.
    onsets: label id → time (s) at which that label's curve starts contracting; with a
    per-vertex activation map these are taken out again (see `simulation_kwargs`).
    t0..t3: the phase boundaries of Fig. 8C (s).
    """

    cycle: float
    curves: Mapping[int, ContractionCurve]
    default_curve: ContractionCurve
    excluded_labels: tuple[int, ...]
    t0: float
    t1: float
    t2: float
    t3: float
    onsets: Mapping[int, float] = field(default_factory=dict)
    default_onset: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.cycle) and self.cycle > 0):
            raise InputError(f"cycle must be a positive duration in s, got {self.cycle}")
        bounds = (self.t0, self.t1, self.t2, self.t3)
        if not all(math.isfinite(b) for b in bounds) or not (
                0.0 <= self.t0 <= self.t1 <= self.t2 <= self.t3 <= self.cycle):
            raise InputError(f"phase boundaries must satisfy 0 <= t0 <= t1 <= t2 <= t3 <= "
                             f"cycle = {self.cycle} s, got {bounds}")
        for key in list(self.curves) + list(self.onsets) + list(self.excluded_labels):
            if isinstance(key, bool) or not isinstance(key, (int, np.integer)):
                raise InputError(f"timing labels must be integers, got {key!r}")
        named: list[tuple[object, float]] = [*self.onsets.items(),
                                              ("default", self.default_onset)]
        for name, onset in named:
            if not (math.isfinite(onset) and 0.0 <= onset < self.cycle):
                raise InputError(f"onset of label {name} must lie in [0, cycle) s, got "
                                 f"{onset}")

    def curve_for(self, label: int) -> ContractionCurve | None:
        """The curve of a label, or None for an excluded label."""
        if label in self.excluded_labels:
            return None
        return self.curves.get(label, self.default_curve)

    def contraction(self, label: int, t: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """c(t) ∈ [0, 1] of a label at times t (s), periodic over the cycle."""
        curve = self.curve_for(label)
        if curve is None:
            return np.zeros(np.shape(t))
        return curve.at_time(t, self.cycle)

    def onset_of(self, label: int) -> float:
        return float(self.onsets.get(label, self.default_onset))

    def simulation_kwargs(self, model: Model | None = None,
                          activation_delay: npt.ArrayLike | None = None) -> dict[str, Any]:
        """Keyword arguments for `cardiokin.simulation.Simulation`.

        Without an activation map: curve, curves, excluded_labels and cycle, so every label
        contracts at its onset. With `activation_delay` (s per vertex, relative to t = 0 of
        the cycle, e.g. from `cardiokin.activation`): the delays already carry the
        atrioventricular offset, so each vertex's delay is reduced by its label's onset
        (the model gives the labels): a ventricular vertex activated at τ = t1 then
        contracts exactly as the default curve does, and no offset counts twice.
        """
        kwargs: dict[str, Any] = {"curve": self.default_curve, "curves": dict(self.curves),
                                  "excluded_labels": tuple(self.excluded_labels),
                                  "cycle": self.cycle}
        if activation_delay is None:
            return kwargs
        if model is None:
            raise InputError("simulation_kwargs needs the model (its labels) to combine the "
                             "timing with an activation map")
        tau = np.asarray(activation_delay, dtype=np.float64)
        if tau.shape != (model.n_vertices,):
            raise InputError(f"activation_delay must have one value per vertex "
                             f"({model.n_vertices}), got shape {tau.shape}")
        onset = np.full(model.n_vertices, self.default_onset)
        for label, value in self.onsets.items():
            onset[model.labels == label] = value
        kwargs["activation_delay"] = tau - onset
        return kwargs

    def to_dict(self) -> dict[str, Any]:
        """Everything that defines the timing, for summary files."""
        return {"cycle_s": self.cycle,
                "phase_boundaries_s": {"t0": self.t0, "t1": self.t1, "t2": self.t2,
                                       "t3": self.t3},
                "curves_by_label": {str(k): v.to_dict() for k, v in self.curves.items()},
                "default_curve": self.default_curve.to_dict(),
                "excluded_labels": list(self.excluded_labels),
                "onsets_s": {str(k): v for k, v in self.onsets.items()},
                "default_onset_s": self.default_onset}


def default_timing(cycle: float = REFERENCE_CYCLE) -> Timing:
    """The paper's Fig. 8C timing for the shared heart labels, over `cycle` seconds.

    LV, RV and septum use the ventricular curve (onset t1), LA and RA the atrial curve
    (onset t0), excluded tissue never contracts; any other label (e.g. 0 of an unlabelled
    LV mesh) uses the ventricular curve.
    """
    if not (isinstance(cycle, (int, float)) and math.isfinite(cycle) and cycle > 0):
        raise InputError(f"cycle must be a positive duration in s, got {cycle!r}")
    scale = float(cycle) / REFERENCE_CYCLE
    t0, t1, t2, t3 = (b * scale for b in PHASE_BOUNDARIES)
    ventricular, atrial = ventricular_curve(), atrial_curve()
    curves = {label: ventricular for label in VENTRICULAR_LABELS}
    curves.update({label: atrial for label in ATRIAL_LABELS})
    onsets = {label: t1 for label in VENTRICULAR_LABELS}
    onsets.update({label: t0 for label in ATRIAL_LABELS})
    return Timing(cycle=float(cycle), curves=curves, default_curve=ventricular,
                  excluded_labels=(EXCLUDED,), t0=t0, t1=t1, t2=t2, t3=t3, onsets=onsets,
                  default_onset=t1)
