"""The simplified LV beat (paper Figs. 4–5): a thick-walled cylinder with helical fibres,
one beat per maximum contraction rate A^mc, measured by W, L, V and S_ext."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cardiokin.curves import ContractionCurve
from cardiokin.errors import InputError
from cardiokin.figures.paper import plot_cylinder_measures
from cardiokin.geometry import lv_cylinder
from cardiokin.io.atomic import write_csv, write_json
from cardiokin.io.resume import VELOCITY, check_same_run, written_frames
from cardiokin.io.series import SeriesWriter
from cardiokin.measures.cylinder import cylinder_measures, ejection_fraction
from cardiokin.model import Model
from cardiokin.params import SolverParams, Weights
from cardiokin.simulation import Recording, Simulation, check_parameters

MEASURES = ("W", "L", "V", "S_ext")
CSV_HEADER = ("max_contraction", "time_s", "W_mm", "L_mm", "V_mm3", "S_ext_deg")
Progress = Callable[[int, int], None]


@dataclass
class LVCylinderConfig:
    """Parameters of the beat (mm, s, degrees)."""

    max_contractions: Sequence[float] = (0.5,)
    helix_endo: float = 60.0
    helix_epi: float = -60.0
    transverse: float = 0.0
    weights: Weights = SolverParams.weights
    stiffness_iterations: int = SolverParams.stiffness_iterations
    dt: float = SolverParams.dt
    cycle: float = 1.0
    damping: float = SolverParams.damping
    volume_preservation: bool = SolverParams.volume_preservation
    resolution: tuple[int, int, int] = (4, 30, 10)
    curve_file: str | None = None
    write_frames: bool = True
    threads: int = SolverParams.threads
    extra: dict[str, Any] = field(default_factory=dict)


def build_model(config: LVCylinderConfig) -> Model:
    radial, circumferential, axial = config.resolution
    return lv_cylinder(radial=radial, circumferential=circumferential, axial=axial,
                       helix_endo=config.helix_endo, helix_epi=config.helix_epi,
                       transverse=config.transverse)


def load_curve(config: LVCylinderConfig) -> ContractionCurve:
    if config.curve_file is None:
        return ContractionCurve.paper_fig5a()
    return ContractionCurve.from_csv(config.curve_file)


def beat(model: Model, config: LVCylinderConfig, max_contraction: float,
         curve: ContractionCurve, out_dir: Path | None = None,
         progress: Progress | None = None, resume: bool = False) -> tuple[Recording, Simulation]:
    """One beat at A^mc = `max_contraction`, frames written to `out_dir` when given;
    `resume` continues the frames already there (cardiokin.io.resume)."""
    sim = Simulation(model, max_contraction=max_contraction, curve=curve, cycle=config.cycle,
                     dt=config.dt, stiffness_iterations=config.stiffness_iterations,
                     weights=config.weights, damping=config.damping,
                     volume_preservation=config.volume_preservation, threads=config.threads)
    for name in MEASURES:
        sim.add_measure(name, _cylinder_measure(model, name))
    done = written_frames(out_dir, model.n_vertices) if resume and out_dir else None
    writer = None
    if out_dir is not None:
        writer = SeriesWriter(out_dir, model, frames=done.entries if done is not None else ())
    try:
        on_frame = None
        if writer is not None:
            w = writer

            def on_frame(s: Simulation) -> None:
                w.write_frame(s.time, s.positions, contraction=s.contraction_at(s.time),
                              **{VELOCITY: s.velocities})

        if done is None:
            rec = sim.run(1.0, progress=progress, on_frame=on_frame)
        else:
            rec = sim.resume(done.times, done.positions, done.velocity, 1.0,
                             progress=progress, on_frame=on_frame)
    finally:
        if writer is not None:
            writer.close()
    return rec, sim


def _cylinder_measure(model: Model, name: str) -> Callable[[np.ndarray], float]:
    return lambda x: cylinder_measures(x, model)[name]


def summarize(rec: Recording) -> dict[str, float]:
    """The per-A^mc numbers of summary.json (ratios to the rest shape)."""
    w, length, v, s = (rec.measure(k) for k in MEASURES)
    return {
        "ejection_fraction": ejection_fraction(v),
        "max_wall_thickness_ratio": float(w.max() / w[0]),
        "min_length_ratio": float(length.min() / length[0]),
        "max_length_ratio": float(length.max() / length[0]),
        "min_volume_ratio": float(v.min() / v[0]),
        "max_slant_angle_deg": float(np.abs(s).max()),
        "rest_wall_thickness_mm": float(w[0]),
        "rest_length_mm": float(length[0]),
        "rest_volume_mm3": float(v[0]),
        "ms_per_frame": rec.ms_per_frame,
    }


def run_lv_cylinder(config: LVCylinderConfig, out_dir: str | Path,
                    progress: Callable[[str, int, int], None] | None = None,
                    resume: bool = False) -> dict[str, Any]:
    """Runs every A^mc of `config`, writes the outputs under `out_dir`, returns the summary.
    `resume` continues an interrupted run of the same config in `out_dir` (finished beats
    are read back from their frames)."""
    for amc in config.max_contractions:  # refuse bad parameters before writing anything
        check_parameters(amc, config.cycle, config.dt, config.stiffness_iterations,
                         config.damping)
    model = build_model(config)
    curve = load_curve(config)
    probe = Simulation(model, max_contraction=config.max_contractions[0], curve=curve,
                       cycle=config.cycle, dt=config.dt,
                       stiffness_iterations=config.stiffness_iterations,
                       weights=config.weights, damping=config.damping,
                       volume_preservation=config.volume_preservation, threads=config.threads)
    out = Path(out_dir)
    record = {"experiment": "lv-cylinder", "config": asdict(config),
              "simulation": probe.parameters(), "vertices": model.n_vertices,
              "tets": model.n_tets}
    if resume:
        if not config.write_frames:
            raise InputError("--resume continues from the written frames; it cannot with "
                             "--no-frames")
        # The thread count and the SIMD level never change a result.
        check_same_run(out, record, [("config", "threads"), ("simulation", "threads"),
                                     ("simulation", "isa")])
    else:
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "run.json", record)
    rows: list[list[float]] = []
    series: dict[str, dict[str, np.ndarray]] = {}
    per_case: dict[str, dict[str, float]] = {}
    started = time.perf_counter()
    for amc in config.max_contractions:
        label = f"{amc:.2f}"
        frames_dir = out / f"amc_{label}" if config.write_frames else None
        report = None if progress is None else (lambda d, t, lab=label: progress(lab, d, t))
        rec, sim = beat(model, config, amc, curve, frames_dir, report, resume)
        per_case[label] = summarize(rec)
        series[f"A^mc={label}"] = {"time": np.asarray(rec.times),
                                   **{k: rec.measure(k) for k in MEASURES}}
        rows += [[amc, t, *(rec.measures[k][i] for k in MEASURES)]
                 for i, t in enumerate(rec.times)]
        # Rewritten after every case, so an interrupted run keeps the finished ones.
        write_csv(out / "timeseries.csv", rows, header=CSV_HEADER)
    plot_cylinder_measures(series, out / "measures.png")
    summary = {
        "experiment": "lv-cylinder",
        "vertices": model.n_vertices,
        "tets": model.n_tets,
        "frames": round(config.cycle / config.dt),
        "ms_per_frame": float(np.median([c["ms_per_frame"] for c in per_case.values()])),
        "wall_time_s": time.perf_counter() - started,
        "max_contraction": per_case,
    }
    write_json(out / "summary.json", summary)
    return summary
