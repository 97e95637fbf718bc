"""Vectorized assembly of the u–p mixed hyperelastic system on a P2Mesh, and of follower
pressure on P2 triangles.

Weak form (total Lagrangian), with Π = ∫ W(C) + p (J − 1) − p²/(2κ) dV:
  r_u = ∫ S : δE dV + Σ_surfaces p_s ∫ n da · δu,   S = S_W + S_a + p J C⁻¹,
  r_p = ∫ (J − 1 − p/κ) q dV.
p is the hydrostatic part the constraint adds to the Cauchy stress (σ = σ_W + p I).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cardiokin.physics.active import active_stress_tangent
from cardiokin.physics.materials import Material
from cardiokin.physics.mesh import P2Mesh, triangle_reference
from cardiokin.physics.tensors import VOIGT, outer, stress_voigt, sym_product, tangent_voigt

__all__ = ["ElementSystem", "element_system", "pressure_system"]

FloatArray = NDArray[np.float64]

#: Elements per chunk: bounds the memory of the per-point 4th-order tangents (~100 MB).
CHUNK = 4000

# Levi-Civita symbol, for the derivative of a cross product.
_EPS = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _EPS[_i, _j, _k], _EPS[_i, _k, _j] = 1.0, -1.0


@dataclass
class ElementSystem:
    """Per-element residuals (m, 34) and Jacobians (m, 34, 34): 30 displacement unknowns
    (node-major: 3 a + i) then the 4 vertex pressures."""

    residual: FloatArray
    jacobian: FloatArray | None


def element_system(mesh: P2Mesh, material: Material, f0: FloatArray | None,
                   u: FloatArray, p: FloatArray, tension: float, length_dependent: bool,
                   inv_bulk: float, with_jacobian: bool, penalty: float = 0.0) -> ElementSystem:
    """u (N, 3) nodal displacements, p (n,) vertex pressures, f0 (m, nq, 3) or None;
    penalty κ_J (kPa) adds κ_J/2 (J − 1)² to W at every quadrature point."""
    m = len(mesh.tets)
    residual = np.empty((m, 34))
    jacobian = np.empty((m, 34, 34)) if with_jacobian else None
    for start in range(0, m, CHUNK):
        part = slice(start, min(start + CHUNK, m))
        r, k = _chunk(mesh, material, None if f0 is None else f0[part], u, p, part, tension,
                      length_dependent, inv_bulk, with_jacobian, penalty)
        residual[part] = r
        if jacobian is not None and k is not None:
            jacobian[part] = k
    return ElementSystem(residual, jacobian)


def _chunk(mesh: P2Mesh, material: Material, f0: FloatArray | None, u: FloatArray,
           p: FloatArray, part: slice, tension: float, length_dependent: bool,
           inv_bulk: float, with_jacobian: bool, penalty: float
           ) -> tuple[FloatArray, FloatArray | None]:
    grad, dv = mesh.grad[part], mesh.dv[part]
    n_el, nq = dv.shape
    f = np.eye(3) + np.einsum("mai,mqaj->mqij", u[mesh.elements[part]], grad)
    c = np.einsum("mqki,mqkj->mqij", f, f)
    jac_det = np.linalg.det(f)
    c_inv = np.linalg.inv(c)
    pq = np.einsum("qa,ma->mq", mesh.shape_p, p[mesh.tets[part]])
    s, tangent = material.stress_tangent(c, f0)
    if f0 is not None and (tension != 0.0 or length_dependent):
        s_a, t_a = active_stress_tangent(c, f0, tension, length_dependent)
        s, tangent = s + s_a, tangent + t_a
    # The pressure and the optional pointwise penalty act alike: (p + κ_J (J − 1)) J C⁻¹.
    pj = ((pq + penalty * (jac_det - 1.0)) * jac_det)[..., None, None]
    s = s + pj * c_inv
    # δE of unknown (a, i): sym(F_i· ⊗ ∇N_a), engineering Voigt (shears doubled).
    fg = f[:, :, None, :, :, None] * grad[:, :, :, None, None, :]     # F_ik ∂_l N_a
    b = np.stack([fg[..., i, i] if i == j else fg[..., i, j] + fg[..., j, i]
                  for i, j in VOIGT], axis=-1).reshape(n_el, nq, 30, 6)
    s_v = stress_voigt(s)
    jc_v = stress_voigt(jac_det[..., None, None] * c_inv)
    r_u = np.einsum("mqxv,mqv->mx", b, s_v * dv[..., None])
    r_p = np.einsum("mq,qa->ma", dv * (jac_det - 1.0 - inv_bulk * pq), mesh.shape_p)
    residual = np.hstack([r_u, r_p])
    if not with_jacobian:
        return residual, None
    tangent = tangent + pj[..., None, None] * (outer(c_inv, c_inv)
                                               - 2.0 * sym_product(c_inv, c_inv))
    if penalty:
        tangent = tangent + (penalty * jac_det**2)[..., None, None, None, None] * outer(c_inv,
                                                                                        c_inv)
    bw = b * dv[..., None, None]
    bc = np.matmul(bw, tangent_voigt(tangent))                       # (m, nq, 30, 6)
    k_uu = np.matmul(bc.transpose(0, 2, 1, 3).reshape(n_el, 30, nq * 6),
                     b.transpose(0, 1, 3, 2).reshape(n_el, nq * 6, 30))
    geo = np.matmul(np.matmul(grad * dv[..., None, None], s), grad.swapaxes(-1, -2)).sum(axis=1)
    k_uu += _expand_geometric(geo)
    k_up = np.einsum("mqxv,mqv,qb->mxb", bw, jc_v, mesh.shape_p, optimize=True)
    k_pp = -inv_bulk * np.einsum("mq,qa,qb->mab", dv, mesh.shape_p, mesh.shape_p)
    k = np.empty((n_el, 34, 34))
    k[:, :30, :30] = k_uu
    k[:, :30, 30:] = k_up
    k[:, 30:, :30] = k_up.transpose(0, 2, 1)
    k[:, 30:, 30:] = k_pp
    return residual, k


def _expand_geometric(geo: FloatArray) -> FloatArray:
    """(m, 10, 10) → (m, 30, 30): G_ab δ_ij at (3a + i, 3b + j)."""
    n_el, nb, _ = geo.shape
    out = np.zeros((n_el, nb, 3, nb, 3))
    for i in range(3):
        out[:, :, i, :, i] = geo
    return out.reshape(n_el, 3 * nb, 3 * nb)


def pressure_system(x_faces: FloatArray, pressure: float, with_jacobian: bool
                    ) -> tuple[FloatArray, FloatArray | None]:
    """Follower pressure on P2 triangles with deformed nodes x_faces (k, 6, 3) (mm) and
    normals outward from the tissue: residual p ∫ N_a n da (k, 18) and its derivative with
    respect to the nodal positions (k, 18, 18). n da = (x_ξ × x_η) dξ dη, so the load follows
    the deformed surface's orientation and area."""
    weights, shape, dref = triangle_reference()
    a1 = np.einsum("kai,qa->kqi", x_faces, dref[:, :, 0])
    a2 = np.einsum("kai,qa->kqi", x_faces, dref[:, :, 1])
    normal = np.cross(a1, a2)
    wn = pressure * weights[:, None] * shape                        # (nq, 6)
    residual = np.einsum("qa,kqi->kai", wn, normal).reshape(len(x_faces), 18)
    if not with_jacobian:
        return residual, None
    # ∂(a1 × a2)_i/∂x_bj = ε_ijl (a2_l ∂N_b/∂ξ − a1_l ∂N_b/∂η).
    w2 = np.einsum("ijl,kql->kqij", _EPS, a2)
    w1 = np.einsum("ijl,kql->kqij", _EPS, a1)
    k = (np.einsum("qa,kqij,qb->kaibj", wn, w2, dref[:, :, 0])
         - np.einsum("qa,kqij,qb->kaibj", wn, w1, dref[:, :, 1]))
    return residual, k.reshape(len(x_faces), 18, 18)
