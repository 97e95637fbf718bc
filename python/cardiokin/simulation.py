"""The simulation driver: a model, its contraction timing, and the core solver stepping it.

In the manner of polyscope: build a `Simulation` from a `Model`, add per-frame quantities
(`add_measure`), then `step()` or `run()` whole cycles into a `Recording`. Units: mm, s, g;
forces in µN (g·mm/s²), gravity in mm/s².
"""

from __future__ import annotations

import hashlib
import time as _time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from cardiokin import _core, limits
from cardiokin.checks import flag, float_array, index_array, real, show
from cardiokin.curves import ContractionCurve
from cardiokin.errors import InputError, SimulationError
from cardiokin.model import Model
from cardiokin.ordering import VertexOrder
from cardiokin.params import PAPER_TRANSMURAL_SHARE, Precision, SolverParams, Weights
from cardiokin.signals import uninterrupted
from cardiokin.supports import Supports

FloatArray = npt.NDArray[np.float64]
Measure = Callable[[FloatArray], float]
Progress = Callable[[int, int], None]


@dataclass
class Recording:
    """Per-frame results of a run: times (s), measures, and positions when kept (mm)."""

    times: list[float] = field(default_factory=list)
    measures: dict[str, list[float]] = field(default_factory=dict)
    positions: list[FloatArray] = field(default_factory=list)
    step_seconds: list[float] = field(default_factory=list)

    def measure(self, name: str) -> FloatArray:
        return np.asarray(self.measures[name], dtype=np.float64)

    @property
    def ms_per_frame(self) -> float:
        """Median wall time of the solver step (ms), robust to a stray slow frame."""
        return 1e3 * float(np.median(self.step_seconds)) if self.step_seconds else float("nan")


class Simulation:
    """One beating model.

    Contraction timing: every region r contracts with c_r(t) = curve_r((t − τ_r) mod T / T),
    where curve_r is the curve of its label (`curves`, falling back to `curve`), T = `cycle`
    and τ_r = `activation_delay` (s, per vertex). Labels listed in `excluded_labels` never
    contract. `supports` (a `cardiokin.supports.Supports`, e.g. `Supports.pericardium(model)`)
    holds the model as the pericardium and anchors do; None lets it float.
    `vertex_max_contraction` (per vertex, each in [0, 1)) replaces the one A^mc of
    the solver parameters region by region (per chamber, per AHA segment).
    `reorder_vertices` numbers the vertices inside the core in reverse Cuthill–McKee order
    for memory locality (`cardiokin.ordering`); every argument and result stays in the
    model's numbering, and the run differs from the unreordered one by rounding only.
    """

    def __init__(
        self,
        model: Model,
        *,
        max_contraction: float = SolverParams.max_contraction,
        curve: ContractionCurve | None = None,
        curves: Mapping[int, ContractionCurve] | None = None,
        excluded_labels: tuple[int, ...] = (),
        activation_delay: npt.ArrayLike | None = None,
        vertex_max_contraction: npt.ArrayLike | None = None,
        cycle: float = 1.0,
        dt: float = SolverParams.dt,
        stiffness_iterations: int = SolverParams.stiffness_iterations,
        weights: Weights = SolverParams.weights,
        damping: float = SolverParams.damping,
        gravity: tuple[float, float, float] = SolverParams.gravity,
        volume_preservation: bool = SolverParams.volume_preservation,
        threads: int = SolverParams.threads,
        precision: Precision = SolverParams.precision,
        region_rings: int = SolverParams.region_rings,
        transmural_share: float = SolverParams.transmural_share,
        supports: Supports | None = None,
        reorder_vertices: bool = True,
    ) -> None:
        """The solver keywords make `self.params` (a SolverParams, checked there); the others
        are the timing (class docstring). `Simulation.from_params` takes a SolverParams."""
        if not isinstance(model, Model):
            raise InputError(f"model must be a cardiokin.model.Model, got {show(model)} (read "
                             "a file with cardiokin.io.formats.read_model)")
        self.params = SolverParams(
            max_contraction=max_contraction, stiffness_iterations=stiffness_iterations, dt=dt,
            damping=damping, weights=weights, volume_preservation=volume_preservation,
            gravity=gravity, threads=threads, precision=precision, region_rings=region_rings,
            transmural_share=transmural_share)
        check_cycle(cycle, self.params.dt)
        limits.check_frame_work(model.n_vertices, self.params.stiffness_iterations)
        self.model = model
        self.curve = ContractionCurve.paper_fig5a() if curve is None else _curve("curve", curve)
        self.curves = _label_curves(curves)
        self.excluded_labels = _labels("excluded_labels", excluded_labels)
        self.cycle = float(cycle)
        self.activation_delay = _delays(activation_delay, model.n_vertices)
        self.vertex_max_contraction = _vertex_max_contraction(vertex_max_contraction,
                                                              model.n_vertices)
        self.time = 0.0
        self.frame = 0
        self._measures: dict[str, Measure] = {}
        model.require_fibers()  # its own InputError, before the core's
        self.reorder_vertices = flag("reorder_vertices", reorder_vertices)
        self._order = vertex_order(model, self.reorder_vertices)
        o = self._order
        try:
            self._solver = core_solver(model, o, self.params.weights, self.params.threads,
                                       self.params.precision,
                                       region_rings=self.params.region_rings)
            split_expansion(self._solver, model, o, self.params.transmural_share)
        except ValueError as exc:
            raise InputError(f"the core refused the model: {o.user_message(str(exc))}") from exc
        self.supports = supports
        self._corrections = _Corrections()
        if supports is not None:
            supports.validate_for(model)
            try:
                hold(self._solver, supports, o)
            except ValueError as exc:
                raise InputError(
                    f"the core refused the supports: {o.user_message(str(exc))}") from exc

    @classmethod
    def from_params(cls, model: Model, params: SolverParams, **timing: Any) -> Simulation:
        """A simulation with the solver parameters `params` (a `[solver]` section too) and
        the timing keywords (curve, curves, excluded_labels, activation_delay,
        vertex_max_contraction, cycle)."""
        solver = {f.name: getattr(params, f.name) for f in fields(SolverParams)}
        return cls(model, **solver, **timing)

    # -- quantities and constraints ---------------------------------------------------
    def add_measure(self, name: str, measure: Measure) -> None:
        """Evaluates `measure(positions)` after every frame (and at t = 0) under `name`."""
        if not isinstance(name, str):
            raise InputError(f"measure name must be a str, got {show(name)}")
        if not callable(measure):
            raise InputError(f"measure {name!r} must be a function of the positions, got "
                             f"{show(measure)}")
        self._measures[name] = measure

    def fix(self, vertices: npt.ArrayLike, axes: str = "xyz") -> None:
        """Holds the given axes of the given vertices (indices) where they are now; replaces
        an earlier fix."""
        n = self.model.n_vertices
        if isinstance(vertices, np.ndarray) and vertices.dtype == bool:
            raise InputError("fix takes vertex indices, not a boolean mask (give "
                             "np.flatnonzero(mask))")
        index = index_array("vertices", vertices, None, "a list of vertex indices").ravel()
        bad = index[(index < 0) | (index >= n)]
        if bad.size:
            raise InputError(f"cannot fix vertex {bad[0]}: the model has {n} vertices")
        if not isinstance(axes, str) or not axes or any(a not in "xyz" for a in axes):
            raise InputError(f"axes must be letters of 'xyz', got {show(axes)}")
        mask = np.zeros((n, 3), dtype=bool)
        for axis in axes:
            mask[index, "xyz".index(axis)] = True
        self._solver.set_fixed(self._order.to_internal(mask))

    def set_forces(self, forces: npt.ArrayLike) -> None:
        """External forces (µN), one row per vertex, kept until changed."""
        n = self.model.n_vertices
        f = float_array("forces", forces, (n, 3), f"({n}, 3)")
        try:
            self._solver.set_forces(self._order.to_internal(f))
        except ValueError as exc:
            raise InputError(self._order.user_message(str(exc))) from exc

    @property
    def positions(self) -> FloatArray:
        return self._order.to_user(self._solver.positions)

    @property
    def velocities(self) -> FloatArray:
        return self._order.to_user(self._solver.velocities)

    @property
    def memory_bytes(self) -> int:
        return int(self._solver.memory_bytes)

    @property
    def isa(self) -> str:
        """The instruction-set level the core runs on ("sse2", "avx2", "avx512"; "neon" on
        aarch64): the widest this CPU has, or the one the environment's CARDIOKIN_ISA forces.
        Every level gives the same numbers, bit for bit."""
        return str(self._solver.isa)

    # -- timing -------------------------------------------------------------------------
    def contraction_at(self, t: float) -> FloatArray:
        """c_r(t) ∈ [0, 1] for every region (t in s)."""
        phase = np.mod(real("t", t) - self.activation_delay, self.cycle) / self.cycle
        labels = self.model.labels
        c = np.asarray(self.curve(phase), dtype=np.float64)
        c = np.broadcast_to(c, (self.model.n_vertices,)).copy()
        for label, curve in self.curves.items():
            sel = labels == label
            c[sel] = np.asarray(curve(phase if np.ndim(phase) == 0 else phase[sel]))
        for label in self.excluded_labels:
            c[labels == label] = 0.0
        return np.clip(c, 0.0, 1.0)

    # -- stepping -----------------------------------------------------------------------
    def step(self) -> float:
        """Advances one frame of dt; returns the solver's wall time (s)."""
        p = self.params
        contraction, max_contraction = self._scaled(self.contraction_at(self.time + p.dt))
        start = _time.perf_counter()
        try:
            self._solver.step(self._order.to_internal(contraction), max_contraction,
                              p.stiffness_iterations, p.dt, p.damping, p.gravity,
                              p.volume_preservation)
        except (ValueError, RuntimeError) as exc:
            raise SimulationError(f"frame {self.frame + 1} (t = {self.time + p.dt:.4f} s) "
                                  f"failed: {self._order.user_message(str(exc))}") from exc
        elapsed = _time.perf_counter() - start
        self.time += p.dt
        self.frame += 1
        self._corrections.add(self._solver.support_report())
        return elapsed

    def _scaled(self, contraction: FloatArray) -> tuple[FloatArray, float]:
        """The core's (c, A^mc) pair: s = 1 − c·A^mc takes one A^mc, so per-vertex values
        become c·A_v/max(A) with max(A) as the core's A^mc (c stays in [0, 1])."""
        a = self.vertex_max_contraction
        if a is None:
            return contraction, self.params.max_contraction
        top = float(a.max())
        if top == 0.0:
            return np.zeros_like(contraction), 0.0
        return contraction * (a / top), top

    def frames_per_cycle(self) -> int:
        return limits.frames_per_cycle(self.cycle, self.params.dt)

    def run(
        self,
        cycles: float = 1.0,
        *,
        keep_positions: bool = False,
        progress: Progress | None = None,
        on_frame: Callable[[Simulation], None] | None = None,
    ) -> Recording:
        """Runs `cycles` beats; records t = now and every frame after it.

        `progress(done, total)` is called after every frame; `on_frame(sim)` too (for writers).
        Each frame, with its recording and `on_frame`, is one `uninterrupted()` section.
        """
        total, keep = self._run_size(cycles, keep_positions, progress, on_frame)
        rec = Recording(measures={name: [] for name in self._measures})
        with uninterrupted():
            self._record(rec, keep, self.time, self.positions)
            if on_frame is not None:
                on_frame(self)
        return self._frames(rec, total, keep, progress, on_frame)

    def resume(
        self,
        times: list[float],
        positions: list[FloatArray],
        velocities: npt.ArrayLike,
        cycles: float = 1.0,
        *,
        keep_positions: bool = False,
        progress: Progress | None = None,
        on_frame: Callable[[Simulation], None] | None = None,
    ) -> Recording:
        """Continues a run of `cycles` beats whose first frames were written (their times
        in s and positions in mm, from t = 0), from the last of them (its velocities in
        mm/s); returns the whole run's recording, the written frames' measures evaluated
        again."""
        total, keep = self._run_size(cycles, keep_positions, progress, on_frame)
        if not 1 <= len(times) <= total + 1 or len(positions) != len(times):
            raise InputError(f"a run of {total} frames cannot resume after {len(times) - 1} "
                             f"frames ({len(positions)} positions)")
        self.restore(len(times) - 1, times[-1], positions[-1], velocities)
        done = Recording(measures={name: [] for name in self._measures})
        for t, x in zip(times, positions, strict=True):
            self._record(done, keep, t, np.asarray(x, dtype=np.float64))
        return self._frames(done, total, keep, progress, on_frame)

    def restore(self, frame: int, time: float, positions: npt.ArrayLike,
                velocities: npt.ArrayLike) -> None:
        """Sets the state to a written frame's (frame number, time in s, positions in mm,
        velocities in mm/s)."""
        n = self.model.n_vertices
        x = float_array("positions", positions, (n, 3), f"({n}, 3)")
        v = float_array("velocities", velocities, (n, 3), f"({n}, 3)")
        try:
            self._solver.set_state(self._order.to_internal(x), self._order.to_internal(v))
        except ValueError as exc:
            raise InputError(f"cannot restore frame {frame}: "
                             f"{self._order.user_message(str(exc))}") from exc
        self.frame = int(frame)
        self.time = real("time", time)

    def _run_size(self, cycles: float, keep_positions: bool, progress: Progress | None,
                  on_frame: Callable[[Simulation], None] | None) -> tuple[int, bool]:
        total = limits.frame_count(cycles, self.frames_per_cycle())
        keep = flag("keep_positions", keep_positions)
        if keep:
            limits.check_kept_positions(total, self.model.n_vertices)
        for name, callback in (("progress", progress), ("on_frame", on_frame)):
            if callback is not None and not callable(callback):
                raise InputError(f"{name} must be a function or None, got {show(callback)}")
        return total, keep

    def _frames(self, rec: Recording, total: int, keep: bool, progress: Progress | None,
                on_frame: Callable[[Simulation], None] | None) -> Recording:
        for done in range(len(rec.times), total + 1):
            with uninterrupted():
                rec.step_seconds.append(self.step())
                self._record(rec, keep, self.time, self.positions)
                if on_frame is not None:
                    on_frame(self)
                if progress is not None:
                    progress(done, total)
        return rec

    def _record(self, rec: Recording, keep_positions: bool, t: float, x: FloatArray) -> None:
        rec.times.append(t)
        for name, measure in self._measures.items():
            rec.measures[name].append(float(measure(x)))
        if keep_positions:
            rec.positions.append(x)

    def boundary(self) -> dict[str, Any]:
        """What held the model: the supports and their corrections over the frames run (mm;
        the sliding correction is along the surface normal)."""
        if self.supports is None:
            return {"pericardium": False, "sliding_vertices": 0, "anchored_vertices": 0}
        return {**self.supports.describe(), **self._corrections.summary()}

    def parameters(self) -> dict[str, Any]:
        """Every parameter that shaped the run, for run.json."""
        p = self.params
        return {
            "max_contraction": p.max_contraction,
            "vertex_max_contraction": _range_summary(self.vertex_max_contraction),
            "cycle_s": self.cycle,
            "dt_s": p.dt,
            "stiffness_iterations": p.stiffness_iterations,
            "weights": p.weights,
            "damping": p.damping,
            "gravity_mm_s2": list(p.gravity),
            "volume_preservation": p.volume_preservation,
            "curve": self.curve.to_dict(),
            "curves_by_label": {str(k): v.to_dict() for k, v in self.curves.items()},
            "excluded_labels": list(self.excluded_labels),
            "activation_delay_s": _delay_summary(self.activation_delay),
            "threads": int(self._solver.threads),
            "precision": p.precision,
            "region_rings": p.region_rings,
            "transmural_share": p.transmural_share,
            "isa": self.isa,
            "supports": None if self.supports is None else self.supports.describe(),
            "reorder_vertices": self.reorder_vertices,
        }


def vertex_order(model: Model, reorder: bool = True) -> VertexOrder:
    """The core's numbering of `model`: reverse Cuthill–McKee, or the model's own."""
    return (VertexOrder.of_mesh(model.n_vertices, model.tets) if reorder
            else VertexOrder.identity(model.n_vertices))


def core_solver(model: Model, order: VertexOrder, weights: Weights = SolverParams.weights,
                threads: int = SolverParams.threads,
                precision: Precision = SolverParams.precision,
                isa: str | None = None,
                region_rings: int = SolverParams.region_rings) -> _core.Solver:
    """The core solver of `model` with its vertices numbered by `order`, on SIMD level `isa`
    (None: the widest the CPU has, or $CARDIOKIN_ISA); ValueError where the core refuses
    the model."""
    return _core.Solver(order.to_internal(model.points), order.renumber(model.tets),
                        order.to_internal(model.require_fibers()),
                        order.to_internal(model.masses), weights, threads, precision, isa,
                        region_rings)


#: The model's per-vertex wall normals (transmural, unit), as
#: `cardiokin.fibers.rules.wall_normals` gives them; the orthotropic contraction reads them.
WALL_NORMAL = "wall_normal"


def split_expansion(solver: _core.Solver, model: Model, order: VertexOrder,
                    share: float) -> None:
    """Gives the core solver the transmural share β and, where β ≠ 1/2, the model's wall
    normals (InputError where it has none; ValueError where the core refuses them)."""
    if share != PAPER_TRANSMURAL_SHARE:
        solver.set_transmural_share(share, order.to_internal(model_wall_normals(model, share)))


def model_wall_normals(model: Model, share: float) -> FloatArray:
    """The model's wall normals, which a transmural share `share` other than the paper's
    needs (InputError where the model has none)."""
    normals = model.point_data.get(WALL_NORMAL)
    if normals is None:
        raise InputError(f"transmural_share = {share} needs the model's wall normals, "
                         f"point_data[{WALL_NORMAL!r}]: cardiokin.fibers.rules.wall_normals"
                         "(model) computes them from its endocardial and epicardial surfaces "
                         "(scenarios add them)")
    return np.asarray(normals, dtype=np.float64)


def hold(solver: _core.Solver, supports: Supports, order: VertexOrder) -> None:
    """Gives the core solver (numbered by `order`) the supports (ValueError where the core
    refuses them)."""
    solver.set_supports(order.renumber(supports.surface), order.renumber(supports.sliding),
                        supports.sliding_stiffness, order.renumber(supports.anchored),
                        supports.anchor_stiffness, order.renumber(supports.placing))


class _Corrections:
    """Running mean and maximum of the supports' per-frame corrections (mm)."""

    def __init__(self) -> None:
        self.frames = 0
        self.sums = {"sliding": 0.0, "anchor": 0.0}
        self.maxima = {"sliding": 0.0, "anchor": 0.0}

    def add(self, report: dict[str, float] | None) -> None:
        if report is None:
            return
        self.frames += 1
        for kind in self.sums:
            self.sums[kind] += report[f"mean_{kind}_correction_mm"]
            self.maxima[kind] = max(self.maxima[kind], report[f"max_{kind}_correction_mm"])

    def summary(self) -> dict[str, float]:
        frames = max(self.frames, 1)
        return {"mean_normal_correction_mm": self.sums["sliding"] / frames,
                "max_normal_correction_mm": self.maxima["sliding"],
                "mean_anchor_correction_mm": self.sums["anchor"] / frames,
                "max_anchor_correction_mm": self.maxima["anchor"]}


def check_parameters(max_contraction: float, cycle: float, dt: float, iterations: int,
                     damping: float) -> None:
    """Raises InputError naming the first bad timing or stiffness parameter."""
    SolverParams(max_contraction=max_contraction, stiffness_iterations=iterations, dt=dt,
                 damping=damping)
    check_cycle(cycle, dt)


def check_cycle(cycle: float, dt: float) -> None:
    """Raises InputError unless the cycle is a positive duration of at least one step and
    of at most MAX_FRAMES steps (s)."""
    period = real("cycle", cycle)
    if not period > 0:
        raise InputError(f"cycle must be a positive number of seconds, got {period}")
    if dt > period:
        raise InputError(f"dt ({dt} s) must not exceed the cycle ({period} s)")
    limits.frames_per_cycle(period, dt)


def _curve(name: str, curve: Any) -> ContractionCurve:
    if not isinstance(curve, ContractionCurve):
        raise InputError(f"{name} must be a ContractionCurve, got {show(curve)}")
    return curve


def _label_id(name: str, label: Any) -> int:
    if isinstance(label, (bool, np.bool_)) or not isinstance(label, (int, np.integer)):
        raise InputError(f"{name}: {show(label)} is not a label id (an integer of "
                         "model.labels; names are in model.label_names)")
    return int(label)


def _label_curves(curves: Any) -> dict[int, ContractionCurve]:
    if curves is None:
        return {}
    if not isinstance(curves, Mapping):
        raise InputError(f"curves must be a dict {{label id: ContractionCurve}}, got "
                         f"{show(curves)}")
    return {_label_id("curves", k): _curve(f"curves[{k!r}]", v) for k, v in curves.items()}


def _labels(name: str, labels: Any) -> tuple[int, ...]:
    # A 0-d array is Iterable by its type but cannot be iterated.
    zero_d = isinstance(labels, np.ndarray) and labels.ndim == 0
    if isinstance(labels, (str, bytes, Mapping)) or not isinstance(labels, Iterable) or zero_d:
        raise InputError(f"{name} must be a sequence of label ids, got {show(labels)}")
    return tuple(_label_id(name, label) for label in labels)


def _delay_summary(tau: FloatArray) -> dict[str, Any] | None:
    """Range and digest of the per-vertex delays (the full map stays with its source file)."""
    if not tau.any():
        return None
    return _range_summary(tau)


def _range_summary(values: FloatArray | None) -> dict[str, Any] | None:
    if values is None:
        return None
    digest = hashlib.sha256(np.ascontiguousarray(values).tobytes()).hexdigest()
    return {"min": float(values.min()), "max": float(values.max()), "sha256": digest}


def _delays(delay: npt.ArrayLike | None, n: int) -> FloatArray:
    if delay is None:
        return np.zeros(n)
    tau = float_array("activation_delay", delay, (n,), f"one value per vertex ({n},)")
    bad = np.flatnonzero(~np.isfinite(tau))
    if bad.size:
        raise InputError(f"activation_delay of vertex {bad[0]} is not finite")
    return tau


def _vertex_max_contraction(values: npt.ArrayLike | None, n: int) -> FloatArray | None:
    if values is None:
        return None
    a = np.asarray(values, dtype=np.float64)
    if a.shape != (n,):
        raise InputError(f"vertex_max_contraction must have one value per vertex ({n}), got "
                         f"{a.shape}")
    bad = np.flatnonzero(~(np.isfinite(a) & (a >= 0.0) & (a < 1.0)))
    if bad.size:
        raise InputError(f"vertex_max_contraction of vertex {bad[0]} must be in [0, 1) "
                         f"(A^mc), got {a[bad[0]]}")
    return a
