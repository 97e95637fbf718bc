"""Scenario files (TOML): one beat of one model, every choice written down.

A scenario names the model (built-in or a file), its fibres, the contraction timing per
label, the activation, the solver parameters and the outputs. `load_scenario(path)`
validates it completely before anything runs: an unknown key, a wrong type or a value
outside its allowed set is an `InputError` naming the key (as `section.key`) and what is
allowed. Relative paths are resolved against the scenario file's folder.

Example::

    [model]
    builtin = "four-chamber"      # or "anatomical" (a real heart), or: file = "heart.vtu"
    resolution = "B"
    # calibrated = false          # anatomical: the paper's defaults, not its calibrated
                                  # ones (ANATOMICAL_CALIBRATION, docs/anatomy.md)
    # builtin = "lv-cylinder" takes its size in [model.cylinder]: vertex counts radial,
    # circumferential, axial; inner_diameter, wall_thickness, length (mm); density (g/mm³)

    [fibers]
    method = "rule"               # rule | strokes | file | model | circumferential
    helix_endo = 60.0
    helix_epi = -60.0
    # chamber_helix = { RV = [90.0, -25.0] }   # per ventricle (LV, RV, septum): [endo, epi]

    [timing]
    cycle = 1.1                   # s; per-label curves: [timing.curves] LV = "lv.csv"
    # a curve is a CSV file or inline knots: { phases = [...], values = [...], kind = "linear" }
    # default_curve = "c.csv"     # the curve of the labels without their own (the cylinder's)
    follow_curve = true           # lead the curves by the lag, ES on the curve's peak

    start = "cycle"               # t = 0: the cycle's start; "end-diastole": the
                                  # ventricles' onset (t1), as a fit's beat

    [contraction]                 # per region (cardiokin.regional), over solver's A^mc
    amc = { LV = 0.4, RV = 0.45 } # A^mc of a ventricle's tissue (LV: labels LV, septum)
    segments = { 3 = 0.35 }       # A^mc of LV AHA segments 1-17
    rv_regions = { apex = 0.5 }   # A^mc of RV regions inflow | apex | outflow
    onset = { LV = 0.02 }         # s: the ventricle's contraction starts this much later
    peak = { RV = -0.03 }         # s: its curve's peak moves this much later

    [activation]
    method = "none"               # none | file | pacing

    [solver]
    max_contraction = 0.5
    stiffness_iterations = 10
    dt = 0.01
    precision = "f64"             # the reference; "f32" is faster and close (decisions.md)
    region_rings = 1              # rings of neighbours per region: 1 the paper's, 2 or 3 wider
    transmural_share = 0.5        # of the fibre's expansion, into the wall's thickness (0.5 eq. 2)
    beats = 3                     # whole beats, the last reported; omitted: until steady

    [boundary]
    pericardium = true            # default: on for the built-in hearts, off otherwise
    stiffness = 1.0               # per frame at the apex, in [0, 1]
    profile = "apex-to-base"      # or "uniform"
    anchors = ["venous-inlets", "great-vessels", "apex"]   # rules or vertex groups

    [output]
    dir = "out/run"
    end_shape = false             # true: end_shape.vtu, the model at the end of the run
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cardiokin import limits
from cardiokin.checks import path as checked_path
from cardiokin.checks import real, show, whole
from cardiokin.curves import ContractionCurve
from cardiokin.documents import read_document
from cardiokin.errors import InputError
from cardiokin.labels import HEART_LABEL_NAMES, VENTRICULAR_NAMES
from cardiokin.params import (
    ANCHOR_STIFFNESS,
    DEFAULT_ANCHORS,
    DEFAULT_PROFILE,
    PERICARDIUM_STIFFNESS,
    STIFFNESS_PROFILES,
    SolverParams,
)
from cardiokin.scenario_overrides import apply_overrides

BUILTIN_MODELS = ("four-chamber", "anatomical", "lv-cylinder", "lv-ellipsoid", "biv-ellipsoid")
RESOLUTIONS = ("A", "B", "C")
FIBER_METHODS = ("rule", "strokes", "file", "model", "circumferential")
ACTIVATION_METHODS = ("none", "file", "pacing")
TIMING_STARTS = ("cycle", "end-diastole")
VENTRICLES = ("LV", "RV")
#: The RV's regions (cardiokin.regional): from the base, inflow (inferior) and outflow
#: (anterior); the apical third.
RV_REGIONS = ("inflow", "apex", "outflow")
N_AHA_SEGMENTS = 17
#: [model.cylinder] of the built-in lv-cylinder (cardiokin.geometry.lv_cylinder's arguments,
#: whose defaults apply): vertex counts, and lengths (mm) and density (g/mm³).
CYLINDER_COUNTS = ("radial", "circumferential", "axial")
CYLINDER_SIZES = ("inner_diameter", "wall_thickness", "length", "density")
#: The keys of an inline curve (cardiokin.curves.ContractionCurve.to_dict).
CURVE_TABLE_KEYS = ("phases", "values", "kind")


@dataclass
class ModelSpec:
    builtin: str | None = None
    resolution: str = "B"
    file: Path | None = None
    surfaces: dict[str, Path] = field(default_factory=dict)
    scale: float = 1.0
    #: Give every vertex and tet this heart label (a file without labels, e.g. one atrium).
    label: str | None = None
    options: dict[str, Any] = field(default_factory=dict)
    #: The built-in lv-cylinder's size (CYLINDER_COUNTS, CYLINDER_SIZES); unset keys keep
    #: cardiokin.geometry.lv_cylinder's defaults.
    cylinder: dict[str, Any] = field(default_factory=dict)
    #: Whether the unset keys of `ANATOMICAL_CALIBRATION` take its values (None: yes for the
    #: built-in anatomical heart, the only model with a calibration; false: the paper's).
    calibrated: bool | None = None


@dataclass
class FiberSpec:
    method: str = "rule"
    helix_endo: float = 60.0
    helix_epi: float = -60.0
    transverse: float = 0.0
    #: "LV", "RV" or "septum" → [endo, epi] helix angles (degrees) there, in place of
    #: helix_endo / helix_epi (the rule method only).
    chamber_helix: dict[str, Any] = field(default_factory=dict)
    strokes: Path | None = None
    file: Path | None = None


@dataclass
class TimingSpec:
    cycle: float = 1.1
    #: label name → its curve, replacing that label's default one: a CSV file of (phase or
    #: time, value) or an inline table {phases, values, kind} (ContractionCurve.to_dict).
    curves: dict[str, Path | dict[str, Any]] = field(default_factory=dict)
    #: The curve of every label without its own (an unlabelled model such as the
    #: lv-cylinder), as a CSV file or an inline table; None: the ventricular curve.
    default_curve: Path | dict[str, Any] | None = None
    excluded: list[str] = field(default_factory=lambda: ["excluded"])
    #: Run the curves earlier by the lag of the previous beat, so the ES falls on the
    #: curve's peak (cardiokin.experiments.beats; docs/lag.md).
    follow_curve: bool = True
    #: Time 0 of the run: "cycle" (the atria's onset t0) or "end-diastole" (the ventricles'
    #: onset t1: every activation delay less t1, as the beat a fit simulates).
    start: str = "cycle"


@dataclass
class ContractionSpec:
    """[contraction]: per-region A^mc and per-ventricle timing (cardiokin.regional); keys
    are ventricles (amc, onset, peak), AHA segments "1"-"17" (segments) or RV regions."""

    amc: dict[str, float] = field(default_factory=dict)
    segments: dict[str, float] = field(default_factory=dict)
    rv_regions: dict[str, float] = field(default_factory=dict)
    onset: dict[str, float] = field(default_factory=dict)
    peak: dict[str, float] = field(default_factory=dict)

    def is_empty(self) -> bool:
        return not any(vars(self).values())


@dataclass
class ActivationSpec:
    method: str = "none"
    file: Path | None = None
    conduction_velocity_m_s: float = 0.6
    av_delay_s: float = 0.14


@dataclass(frozen=True)
class SolverSpec(SolverParams):
    """[solver]: the solver parameters (`SolverParams`, its defaults) and the beats to run."""

    #: The length of a single partial beat (a quick look), in cycles; 1 for whole beats.
    cycles: float = 1.0
    #: Whole beats to run, the last one reported; 0: until the EDV repeats within 1 %.
    beats: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        cycles = real("cycles", self.cycles, allowed="in (0, 1] (more cycles: solver.beats)")
        if not 0 < cycles <= 1:
            raise InputError(f"cycles must be in (0, 1] (more cycles: solver.beats), "
                             f"got {cycles}")
        beats = whole("beats", self.beats, 0, allowed=">= 0 (0: until steady)")
        object.__setattr__(self, "cycles", cycles)
        object.__setattr__(self, "beats", beats)


@dataclass
class BoundarySpec:
    """What holds the model (cardiokin.supports). pericardium None: on for the built-in
    hearts, off for imported models and the paper's experiments (assembly.build_supports)."""

    pericardium: bool | None = None
    stiffness: float = PERICARDIUM_STIFFNESS
    profile: str = DEFAULT_PROFILE
    anchor_stiffness: float = ANCHOR_STIFFNESS
    anchors: list[str] = field(default_factory=lambda: list(DEFAULT_ANCHORS))


@dataclass
class OutputSpec:
    dir: Path = Path("out/run")
    frames: bool = True
    every: int = 1
    figures: bool = True
    #: end_shape.vtu: the model at the end of the run (positions, displacement, fibres).
    end_shape: bool = False


@dataclass
class Scenario:
    model: ModelSpec
    fibers: FiberSpec
    timing: TimingSpec
    activation: ActivationSpec
    solver: SolverSpec
    output: OutputSpec
    boundary: BoundarySpec = field(default_factory=BoundarySpec)
    contraction: ContractionSpec = field(default_factory=ContractionSpec)
    source: Path | None = None


SECTIONS = {"model": ModelSpec, "fibers": FiberSpec, "timing": TimingSpec,
            "contraction": ContractionSpec, "activation": ActivationSpec,
            "solver": SolverSpec, "boundary": BoundarySpec, "output": OutputSpec}
#: Keys whose default None stands for "decided by the model", given as true or false.
OPTIONAL_BOOLS = ("boundary.pericardium", "model.calibrated")

#: The built-in anatomical heart's calibrated defaults: chosen by a search against the
#: healthy-adult ranges on its model B (docs/anatomy.md, "Calibrated defaults"), so its
#: measures there are a calibration, not a prediction. Keys a scenario sets keep its values;
#: `[model] calibrated = false` gives the paper's defaults instead.
ANATOMICAL_CALIBRATION: dict[str, dict[str, Any]] = {
    "solver": {"max_contraction": 0.44, "transmural_share": 0.6},
    "contraction": {"amc": {"RV": 0.75}},
    "fibers": {"chamber_helix": {"RV": [65.0, -65.0]}},
}


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Reads and validates a scenario file; `overrides` ({"solver.dt": 0.02, ...}) change
    its raw table first, so they are validated like the file (cardiokin.scenario_overrides).
    """
    p = checked_path("scenario", path)
    data = read_scenario_table(p)
    if overrides:
        data = apply_overrides(data, overrides)
    return parse_scenario(data, base=p.parent, source=p)


def read_scenario_table(path: Path) -> dict[str, Any]:
    """The scenario file's parsed TOML, not yet validated."""
    return parse_toml(read_document(path, "scenario file"), path)


def parse_toml(text: str, source: Path) -> dict[str, Any]:
    """The TOML document `text` (from `source`), or an InputError saying why not."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML: {exc}") from exc
    except RecursionError:
        raise InputError(f"{source}: not valid TOML: nested too deeply") from None


def parse_scenario(data: dict[str, Any], base: Path = Path("."),
                   source: Path | None = None) -> Scenario:
    """Validates a scenario given as a dict (the parsed TOML)."""
    if not isinstance(data, dict):
        raise InputError(f"a scenario must be a table (a dict of sections), got {show(data)}")
    _no_unknown("scenario", data, SECTIONS)
    data = _calibrated(data)
    sections = {name: _section(name, data.get(name, {}), base) for name in SECTIONS}
    scenario = Scenario(**sections, source=source)
    _check(scenario)
    return scenario


def _calibrated(data: dict[str, Any]) -> dict[str, Any]:
    """The scenario with `[model] calibrated` decided and, where true, the calibration's
    values under every key it leaves unset (tables merged key by key); malformed sections
    pass through for `_section` to name."""
    model = data.get("model", {})
    if not isinstance(model, dict):
        return data
    anatomical = model.get("builtin") == "anatomical"
    wanted = model.get("calibrated", anatomical)
    if wanted is True and not anatomical:
        raise InputError("model.calibrated: only the built-in anatomical heart has calibrated "
                         "defaults (docs/anatomy.md)")
    out = {**data, "model": {**model, "calibrated": wanted}}
    if wanted is True:
        for name, defaults in ANATOMICAL_CALIBRATION.items():
            given = out.get(name, {})
            if isinstance(given, dict):
                out[name] = _under(defaults, given)
    return out


def _under(defaults: dict[str, Any], given: dict[str, Any]) -> dict[str, Any]:
    """`given` with `defaults` filling what it leaves unset, tables merged key by key."""
    out = dict(given)
    for key, value in defaults.items():
        if key not in out:
            out[key] = value
        elif isinstance(value, dict) and isinstance(out[key], dict):
            out[key] = _under(value, out[key])
    return out


def _section(name: str, raw: Any, base: Path) -> Any:
    if not isinstance(raw, dict):
        raise InputError(f"[{name}] must be a table, got {type(raw).__name__}")
    cls = SECTIONS[name]
    defaults = cls()
    _no_unknown(f"[{name}]", raw, vars(defaults))
    values = {key: _coerce(f"{name}.{key}", value, getattr(defaults, key), base)
              for key, value in raw.items()}
    try:
        return cls(**{**vars(defaults), **values})
    except InputError as exc:  # the section checks itself (SolverParams); say where
        raise InputError(f"{name}.{exc}") from None


def _no_unknown(where: str, raw: dict[str, Any], allowed: Any) -> None:
    for key in raw:
        if key not in allowed:
            raise InputError(f"{where}: unknown key {key!r}; allowed: {', '.join(allowed)}")


def _coerce(key: str, value: Any, default: Any, base: Path) -> Any:
    """The value in the default's type (paths resolved against `base`)."""
    if key == "timing.default_curve":
        return _curve_value(key, value, base)
    if isinstance(default, bool) or key in OPTIONAL_BOOLS:
        if not isinstance(value, bool):
            raise InputError(f"{key} must be true or false, got {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"{key} must be a whole number, got {value!r}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{key} must be a number, got {value!r}")
        return float(value)
    if isinstance(default, Path) or key.endswith((".file", ".strokes")):
        if not isinstance(value, str):
            raise InputError(f"{key} must be a path (a string), got {value!r}")
        return _path(base, checked_path(key, value))
    if isinstance(default, dict):
        if not isinstance(value, dict):
            raise InputError(f"{key} must be a table, got {type(value).__name__}")
        if key == "model.surfaces":
            return {name: _coerce(f"{key}.{name}", v, Path(), base) for name, v in value.items()}
        if key == "timing.curves":
            return {name: _curve_value(f"{key}.{name}", v, base) for name, v in value.items()}
        return dict(value)
    if isinstance(default, tuple):
        if not (isinstance(value, list) and len(value) == len(default)
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            raise InputError(f"{key} must be a list of {len(default)} numbers, got {value!r}")
        return tuple(float(v) for v in value)
    if isinstance(default, list):
        if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
            raise InputError(f"{key} must be a list of strings, got {value!r}")
        return list(value)
    if not isinstance(value, str):
        raise InputError(f"{key} must be a string, got {value!r}")
    return value


def _curve_value(key: str, value: Any, base: Path) -> Path | dict[str, Any]:
    """A curve: a CSV path (resolved against `base`) or an inline table of knots, checked
    by building it."""
    if isinstance(value, str):
        return _path(base, checked_path(key, value))
    if not isinstance(value, dict):
        raise InputError(f"{key} must be a CSV path or a table {{phases = [...], values = "
                         f"[...], kind = \"linear\" | \"smooth\"}}, got {show(value)}")
    _no_unknown(key, value, CURVE_TABLE_KEYS)
    try:
        ContractionCurve.from_dict(value)
    except InputError as exc:
        raise InputError(f"{key}: {exc}") from None
    return dict(value)


def _path(base: Path, value: Path) -> Path:
    p = value.expanduser()
    return p if p.is_absolute() else base / p


def _one_of(key: str, value: Any, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise InputError(f"{key} must be one of {', '.join(allowed)}; got {value!r}")


def _check(s: Scenario) -> None:
    m = s.model
    if (m.builtin is None) == (m.file is None and not m.surfaces):
        raise InputError("[model] needs exactly one of: builtin = NAME, file = PATH, or "
                         "surfaces = {name = PATH, ...}")
    if m.builtin is not None:
        _one_of("model.builtin", m.builtin, BUILTIN_MODELS)
    _one_of("model.resolution", m.resolution, RESOLUTIONS)
    if m.label is not None:
        _one_of("model.label", m.label, tuple(HEART_LABEL_NAMES.values()))
    if "scale" in m.options:
        raise InputError("model.options.scale: give the scale as model.scale")
    _check_cylinder(m)
    _one_of("fibers.method", s.fibers.method, FIBER_METHODS)
    if s.fibers.method == "strokes" and s.fibers.strokes is None:
        raise InputError("fibers.method = 'strokes' needs fibers.strokes = PATH")
    if s.fibers.method == "file" and s.fibers.file is None:
        raise InputError("fibers.method = 'file' needs fibers.file = PATH")
    _one_of("timing.start", s.timing.start, TIMING_STARTS)
    _check_contraction(s.contraction, s.timing.cycle)
    _one_of("activation.method", s.activation.method, ACTIVATION_METHODS)
    if s.activation.method == "file" and s.activation.file is None:
        raise InputError("activation.method = 'file' needs activation.file = PATH")
    _one_of("boundary.profile", s.boundary.profile, STIFFNESS_PROFILES)
    _check_numbers(s)
    for path in _input_paths(s):
        if not _exists(path):
            raise InputError(f"file {path} named in the scenario does not exist")


def _exists(path: Path) -> bool:
    try:
        return path.exists()
    except OSError:  # a name too long for the file system, for one
        return False


def _check_numbers(s: Scenario) -> None:
    v, f = s.solver, s.fibers
    cycle = _positive("timing.cycle", s.timing.cycle)
    if v.dt > cycle:
        raise InputError(f"solver.dt ({v.dt} s) must not exceed timing.cycle ({cycle} s)")
    per_beat = limits.frames_per_cycle(cycle, v.dt)
    limits.frame_count(v.cycles, per_beat, "solver.cycles")
    if v.beats:
        limits.frame_count(v.beats, per_beat, "solver.beats")
    if v.cycles < 1 and v.beats > 1:
        raise InputError(f"solver.cycles = {v.cycles} records one partial beat; it cannot "
                         f"be combined with solver.beats = {v.beats}")
    _positive("model.scale", s.model.scale)
    for key in ("helix_endo", "helix_epi", "transverse"):
        real(f"fibers.{key}", getattr(f, key))
    _check_chamber_helix(f.chamber_helix)
    _positive("activation.conduction_velocity_m_s", s.activation.conduction_velocity_m_s)
    real("activation.av_delay_s", s.activation.av_delay_s, 0.0)
    whole("output.every", s.output.every, 1)
    for key in ("stiffness", "anchor_stiffness"):
        real(f"boundary.{key}", getattr(s.boundary, key), 0.0, 1.0, "in [0, 1] (per frame)")


def _check_chamber_helix(table: dict[str, Any]) -> None:
    """[fibers] chamber_helix: ventricles only, each an [endo, epi] pair of finite degrees."""
    _no_unknown("fibers.chamber_helix", table, VENTRICULAR_NAMES)
    for chamber, pair in table.items():
        where = f"fibers.chamber_helix.{chamber}"
        if not isinstance(pair, list) or len(pair) != 2:
            raise InputError(f"{where} must be [endo, epi] helix angles in degrees, "
                             f"got {show(pair)}")
        for side, angle in zip(("endo", "epi"), pair, strict=True):
            real(f"{where} ({side})", angle)


def _check_cylinder(m: ModelSpec) -> None:
    """[model.cylinder]: only with the lv-cylinder; known keys; whole vertex counts and
    positive sizes (the geometry checks the counts' own rules when it builds the mesh)."""
    if not m.cylinder:
        return
    if m.builtin != "lv-cylinder":
        raise InputError(f"model.cylinder sizes the built-in lv-cylinder; this model is "
                         f"{m.builtin or m.file or 'a set of surfaces'}")
    _no_unknown("model.cylinder", m.cylinder, CYLINDER_COUNTS + CYLINDER_SIZES)
    for key, value in m.cylinder.items():
        where = f"model.cylinder.{key}"
        if key in CYLINDER_COUNTS:
            m.cylinder[key] = whole(where, value, 2, allowed="a whole number of vertices >= 2")
        else:
            m.cylinder[key] = _positive(where, value)


def _check_contraction(c: ContractionSpec, cycle: float) -> None:
    """Known region keys; A^mc in [0, 1) like solver.max_contraction; times within a cycle."""
    segments = tuple(str(k) for k in range(1, N_AHA_SEGMENTS + 1))
    for name, keys in (("amc", VENTRICLES), ("segments", segments),
                       ("rv_regions", RV_REGIONS), ("onset", VENTRICLES),
                       ("peak", VENTRICLES)):
        table = getattr(c, name)
        _no_unknown(f"contraction.{name}", table, keys)
        is_time = name in ("onset", "peak")
        allowed = f"in (-{cycle}, {cycle}) s (within a cycle)" if is_time else "in [0, 1)"
        for key, value in table.items():
            where = f"contraction.{name}.{key}"
            x = real(where, value, allowed=allowed)
            if not (abs(x) < cycle if is_time else 0.0 <= x < 1.0):
                raise InputError(f"{where} must be {allowed}, got {x}")
            table[key] = x


def _positive(key: str, value: float) -> float:
    x = real(key, value)
    if not x > 0:
        raise InputError(f"{key} must be > 0, got {x}")
    return x


def _input_paths(s: Scenario) -> list[Path]:
    paths = [p for p in (s.model.file, s.fibers.strokes, s.fibers.file, s.activation.file) if p]
    curves = [*s.timing.curves.values(), s.timing.default_curve]
    return (paths + list(s.model.surfaces.values())
            + [c for c in curves if isinstance(c, Path)])
