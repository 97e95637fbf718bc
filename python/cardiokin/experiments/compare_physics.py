"""The physics side of `cardiokin compare`: the LV cylinder contracted quasi-statically by
an active fibre stress T_a(t) = T_max · a(t), with the Mooney–Rivlin myocardium of the paper.

Boundary conditions: the kinematic solver floats free, so the physics model gets only the
six constraints that remove rigid motion, all on the bottom ring of the endocardium:
z at the vertices at θ = 0°, 90° and 180°, y at θ = 0° and 180°, x at θ = 90°. These six
are statically determinate and the active stress is self-equilibrated (no pressure, no
other load), so their reactions are zero and the solution is the free-floating one up to a
rigid motion, which none of W, L, V and S_ext sees.

Quasi-static and elastic: the shape depends only on the current activation, so frames with
the same a(t) (the rise and the fall of Fig. 5A) share one solve. Levels are solved in
increasing order, each warm-started from the one below.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cardiokin.errors import InputError, SimulationError
from cardiokin.model import Model
from cardiokin.physics import (
    Material,
    MechanicsProblem,
    MechanicsState,
    MooneyRivlin,
    NeoHookean,
    NewtonError,
)

FloatArray = NDArray[np.float64]
Progress = Callable[[int, int], None]

#: The paper's material (Ijiri et al. 2012, "Comparison with a physics-based model").
PAPER_YOUNG_KPA = 20.0
PAPER_T_MAX_KPA = 400.0
#: Our default peak active tension: the Land et al. 2015 benchmark's 60 kPa. The paper's
#: 400 kPa is out of reach with our force–length curve (docs/compare.md: the cavity is
#: nearly empty at 160 kPa and Newton stalls beyond).
DEFAULT_T_MAX_KPA = 60.0
#: Load steps tried, in turn, per frame (the solver also halves failing steps itself).
SUBSTEPS = (1, 4)


@dataclass
class PhysicsConfig:
    """Material and activation of the physics model (kPa)."""

    young_kpa: float = PAPER_YOUNG_KPA
    t_max_kpa: float = DEFAULT_T_MAX_KPA
    length_dependent: bool = True
    material: str = "mooney-rivlin"


@dataclass
class PhysicsBeat:
    """Vertex positions (mm) per frame, and how the solves went."""

    positions: list[FloatArray]
    activations: FloatArray
    t_max_kpa: float
    solve_seconds: list[float] = field(default_factory=list)
    newton_iterations: list[int] = field(default_factory=list)
    substeps: list[int] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def ms_per_frame(self) -> float:
        """Median wall time (ms) of one frame's solve, warm-started from the previous level."""
        return 1e3 * float(np.median(self.solve_seconds)) if self.solve_seconds else float("nan")


def rigid_constraints(model: Model) -> dict[str, list[int]]:
    """The six rigid-motion constraints: vertex indices per fixed component."""
    inner = model.vertex_groups.get("inner_grid")
    if inner is None:
        raise InputError(f"model {model.name!r} has no vertex group 'inner_grid'; build it "
                         "with cardiokin.geometry.lv_cylinder")
    circ = inner.shape[0]
    v0, v90, v180 = (int(inner[i % circ, 0]) for i in (0, round(circ / 4), circ // 2))
    return {"x": [v90], "y": [v0, v180], "z": [v0, v90, v180]}


def make_problem(model: Model, config: PhysicsConfig) -> MechanicsProblem:
    """A MechanicsProblem on the model's mesh and fibres, constrained by `rigid_constraints`."""
    problem = MechanicsProblem(model.points, model.tets, _material(config),
                               fibers=model.require_fibers(),
                               active_length_dependent=config.length_dependent)
    for component, vertices in rigid_constraints(model).items():
        problem.clamp(np.asarray(vertices, dtype=np.int64), components=component)
    return problem


def _material(config: PhysicsConfig) -> Material:
    if config.material == "mooney-rivlin":
        return MooneyRivlin.from_youngs_modulus(config.young_kpa)
    if config.material == "neo-hookean":  # incompressible: E = 3 μ
        return NeoHookean(mu=config.young_kpa / 3.0)
    raise InputError(f"material must be 'mooney-rivlin' or 'neo-hookean', got "
                     f"{config.material!r}")


def physics_beat(model: Model, activations: FloatArray, config: PhysicsConfig,
                 progress: Progress | None = None) -> PhysicsBeat:
    """Solves every distinct activation level of `activations` (one per frame, in [0, 1]).

    If Newton cannot reach full activation, the beat is redone once with T_max scaled to
    the largest level reached, and the reason is kept in `notes`.
    """
    try:
        return _beat(model, activations, config, config.t_max_kpa, progress)
    except _UnreachedError as miss:
        if miss.reached <= 0.0:
            raise SimulationError(f"the physics solver failed at the first activation level "
                                  f"(T_a = {miss.level * config.t_max_kpa:g} kPa): "
                                  f"{miss.reason}") from None
        t_used = miss.reached * config.t_max_kpa
        beat = _beat(model, activations, config, t_used, progress)
        beat.notes.append(f"T_max = {config.t_max_kpa:g} kPa not reached: Newton failed at "
                          f"T_a = {miss.level * config.t_max_kpa:g} kPa ({miss.reason}); "
                          f"the beat uses the largest level reached, {t_used:g} kPa")
        return beat


class _UnreachedError(Exception):
    def __init__(self, level: float, reached: float, reason: str) -> None:
        super().__init__(reason)
        self.level, self.reached, self.reason = level, reached, reason


def _beat(model: Model, activations: FloatArray, config: PhysicsConfig, t_max: float,
          progress: Progress | None) -> PhysicsBeat:
    a = np.asarray(activations, dtype=np.float64)
    if a.ndim != 1 or not np.isfinite(a).all() or a.min() < 0 or a.max() > 1:
        raise InputError("activations must be a 1-D array of values in [0, 1]")
    keys = np.round(a, 12)  # frames of equal activation share one solve
    levels = np.unique(keys)
    problem = make_problem(model, config)
    beat = PhysicsBeat(positions=[], activations=a, t_max_kpa=t_max)
    shapes: dict[float, FloatArray] = {0.0: model.points.copy()}
    state: MechanicsState | None = None
    reached = 0.0
    solved = [lv for lv in levels if lv > 0.0]
    for done, level in enumerate(solved, start=1):
        state, seconds, iterations, substeps = _solve_level(problem, level, t_max, state,
                                                            reached)
        shapes[float(level)] = np.asarray(state.positions, dtype=np.float64)
        beat.solve_seconds.append(seconds)
        beat.newton_iterations.append(iterations)
        beat.substeps.append(substeps)
        reached = float(level)
        if progress is not None:
            progress(done, len(solved))
    beat.positions = [shapes[float(k)] for k in keys]
    return beat


def _solve_level(problem: MechanicsProblem, level: float, t_max: float,
                 previous: MechanicsState | None, reached: float
                 ) -> tuple[MechanicsState, float, int, int]:
    """(state, wall seconds, Newton iterations, substeps) at T_a = level · t_max."""
    start = time.perf_counter()
    reason = ""
    for steps in SUBSTEPS:
        try:
            state = problem.solve(active_tension=level * t_max, steps=steps, initial=previous)
        except NewtonError as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            continue
        return state, time.perf_counter() - start, state.total_newton_iterations, steps
    raise _UnreachedError(level, reached, reason)
