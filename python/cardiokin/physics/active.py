"""Active fibre stress S_a = T_a g(λ) f0 ⊗ f0 (second Piola–Kirchhoff), λ = |F f0| the fibre
stretch, and its tangent ∂S_a/∂E.

g = 1 (no length dependence, the Land et al. 2015 benchmark) or a Zajac-type force–length
factor g(λ) = exp(−(λ − 1)² / γ), γ = 0.45: Zajac's (1989) normalized active force–length
curve in the Gaussian form of Thelen (2003), with the rest length taken as the optimal
fibre length (g(1) = 1, half force at λ ≈ 0.44 and 1.56).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cardiokin.physics.tensors import outer

__all__ = ["FORCE_LENGTH_WIDTH", "active_stress_tangent", "force_length"]

FloatArray = NDArray[np.float64]

#: γ of the force–length factor exp(−(λ − 1)² / γ).
FORCE_LENGTH_WIDTH = 0.45


def force_length(stretch: FloatArray) -> tuple[FloatArray, FloatArray]:
    """g(λ) and g'(λ) of the Zajac-type force–length factor."""
    g = np.exp(-((stretch - 1.0) ** 2) / FORCE_LENGTH_WIDTH)
    return g, -2.0 * (stretch - 1.0) / FORCE_LENGTH_WIDTH * g


def active_stress_tangent(c: FloatArray, f0: FloatArray, tension: float | FloatArray,
                          length_dependent: bool = False) -> tuple[FloatArray, FloatArray]:
    """(S_a (..., 3, 3), ∂S_a/∂E (..., 3, 3, 3, 3)) for C (..., 3, 3), unit f0 (..., 3) and
    the tension T_a (kPa; a scalar or one value per point)."""
    t = np.broadcast_to(np.asarray(tension, dtype=np.float64), c.shape[:-2])
    ff = np.einsum("...i,...j->...ij", f0, f0)
    if not length_dependent:
        return t[..., None, None] * ff, np.zeros((*c.shape[:-2], 3, 3, 3, 3))
    stretch = np.sqrt(np.einsum("...i,...ij,...j->...", f0, c, f0))
    g, dg = force_length(stretch)
    # λ² = 1 + 2 f·E f, so dλ/dE = f0 ⊗ f0 / λ.
    return ((t * g)[..., None, None] * ff,
            (t * dg / stretch)[..., None, None, None, None] * outer(ff, ff))
