"""Fitting the beat to an observed heart: the contraction parameters (A^mc per ventricle,
AHA segment or RV region, each ventricle's onset and peak time) whose beat reproduces a
series of observed surfaces, or observed volume curves.

`fit_motion(observed, base, settings)` runs the fit (`engine`), `write_fit_outputs` writes
its folder (`outputs`, with the fitted scenario `cardiokin run` replays); `build_problem`
and `simulate` are the forward problem (`problem`), `Objective` the residuals (`objective`).
"""

from cardiokin.fit.engine import FitResult, FitSettings, fit_motion, no_motion_beat
from cardiokin.fit.objective import Objective
from cardiokin.fit.problem import (
    BeatProblem,
    ParameterChoice,
    ParameterSpec,
    build_problem,
    simulate,
)

__all__ = ["BeatProblem", "FitResult", "FitSettings", "Objective", "ParameterChoice",
           "ParameterSpec", "build_problem", "fit_motion", "no_motion_beat", "simulate"]
