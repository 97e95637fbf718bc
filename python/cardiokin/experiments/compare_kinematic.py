"""The kinematic side of `cardiokin compare`: beats of the LV cylinder, the choice of the
A^mc search of Fig. 6 (its runs: `compare_search`), and the distances between normalized
measure curves used by Fig. 5."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cardiokin.curves import ContractionCurve
from cardiokin.errors import InputError
from cardiokin.measures.cylinder import cylinder_measures
from cardiokin.model import Model
from cardiokin.params import SolverParams
from cardiokin.simulation import Simulation

FloatArray = NDArray[np.float64]
Progress = Callable[[int, int], None]
MEASURES = ("W", "L", "V", "S_ext")
#: Phase at the end of full activation in Fig. 5A: the "contracted shape" of Fig. 6.
PEAK_PHASE = 0.75
#: Fig. 6's A^mc grid: 0.05, 0.10, ..., 0.95.
SEARCH_GRID = tuple(round(0.05 * k, 2) for k in range(1, 20))


@dataclass
class KinematicConfig:
    """Solver parameters of the kinematic side (s); the paper's defaults."""

    dt: float = SolverParams.dt
    cycle: float = 1.0
    stiffness_iterations: int = SolverParams.stiffness_iterations
    damping: float = SolverParams.damping
    threads: int = SolverParams.threads


@dataclass
class KinematicBeat:
    times: FloatArray
    measures: dict[str, FloatArray]
    peak_positions: FloatArray
    ms_per_frame: float


def simulation(model: Model, config: KinematicConfig, max_contraction: float,
               curve: ContractionCurve) -> Simulation:
    return Simulation(model, max_contraction=max_contraction, curve=curve, cycle=config.cycle,
                      dt=config.dt, stiffness_iterations=config.stiffness_iterations,
                      damping=config.damping, threads=config.threads)


def kinematic_beat(model: Model, config: KinematicConfig, max_contraction: float,
                   curve: ContractionCurve, progress: Progress | None = None) -> KinematicBeat:
    """One beat with W, L, V, S_ext per frame and the shape at the end of full activation."""
    sim = simulation(model, config, max_contraction, curve)
    for name in MEASURES:
        sim.add_measure(name, _measure(model, name))
    peak_frame = round(PEAK_PHASE * sim.frames_per_cycle())
    peak: list[FloatArray] = []

    def keep_peak(s: Simulation) -> None:
        if s.frame == peak_frame:
            peak.append(s.positions.copy())

    rec = sim.run(1.0, progress=progress, on_frame=keep_peak)
    return KinematicBeat(np.asarray(rec.times), {k: rec.measure(k) for k in MEASURES},
                         peak[0], rec.ms_per_frame)


def _measure(model: Model, name: str) -> Callable[[FloatArray], float]:
    return lambda x: cylinder_measures(x, model)[name]


def peak_shape(model: Model, config: KinematicConfig, max_contraction: float,
               curve: ContractionCurve) -> FloatArray:
    """Positions (mm) at the end of full activation (only the frames up to it are run), in
    this process: one candidate of the search, which runs them on the sweep engine
    (`cardiokin.experiments.compare_search`)."""
    sim = simulation(model, config, max_contraction, curve)
    sim.run(PEAK_PHASE)
    return sim.positions.copy()


#: Below this spread of the grid's volumes (relative to the rest volume) V cannot tell the
#: shapes apart (axial fibres: the cavity keeps its volume while it shortens and widens).
FLAT_VOLUME = 0.01


@dataclass
class SearchResult:
    max_contraction: float
    #: The chosen candidate's contracted shape (mm).
    positions: FloatArray
    #: {"max_contraction", "W", "L", "V", "S_ext"} per grid value.
    tried: list[dict[str, float]]
    #: "V" (the paper's closeness) or "W+L" where the volume does not change.
    metric: str
    #: Each candidate's run status in the sweep (ok | skipped-cached), in grid order.
    statuses: list[str] = field(default_factory=list)


def choose_max_contraction(tried: Sequence[dict[str, float]], rest: dict[str, float],
                           target: dict[str, float]) -> tuple[int, str]:
    """The index of the candidate (one {"max_contraction", "W", "L", "V", "S_ext"} per grid
    value, in grid order) whose contracted shape is closest to `target`, and the metric.

    Closeness is |V − V_target|, as in the paper. Only grid values up to the smallest volume
    are candidates: past it the cavity has collapsed and turns inside out, a second,
    meaningless branch of volumes. Where the volumes spread by less than FLAT_VOLUME of the
    rest volume (`rest`: the measures of the rest shape), V cannot choose and the mean
    relative difference of W and L does. Ties go to the smaller A^mc.
    """
    if not tried:
        raise InputError("the A^mc grid is empty")
    volumes = np.array([t["V"] for t in tried])
    if np.ptp(volumes) < FLAT_VOLUME * rest["V"]:
        metric = "W+L"
        miss = [0.5 * (abs(t["W"] - target["W"]) / rest["W"]
                       + abs(t["L"] - target["L"]) / rest["L"]) for t in tried]
    else:
        metric = "V"
        last = int(np.argmin(volumes))
        miss = [abs(v - target["V"]) if i <= last else np.inf for i, v in enumerate(volumes)]
    return int(np.argmin(miss)), metric  # the first of equal misses: the smaller A^mc


def normalized(values: ArrayLike) -> FloatArray | None:
    """Values mapped to [0, 1] by their min and max; None for a (numerically) flat curve."""
    v = np.asarray(values, dtype=np.float64)
    span = float(v.max() - v.min())
    if span <= 1e-9 * max(1.0, float(np.abs(v).max())):
        return None
    return (v - v.min()) / span


def curve_differences(a: dict[str, FloatArray], b: dict[str, FloatArray]
                      ) -> dict[str, dict[str, float | None]]:
    """Max and RMS differences of the normalized curves, per measure (same frame times).

    None where either curve is flat (no shape to compare)."""
    out: dict[str, dict[str, float | None]] = {}
    for name in MEASURES:
        na, nb = normalized(a[name]), normalized(b[name])
        if na is None or nb is None:
            out[name] = {"max": None, "rms": None}
            continue
        diff = na - nb
        out[name] = {"max": float(np.abs(diff).max()), "rms": float(np.sqrt(np.mean(diff**2)))}
    return out
