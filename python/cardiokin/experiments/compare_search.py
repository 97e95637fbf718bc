"""The A^mc search of `cardiokin compare` (Fig. 6) on the sweep engine (cardiokin.sweep).

Each candidate A^mc is one run of the LV-cylinder scenario `search_scenario` (the case's
fibres and mesh, the Fig. 5A curve inline, run up to the end of full activation,
t = 0.75 T) in `<folder>/runs/<hash>/`, beside the sweep's results.parquet/csv and
sweep.json; its summary.json carries the cylinder's W, L, V, S_ext at the end of the run,
and its end_shape.vtu the contracted shape. A rerun skips the finished candidates; a failing
one is a row with its error, and the search then fails naming it. The best candidate is
picked from the table by `compare_kinematic.choose_max_contraction`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from cardiokin.curves import ContractionCurve
from cardiokin.errors import InputError, SimulationError
from cardiokin.experiments.compare_kinematic import (
    MEASURES,
    PEAK_PHASE,
    SEARCH_GRID,
    KinematicConfig,
    SearchResult,
    choose_max_contraction,
)
from cardiokin.experiments.heart_beat import END_SHAPE
from cardiokin.io.series import read_shape
from cardiokin.measures.cylinder import cylinder_measures
from cardiokin.model import Model
from cardiokin.sweep import ClusterSettings, Sweep, product, run_sweep
from cardiokin.sweep.runs import RUNS_FOLDER

__all__ = ["MAX_CONTRACTION", "search_max_contraction", "search_scenario"]

#: The swept key: one run per candidate.
MAX_CONTRACTION = "solver.max_contraction"
Progress = Callable[[int, int], None]


def search_scenario(helix_endo: float, helix_epi: float,
                    vertex_counts: tuple[int, int, int], density: float,
                    config: KinematicConfig, curve: ContractionCurve) -> dict[str, Any]:
    """The raw scenario of one candidate (A^mc left to the sweep): the LV cylinder of these
    helix angles (degrees), vertex counts (radial, circumferential, axial) and density
    (g/mm³), contracting with `curve` up to PEAK_PHASE of the cycle, floating, one run."""
    radial, circumferential, axial = vertex_counts
    return {
        "model": {"builtin": "lv-cylinder",
                  "cylinder": {"radial": radial, "circumferential": circumferential,
                               "axial": axial, "density": density}},
        "fibers": {"helix_endo": helix_endo, "helix_epi": helix_epi},
        # A partial single beat: there is no previous beat's lag to follow.
        "timing": {"cycle": config.cycle, "default_curve": curve.to_dict(),
                   "follow_curve": False},
        "solver": {"dt": config.dt, "stiffness_iterations": config.stiffness_iterations,
                   "damping": config.damping, "cycles": PEAK_PHASE},
        "output": {"frames": False, "figures": False, "end_shape": True},
    }


def search_max_contraction(scenario: dict[str, Any], model: Model, target: dict[str, float],
                           folder: str | Path, grid: Sequence[float] = SEARCH_GRID,
                           cluster: ClusterSettings | None = None,
                           cache_dir: Path | None = None,
                           progress: Progress | None = None) -> SearchResult:
    """The A^mc of `grid` whose contracted shape is closest to `target` (W, L, V, S_ext),
    each candidate a sweep run of `scenario` in `folder`; `model` is the scenario's model
    (its rest shape and vertex count). SimulationError where a candidate failed."""
    if not grid:
        raise InputError("the A^mc grid is empty")
    rows = product({MAX_CONTRACTION: list(grid)})
    result = run_sweep(Sweep(scenario, rows, grid={"experiment": "compare A^mc search"}),
                       folder, cluster, progress, cache_dir, figures=False)
    failed = [r for r in result.rows if r["status"] == "failed"]
    if failed:
        errors = "; ".join(f"A^mc = {r[MAX_CONTRACTION]}: {r['error']}" for r in failed)
        raise SimulationError(f"A^mc search: {len(failed)} of {len(rows)} candidates failed "
                              f"({errors}); their rows are in {result.out}, and a rerun "
                              "runs them again")
    tried = [{"max_contraction": float(amc), **{m: float(row[f"cylinder.{m}"]) for m in MEASURES}}
             for amc, row in zip(grid, result.rows, strict=True)]
    best, metric = choose_max_contraction(tried, cylinder_measures(model.points, model), target)
    shape = result.out / RUNS_FOLDER / result.rows[best]["hash"] / END_SHAPE
    return SearchResult(float(grid[best]), read_shape(shape, model.n_vertices), tried, metric,
                        [r["status"] for r in result.rows])
