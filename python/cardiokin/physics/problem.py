"""The quasi-static mechanics problem: P2–P1 (Taylor–Hood) u–p mixed finite elements on a
linear tet mesh, clamped and sliding boundaries, follower pressure on named surfaces, active
fibre tension, load stepping with automatic step halving, Newton with line search.

Units: mm, kPa (forces in mN). Unknowns: P2 nodal displacements (node-major, 3 per node),
then the P1 vertex pressures.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from cardiokin.errors import InputError, MeshError
from cardiokin.physics.assembly import element_system, pressure_system
from cardiokin.physics.materials import Material
from cardiokin.physics.mesh import Curve, P2Mesh
from cardiokin.physics.newton import NewtonError, NewtonSettings, newton

__all__ = ["MechanicsProblem", "MechanicsState"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
#: An analytic fibre field: reference positions (k, 3) mm → unit fibres (k, 3).
FiberField = Callable[[FloatArray], FloatArray]


@dataclass
class MechanicsState:
    """A converged (or the reference) state and how it was reached."""

    #: (n, 3) displacement of the mesh vertices (mm).
    displacement: FloatArray
    #: (n, 3) deformed vertex positions (mm).
    positions: FloatArray
    #: (N, 3) displacement of every P2 node (vertices first, then edge nodes; mm).
    nodal_displacement: FloatArray
    #: (n,) the pressure field p at the vertices (kPa; σ = σ_material + p I).
    pressure_field: FloatArray
    #: The loads this state carries: surface pressures (kPa) and the active tension (kPa).
    pressure: dict[str, float] = field(default_factory=dict)
    active_tension: float = 0.0
    #: Per converged load step of the solve that made it: Newton iterations, residual norms
    #: and the load fraction reached.
    newton_iterations: list[int] = field(default_factory=list)
    residual_history: list[list[float]] = field(default_factory=list)
    load_fractions: list[float] = field(default_factory=list)
    #: Wall-clock time of that solve (s).
    time_s: float = 0.0

    @property
    def total_newton_iterations(self) -> int:
        return int(sum(self.newton_iterations))


class MechanicsProblem:
    """Quasi-static hyperelastic mechanics on a tet mesh (mm, kPa).

    points (n, 3), tets (m, 4): the linear mesh; material: a `Material`; fibers: (n, 3) unit
    fibre directions per vertex (interpolated to the quadrature points), or a function of
    reference positions (k, 3) → (k, 3) evaluated at the quadrature points themselves (an
    analytic field, as the benchmark's, keeps what P1 interpolation across a coarse wall
    loses), or None for isotropic laws without active tension;
    active_length_dependent: scale the active tension by the Zajac-type force–length factor;
    bulk_modulus: None for an incompressible material (J = 1 weakly), else κ (kPa) of the
    perturbed Lagrangian; volumetric_penalty: κ_J (kPa) adding κ_J/2 (J − 1)² pointwise (it
    controls J between the P1 pressure nodes; 0 = none); curved: (triangles, curve) pairs
    placing those triangles' edge nodes on the true surface (isoparametric elements).
    """

    def __init__(self, points: ArrayLike, tets: ArrayLike, material: Material,
                 fibers: ArrayLike | FiberField | None = None,
                 active_length_dependent: bool = False,
                 bulk_modulus: float | None = None,
                 curved: list[tuple[IntArray, Curve]] | None = None,
                 newton_settings: NewtonSettings | None = None,
                 volumetric_penalty: float = 0.0) -> None:
        self.mesh = P2Mesh.build(points, tets, curved)
        self.material = material
        self.active_length_dependent = bool(active_length_dependent)
        if bulk_modulus is not None and not (math.isfinite(bulk_modulus) and bulk_modulus > 0):
            raise InputError(f"bulk_modulus must be positive (kPa) or None, got {bulk_modulus!r}")
        self.inv_bulk = 0.0 if bulk_modulus is None else 1.0 / bulk_modulus
        if not (math.isfinite(volumetric_penalty) and volumetric_penalty >= 0):
            raise InputError(f"volumetric_penalty must be >= 0 (kPa), got {volumetric_penalty!r}")
        self.volumetric_penalty = float(volumetric_penalty)
        self.fibers, self._f0 = _fibers(self.mesh, fibers)
        if self.fibers is None and material.needs_fibers:
            raise InputError(f"{type(material).__name__} is anisotropic: fibers are required")
        self.newton_settings = newton_settings or NewtonSettings()
        self._fixed = np.zeros((self.mesh.n_nodes, 3), dtype=bool)
        self._surfaces: dict[str, IntArray] = {}
        self._pattern: _Pattern | None = None
        #: The last converged state of any solve (kept when a later solve fails).
        self.last_state: MechanicsState = self._state(np.zeros(self.n_unknowns), {}, 0.0)

    # -- set-up ---------------------------------------------------------------------------
    @property
    def n_unknowns(self) -> int:
        return 3 * self.mesh.n_nodes + self.mesh.n_vertices

    def clamp(self, vertices: ArrayLike, components: str = "xyz") -> None:
        """Zero displacement in `components` ("xyz", "z", ...) at these vertices and at the
        P2 nodes of the edges joining two of them (so a "z" clamp on a flat base slides)."""
        ids = np.unique(np.asarray(vertices, dtype=np.int64).ravel())
        if ids.size == 0:
            raise InputError("clamp: no vertices given")
        if ids.min() < 0 or ids.max() >= self.mesh.n_vertices:
            raise InputError(f"clamp: vertex indices must be in 0..{self.mesh.n_vertices - 1}, "
                             f"got {ids.min()}..{ids.max()}")
        if not components or set(components) - set("xyz"):
            raise InputError(f"clamp: components must be letters of 'xyz', got {components!r}")
        axes = ["xyz".index(c) for c in sorted(set(components))]
        chosen = np.zeros(self.mesh.n_vertices, dtype=bool)
        chosen[ids] = True
        pairs = np.array(list(self.mesh.edge_index), dtype=np.int64).reshape(-1, 2)
        nodes = np.fromiter(self.mesh.edge_index.values(), dtype=np.int64)
        on_edge = nodes[chosen[pairs[:, 0]] & chosen[pairs[:, 1]]]
        for axis in axes:
            self._fixed[ids, axis] = True
            self._fixed[on_edge, axis] = True
        self._pattern = None

    def add_pressure(self, triangles: ArrayLike, name: str) -> None:
        """A follower-pressure surface: triangles (k, 3) of the mesh, oriented outward from
        the tissue; a positive pressure pushes into the tissue (a cavity pressure)."""
        if not name or name in self._surfaces:
            raise InputError(f"add_pressure: the surface name must be new and non-empty, got "
                             f"{name!r}")
        faces = self.mesh.face_nodes(triangles)
        if len(faces) == 0:
            raise MeshError(f"pressure surface {name!r} has no triangles")
        self._surfaces[name] = faces
        self._pattern = None

    # -- solving --------------------------------------------------------------------------
    def solve(self, pressure: Mapping[str, float] | None = None, active_tension: float = 0.0,
              steps: int = 1, initial: MechanicsState | None = None,
              max_halvings: int = 6,
              progress: Callable[[float], None] | None = None) -> MechanicsState:
        """Ramps the loads linearly from `initial`'s (or zero) to these over `steps` load steps
        and returns the converged state. A step that fails is halved (at most `max_halvings`
        times in all); then NewtonError, whose `.state` (and `self.last_state`) is the last
        converged state. `progress(fraction)` is called after every converged load step."""
        started = time.perf_counter()
        target = self._loads(pressure, active_tension)
        if not (isinstance(steps, int) and steps >= 1):
            raise InputError(f"steps must be a whole number >= 1, got {steps!r}")
        x = np.zeros(self.n_unknowns) if initial is None else self._unknowns(initial)
        begin = (dict.fromkeys(self._surfaces, 0.0), 0.0) if initial is None else \
            (self._loads(initial.pressure, initial.active_tension))
        pattern = self._sparsity()
        fraction, increment, halvings = 0.0, 1.0 / steps, 0
        iterations: list[int] = []
        histories: list[list[float]] = []
        fractions: list[float] = []
        while fraction < 1.0 - 1e-12:
            trial = min(1.0, fraction + increment)
            loads = _blend(begin, target, trial)
            result = newton(functools.partial(self._system, loads=loads, pattern=pattern),
                            x[pattern.free], self.newton_settings)
            if result.converged:
                x = np.zeros_like(x)
                x[pattern.free] = result.x
                fraction = trial
                iterations.append(result.iterations)
                histories.append(result.history)
                fractions.append(trial)
                if progress is not None:
                    progress(trial)
                continue
            if halvings >= max_halvings:
                state = self._state(x, *_blend(begin, target, fraction))
                state.newton_iterations, state.residual_history = iterations, histories
                state.load_fractions = fractions
                state.time_s = time.perf_counter() - started
                raise _failure(len(iterations) + 1, trial, result.history, result.reason,
                               target, steps, state)
            increment *= 0.5
            halvings += 1
        state = self._state(x, *target)
        state.newton_iterations, state.residual_history = iterations, histories
        state.load_fractions = fractions
        state.time_s = time.perf_counter() - started
        self.last_state = state
        return state

    def _loads(self, pressure: Mapping[str, float] | None, active_tension: float
               ) -> tuple[dict[str, float], float]:
        values = dict.fromkeys(self._surfaces, 0.0)
        for name, value in (pressure or {}).items():
            if name not in self._surfaces:
                raise InputError(f"no pressure surface named {name!r}; added: "
                                 f"{sorted(self._surfaces)}")
            if not math.isfinite(value):
                raise InputError(f"pressure {name!r} must be finite (kPa), got {value!r}")
            values[name] = float(value)
        if not math.isfinite(active_tension):
            raise InputError(f"active_tension must be finite (kPa), got {active_tension!r}")
        if active_tension != 0.0 and self._f0 is None:
            raise InputError("an active tension needs fibres (fibers is None)")
        return values, float(active_tension)

    def _unknowns(self, state: MechanicsState) -> FloatArray:
        u = np.asarray(state.nodal_displacement, dtype=np.float64)
        p = np.asarray(state.pressure_field, dtype=np.float64)
        if u.shape != (self.mesh.n_nodes, 3) or p.shape != (self.mesh.n_vertices,):
            raise InputError(f"initial state does not fit this problem: nodal_displacement "
                             f"{u.shape} (expected {(self.mesh.n_nodes, 3)}), pressure_field "
                             f"{p.shape} (expected {(self.mesh.n_vertices,)})")
        x = np.concatenate([u.ravel(), p])
        x[:3 * self.mesh.n_nodes][self._fixed.ravel()] = 0.0
        return x

    def _state(self, x: FloatArray, pressure: dict[str, float], tension: float
               ) -> MechanicsState:
        n = self.mesh.n_vertices
        u = x[:3 * self.mesh.n_nodes].reshape(-1, 3).copy()
        return MechanicsState(displacement=u[:n].copy(), positions=self.mesh.points + u[:n],
                              nodal_displacement=u, pressure_field=x[3 * self.mesh.n_nodes:].copy(),
                              pressure=dict(pressure), active_tension=tension)

    def _sparsity(self) -> _Pattern:
        if self._pattern is None:
            self._pattern = _Pattern.build(self)
        return self._pattern

    def residual(self, state: MechanicsState) -> FloatArray:
        """The full residual (all unknowns, constrained ones included) of a state under its
        own loads: reactions at the clamped components, ≈ 0 elsewhere (mN)."""
        loads = self._loads(state.pressure, state.active_tension)
        return self._assemble(self._unknowns(state), loads, False)[0]

    def _system(self, x_free: FloatArray, with_jacobian: bool, *,
                loads: tuple[dict[str, float], float], pattern: _Pattern
                ) -> tuple[FloatArray, sp.csc_matrix | None]:
        x = np.zeros(self.n_unknowns)
        x[pattern.free] = x_free
        r, values = self._assemble(x, loads, with_jacobian)
        jac = pattern.matrix(values) if values is not None else None
        return r[pattern.free], jac

    def _assemble(self, x: FloatArray, loads: tuple[dict[str, float], float],
                  with_jacobian: bool) -> tuple[FloatArray, FloatArray | None]:
        """Full residual and the Jacobian entries in the pattern's COO order."""
        nn = self.mesh.n_nodes
        u = x[:3 * nn].reshape(-1, 3)
        p = x[3 * nn:]
        el = element_system(self.mesh, self.material, self._f0, u, p, loads[1],
                            self.active_length_dependent, self.inv_bulk, with_jacobian,
                            self.volumetric_penalty)
        pattern = self._sparsity()
        r = np.bincount(pattern.element_dofs.ravel(), weights=el.residual.ravel(),
                        minlength=self.n_unknowns).astype(np.float64)
        blocks = [] if el.jacobian is None else [el.jacobian.ravel()]
        positions = self.mesh.nodes + u
        for name, faces in self._surfaces.items():
            value = loads[0].get(name, 0.0)
            fr, fk = pressure_system(positions[faces], value, with_jacobian)
            dofs = _face_dofs(faces)
            r += np.bincount(dofs.ravel(), weights=fr.ravel(), minlength=self.n_unknowns)
            if fk is not None:
                blocks.append(fk.ravel())
        return r, (np.concatenate(blocks) if with_jacobian else None)


@dataclass
class _Pattern:
    """The CSC structure of the Jacobian on the free unknowns and where each COO entry of
    the element blocks lands in it (computed once per set of constraints and surfaces)."""

    free: IntArray
    element_dofs: IntArray
    keep: NDArray[np.bool_]
    slot: IntArray
    indices: IntArray
    indptr: IntArray
    n_free: int

    @classmethod
    def build(cls, problem: MechanicsProblem) -> _Pattern:
        mesh = problem.mesh
        nn = mesh.n_nodes
        u_dofs = (3 * mesh.elements[:, :, None] + np.arange(3)).reshape(-1, 30)
        element_dofs = np.hstack([u_dofs, 3 * nn + mesh.tets])
        blocks = [element_dofs] + [_face_dofs(f) for f in problem._surfaces.values()]
        rows = np.concatenate([np.repeat(b, b.shape[1], axis=1).ravel() for b in blocks])
        cols = np.concatenate([np.tile(b, (1, b.shape[1])).ravel() for b in blocks])
        fixed = np.concatenate([problem._fixed.ravel(), np.zeros(mesh.n_vertices, bool)])
        free = np.flatnonzero(~fixed)
        new_index = np.full(len(fixed), -1, dtype=np.int64)
        new_index[free] = np.arange(len(free))
        keep = (new_index[rows] >= 0) & (new_index[cols] >= 0)
        r, c = new_index[rows[keep]], new_index[cols[keep]]
        keys, slot = np.unique(c * len(free) + r, return_inverse=True)
        indptr = np.searchsorted(keys // len(free), np.arange(len(free) + 1))
        return cls(free, element_dofs, keep, slot, keys % len(free), indptr, len(free))

    def matrix(self, values: FloatArray) -> sp.csc_matrix:
        data = np.bincount(self.slot, weights=values[self.keep], minlength=len(self.indices))
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.n_free,) * 2)


def _face_dofs(faces: IntArray) -> IntArray:
    return (3 * faces[:, :, None] + np.arange(3)).reshape(-1, 18)


def _blend(begin: tuple[dict[str, float], float], end: tuple[dict[str, float], float],
           t: float) -> tuple[dict[str, float], float]:
    pressures = {k: (1.0 - t) * begin[0].get(k, 0.0) + t * v for k, v in end[0].items()}
    return pressures, (1.0 - t) * begin[1] + t * end[1]


def _failure(step: int, fraction: float, history: list[float], reason: str,
             target: tuple[dict[str, float], float], steps: int, state: MechanicsState
             ) -> NewtonError:
    advice = (f"try more load steps (steps={2 * steps} or more), a smaller load, or a "
              "finer or better-shaped mesh; check the boundary conditions hold the body")
    shown = ", ".join(f"{h:.3e}" for h in history[:12]) + (" ..." if len(history) > 12 else "")
    message = (f"Newton did not converge in load step {step} (load fraction {fraction:.4g} of "
               f"pressures {target[0]} kPa, active tension {target[1]:g} kPa): {reason}; "
               f"residual norms {shown}. {advice[0].upper() + advice[1:]}. The last converged "
               f"state (load fraction {state.load_fractions[-1] if state.load_fractions else 0:.4g}"
               ") is kept in the error's .state and the problem's .last_state.")
    return NewtonError(message, step=step, load=fraction, history=history, advice=advice,
                       state=state)


def _unit_fibers(fibers: ArrayLike, n: int) -> FloatArray:
    f = np.asarray(fibers, dtype=np.float64)
    if f.shape != (n, 3):
        raise InputError(f"fibers must be (n, 3) = ({n}, 3) per vertex, got {f.shape}")
    norm = np.linalg.norm(f, axis=1)
    bad = ~np.isfinite(norm) | (norm < 1e-12)
    if bad.any():
        raise InputError(f"fibers: vertex {int(np.argmax(bad))} has a zero or non-finite "
                         f"direction {f[np.argmax(bad)].tolist()}")
    return f / norm[:, None]


def _fibers(mesh: P2Mesh, fibers: ArrayLike | FiberField | None
            ) -> tuple[FloatArray | None, FloatArray | None]:
    """(per-vertex fibres, fibres at the quadrature points (m, nq, 3))."""
    if fibers is None:
        return None, None
    n = mesh.n_vertices
    if not callable(fibers):
        per_vertex = _unit_fibers(fibers, n)
        return per_vertex, _quadrature_fibers(mesh, per_vertex)
    per_vertex = _unit_fibers(fibers(mesh.points), n)
    xq = mesh.to_quadrature(mesh.points).reshape(-1, 3)         # reference positions
    return per_vertex, _unit_fibers(fibers(xq), len(xq)).reshape(len(mesh.tets), -1, 3)


def _quadrature_fibers(mesh: P2Mesh, fibers: FloatArray) -> FloatArray:
    """Unit fibres at the quadrature points: P1 interpolation after turning each tet's vertex
    fibres to its first vertex's sense (f and −f are the same fibre; mixing them would cancel)."""
    f = fibers[mesh.tets]                                        # (m, 4, 3)
    sense = np.sign(np.einsum("mai,mi->ma", f, f[:, 0]))
    sense[sense == 0] = 1.0
    fq = np.einsum("qa,mai->mqi", mesh.shape_p, f * sense[..., None])
    norm = np.linalg.norm(fq, axis=-1, keepdims=True)
    return np.asarray(fq / np.maximum(norm, 1e-12))
