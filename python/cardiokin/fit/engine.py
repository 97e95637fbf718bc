"""`fit_motion`: the contraction parameters that reproduce an observed beat.

Optimizer: scipy's bounded least squares (trust-region reflective) on the residuals of
`cardiokin.fit.objective`, with a forward-difference Jacobian whose beats (one per
parameter) run together as Dask tasks on the sweep's cluster (`ClusterSettings`, its
`threads_per_run` the core's threads in each beat). It stops
early when a step lowers the cost by less than `tolerance` (relative), or when the beat
budget `max_beats` would be exceeded (the best beat so far is the result).

Every evaluated beat is a line of the JSON-lines log (beat number, parameters, cost). A fit
started on an existing log resumes: its beats count against the budget and the search
restarts from the best of them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from cardiokin.errors import InputError
from cardiokin.fit.objective import (
    SMOOTHNESS_WEIGHT_MM,
    VOLUME_WEIGHT,
    Objective,
    segment_pairs,
)
from cardiokin.fit.problem import (
    BeatProblem,
    ParameterChoice,
    SimulatedBeat,
    build_problem,
    observed_volumes_ml,
    simulate,
)
from cardiokin.io.observed import ObservedMotion
from cardiokin.sweep.cluster import ClusterSettings, dask_client
from cardiokin.sweep.runs import with_threads

__all__ = ["DEFAULT_MAX_BEATS", "FitResult", "FitSettings", "fit_motion", "no_motion_beat"]

FloatArray = npt.NDArray[np.float64]
#: The issue's budget for a 20-parameter fit.
DEFAULT_MAX_BEATS = 400


@dataclass(frozen=True)
class FitSettings:
    """`parameters`: which parameters besides A^mc per ventricle (`ParameterChoice`)."""

    parameters: ParameterChoice = field(default_factory=ParameterChoice)
    #: Beat the scenario's [model] instead of the observed end-diastolic surfaces (their
    #: vertices then need not be the model's: nearest-point distances, docs/fit.md).
    scenario_model: bool = False
    max_beats: int = DEFAULT_MAX_BEATS
    tolerance: float = 1e-4
    volume_weight: float = VOLUME_WEIGHT
    smoothness_weight: float = SMOOTHNESS_WEIGHT_MM
    cluster: ClusterSettings = field(default_factory=ClusterSettings)

    def check(self) -> None:
        if self.max_beats < 2:
            raise InputError(f"max_beats must be at least 2, got {self.max_beats}")
        for name in ("tolerance", "volume_weight", "smoothness_weight"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"{name} must be a finite number ≥ 0, got {value}")
        self.cluster.check()


@dataclass(frozen=True)
class FitResult:
    problem: BeatProblem
    objective: Objective
    parameters: dict[str, float]
    cost: float
    beat: SimulatedBeat
    beats_evaluated: int
    stopped: str


class _BudgetSpentError(Exception):
    pass


class _Evaluator:
    """Beats as Dask tasks, each remembered by its parameters and logged."""

    def __init__(self, client: Any, problem: BeatProblem, objective: Objective,
                 log: Path | None, budget: int, done: int) -> None:
        self.client, self.problem, self.objective = client, problem, objective
        self.remote = client.scatter(problem, broadcast=True)
        self.log, self.budget, self.done = log, budget, done
        self.cache: dict[bytes, tuple[FloatArray, SimulatedBeat]] = {}
        self.best: tuple[float, FloatArray] | None = None

    def residuals(self, xs: Sequence[FloatArray]) -> list[FloatArray]:
        todo = [x for x in {x.tobytes(): x for x in xs}.values() if x.tobytes() not in self.cache]
        if self.done + len(todo) > self.budget:
            raise _BudgetSpentError
        futures = [self.client.submit(simulate, self.remote, x.tolist(), pure=False)
                   for x in todo]
        for x, beat in zip(todo, self.client.gather(futures), strict=True):
            r = self.objective.residuals(beat, x)
            self.cache[x.tobytes()] = (r, beat)
            self._record(x, float(0.5 * r @ r))
        return [self.cache[x.tobytes()][0] for x in xs]

    def _record(self, x: FloatArray, cost: float) -> None:
        self.done += 1
        if self.best is None or cost < self.best[0]:
            self.best = (cost, x.copy())
        if self.log is not None:
            line = {"beat": self.done, "cost": cost,
                    "parameters": dict(zip(self.problem.names, x.tolist(), strict=True))}
            with self.log.open("a") as f:
                f.write(json.dumps(line) + "\n")

    def jacobian(self, x: FloatArray) -> FloatArray:
        """Forward differences (backward at an upper bound), the beats run together."""
        lower, upper = self.problem.bounds()
        steps = np.array([p.step for p in self.problem.specs])
        steps = np.where(x + steps > upper, -steps, steps)
        shifted = [x + np.eye(len(x))[i] * steps[i] for i in range(len(x))]
        base, *rows = self.residuals([x, *shifted])
        return np.stack([(r - base) / h for r, h in zip(rows, steps, strict=True)], axis=1)


def read_log(log: Path, names: Sequence[str]) -> tuple[int, FloatArray | None]:
    """(beats logged, the best parameters) of a fit log; (0, None) without one."""
    if not log.is_file():
        return 0, None
    lines = [json.loads(s) for s in log.read_text().splitlines() if s.strip()]
    if not lines:
        return 0, None
    for number, line in enumerate(lines, start=1):
        if sorted(line.get("parameters", {})) != sorted(names):
            raise InputError(f"{log}, line {number}: its parameters "
                             f"{sorted(line.get('parameters', {}))} are not this fit's "
                             f"{sorted(names)}; fit into a fresh folder")
    best = min(lines, key=lambda line: float(line["cost"]))
    return len(lines), np.array([best["parameters"][n] for n in names])


def fit_motion(observed: ObservedMotion, base: dict[str, Any] | None = None,
               settings: FitSettings | None = None, log: Path | None = None,
               folder: Path = Path("."), cache_dir: Path | None = None,
               ed_folder: Path | None = None) -> FitResult:
    """Fits the beat of scenario table `base` (model replaced by the observed end-diastolic
    frame, written into `ed_folder` where its files are no surface files; relative paths
    from `folder`) to `observed`; logs every beat to `log` and resumes from it (module
    doc)."""
    s = settings or FitSettings()
    s.check()
    problem = build_problem(observed, base, choice=s.parameters, folder=folder,
                            cache_dir=cache_dir, ed_folder=ed_folder,
                            scenario_model=s.scenario_model)
    problem = replace(problem, scenario=with_threads(problem.scenario, s.cluster.run_threads()))
    objective = Objective(observed.vertices, observed_volumes_ml(problem, observed),
                          segment_pairs(problem), s.volume_weight, s.smoothness_weight,
                          problem.corresponding)
    done, resumed = read_log(log, problem.names) if log is not None else (0, None)
    if log is not None:
        log.parent.mkdir(parents=True, exist_ok=True)
    start = problem.start() if resumed is None else resumed
    with dask_client(s.cluster) as (client, _):
        ev = _Evaluator(client, problem, objective, log, s.max_beats, done)
        stopped = _search(ev, start, s.tolerance)
        assert ev.best is not None
        cost, x = ev.best
        beat = ev.cache[x.tobytes()][1]
    return FitResult(problem, objective, dict(zip(problem.names, x.tolist(), strict=True)),
                     cost, beat, ev.done, stopped)


def _search(ev: _Evaluator, start: FloatArray, tolerance: float) -> str:
    """Runs the least-squares search; returns why it stopped."""
    lower, upper = ev.problem.bounds()
    x0 = np.clip(start, lower, upper)
    try:
        ev.residuals([x0])
        result = least_squares(lambda x: ev.residuals([x])[0], x0, jac=ev.jacobian,
                               bounds=(lower, upper), x_scale="jac", ftol=tolerance,
                               xtol=tolerance, gtol=1e-10, method="trf")
    except _BudgetSpentError:
        return "max_beats"
    return str(result.message)


def no_motion_beat(problem: BeatProblem, observed: ObservedMotion,
                   volumes_ml: dict[str, FloatArray]) -> SimulatedBeat:
    """The baseline a fit must beat: the model's end-diastolic shape kept through the cycle
    (where the vertices correspond, the observed end-diastolic frame within 1e-4 mm)."""
    n = observed.n_frames
    rest = problem.model.points
    return SimulatedBeat({k: np.repeat(rest[i][None], n, axis=0)
                          for k, i in problem.vertex_index.items()},
                         {c: np.full(n, v[0]) for c, v in volumes_ml.items()})
