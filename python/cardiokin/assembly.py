"""Model assembly: a scenario's model with its fibres, and its contraction timing.

The one place where a scenario becomes a model ready to beat: `build_model` builds or
imports the mesh, labels the ventricles, finds the landmarks and gives it fibres (built-in
models are cached); `build_timing` gives it the per-label curves, exclusions and activation.
`cardiokin run`, the sweeps and the viewer's model folder all build their models here.

The demo scenario (`cardiokin demo`) is the built-in four-chamber heart at the paper's
model-B resolution with rule-based fibres and the default timing.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from cardiokin.activation import default_activation
from cardiokin.curves import ContractionCurve
from cardiokin.errors import InputError
from cardiokin.io.activation import read_activation_times
from cardiokin.io.cache import cached_model
from cardiokin.labels import HEART_LABEL_NAMES
from cardiokin.landmarks import with_landmarks, with_ventricle_labels
from cardiokin.model import Model
from cardiokin.params import PAPER_TRANSMURAL_SHARE
from cardiokin.regional import RegionalContraction
from cardiokin.scenario import Scenario, parse_scenario
from cardiokin.simulation import WALL_NORMAL
from cardiokin.supports import Supports
from cardiokin.timing import Timing, default_timing

__all__ = ["build_model", "build_timing", "demo_scenario"]


def demo_scenario(out_dir: str | Path = "out/demo", pericardium: bool = True,
                  beats: int = 0, builtin: str = "four-chamber",
                  resolution: str = "B") -> Scenario:
    """The main job: a built-in four-chamber heart (idealized "four-chamber" or "anatomical"),
    model B, rule fibres, default timing, held by its pericardium (unless `pericardium` is
    False), until steady (or `beats` beats; validated like a scenario's `[solver] beats`)."""
    return parse_scenario({"model": {"builtin": builtin, "resolution": resolution},
                           "boundary": {"pericardium": pericardium},
                           "solver": {"beats": beats}, "output": {"dir": str(out_dir)}})


# -- the model ------------------------------------------------------------------------
def build_model(s: Scenario, cache_dir: Path | None = None) -> tuple[Model, dict[str, Any]]:
    """The scenario's model with its fibres; built-in models are cached. (model, notes)."""
    recipe = {"model": {k: str(v) for k, v in asdict(s.model).items()},
              "fibers": {k: str(v) for k, v in asdict(s.fibers).items()}}
    info: dict[str, Any] = {}

    def build() -> Model:
        started = time.perf_counter()
        model, label_notes = with_ventricle_labels(_relabelled(_geometry(s), s.model.label))
        model, notes = with_landmarks(model)
        notes = label_notes + notes
        info["geometry_s"] = time.perf_counter() - started
        if notes:
            info["landmark_notes"] = notes
        started = time.perf_counter()
        model = _with_fibers(model, s, info)
        info["fibers_s"] = time.perf_counter() - started
        return model

    if s.model.builtin is None:
        return _with_wall_normals(build(), s), info
    model, hit = cached_model(recipe, build, cache_dir)
    info["cached"] = hit
    return _with_wall_normals(model, s), info


def _with_wall_normals(model: Model, s: Scenario) -> Model:
    """The model with its wall normals where the solver splits the expansion (and it has
    none of its own); kept out of the cache, which holds what every run needs."""
    if s.solver.transmural_share == PAPER_TRANSMURAL_SHARE or WALL_NORMAL in model.point_data:
        return model
    from cardiokin.fibers.rules import wall_normals

    try:
        normals = wall_normals(model)
    except InputError as exc:
        raise InputError(f"solver.transmural_share = {s.solver.transmural_share} needs wall "
                         f"normals, from the depth: {exc}") from None
    return _replace(model, model.require_fibers(), {WALL_NORMAL: normals})


def _geometry(s: Scenario) -> Model:
    m = s.model
    if m.builtin == "four-chamber":
        from cardiokin.geometry.heart import heart_models

        return heart_models((m.resolution,))[m.resolution]
    if m.builtin == "anatomical":
        from cardiokin.geometry.anatomy import anatomical_heart

        return anatomical_heart(m.resolution)
    if m.builtin == "lv-cylinder":
        from cardiokin.geometry import lv_cylinder

        try:
            return lv_cylinder(helix_endo=s.fibers.helix_endo, helix_epi=s.fibers.helix_epi,
                               transverse=s.fibers.transverse, **m.cylinder)
        except InputError as exc:  # the sizes of [model.cylinder] break the grid's rules
            raise InputError(f"model.cylinder: {exc}") from None
    if m.builtin == "lv-ellipsoid":
        from cardiokin.geometry.ellipsoids import lv_ellipsoid

        return lv_ellipsoid()
    if m.builtin == "biv-ellipsoid":
        from cardiokin.geometry.ellipsoids import biv_ellipsoid

        return biv_ellipsoid()
    from cardiokin.io.formats import read_model, read_surface_set

    if m.surfaces:
        return read_surface_set(m.surfaces, scale=m.scale, **m.options).model
    assert m.file is not None
    return read_model(m.file, scale=m.scale, **m.options)


def _relabelled(model: Model, label: str | None) -> Model:
    """The whole model under one heart label (for a file that carries none)."""
    if label is None:
        return model
    ids = {v: k for k, v in HEART_LABEL_NAMES.items()}
    return Model(model.points, model.tets, fibers=model.fibers,
                 labels=np.full(model.n_vertices, ids[label]), label_names=HEART_LABEL_NAMES,
                 masses=model.masses, density=model.density, surfaces=model.surfaces,
                 vertex_groups=model.vertex_groups, point_data=model.point_data,
                 axis=model.axis, name=model.name,
                 cell_labels=np.full(model.n_tets, ids[label]))


def _with_fibers(model: Model, s: Scenario, info: dict[str, Any]) -> Model:
    f = s.fibers
    if f.method == "circumferential":
        from cardiokin.fibers.analytic import circumferential_fibers

        return _replace(model, circumferential_fibers(model.points, model.axis), {})
    if f.method == "model" or (s.model.builtin == "lv-cylinder" and f.method == "rule"):
        model.require_fibers()
        return model
    if f.method == "rule":
        from cardiokin.fibers.rules import rule_fibers

        result = rule_fibers(model, helix_endo=f.helix_endo, helix_epi=f.helix_epi,
                             transverse=f.transverse, conflicts="mean",
                             chamber_helix=f.chamber_helix)
        info["fiber_notes"] = list(result.notes)
        return _replace(model, result.fibers, {"depth": result.depth})
    if f.method == "strokes":
        from cardiokin.fibers.strokes import read_strokes, stroke_fibers

        assert f.strokes is not None
        return _replace(model, stroke_fibers(model, read_strokes(f.strokes)).fibers, {})
    from cardiokin.fibers.transfer import imported_fibers, read_fiber_file

    assert f.file is not None
    return _replace(model, imported_fibers(model.points, model.tets, read_fiber_file(f.file)),
                    {})


def _replace(model: Model, fibers: np.ndarray, extra: dict[str, np.ndarray]) -> Model:
    return Model(model.points, model.tets, fibers=fibers, labels=model.labels,
                 label_names=model.label_names, masses=model.masses, density=model.density,
                 surfaces=model.surfaces, vertex_groups=model.vertex_groups,
                 point_data={**model.point_data, **extra}, axis=model.axis, name=model.name,
                 cell_labels=model.cell_labels)


# -- timing ---------------------------------------------------------------------------
def build_timing(model: Model, s: Scenario) -> tuple[Timing, dict[str, Any], np.ndarray]:
    """The timing, the Simulation keyword arguments it gives (with `timing.start` and the
    regional `[contraction]` applied, `cardiokin.regional`), and the activation map (s)."""
    timing, kwargs, tau = _label_timing(model, s)
    if s.timing.start == "end-diastole":  # every delay less t1: the ventricles start at 0
        delay = kwargs.get("activation_delay", np.zeros(model.n_vertices))
        kwargs["activation_delay"] = np.asarray(delay, dtype=np.float64) - timing.t1
    if not s.contraction.is_empty():
        kwargs = RegionalContraction.of(model).simulation_kwargs(
            kwargs, s.solver.max_contraction, s.contraction, timing.cycle)
    return timing, kwargs, tau


def _label_timing(model: Model, s: Scenario) -> tuple[Timing, dict[str, Any], np.ndarray]:
    """The timing of the labels and the activation: curves, exclusions, delays."""
    timing = default_timing(s.timing.cycle)
    curves = dict(timing.curves)
    for name, given in s.timing.curves.items():
        curves[_label_id(model, name, "timing.curves")] = scenario_curve(given)
    default = (timing.default_curve if s.timing.default_curve is None
               else scenario_curve(s.timing.default_curve))
    excluded = tuple(_label_id(model, name, "timing.excluded") for name in s.timing.excluded
                     if name in model.label_names.values())
    timing = Timing(timing.cycle, curves, default, excluded, timing.t0, timing.t1,
                    timing.t2, timing.t3, timing.onsets, timing.default_onset)
    a = s.activation
    if a.method == "none":
        return timing, timing.simulation_kwargs(), _onsets(model, timing)
    if a.method == "file":
        assert a.file is not None
        tau = read_activation_times(a.file, model, cycle=s.timing.cycle)
    else:
        tau = default_activation(model, av_delay=a.av_delay_s,
                                 myocardial_velocity=1e3 * a.conduction_velocity_m_s)
    return timing, timing.simulation_kwargs(model, tau), tau


def scenario_curve(given: Path | dict[str, Any]) -> ContractionCurve:
    """A scenario's curve: its CSV file, or its inline table of knots."""
    if isinstance(given, Path):
        return ContractionCurve.from_csv(given)
    return ContractionCurve.from_dict(given)


def _onsets(model: Model, timing: Timing) -> np.ndarray:
    return np.array([timing.onset_of(int(label)) for label in model.labels])


def _label_id(model: Model, name: str, key: str) -> int:
    ids = [k for k, v in model.label_names.items() if v == name]
    if not ids:
        raise InputError(f"{key}: the model has no label {name!r}; its labels are "
                         f"{sorted(model.label_names.values())}")
    return ids[0]


# -- supports -------------------------------------------------------------------------
#: The built-in models held by their pericardium unless the scenario says otherwise.
HELD_BUILTINS = ("four-chamber", "anatomical")


def build_supports(model: Model, s: Scenario) -> Supports | None:
    """The scenario's supports: the pericardium and anchors of `cardiokin.supports`, on by
    default for the built-in hearts (HELD_BUILTINS) and on request (`[boundary] pericardium
    = true`) for any model with an epicardium surface; None where they are off. Imported
    hearts float by default: held over repeated beats, the biv-me biventricle's cavities
    keep shrinking beat after beat (docs/decisions.md, "Supports")."""
    b = s.boundary
    wanted = b.pericardium
    if wanted is None:
        wanted = s.model.builtin in HELD_BUILTINS and "epicardium" in model.surfaces
    if not wanted:
        return None
    try:
        return Supports.pericardium(model, stiffness=b.stiffness, profile=b.profile,
                                    anchor_stiffness=b.anchor_stiffness, anchors=b.anchors)
    except InputError as exc:
        raise InputError(f"[boundary]: {exc}") from exc
