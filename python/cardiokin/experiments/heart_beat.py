"""A whole-heart beat from a scenario: the model and timing of `cardiokin.assembly`, beaten,
with frames, tables, figures and a summary written into one folder.

The demo (`cardiokin demo`) is `cardiokin.assembly.demo_scenario`: the built-in four-chamber
heart at the paper's model-B resolution with rule-based fibres and the default timing
(h = 0.01 s, A^mc = 0.5, M = 10).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from cardiokin.assembly import build_model, build_supports, build_timing
from cardiokin.documents import read_json_document
from cardiokin.errors import InputError
from cardiokin.experiments.beats import (
    BeatRun,
    Checkpoint,
    ShapeTracker,
    chamber_regions,
    run_beats,
)
from cardiokin.io.atomic import write_csv, write_json
from cardiokin.io.resume import VELOCITY, WrittenFrames, check_same_run, written_frames
from cardiokin.io.series import SeriesWriter, write_shape
from cardiokin.labels import HEART_LABEL_NAMES
from cardiokin.measures.chambers import (
    chamber_measures,
    chamber_summary,
    model_chambers,
    volume_measure_name,
)
from cardiokin.measures.clinical import ClinicalMeasures
from cardiokin.measures.cylinder import CYLINDER_MEASURES
from cardiokin.measures.lv import LVMeasures, summarize
from cardiokin.model import Model
from cardiokin.scenario import Scenario
from cardiokin.simulation import Simulation
from cardiokin.supports import Supports
from cardiokin.timing import Timing

Progress = Callable[[str, int, int], None]
ML_SUFFIX = "_volume_ml"
#: The checkpoint of the beat in progress, beside its frames (for --resume).
CHECKPOINT_NAME = "beat.json"
#: The model at the end of the run (output.end_shape).
END_SHAPE = "end_shape.vtu"
#: The per-frame names of the LV cylinder's measures (CYLINDER_MEASURES) in the recording.
CYLINDER_PREFIX = "cylinder_"


# -- the beat -------------------------------------------------------------------------
def run_heart(s: Scenario, progress: Progress | None = None,
              cache_dir: Path | None = None, resume: bool = False) -> dict[str, Any]:
    """Runs the scenario; writes its outputs under s.output.dir; returns the summary.

    resume: continue the interrupted run of the same scenario in s.output.dir from its
    last written frame (the result is the uninterrupted run's to round-off, see
    cardiokin.io.resume)."""
    out = Path(s.output.dir)
    model, build_info = build_model(s, cache_dir)
    timing, timing_kwargs, activation = build_timing(model, s)
    sim = _simulation(model, s, timing_kwargs, build_supports(model, s))
    record = {"experiment": "heart-beat", "scenario": _as_json(s),
              "simulation": sim.parameters(), "timing": timing.to_dict(),
              "model": {"name": model.name, "vertices": model.n_vertices,
                        "tets": model.n_tets, **build_info}}
    if resume:
        _check_resumable(out, s, record)
    else:
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "run.json", record)
        (out / CHECKPOINT_NAME).unlink(missing_ok=True)  # an earlier run's
    volumes, lv = _add_measures(sim, model)
    cylinder = _add_cylinder_measures(sim, model, s)
    point = _resume_point(out, model) if resume else None
    run = _beats(sim, model, s, activation, out, progress, volumes, point)
    summary = _summary(model, s, run, lv, sim.boundary())
    if cylinder:
        summary["cylinder"] = _cylinder_summary(run)
    if s.output.end_shape:
        write_shape(out / END_SHAPE, model, sim.positions)
    _write_tables(out, run)
    if s.output.figures:
        _figures(out, model, timing, run, lv)
    write_json(out / "summary.json", summary)
    return summary


def run_beat_measures(model: Model, s: Scenario,
                      timing_kwargs: dict[str, Any]) -> dict[str, dict[str, float]]:
    """One beat of a prepared model measuring chamber volumes only (for sweeps)."""
    sim = _simulation(model, s, timing_kwargs, build_supports(model, s))
    for name, measure in chamber_measures(model).items():
        sim.add_measure(name, measure)
    rec = sim.run(s.solver.cycles)
    volumes = {c: rec.measure(c + ML_SUFFIX) for c in model_chambers(model)}
    return chamber_summary(volumes, rec.times)


def _simulation(model: Model, s: Scenario, timing_kwargs: dict[str, Any],
                supports: Supports | None) -> Simulation:
    return Simulation.from_params(model, s.solver, supports=supports, **timing_kwargs)


def _add_measures(sim: Simulation, model: Model
                  ) -> tuple[dict[str, Callable[[np.ndarray], float]], ClinicalMeasures | None]:
    """Registers the chamber volumes and, where the model has LV landmarks, the LV and
    clinical series; returns the volume measures and the clinical measures (or None)."""
    volumes = chamber_measures(model) if model_chambers(model) else {}
    for name, measure in volumes.items():  # a model without endocardia beats unmeasured
        sim.add_measure(name, measure)
    try:
        clinical = ClinicalMeasures(LVMeasures(model))
    except InputError:
        return volumes, None  # a model without LV landmarks still gets its chamber volumes
    for name, measure in {**clinical.lv.measures(), **clinical.measures()}.items():
        if name != "lv_volume_ml":
            sim.add_measure(name, measure)
    return volumes, clinical


def _add_cylinder_measures(sim: Simulation, model: Model, s: Scenario) -> bool:
    """Registers W, L, V, S_ext of the built-in LV cylinder (cardiokin.measures.cylinder);
    False for any other model."""
    if s.model.builtin != "lv-cylinder":
        return False
    for name, measure in CYLINDER_MEASURES.items():
        sim.add_measure(CYLINDER_PREFIX + name, _of_model(measure, model))
    return True


def _of_model(measure: Callable[[np.ndarray, Model], float], model: Model
              ) -> Callable[[np.ndarray], float]:
    return lambda x: measure(x, model)


def _cylinder_summary(run: BeatRun) -> dict[str, Any]:
    """The cylinder's W (mm), L (mm), V (mm³), S_ext (°) at the end of the run, and their
    series over the reported beat (`series`: time_s and one list per measure)."""
    rec = run.last.recording
    series = {name: rec.measure(CYLINDER_PREFIX + name) for name in CYLINDER_MEASURES}
    return {**{name: float(values[-1]) for name, values in series.items()},
            "series": {"time_s": run.last.times.tolist(),
                       **{name: values.tolist() for name, values in series.items()}}}


def _beats(sim: Simulation, model: Model, s: Scenario, activation: np.ndarray, out: Path,
           progress: Progress | None, volumes: dict[str, Callable[[np.ndarray], float]],
           resume: tuple[Checkpoint, WrittenFrames | None] | None = None) -> BeatRun:
    """The scenario's beats; frames of the beat in progress go to a fresh series each beat,
    so the folder ends with the reported (last) beat's frames. Each beat's checkpoint is
    written with its first frame (one uninterrupted section), so the two always agree;
    `resume` continues the beat a checkpoint names from its written frames."""
    writers: list[SeriesWriter] = []
    pending: list[Checkpoint] = []
    chambers = model_chambers(model) if volumes else []
    tracker = ShapeTracker(volumes[volume_measure_name(chambers[0])]) if chambers else None
    if s.output.frames and resume is not None:
        written = resume[1]
        writers.append(SeriesWriter(out, model, every=s.output.every,
                                    frames=written.entries if written is not None else ()))

    def start_beat(_: int) -> None:
        if s.output.frames:
            writers[:] = [SeriesWriter(out, model, every=s.output.every)]

    def on_frame(sim_: Simulation, t: float) -> None:
        if writers:
            writers[0].write_frame(t, sim_.positions, contraction=sim_.contraction_at(sim_.time),
                                   activation=activation, **{VELOCITY: sim_.velocities})
        if pending:
            write_json(out / CHECKPOINT_NAME, pending.pop().to_dict())

    partial = s.solver.cycles < 1.0
    beats = 1 if partial else (s.solver.beats or None)  # 0: until steady
    try:
        return run_beats(sim, chamber_regions(model, chambers), beats=beats,
                         follow_curve=s.timing.follow_curve, cycles=s.solver.cycles,
                         tracker=tracker, on_frame=on_frame, start_beat=start_beat,
                         progress=progress, checkpoint=pending.append, resume=resume)
    finally:
        for writer in writers:
            writer.close()


def _check_resumable(out: Path, s: Scenario, record: dict[str, Any]) -> None:
    """Refuses to resume a run of other parameters, or one whose frames cannot tell the
    state (frames off or thinned)."""
    if not s.output.frames or s.output.every != 1:
        raise InputError("--resume continues from the written frames; it needs "
                         "output.frames = true and output.every = 1")
    # The folder, the thread count and SIMD level (neither changes a result) and the build's
    # timings.
    check_same_run(out, record, [("scenario", "output", "dir"), ("simulation", "threads"),
                                 ("simulation", "isa"),
                                 ("model", "geometry_s"), ("model", "fibers_s"),
                                 ("model", "cached")])


def _resume_point(out: Path, model: Model) -> tuple[Checkpoint, WrittenFrames | None]:
    """The beat in progress (its checkpoint; none yet: the first beat from its start) and
    its written frames."""
    path = out / CHECKPOINT_NAME
    point = (Checkpoint.from_dict(read_json_document(path, "beat checkpoint"), str(path))
             if path.is_file() else Checkpoint(beat=1, start_s=0.0, lead_s=0.0))
    written = written_frames(out, model.n_vertices)
    if written is None and point.beat > 1:
        raise InputError(f"--resume: {out} holds no frame of beat {point.beat}, the beat in "
                         "progress; run again without --resume")
    return point, written


def _summary(model: Model, s: Scenario, run: BeatRun,
             clinical: ClinicalMeasures | None, boundary: dict[str, Any]) -> dict[str, Any]:
    last = run.last
    rec = last.recording
    summary: dict[str, Any] = {
        "model": model.name, "vertices": model.n_vertices, "tets": model.n_tets,
        "frames": len(rec.times) - 1, "ms_per_frame": rec.ms_per_frame,
        "max_contraction": s.solver.max_contraction,
        "stiffness_iterations": s.solver.stiffness_iterations, "dt_s": s.solver.dt,
        "weights": s.solver.weights, "boundary": boundary, "chambers": last.chambers,
        **run.summary()}
    if clinical is None:
        return summary
    series = {k: rec.measure(k) for k in rec.measures}
    series["lv_volume_ml"] = rec.measure(volume_measure_name("LV"))
    summary["lv"] = summarize({k: v for k, v in series.items() if k.startswith("lv_")})
    if last.ed_shape is not None and last.es_shape is not None:
        rv = series.get(volume_measure_name("RV"))
        extra = clinical.summary(series, last.times, int(np.argmax(series["lv_volume_ml"])),
                                 None if rv is None else int(np.argmax(rv)), last.ed_shape,
                                 last.es_shape)
        summary["lv"].update(extra["lv"])
        if "rv" in extra:
            summary["rv"] = extra["rv"]
    return summary


def _write_tables(out: Path, run: BeatRun) -> None:
    """volumes.csv, lv_measures.csv (and rv_measures.csv, cylinder_measures.csv) of the
    reported beat."""
    rec, times = run.last.recording, run.last.times
    for name, keys in (("volumes.csv", [k for k in rec.measures if k.endswith(ML_SUFFIX)]),
                       ("lv_measures.csv", [k for k in rec.measures if k.startswith("lv_")]),
                       ("rv_measures.csv", [k for k in rec.measures if k.startswith("rv_")]),
                       ("cylinder_measures.csv",
                        [k for k in rec.measures if k.startswith(CYLINDER_PREFIX)])):
        if keys or name == "volumes.csv":
            rows = [[t, *(rec.measures[k][i] for k in keys)] for i, t in enumerate(times)]
            header = [k.replace(ML_SUFFIX, "_ml").removeprefix(CYLINDER_PREFIX) for k in keys]
            write_csv(out / name, rows, header=["time_s", *header])


def _figures(out: Path, model: Model, timing: Timing, run: BeatRun,
             clinical: ClinicalMeasures | None) -> None:
    from cardiokin.figures.clinical import plot_bulls_eye, plot_volume_time
    from cardiokin.figures.heart import (
        plot_chamber_volumes,
        plot_contraction_curves,
        plot_heart_states,
        plot_wall_thickness,
    )

    last = run.last
    rec, times = last.recording, last.times
    volumes = {k.replace(ML_SUFFIX, ""): rec.measure(k) for k in rec.measures
               if k.endswith(ML_SUFFIX)}
    plot_chamber_volumes(times, volumes, out / "chamber_volumes.png")
    if last.chambers:
        ventricle = next((c for c in ("LV", "RV") if c in run.curve_peak_s), None)
        events = ({} if ventricle is None else
                  {f"{ventricle} curve's peak (as designed)": run.curve_peak_s[ventricle]})
        plot_volume_time(times, volumes, last.chambers, out / "volume_time.png", events)
    if "lv_wall_thickness_mm" in rec.measures:
        plot_wall_thickness(times, rec.measure("lv_wall_thickness_mm"),
                            out / "lv_wall_thickness.png")
    names = {HEART_LABEL_NAMES.get(k, str(k)): c for k, c in timing.curves.items()
             if k not in timing.excluded_labels}
    plot_contraction_curves(names or {"default": timing.default_curve}, timing.cycle,
                            out / "contraction_curves.png")
    if last.ed_shape is None or last.es_shape is None:
        return
    first = next(iter(last.chambers.values()))
    tris = model.boundary_triangles()
    axis = model.axis if model.axis is not None else np.array([0.0, 0.0, 1.0])
    plot_heart_states({f"end-diastole (t = {first['t_ed_s']:.2f} s)": last.ed_shape,
                       f"end-systole (t = {first['t_es_s']:.2f} s)": last.es_shape},
                      tris, _face_labels(model, tris), axis, out / "heart_ed_es.png")
    if clinical is not None:
        strains = clinical.segments.segment_strains(last.ed_shape, last.es_shape)
        plot_bulls_eye({"GLS": strains["gls"], "GCS": strains["gcs"]},
                       out / "aha_bulls_eye.png")


def _face_labels(model: Model, tris: np.ndarray) -> np.ndarray:
    """Each boundary triangle's label: the most common of its three vertices' labels."""
    labels = model.labels[tris]
    same = labels[:, 1] == labels[:, 2]
    return np.where(same, labels[:, 1], labels[:, 0])


def _as_json(s: Scenario) -> dict[str, Any]:
    """The scenario as written to run.json (paths as strings by write_json)."""
    return {k: asdict(v) for k, v in vars(s).items() if k != "source"}
