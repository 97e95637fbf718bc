"""The fit's forward problem: the model of the end-diastolic frame, the parameters, one beat.

The model is the observed end-diastolic surfaces tetrahedralized with their vertices kept
(no remeshing), so every observed vertex is a model vertex (`vertex_index`); a fit to
volume curves alone beats the scenario's model. Time 0 of the fit is end-diastole
(`timing.start = "end-diastole"`: the ventricles' onset falls at t = 0). A candidate's
parameters are a scenario's [contraction] (`cardiokin.regional`, the code `cardiokin run`
uses), so its beat is the beat of that scenario.

Parameters (`ParameterSpec`; `ParameterChoice` picks them):

- ``amc.LV``, ``amc.RV``: A^mc of all the ventricle's tissue (LV: labels LV and septum);
- ``amc.LV.1`` … ``amc.LV.17``: A^mc per AHA segment (in place of ``amc.LV``);
- ``amc.RV.inflow``, ``amc.RV.apex``, ``amc.RV.outflow``: per RV region (in place of
  ``amc.RV``);
- ``onset.LV``, ``onset.RV``: the ventricle's contraction onset after end-diastole (s);
- ``peak.LV``, ``peak.RV``: the shift of its curve's peak (s, later when positive).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from cardiokin.assembly import build_model, build_supports, build_timing
from cardiokin.errors import InputError, MeshError
from cardiokin.io.observed import ObservedMotion
from cardiokin.measures.chambers import CHAMBER_SURFACES, chamber_volume_ml, model_chambers
from cardiokin.measures.volume import closed_cavity_volume
from cardiokin.model import Model
from cardiokin.regional import RegionalContraction, spec_from_parameters
from cardiokin.scenario import (
    N_AHA_SEGMENTS,
    RV_REGIONS,
    VENTRICLES,
    ContractionSpec,
    Scenario,
    parse_scenario,
)
from cardiokin.scenario_overrides import apply_overrides
from cardiokin.simulation import Simulation
from cardiokin.supports import Supports
from cardiokin.units import MM3_PER_ML

__all__ = ["AMC_BOUNDS", "ONSET_BOUNDS_S", "PEAK_BOUNDS_S", "BeatProblem", "ParameterChoice",
           "ParameterSpec", "SimulatedBeat", "build_problem", "observed_volumes_ml",
           "parameter_specs", "simulate", "vertex_index"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: A^mc stays inside the solver's [0, 1) with a margin: s = 1 − c·A^mc near 0 folds tets.
AMC_BOUNDS = (0.05, 0.8)
#: Onsets within the first fifth of the cycle after end-diastole (the isovolumic phase).
ONSET_BOUNDS_S = (-0.1, 0.2)
#: Peak shifts of at most a tenth of a second: the default curve's peak lies 0.35 cycles
#: after its onset and 0.5 before its end, so at a cycle of 0.3 s or more the peak stays
#: between them.
PEAK_BOUNDS_S = (-0.1, 0.1)
#: Forward-difference steps: 0.01 of A^mc and 5 ms move the surfaces by tenths of a mm,
#: well above the solver's round-off and small against the curvature of the residual.
AMC_STEP, TIME_STEP_S = 0.01, 0.005
#: An observed vertex must coincide with a model vertex within this (mm; print rounding).
MATCH_TOLERANCE_MM = 1e-4


@dataclass(frozen=True)
class ParameterSpec:
    """One fitted parameter: name, bounds, the neutral start and the difference step."""

    name: str
    lower: float
    upper: float
    start: float
    step: float


@dataclass(frozen=True)
class ParameterChoice:
    """Which parameters a fit estimates besides A^mc per ventricle (module doc)."""

    segments: bool = False  # A^mc per LV AHA segment, in place of amc.LV
    rv_regions: bool = False  # A^mc per RV region, in place of amc.RV
    onsets: bool = True
    peaks: bool = False


def parameter_specs(chambers: Sequence[str], choice: ParameterChoice,
                    start_amc: float) -> list[ParameterSpec]:
    """The parameter set of `choice` for the fitted ventricles `chambers`."""
    names = []
    for chamber in chambers:
        if chamber == "LV" and choice.segments:
            names += [f"amc.LV.{k}" for k in range(1, N_AHA_SEGMENTS + 1)]
        elif chamber == "RV" and choice.rv_regions:
            names += [f"amc.RV.{r}" for r in RV_REGIONS]
        else:
            names.append(f"amc.{chamber}")
    specs = [ParameterSpec(n, *AMC_BOUNDS, start_amc, AMC_STEP) for n in names]
    for kind, wanted, bounds in (("onset", choice.onsets, ONSET_BOUNDS_S),
                                 ("peak", choice.peaks, PEAK_BOUNDS_S)):
        if wanted:
            specs += [ParameterSpec(f"{kind}.{c}", *bounds, 0.0, TIME_STEP_S)
                      for c in chambers]
    return specs


@dataclass(frozen=True)
class BeatProblem:
    """What a candidate beat needs (sent once to every Dask worker)."""

    model: Model
    scenario: Scenario
    table: dict[str, Any]  # the raw scenario table the model and timing come from
    timing_kwargs: dict[str, Any]  # end-diastole at t = 0, no [contraction]
    regions: RegionalContraction
    supports: Supports | None
    specs: list[ParameterSpec]
    #: observed surface → the model vertex of each observed vertex where they correspond,
    #: else the vertices of the model's surface of that name (`vertex_index`)
    vertex_index: dict[str, IntArray]
    corresponding: bool
    times: FloatArray  # the observed frame times (s after end-diastole)
    chambers: list[str]

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.specs]

    def start(self) -> FloatArray:
        return np.array([p.start for p in self.specs])

    def bounds(self) -> tuple[FloatArray, FloatArray]:
        return np.array([p.lower for p in self.specs]), np.array([p.upper for p in self.specs])

    def contraction(self, x: Sequence[float]) -> ContractionSpec:
        """The [contraction] of parameter vector `x`."""
        return spec_from_parameters(dict(zip(self.names, x, strict=True)))

    def simulation_kwargs(self, x: Sequence[float]) -> dict[str, Any]:
        """The Simulation keywords of parameter vector `x` (as `cardiokin run` builds them
        from a scenario with this [contraction])."""
        return self.regions.simulation_kwargs(self.timing_kwargs,
                                              self.scenario.solver.max_contraction,
                                              self.contraction(x), self.scenario.timing.cycle)


@dataclass(frozen=True)
class SimulatedBeat:
    """Positions of the observed vertices at the frame times (frames, m, 3) per surface,
    and chamber volumes (mL) at the frame times."""

    surfaces: dict[str, FloatArray]
    volumes_ml: dict[str, FloatArray]


#: The model of a volume-only fit without a scenario's [model]: the demo's heart.
DEFAULT_MODEL = {"builtin": "four-chamber"}


def build_problem(observed: ObservedMotion, base: dict[str, Any] | None = None, *,
                  choice: ParameterChoice = ParameterChoice(), folder: Path = Path("."),
                  cache_dir: Path | None = None, ed_folder: Path | None = None,
                  scenario_model: bool = False) -> BeatProblem:
    """The forward problem of `observed`: the raw scenario table `base` (its [solver],
    [fibers], [timing], [activation], [boundary]; relative paths from `folder`) with the
    observed cycle, time 0 at end-diastole and no [contraction] (the fit's parameters
    replace it). The model is the end-diastolic frame of observed surfaces (their files, or
    OBJ copies written into `ed_folder`); for volume curves, or with `scenario_model`, the
    scenario's own (DEFAULT_MODEL without one)."""
    table = apply_overrides(dict(base or {}), {"timing.cycle": observed.cycle,
                                               "timing.start": "end-diastole"})
    table.pop("contraction", None)
    if observed.vertices and not scenario_model:
        table["model"] = {"surfaces": {k: str(v) for k, v
                                       in observed.ed_files(ed_folder).items()}}
    else:
        table.setdefault("model", dict(DEFAULT_MODEL))
    scenario = parse_scenario(table, folder)
    model, _ = build_model(scenario, cache_dir)
    _, kwargs, _ = build_timing(model, scenario)
    chambers = [c for c in model_chambers(model) if c in VENTRICLES]
    if not chambers:
        raise InputError(f"model {model.name!r}: no ventricle (LV or RV cavity) to fit")
    regions = RegionalContraction.of(model, chambers)
    for chamber in chambers:
        regions.rows("amc", chamber)  # refuses a ventricle without tissue
    specs = parameter_specs(chambers, choice, scenario.solver.max_contraction)
    index, corresponding = vertex_index(model, observed)
    return BeatProblem(model, scenario, table, kwargs, regions, build_supports(model, scenario),
                       specs, index, corresponding, observed.times, chambers)


def vertex_index(model: Model, observed: ObservedMotion) -> tuple[dict[str, IntArray], bool]:
    """The model vertices standing for each observed surface, and whether they correspond:
    the model vertex of every observed vertex (the end-diastolic frame's positions) where
    each has one within MATCH_TOLERANCE_MM, else the vertices of the model's surface of the
    same name (compared by symmetric nearest-point distance)."""
    tree = cKDTree(model.points)
    matched = {}
    for name, frames in observed.vertices.items():
        distance, index = tree.query(frames[0])
        if distance.max() > MATCH_TOLERANCE_MM:
            return _surface_vertices(model, observed), False
        matched[name] = np.asarray(index, dtype=np.int64)
    return matched, True


def _surface_vertices(model: Model, observed: ObservedMotion) -> dict[str, IntArray]:
    out = {}
    for name in observed.vertices:
        if len(model.surfaces.get(name, ())) == 0:
            raise MeshError(f"{name}: the observed vertices are not the model's, and the "
                            f"model has no surface {name!r} to compare them with; its "
                            f"surfaces are {sorted(model.surfaces)}")
        out[name] = np.unique(model.surfaces[name]).astype(np.int64)
    return out


def simulate(problem: BeatProblem, x: Sequence[float]) -> SimulatedBeat:
    """One beat of parameter vector `x` from end-diastole (one candidate, a Dask task)."""
    sim = Simulation.from_params(problem.model, problem.scenario.solver,
                                 supports=problem.supports, **problem.simulation_kwargs(x))
    step = sim.params.dt
    last = int(np.ceil(problem.times[-1] / step)) + 1
    rec = sim.run(last / sim.frames_per_cycle(), keep_positions=True)
    frames = np.stack(rec.positions)
    at = _interpolate(frames, np.asarray(rec.times), problem.times)
    volumes = {c: np.array([chamber_volume_ml(p, problem.model, c) for p in at])
               for c in problem.chambers}
    return SimulatedBeat({k: at[:, i] for k, i in problem.vertex_index.items()}, volumes)


def _interpolate(frames: FloatArray, times: FloatArray, at: FloatArray) -> FloatArray:
    """Positions at times `at`, linear between the solver's frames."""
    k = np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 2)
    w = ((at - times[k]) / (times[k + 1] - times[k]))[:, None, None]
    return np.asarray((1.0 - w) * frames[k] + w * frames[k + 1])


def observed_volumes_ml(problem: BeatProblem, observed: ObservedMotion) -> dict[str, FloatArray]:
    """Chamber volumes (mL) of the observed frames: the observed volume curves where given,
    else the cavities of the observed surfaces."""
    if observed.volumes_ml is not None:
        missing = [c for c in problem.chambers if c not in observed.volumes_ml]
        if missing:
            raise InputError(f"the observed volume curves have no {missing[0]} column; the "
                             f"model has the ventricles {problem.chambers}")
        return {c: np.asarray(observed.volumes_ml[c]) for c in problem.chambers}
    if not problem.corresponding:
        return _own_cavity_volumes_ml(problem.chambers, observed)
    out = {}
    for chamber in problem.chambers:
        values = []
        for k in range(observed.n_frames):
            x = problem.model.points.copy()
            for name, index in problem.vertex_index.items():
                x[index] = observed.vertices[name][k]
            values.append(chamber_volume_ml(x, problem.model, chamber))
        out[chamber] = np.array(values)
    return out


def _own_cavity_volumes_ml(chambers: Sequence[str], observed: ObservedMotion
                           ) -> dict[str, FloatArray]:
    """Chamber volumes (mL) of observed endocardia closed by their own openings' fans (the
    triangles' orientation unknown: the magnitude)."""
    out = {}
    for chamber in chambers:
        name = CHAMBER_SURFACES[chamber]
        if name not in observed.vertices:
            raise InputError(f"the observed surfaces have no {name} for the {chamber} volume")
        out[chamber] = np.array([abs(closed_cavity_volume(x, observed.triangles[name]))
                                 for x in observed.vertices[name]]) / MM3_PER_ML
    return out
