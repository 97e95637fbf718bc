"""Small tensor helpers, vectorized over leading axes (quadrature points): symmetric 4th-order
products and the Voigt form the assembly uses.

Voigt order (11, 22, 33, 23, 13, 12). Stresses are stored plainly; strain variations carry
engineering shears (2 E_23, ...), so that δE : S = B · S_V and δE : ℂ : ΔE = B · ℂ_V · B'.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
_VI = np.array([v[0] for v in VOIGT])
_VJ = np.array([v[1] for v in VOIGT])


def outer(a: FloatArray, b: FloatArray) -> FloatArray:
    """(a ⊗ b)_ijkl = a_ij b_kl."""
    return a[..., :, :, None, None] * b[..., None, None, :, :]


def sym_product(a: FloatArray, b: FloatArray) -> FloatArray:
    """(a ⊙ b)_ijkl = ½ (a_ik b_jl + a_il b_jk): d(C⁻¹)/dC = −C⁻¹ ⊙ C⁻¹ on symmetric C."""
    ab = a[..., :, None, :, None] * b[..., None, :, None, :]       # a_ik b_jl
    return 0.5 * (ab + ab.swapaxes(-1, -2))


def identity4(shape: tuple[int, ...]) -> FloatArray:
    """The symmetric 4th-order identity, broadcast to `shape` + (3, 3, 3, 3)."""
    eye = np.eye(3)
    return np.broadcast_to(sym_product(eye, eye), (*shape, 3, 3, 3, 3))


def stress_voigt(s: FloatArray) -> FloatArray:
    """(..., 3, 3) symmetric → (..., 6)."""
    return s[..., _VI, _VJ]


def tangent_voigt(c: FloatArray) -> FloatArray:
    """(..., 3, 3, 3, 3) with minor symmetries → (..., 6, 6)."""
    return c[..., _VI[:, None], _VJ[:, None], _VI[None, :], _VJ[None, :]]
