"""The kinematic solver against the physics-based one on the simplified LV cylinder
(the paper's Figs. 5–6 and Table 1).

Per fibre case: a physics beat over the Fig. 5A activation curve; kinematic beats with the
same-shaped contraction curve for each A^mc (Fig. 5 B–E); kinematic beats with a curve
shaped like the physics wall thickness (Fig. 5 F–J); the A^mc of the grid 0.05 … 0.95 whose
contracted volume is closest to the physics one (Fig. 6), each candidate a run of the sweep
engine in <case>/search/ (`compare_search`; a rerun skips the finished ones). Then ms per
frame of both solvers on this mesh and on one with half the elements around and along
(Table 1). Every case's
outputs, the time series and summary.json are rewritten as soon as the case finishes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cardiokin.curves import ContractionCurve
from cardiokin.errors import CardiokinError, InputError
from cardiokin.experiments.compare_kinematic import (
    MEASURES,
    PEAK_PHASE,
    SEARCH_GRID,
    FloatArray,
    KinematicBeat,
    KinematicConfig,
    SearchResult,
    curve_differences,
    kinematic_beat,
)
from cardiokin.experiments.compare_physics import (
    PhysicsBeat,
    PhysicsConfig,
    physics_beat,
    rigid_constraints,
)
from cardiokin.experiments.compare_search import search_max_contraction, search_scenario
from cardiokin.figures.compare import ShapePair, plot_comparison, plot_contracted_shapes
from cardiokin.geometry import lv_cylinder
from cardiokin.io.atomic import write_csv, write_json, write_text
from cardiokin.limits import MAX_PHYSICS_FRAMES
from cardiokin.measures.cylinder import cylinder_measures
from cardiokin.model import Model
from cardiokin.simulation import check_parameters
from cardiokin.sweep import ClusterSettings

#: Fibre cases of Fig. 6: (helix angle at the endocardium, at the epicardium), degrees.
FIBER_CASES: dict[str, tuple[float, float]] = {
    "paper": (60.0, -60.0), "helix0": (0.0, 0.0), "helix90": (90.0, 90.0),
    "helix-60": (-60.0, -60.0)}
#: Vertex counts (radial, circumferential, axial): the paper's 1,200 and a quick one.
RESOLUTIONS: dict[str, tuple[int, int, int]] = {"paper": (4, 30, 10), "coarse": (3, 16, 5)}
#: The paper's relative density 1.1 (g/mm³); it does not change either solver's shapes.
DENSITY = 1.1e-3
#: Each case's A^mc search (a sweep: results table, runs/<hash>/) under <out>/<case>/.
SEARCH_FOLDER = "search"
TIMESERIES_HEADER = ("case", "solver", "curve", "max_contraction", "time_s", "input",
                     "W_mm", "L_mm", "V_mm3", "S_ext_deg")

Progress = Callable[[str, int, int], None]
PhysicsSolver = Callable[..., PhysicsBeat]


@dataclass
class CompareConfig:
    cases: Sequence[str] = ("paper", "helix0", "helix90", "helix-60")
    max_contractions: Sequence[float] = (0.1, 0.3, 0.5, 0.7)
    resolution: str = "paper"
    kinematic: KinematicConfig = field(default_factory=KinematicConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    grid: Sequence[float] = SEARCH_GRID
    timing: bool = True
    #: Where the A^mc search's candidates run (cardiokin.sweep).
    cluster: ClusterSettings = field(default_factory=ClusterSettings)


def coarser(resolution: tuple[int, int, int]) -> tuple[int, int, int]:
    """Half the elements around and along (Table 1's coarser mesh), counts kept valid."""
    radial, circ, axial = resolution
    return radial, max(4, 2 * round(circ / 4)), max(2, (axial + 1) // 2)


def build_model(case: str, resolution: tuple[int, int, int]) -> Model:
    endo, epi = FIBER_CASES[case]
    radial, circ, axial = resolution
    return lv_cylinder(radial=radial, circumferential=circ, axial=axial, helix_endo=endo,
                       helix_epi=epi, density=DENSITY)


def check_config(config: CompareConfig) -> tuple[int, int, int]:
    """Refuses bad parameters before anything is written; returns the vertex counts."""
    unknown = [c for c in config.cases if c not in FIBER_CASES]
    if unknown or not config.cases:
        raise InputError(f"fibre cases must be among {sorted(FIBER_CASES)}, got "
                         f"{list(config.cases)}")
    if config.resolution not in RESOLUTIONS:
        raise InputError(f"resolution must be one of {sorted(RESOLUTIONS)}, got "
                         f"{config.resolution!r}")
    if not config.max_contractions or not config.grid:
        raise InputError("max_contractions and the A^mc grid must not be empty")
    if len(set(config.grid)) != len(config.grid):
        raise InputError(f"the A^mc grid repeats a value: {list(config.grid)}")
    config.cluster.check()
    k = config.kinematic
    for amc in (*config.max_contractions, *config.grid):
        check_parameters(amc, k.cycle, k.dt, k.stiffness_iterations, k.damping)
    if k.cycle / k.dt > MAX_PHYSICS_FRAMES:
        raise InputError(f"dt = {k.dt:g} s gives {k.cycle / k.dt:,.0f} frames a beat; the "
                         f"physics solver takes at most {MAX_PHYSICS_FRAMES:,} (one solve per "
                         "frame's activation)")
    p = config.physics
    for name, value in (("young_kpa", p.young_kpa), ("t_max_kpa", p.t_max_kpa)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"physics {name} must be positive, got {value}")
    return RESOLUTIONS[config.resolution]


@dataclass
class CaseResult:
    summary: dict[str, Any]
    rows: list[list[Any]]
    physics_ms: float
    kinematic_ms: float
    shapes: ShapePair


def run_case(case: str, resolution: tuple[int, int, int], config: CompareConfig, out: Path,
             physics: PhysicsSolver, progress: Progress | None,
             cache_dir: Path | None = None) -> CaseResult:
    """Both solvers on one fibre case; writes the case's folder and returns its results."""
    model = build_model(case, resolution)
    k = config.kinematic
    curve = ContractionCurve.paper_fig5a()
    times, activation = frame_activation(k)
    frames = len(times) - 1
    pbeat = physics(model, activation, config.physics, progress=_task(progress, case,
                                                                      "physics"))
    phys = _measure_frames(pbeat.positions, model)
    fitted = ContractionCurve.from_observed(times, phys["W"])
    same = _beats(model, config, curve, _task(progress, case, "kinematic"))
    refit = _beats(model, config, fitted, _task(progress, case, "kinematic, fitted curve"))
    peak = round(PEAK_PHASE * frames)
    phys_peak = {m: float(phys[m][peak]) for m in MEASURES}
    search = search_max_contraction(
        search_scenario(*FIBER_CASES[case], resolution, DENSITY, k, curve), model, phys_peak,
        out / case / SEARCH_FOLDER, config.grid, config.cluster, cache_dir,
        _task(progress, case, "A^mc search"))
    rows = _rows(case, times, activation, phys, fitted, same, refit)
    case_dir = out / case
    case_dir.mkdir(parents=True, exist_ok=True)
    write_csv(case_dir / "fitted_curve.csv", zip(fitted.phases, fitted.values, strict=True),
              header=("phase", "value"))
    _case_figures(case, case_dir, times, activation, phys, fitted, same, refit)
    shapes = ShapePair(pbeat.positions[peak], search.positions, model.boundary_triangles(),
                       search.max_contraction)
    plot_contracted_shapes({case: shapes}, case_dir / "shapes.png")
    summary = _case_summary(case, search, phys, peak, pbeat, same, refit, model)
    write_json(case_dir / "case.json", summary)
    kin_ms = float(np.median([b.ms_per_frame for b in (*same.values(), *refit.values())]))
    return CaseResult(summary, rows, pbeat.ms_per_frame, kin_ms, shapes)


def _case_summary(case: str, search: SearchResult, phys: dict[str, FloatArray], peak: int,
                  pbeat: PhysicsBeat, same: dict[float, KinematicBeat],
                  refit: dict[float, KinematicBeat], model: Model) -> dict[str, Any]:
    """The case's entry of summary.json (measures at full activation, curve distances)."""
    endo, epi = FIBER_CASES[case]
    return {
        "helix_endo_deg": endo, "helix_epi_deg": epi,
        "best_max_contraction": search.max_contraction,
        "physics": {m: float(phys[m][peak]) for m in MEASURES},
        "kinematic": cylinder_measures(search.positions, model),
        "rest": {m: float(phys[m][0]) for m in MEASURES},
        "search_metric": search.metric,
        "search": search.tried,
        "search_folder": f"{case}/{SEARCH_FOLDER}",
        "physics_solver": {"t_max_kpa": pbeat.t_max_kpa,
                           "frames_solved": len(pbeat.solve_seconds),
                           "newton_iterations": int(sum(pbeat.newton_iterations)),
                           "substeps": pbeat.substeps, "ms_per_frame": pbeat.ms_per_frame,
                           "notes": pbeat.notes},
        "same_curve": {f"{a:.2f}": curve_differences(b.measures, phys) for a, b in same.items()},
        "fitted_curve": {f"{a:.2f}": curve_differences(b.measures, phys)
                         for a, b in refit.items()},
    }


def frame_activation(k: KinematicConfig) -> tuple[FloatArray, FloatArray]:
    """Frame times (s) of one beat, t = 0 included, and the Fig. 5A activation at each."""
    frames = max(1, round(k.cycle / k.dt))
    times = k.dt * np.arange(frames + 1, dtype=np.float64)
    return times, ContractionCurve.paper_fig5a().at_time(times, k.cycle)


def _task(progress: Progress | None, case: str, what: str) -> Callable[[int, int], None] | None:
    if progress is None:
        return None
    name = f"{case}: {what}"
    return lambda done, total: progress(name, done, total)


def _measure_frames(positions: Sequence[FloatArray], model: Model) -> dict[str, FloatArray]:
    frames = [cylinder_measures(x, model) for x in positions]
    return {m: np.array([f[m] for f in frames]) for m in MEASURES}


def _beats(model: Model, config: CompareConfig, curve: ContractionCurve,
           progress: Callable[[int, int], None] | None) -> dict[float, KinematicBeat]:
    beats = {}
    total = len(config.max_contractions)
    for done, amc in enumerate(config.max_contractions, start=1):
        beats[amc] = kinematic_beat(model, config.kinematic, amc, curve)
        if progress is not None:
            progress(done, total)
    return beats


def _rows(case: str, times: FloatArray, activation: FloatArray, phys: dict[str, FloatArray],
          fitted: ContractionCurve, same: dict[float, KinematicBeat],
          refit: dict[float, KinematicBeat]) -> list[list[Any]]:
    rows = [[case, "physics", "fig5a", "", t, activation[i], *(phys[m][i] for m in MEASURES)]
            for i, t in enumerate(times)]
    fitted_values = fitted(times / times[-1])
    for name, beats, values in (("fig5a", same, activation), ("fitted", refit, fitted_values)):
        for amc, b in beats.items():
            rows += [[case, "kinematic", name, amc, t, values[i],
                      *(b.measures[m][i] for m in MEASURES)] for i, t in enumerate(b.times)]
    return rows


def _case_figures(case: str, case_dir: Path, times: FloatArray, activation: FloatArray,
                  phys: dict[str, FloatArray], fitted: ContractionCurve,
                  same: dict[float, KinematicBeat], refit: dict[float, KinematicBeat]) -> None:
    phase = times / times[-1]
    physics_series = {"time": times, **phys}
    for name, curve_values, beats, letters in (
            ("fig5_same_curve.png", activation, same, "ABCDE"),
            ("fig5_fitted_curve.png", fitted(phase), refit, "FGHIJ")):
        kin = {f"A^mc={a:.2f}": {"time": b.times, **b.measures} for a, b in beats.items()}
        plot_comparison({"activation": (phase, activation), "contraction": (phase, curve_values)},
                        physics_series, kin, case_dir / name, letters=letters,
                        title=f"{case}: physics (solid) and kinematic (dashed)")


def run_compare(config: CompareConfig, out_dir: str | Path, progress: Progress | None = None,
                physics: PhysicsSolver = physics_beat,
                cache_dir: Path | None = None) -> dict[str, Any]:
    """Runs every fibre case and the timing, writes the outputs under `out_dir` (`cache_dir`:
    the model cache of the A^mc search's runs)."""
    resolution = check_config(config)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    probe = build_model(config.cases[0], resolution)
    summary: dict[str, Any] = {
        "experiment": "compare", "resolution": config.resolution,
        "vertex_counts": list(resolution), "vertices": probe.n_vertices, "tets": probe.n_tets,
        "physics": {**asdict(config.physics),
                    "boundary_conditions": {"fixed_components": rigid_constraints(probe),
                                            "note": "six rigid-motion constraints on the "
                                            "bottom endocardial ring (zero reactions)"}},
        "kinematic": asdict(config.kinematic), "cases": {}, "failures": {}}
    write_json(out / "run.json", {"experiment": "compare", "config": asdict(config)})
    started = time.perf_counter()
    rows: list[list[Any]] = []
    results: dict[str, CaseResult] = {}
    for case in config.cases:
        try:
            result = run_case(case, resolution, config, out, physics, progress, cache_dir)
        except CardiokinError as exc:
            summary["failures"][case] = str(exc)
            write_json(out / "summary.json", summary)
            continue
        results[case] = result
        summary["cases"][case] = result.summary
        rows += result.rows
        # Rewritten after every case, so a later failure keeps the finished ones.
        write_csv(out / "timeseries.csv", rows, header=TIMESERIES_HEADER)
        plot_contracted_shapes({c: r.shapes for c, r in results.items()}, out / "fig6_shapes.png")
        summary["wall_time_s"] = time.perf_counter() - started
        write_json(out / "summary.json", summary)
    if results and config.timing:
        summary["timing"] = _timing(config, resolution, results, physics, progress, out)
    summary["wall_time_s"] = time.perf_counter() - started
    write_json(out / "summary.json", summary)
    return summary


def _timing(config: CompareConfig, resolution: tuple[int, int, int],
            results: dict[str, CaseResult], physics: PhysicsSolver, progress: Progress | None,
            out: Path) -> dict[str, Any]:
    """Table 1: ms per frame of both solvers, this mesh (from the first case) and coarser.

    Kinematic: the median frame over the Fig. 5A beats of every A^mc; physics: the median
    solve over the distinct activation levels (each warm-started from the one below)."""
    case = next(iter(results))
    first = results[case]
    table: dict[str, Any] = {"case": case, "meshes": {}}
    table["meshes"]["same"] = _timing_row(resolution, first.kinematic_ms, first.physics_ms)
    coarse = coarser(resolution)
    model = build_model(case, coarse)
    try:
        _, activation = frame_activation(config.kinematic)
        pbeat = physics(model, activation, config.physics,
                        progress=_task(progress, "coarser mesh", "physics"))
        kin = _beats(model, config, ContractionCurve.paper_fig5a(), None)
        kin_ms = float(np.median([b.ms_per_frame for b in kin.values()]))
        table["meshes"]["coarser"] = _timing_row(coarse, kin_ms, pbeat.ms_per_frame)
    except CardiokinError as exc:
        table["coarser_failure"] = str(exc)
    write_text(out / "timing.md", _timing_markdown(table))
    return table


def _timing_row(resolution: tuple[int, int, int], kin_ms: float, phys_ms: float
                ) -> dict[str, Any]:
    return {"vertex_counts": list(resolution), "vertices": int(np.prod(resolution)),
            "kinematic_ms_per_frame": kin_ms, "physics_ms_per_frame": phys_ms,
            "physics_to_kinematic": phys_ms / kin_ms if kin_ms > 0 else None}


def _timing_markdown(table: dict[str, Any]) -> str:
    lines = [f"Time per frame, fibre case {table['case']} (kinematic: median step; physics: "
             "median quasi-static solve warm-started from the previous frame).", "",
             "| mesh | vertices | kinematic (ms/frame) | physics (ms/frame) | ratio |",
             "|---|---:|---:|---:|---:|"]
    for name, row in table["meshes"].items():
        ratio = row["physics_to_kinematic"]
        lines.append(f"| {name} ({'×'.join(map(str, row['vertex_counts']))}) | "
                     f"{row['vertices']} | {row['kinematic_ms_per_frame']:.2f} | "
                     f"{row['physics_ms_per_frame']:.1f} | "
                     f"{'–' if ratio is None else f'{ratio:.0f}'} |")
    if "coarser_failure" in table:
        lines += ["", f"Coarser mesh failed: {table['coarser_failure']}"]
    return "\n".join(lines) + "\n"
