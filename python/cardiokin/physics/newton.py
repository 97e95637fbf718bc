"""Newton's method with a backtracking line search on the residual norm, and the error it
raises when it does not converge."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from cardiokin.errors import SimulationError
from cardiokin.physics.linear import factorize

__all__ = ["NewtonError", "NewtonResult", "NewtonSettings", "newton"]

FloatArray = NDArray[np.float64]
#: (x, with_jacobian) -> (residual, Jacobian or None) on the free unknowns.
System = Callable[[FloatArray, bool], tuple[FloatArray, sp.csc_matrix | None]]


class NewtonError(SimulationError):
    """Newton did not converge. Attributes: `step` (the load step, 1-based), `load` (the
    fraction of the requested load it tried), `history` (residual norms), `advice`, and
    `state`, the last converged state (None if none was reached)."""

    def __init__(self, message: str, step: int = 0, load: float = 0.0,
                 history: Sequence[float] = (), advice: str = "", state: Any = None) -> None:
        super().__init__(message)
        self.step = step
        self.load = load
        self.history = list(history)
        self.advice = advice
        self.state = state


@dataclass(frozen=True)
class NewtonSettings:
    """Convergence: |r| ≤ rtol |r₀| or |r| ≤ atol (the residual's units: kPa·mm² = mN)."""

    rtol: float = 1e-9
    atol: float = 1e-11
    max_iterations: int = 25
    #: Halvings of the step length the line search tries before taking the best one.
    line_search_halvings: int = 8


@dataclass
class NewtonResult:
    x: FloatArray
    converged: bool
    iterations: int
    history: list[float] = field(default_factory=list)
    reason: str = ""


def newton(system: System, x0: FloatArray, settings: NewtonSettings) -> NewtonResult:
    """Solves system(x) = 0 from x0; never raises for non-convergence (see `converged`)."""
    x = x0.copy()
    r, jac = system(x, True)
    norm = float(np.linalg.norm(r))
    history = [norm]
    target = max(settings.rtol * norm, settings.atol)
    for k in range(1, settings.max_iterations + 1):
        if not np.isfinite(norm):
            return NewtonResult(x, False, k - 1, history, "the residual is not finite")
        if norm <= target:
            return NewtonResult(x, True, k - 1, history)
        try:
            assert jac is not None
            lu = factorize(jac)
        except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
            return NewtonResult(x, False, k - 1, history, f"singular Jacobian ({exc})")
        x, r, jac, norm = _line_search(system, x, lu, r, settings.line_search_halvings)
        history.append(norm)
    converged = norm <= target
    return NewtonResult(x, converged, settings.max_iterations, history,
                        "" if converged else f"{settings.max_iterations} iterations reached")


def _line_search(system: System, x: FloatArray, lu: Any, r: FloatArray, halvings: int
                 ) -> tuple[FloatArray, FloatArray, sp.csc_matrix | None, float]:
    """Damped Newton step by the natural monotonicity test (Deuflhard): step length α = 1,
    1/2, ... is taken once the simplified correction J⁻¹ r(x + α dx), with the current
    factorization, shrinks: |dx̄| ≤ (1 − α/2) |dx|. Unlike |r| this test does not mix the
    units of the force and incompressibility equations, and it accepts the full steps that
    converge although |r| grows on the way. The full step assembles the Jacobian with the
    residual, shorter ones only the residual, then the Jacobian once at the point taken."""
    dx = lu.solve(-r)
    size = float(np.linalg.norm(dx))
    best: tuple[FloatArray, FloatArray, sp.csc_matrix | None, float] | None = None
    best_size = np.inf
    alpha = 1.0
    for _ in range(halvings + 1):
        trial = x + alpha * dx
        with np.errstate(all="ignore"):
            r_trial, jac = system(trial, alpha == 1.0)
        trial_norm = float(np.linalg.norm(r_trial))
        simplified = float(np.linalg.norm(lu.solve(r_trial))) if np.isfinite(trial_norm) \
            else np.inf
        if simplified < best_size:
            best, best_size = (trial, r_trial, jac, trial_norm), simplified
        if simplified <= (1.0 - 0.5 * alpha) * size or simplified <= 1e-14 * (1.0 + size):
            break
        alpha *= 0.5
    if best is None:  # every trial was non-finite: report it from the full step
        return x + dx, r_trial, None, np.inf
    if best[2] is None and np.isfinite(best[3]):
        with np.errstate(all="ignore"):
            r_best, jac = system(best[0], True)
        best = (best[0], r_best, jac, best[3])
    return best
