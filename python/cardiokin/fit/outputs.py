"""The fit's folder: summary.json, parameters.csv, residuals.csv, volumes.csv and .png, the
per-vertex error at end-systole as VTU (surface_error_es.vtu, for ParaView), and
fitted.toml, the scenario whose `cardiokin run` replays the fitted beat (into replay/).

End-systole is the observed frame of the smallest LV volume (of the first chamber where
there is no LV). Residuals are per-vertex distances (mm) of the fitted beat to the
observation; the baseline's are those of the end-diastolic shape kept still, which a fit
must beat.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from cardiokin.figures.fit import plot_fit_volumes
from cardiokin.fit.engine import FitResult, no_motion_beat
from cardiokin.fit.objective import SurfaceResiduals
from cardiokin.fit.problem import BeatProblem
from cardiokin.io.atomic import write_csv, write_json
from cardiokin.io.observed import ObservedMotion, write_surface_values_vtu
from cardiokin.io.toml_file import write_toml
from cardiokin.regional import spec_from_parameters
from cardiokin.scenario_overrides import apply_overrides

__all__ = ["FITTED_SCENARIO", "fitted_scenario", "write_fit_outputs"]

#: The fitted scenario's file name in the fit's folder.
FITTED_SCENARIO = "fitted.toml"

FloatArray = npt.NDArray[np.float64]


def write_fit_outputs(out: str | Path, result: FitResult, observed: ObservedMotion,
                      figures: bool = True) -> dict[str, Any]:
    """Writes the folder (module doc); returns the summary."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    seen = result.objective.observed_volumes_ml
    baseline = no_motion_beat(result.problem, observed, dict(seen))
    fitted = result.objective.distances(result.beat)
    still = result.objective.distances(baseline)
    es = int(np.argmin(seen["LV" if "LV" in seen else next(iter(seen))]))
    summary = {"chambers": _chambers(observed.times, dict(seen), result.beat.volumes_ml),
               "end_systole_frame": es,
               "residual_mm": fitted.stats(es), "baseline_residual_mm": still.stats(es),
               "beats_evaluated": result.beats_evaluated, "stopped": result.stopped,
               "cost_mm2": result.cost, "parameters": result.parameters}
    _write_tables(folder, result, observed, fitted, still)
    if observed.vertices:  # not for volume curves alone
        write_surface_values_vtu(folder / "surface_error_es.vtu",
                                 {k: v[es] for k, v in observed.vertices.items()},
                                 observed.triangles,
                                 {k: d[es] for k, d in fitted.distance.items()}, "error_mm")
    if figures:
        plot_fit_volumes(observed.times, seen, result.objective.scaled_volumes(result.beat),
                         folder / "volumes.png")
    write_toml(folder / FITTED_SCENARIO, fitted_scenario(result.problem, result.parameters))
    write_json(folder / "summary.json", summary)
    return summary


def fitted_scenario(problem: BeatProblem, parameters: Mapping[str, float]) -> dict[str, Any]:
    """The scenario table of the fitted beat: the fit's own (model, cycle, end-diastole at
    t = 0) with the parameters as [contraction], one beat from rest as the fit runs it (no
    lead from a previous beat), paths absolute, output into replay/ beside the file."""
    table = copy.deepcopy(problem.table)
    s = problem.scenario
    paths: dict[tuple[str, ...], Path | None] = {
        ("model", "file"): s.model.file, ("fibers", "strokes"): s.fibers.strokes,
        ("fibers", "file"): s.fibers.file, ("activation", "file"): s.activation.file}
    paths.update({("model", "surfaces", k): v for k, v in s.model.surfaces.items()})
    paths.update({("timing", "curves", k): v for k, v in s.timing.curves.items()
                  if isinstance(v, Path)})  # an inline curve has no path
    if isinstance(s.timing.default_curve, Path):
        paths[("timing", "default_curve")] = s.timing.default_curve
    for (*section, key), path in paths.items():
        inner = table
        for name in section:
            inner = inner.get(name, {})
        if key in inner and path is not None:
            inner[key] = str(Path(path).resolve())
    spec = spec_from_parameters(parameters)
    table["contraction"] = {k: v for k, v in vars(spec).items() if v}
    return apply_overrides(table, {"timing.follow_curve": False, "solver.beats": 1,
                                   "output.dir": "replay"})


def _chambers(times: FloatArray, seen: dict[str, FloatArray], simulated: dict[str, FloatArray]
              ) -> dict[str, dict[str, float]]:
    def ef(v: FloatArray) -> float:
        return float((v.max() - v.min()) / v.max())

    return {c: {"ef_observed": ef(seen[c]), "ef_simulated": ef(simulated[c]),
                "es_time_observed_s": float(times[np.argmin(seen[c])]),
                "es_time_simulated_s": float(times[np.argmin(simulated[c])])}
            for c in seen}


def _write_tables(folder: Path, result: FitResult, observed: ObservedMotion,
                  fitted: SurfaceResiduals, still: SurfaceResiduals) -> None:
    specs = result.problem.specs
    write_csv(folder / "parameters.csv",
              [[p.name, result.parameters[p.name], p.start, p.lower, p.upper] for p in specs],
              ["parameter", "value", "start", "lower", "upper"])
    rows = []
    for k, t in enumerate(observed.times):
        for name, d in fitted.distance.items():
            b = still.distance[name][k]
            rows.append([k, float(t), name, float(d[k].mean()), float(np.percentile(d[k], 95)),
                         float(d[k].max()), float(b.mean())])
    write_csv(folder / "residuals.csv", rows,
              ["frame", "time_s", "surface", "mean_mm", "p95_mm", "max_mm", "baseline_mean_mm"])
    seen = result.objective.observed_volumes_ml
    simulated = result.objective.scaled_volumes(result.beat)
    chambers = list(seen)
    write_csv(folder / "volumes.csv",
              [[float(t), *[float(seen[c][k]) for c in chambers],
                *[float(simulated[c][k]) for c in chambers]]
               for k, t in enumerate(observed.times)],
              ["time_s", *[f"{c}_observed_ml" for c in chambers],
               *[f"{c}_simulated_ml" for c in chambers]])
