"""Hyperelastic myocardium: strain energy W(C), second Piola–Kirchhoff stress S = 2 ∂W/∂C and
the material tangent ℂ = ∂S/∂E (E = (C − I)/2), vectorized over leading axes.

Units: kPa. Incompressibility is not part of W: the mechanics problem adds p (J − 1)
with a pressure field p. The isotropic laws carry a −μ₀ ln J term so the reference state
is stress-free at p = 0 (it changes nothing where J = 1, only the value p takes).
Every method takes C (..., 3, 3) and the unit reference fibre f0 (..., 3) or None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np
from numpy.typing import NDArray

from cardiokin.errors import InputError
from cardiokin.physics.tensors import identity4, outer, sym_product

__all__ = ["Guccione", "Material", "MooneyRivlin", "NeoHookean"]

FloatArray = NDArray[np.float64]


class Material(Protocol):
    """What the mechanics problem needs from a constitutive law."""

    @property
    def needs_fibers(self) -> bool:
        """True when the law depends on the fibre direction (then fibres are required)."""
        ...

    def energy(self, c: FloatArray, f0: FloatArray | None) -> FloatArray:
        """Strain energy per reference volume (kPa), shape c.shape[:-2]."""
        ...

    def stress_tangent(self, c: FloatArray, f0: FloatArray | None
                       ) -> tuple[FloatArray, FloatArray]:
        """(S (..., 3, 3), ℂ = ∂S/∂E (..., 3, 3, 3, 3)), kPa."""
        ...


def _positive(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InputError(f"{name} must be a positive number (kPa), got {value!r}")
    return float(value)


def _non_negative(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise InputError(f"{name} must be a non-negative number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class NeoHookean:
    """W = μ/2 (I₁ − 3) − μ ln J; μ the shear modulus (kPa)."""

    mu: float
    needs_fibers: ClassVar[bool] = False

    def __post_init__(self) -> None:
        _positive("NeoHookean mu", self.mu)

    def energy(self, c: FloatArray, f0: FloatArray | None = None) -> FloatArray:
        return np.asarray(0.5 * self.mu * (np.trace(c, axis1=-2, axis2=-1) - 3.0)
                          - 0.5 * self.mu * np.log(np.linalg.det(c)))

    def stress_tangent(self, c: FloatArray, f0: FloatArray | None = None
                       ) -> tuple[FloatArray, FloatArray]:
        c_inv = np.asarray(np.linalg.inv(c), dtype=np.float64)
        s = self.mu * (np.eye(3) - c_inv)
        return s, 2.0 * self.mu * sym_product(c_inv, c_inv)


@dataclass(frozen=True)
class MooneyRivlin:
    """W = c₁ (I₁ − 3) + c₂ (I₂ − 3) − 2 (c₁ + 2 c₂) ln J (kPa); small-strain shear modulus
    μ = 2 (c₁ + c₂), Young's modulus 3 μ (incompressible)."""

    c1: float
    c2: float
    needs_fibers: ClassVar[bool] = False

    def __post_init__(self) -> None:
        _non_negative("MooneyRivlin c1", self.c1)
        _non_negative("MooneyRivlin c2", self.c2)
        _positive("MooneyRivlin c1 + c2", self.c1 + self.c2)

    @classmethod
    def from_youngs_modulus(cls, youngs_modulus: float, c2_fraction: float = 0.5
                            ) -> MooneyRivlin:
        """From Young's modulus E (kPa; the paper's 0.02 MPa = 20 kPa): c₁ + c₂ = E / 6,
        c₂ = c2_fraction (c₁ + c₂). The paper gives only E; equal c₁ and c₂ is our choice."""
        e = _positive("Young's modulus", youngs_modulus)
        if not 0.0 <= c2_fraction <= 1.0:
            raise InputError(f"c2_fraction must be in [0, 1], got {c2_fraction!r}")
        total = e / 6.0
        return cls(c1=total * (1.0 - c2_fraction), c2=total * c2_fraction)

    def energy(self, c: FloatArray, f0: FloatArray | None = None) -> FloatArray:
        i1 = np.trace(c, axis1=-2, axis2=-1)
        i2 = 0.5 * (i1**2 - np.einsum("...ij,...ji->...", c, c))
        return np.asarray(self.c1 * (i1 - 3.0) + self.c2 * (i2 - 3.0)
                          - (self.c1 + 2.0 * self.c2) * np.log(np.linalg.det(c)))

    def stress_tangent(self, c: FloatArray, f0: FloatArray | None = None
                       ) -> tuple[FloatArray, FloatArray]:
        eye = np.eye(3)
        c_inv = np.asarray(np.linalg.inv(c), dtype=np.float64)
        i1 = np.trace(c, axis1=-2, axis2=-1)[..., None, None]
        k = self.c1 + 2.0 * self.c2
        s = 2.0 * (self.c1 + self.c2 * i1) * eye - 2.0 * self.c2 * c - 2.0 * k * c_inv
        shape = c.shape[:-2]
        tangent = 4.0 * (self.c2 * (outer(np.broadcast_to(eye, c.shape), eye)
                                    - identity4(shape)) + k * sym_product(c_inv, c_inv))
        return s, tangent


@dataclass(frozen=True)
class Guccione:
    """W = C/2 (e^Q − 1), Q = b_f E_ff² + b_t (E_ss² + E_nn² + E_sn² + E_ns²)
    + b_fs (E_fs² + E_sf² + E_fn² + E_nf²) (Guccione et al. 1991; kPa).

    With one b_t for both cross-fibre directions only f0 is needed:
    Q = b_t E:E + (b_f + b_t − 2 b_fs) E_ff² + 2 (b_fs − b_t) |E f|².
    """

    C: float
    bf: float
    bt: float
    bfs: float

    def __post_init__(self) -> None:
        _positive("Guccione C", self.C)
        for name in ("bf", "bt", "bfs"):
            _non_negative(f"Guccione {name}", getattr(self, name))

    @property
    def needs_fibers(self) -> bool:
        return not (self.bf == self.bt == self.bfs)

    def _fiber(self, c: FloatArray, f0: FloatArray | None) -> FloatArray:
        if f0 is not None:
            return np.broadcast_to(f0, (*c.shape[:-2], 3))
        if self.needs_fibers:
            raise InputError("the anisotropic Guccione law needs fibres (f0 is None)")
        return np.broadcast_to(np.array([1.0, 0.0, 0.0]), (*c.shape[:-2], 3))

    def _q(self, e: FloatArray, f: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Q, E_ff and E f."""
        ef = np.einsum("...ij,...j->...i", e, f)
        eff = np.einsum("...i,...i->...", f, ef)
        q = (self.bt * np.einsum("...ij,...ij->...", e, e)
             + (self.bf + self.bt - 2.0 * self.bfs) * eff**2
             + 2.0 * (self.bfs - self.bt) * np.einsum("...i,...i->...", ef, ef))
        return q, eff, ef

    def energy(self, c: FloatArray, f0: FloatArray | None = None) -> FloatArray:
        q, _, _ = self._q(0.5 * (c - np.eye(3)), self._fiber(c, f0))
        return np.asarray(0.5 * self.C * np.expm1(q))

    def stress_tangent(self, c: FloatArray, f0: FloatArray | None = None
                       ) -> tuple[FloatArray, FloatArray]:
        e = 0.5 * (c - np.eye(3))
        f = self._fiber(c, f0)
        q, eff, ef = self._q(e, f)
        ff = np.einsum("...i,...j->...ij", f, f)
        a = self.bf + self.bt - 2.0 * self.bfs
        b = self.bfs - self.bt
        fg = np.einsum("...i,...j->...ij", f, ef)
        dq = (2.0 * self.bt * e + 2.0 * a * eff[..., None, None] * ff
              + 2.0 * b * (fg + fg.swapaxes(-1, -2)))
        # d(f ⊗ Ef + Ef ⊗ f)/dE on symmetric E = ff ⊙ I + I ⊙ ff.
        eye = np.broadcast_to(np.eye(3), c.shape)
        d_fg = sym_product(ff, eye) + sym_product(eye, ff)
        d2q = 2.0 * self.bt * identity4(c.shape[:-2]) + 2.0 * a * outer(ff, ff) + 2.0 * b * d_fg
        scale = (0.5 * self.C * np.exp(q))[..., None, None]
        return scale * dq, scale[..., None, None] * (outer(dq, dq) + d2q)
