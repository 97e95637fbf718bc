"""Linear (P1) finite-element Laplace–Dirichlet problems on a tetrahedral mesh.

Find u, linear on every tet, with -Δu = 0 weakly, u = g on the Dirichlet vertices and a
zero normal derivative (the natural condition) on the rest of the boundary. With the
stiffness matrix K (K_ij = Σ_tets V ∇λ_i·∇λ_j, λ the barycentric hat functions) this is
K_ff u_f = -K_fc g on the free vertices f.

Solvers: ``"direct"`` (SuperLU, one factorization reused for every right-hand side) or
``"cg"`` (conjugate gradients with a Jacobi preconditioner, stopped when
‖r‖₂ ≤ rtol·‖b‖₂; default rtol 1e-10). Units: points in any length unit (mm), u
unitless; gradients are per that unit.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

from cardiokin.errors import InputError, MeshError

__all__ = ["DirichletSolver", "cell_gradients", "dirichlet_values", "solve_laplace",
           "stiffness_matrix", "tet_gradients", "vertex_gradients"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
Method = Literal["direct", "cg"]
Conflicts = Literal["error", "mean"]

#: Default relative residual of the CG solver (‖r‖ ≤ rtol ‖b‖).
CG_RTOL = 1e-10


def tet_gradients(points: npt.ArrayLike, tets: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(∇λ (m, 4, 3), volumes (m,)): gradients of the four hat functions of every tet.

    Raises MeshError naming the first tet with non-positive volume.
    """
    pts, cells = _mesh(points, tets)
    edges = pts[cells[:, 1:]] - pts[cells[:, :1]]  # rows x_k - x_0, k = 1..3
    volumes = np.linalg.det(edges) / 6.0
    scale = np.abs(edges).max(axis=(1, 2)) ** 3
    bad = np.flatnonzero(~(volumes > 1e-14 * scale))
    if bad.size:
        i = int(bad[0])
        raise MeshError(f"tet {i} (vertices {cells[i].tolist()}) has volume {volumes[i]:.6g}; "
                        f"Laplace solves need positively oriented, non-degenerate tets")
    # x = x_0 + Eᵀ λ', so λ' = E⁻ᵀ (x - x_0) and ∇λ_k is column k of E⁻¹.
    grads = np.empty((len(cells), 4, 3))
    grads[:, 1:, :] = np.linalg.inv(edges).transpose(0, 2, 1)
    grads[:, 0, :] = -grads[:, 1:, :].sum(axis=1)
    return grads, volumes


def stiffness_matrix(points: npt.ArrayLike, tets: npt.ArrayLike) -> sp.csr_matrix:
    """The P1 stiffness matrix K (n, n), symmetric positive semi-definite (rows sum to 0)."""
    pts, cells = _mesh(points, tets)
    grads, volumes = tet_gradients(pts, cells)
    local = np.einsum("mia,mja->mij", grads, grads) * volumes[:, None, None]
    rows = np.broadcast_to(cells[:, :, None], local.shape).ravel()
    cols = np.broadcast_to(cells[:, None, :], local.shape).ravel()
    n = len(pts)
    return sp.csr_matrix((local.ravel(), (rows, cols)), shape=(n, n))


def cell_gradients(points: npt.ArrayLike, tets: npt.ArrayLike,
                   values: npt.ArrayLike) -> FloatArray:
    """∇u on every tet (m, 3) (or (m, 3, c) for c fields) of the P1 field with vertex values."""
    pts, cells = _mesh(points, tets)
    grads, _ = tet_gradients(pts, cells)
    return _cell_gradients(grads, cells, _values(values, len(pts)))


def vertex_gradients(points: npt.ArrayLike, tets: npt.ArrayLike,
                     values: npt.ArrayLike) -> FloatArray:
    """Per-vertex ∇u (n, 3) (or (n, 3, c)): the volume-weighted mean of ∇u over the tets at
    each vertex.

    Exact for a linear u; for a smooth u it is first-order accurate at boundary vertices
    and usually second-order at interior vertices of a regular mesh.
    """
    pts, cells = _mesh(points, tets)
    grads, volumes = tet_gradients(pts, cells)
    cell = _cell_gradients(grads, cells, _values(values, len(pts)))
    n = len(pts)
    weighted = np.zeros((n, *cell.shape[1:]))
    np.add.at(weighted, cells.ravel(), np.repeat(cell * _expand(volumes, cell), 4, axis=0))
    total = np.zeros(n)
    np.add.at(total, cells.ravel(), np.repeat(volumes, 4))
    return np.asarray(weighted / _expand(total, weighted), dtype=np.float64)


def dirichlet_values(n: int, conditions: Mapping[str, tuple[npt.ArrayLike, float]],
                     conflicts: Conflicts = "error") -> tuple[IntArray, FloatArray, IntArray]:
    """(fixed vertices, their values, vertices in sets with different values), sorted.

    ``conditions`` maps a set name to (vertex indices, value). A vertex in several sets
    with different values is refused (``conflicts="error"``, naming the vertex and the
    sets) or given the mean of those values (``"mean"``; the caller reports the returned
    vertices). Repeats of one value are harmless.
    """
    if conflicts not in ("error", "mean"):
        raise InputError(f"conflicts must be 'error' or 'mean', got {conflicts!r}")
    if not conditions:
        raise InputError("a Laplace problem needs at least one Dirichlet vertex set")
    total, count, first = np.zeros(n), np.zeros(n, dtype=np.int64), np.full(n, np.nan)
    owner: dict[int, str] = {}
    conflicted = np.zeros(n, dtype=bool)
    for name, (indices, value) in conditions.items():
        idx = np.unique(_indices(name, indices, n))
        g = float(value)
        if not np.isfinite(g):
            raise InputError(f"Dirichlet set {name!r}: value {value} is not finite")
        clash = idx[(count[idx] > 0) & (first[idx] != g)]
        if clash.size and conflicts == "error":
            v = int(clash[0])
            raise InputError(f"vertex {v} is in Dirichlet set {owner[v]!r} (value "
                             f"{first[v]:g}) and {name!r} (value {g:g}); {clash.size} "
                             f"vertices are shared (pass conflicts='mean' to average them)")
        conflicted[clash] = True
        fresh = idx[count[idx] == 0]
        first[fresh] = g
        owner.update(dict.fromkeys(fresh.tolist(), name))
        total[idx] += g
        count[idx] += 1
    fixed = np.flatnonzero(count > 0)
    if fixed.size == 0:
        raise InputError("the Dirichlet vertex sets are all empty")
    return fixed, total[fixed] / count[fixed], np.flatnonzero(conflicted)


class DirichletSolver:
    """Solves K u = 0 on the free vertices for given values on ``fixed`` (factorized once).

    ``stiffness``: from :func:`stiffness_matrix`. Raises InputError when a connected
    part of the mesh has no fixed vertex (its solution would not be unique) or when
    every vertex is fixed.
    """

    def __init__(self, stiffness: sp.spmatrix, fixed: npt.ArrayLike, method: Method = "direct",
                 rtol: float = CG_RTOL) -> None:
        k = sp.csr_matrix(stiffness)
        n = k.shape[0]
        self.n = n
        self.fixed = np.unique(_indices("fixed", fixed, n))
        is_free = np.ones(n, dtype=bool)
        is_free[self.fixed] = False
        self.free = np.flatnonzero(is_free)
        if method not in ("direct", "cg"):
            raise InputError(f"method must be 'direct' or 'cg', got {method!r}")
        if not (np.isfinite(rtol) and 0 < rtol < 1):
            raise InputError(f"rtol must lie in (0, 1), got {rtol}")
        _check_every_part_fixed(k, self.fixed)
        self.method, self.rtol = method, float(rtol)
        self._k_ff = k[self.free][:, self.free].tocsc()
        self._k_fc = k[self.free][:, self.fixed]
        # K_ff is symmetric positive definite: a symmetric ordering with diagonal pivots
        # keeps the fill (and time) about 3-4 times below SuperLU's general default.
        self._lu = (splu(self._k_ff, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                         options={"SymmetricMode": True})
                    if method == "direct" and self.free.size else None)

    def solve(self, values: npt.ArrayLike) -> FloatArray:
        """u (n,) or (n, c) for fixed values (k,) or (k, c), in the order of ``self.fixed``."""
        g = np.asarray(values, dtype=np.float64)
        if g.shape[:1] != self.fixed.shape or g.ndim > 2 or not np.isfinite(g).all():
            raise InputError(f"Dirichlet values must be finite with leading dimension "
                             f"{self.fixed.size} (the fixed vertices), got shape {g.shape}")
        u = np.zeros((self.n, *g.shape[1:]))
        u[self.fixed] = g
        if self.free.size:
            rhs = -(self._k_fc @ g)
            u[self.free] = self._solve_free(rhs)
        return u

    def _solve_free(self, rhs: FloatArray) -> FloatArray:
        if self._lu is not None:
            return np.asarray(self._lu.solve(rhs), dtype=np.float64)
        columns = rhs.reshape(len(rhs), -1)
        out = np.column_stack([_jacobi_cg(self._k_ff, b, self.rtol) for b in columns.T])
        return out.reshape(rhs.shape)


def solve_laplace(points: npt.ArrayLike, tets: npt.ArrayLike,
                  conditions: Mapping[str, tuple[npt.ArrayLike, float]],
                  conflicts: Conflicts = "error", method: Method = "direct",
                  rtol: float = CG_RTOL) -> FloatArray:
    """The P1 Laplace solution u (n,) with u = value on each named vertex set.

    See :func:`dirichlet_values` for ``conflicts`` and the module docstring for the solver.
    """
    pts, cells = _mesh(points, tets)
    fixed, values, _ = dirichlet_values(len(pts), conditions, conflicts)
    return DirichletSolver(stiffness_matrix(pts, cells), fixed, method, rtol).solve(values)


def _jacobi_cg(a: sp.csc_matrix, b: FloatArray, rtol: float) -> FloatArray:
    """Preconditioned CG (diagonal preconditioner) until ‖b - a x‖ ≤ rtol ‖b‖."""
    inv_diag = 1.0 / a.diagonal()
    x = np.zeros_like(b)
    r = b.copy()
    target = rtol * float(np.linalg.norm(b))
    z = inv_diag * r
    p = z.copy()
    rz = float(r @ z)
    for _ in range(10 * len(b) + 100):
        if float(np.linalg.norm(r)) <= target:
            return x
        ap = a @ p
        alpha = rz / float(p @ ap)
        x += alpha * p
        r -= alpha * ap
        z = inv_diag * r
        rz, rz_old = float(r @ z), rz
        p = z + (rz / rz_old) * p
    raise InputError(f"conjugate gradients did not reach rtol {rtol:g} in {10 * len(b) + 100} "
                     f"iterations (residual {np.linalg.norm(r):.3g}); use method='direct'")


def _check_every_part_fixed(k: sp.csr_matrix, fixed: IntArray) -> None:
    n_parts, part = connected_components(k, directed=False)
    has_fixed = np.zeros(n_parts, dtype=bool)
    has_fixed[part[fixed]] = True
    loose = np.flatnonzero(~has_fixed)
    if loose.size:
        first = int(np.flatnonzero(part == loose[0])[0])
        raise InputError(f"the mesh part containing vertex {first} has no Dirichlet vertex, "
                         f"so its Laplace solution is not unique ({loose.size} of {n_parts} "
                         f"parts lack one)")


def _indices(name: str, indices: npt.ArrayLike, n: int) -> IntArray:
    idx = np.asarray(indices)
    if idx.size == 0:
        return np.zeros(0, dtype=np.int64)
    if idx.dtype.kind not in "iu":
        raise InputError(f"vertex set {name!r} must hold integer indices, got dtype {idx.dtype}")
    idx = idx.astype(np.int64).ravel()
    bad = np.flatnonzero((idx < 0) | (idx >= n))
    if bad.size:
        raise InputError(f"vertex set {name!r}: entry {bad[0]} is vertex {idx[bad[0]]}, but "
                         f"there are only {n} vertices")
    return idx


def _mesh(points: npt.ArrayLike, tets: npt.ArrayLike) -> tuple[FloatArray, IntArray]:
    pts = np.asarray(points, dtype=np.float64)
    cells = np.asarray(tets)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise MeshError(f"points must have shape (n, 3), got {pts.shape}")
    if cells.ndim != 2 or cells.shape[1] != 4 or (cells.size and cells.dtype.kind not in "iu"):
        raise MeshError(f"tets must be integer with shape (m, 4), got {cells.shape} "
                        f"{cells.dtype}")
    cells = cells.astype(np.int64)
    if cells.size and (cells.min() < 0 or cells.max() >= len(pts)):
        i = int(np.flatnonzero(((cells < 0) | (cells >= len(pts))).any(axis=1))[0])
        raise MeshError(f"tet {i} references vertices {cells[i].tolist()}, but there are "
                        f"only {len(pts)} vertices")
    return pts, cells


def _values(values: npt.ArrayLike, n: int) -> FloatArray:
    u = np.asarray(values, dtype=np.float64)
    if u.shape[:1] != (n,):
        raise InputError(f"values must have leading dimension n_vertices = {n}, "
                         f"got shape {u.shape}")
    return u


def _cell_gradients(grads: FloatArray, cells: IntArray, u: FloatArray) -> FloatArray:
    return np.asarray(np.einsum("mka,mk...->ma...", grads, u[cells]), dtype=np.float64)


def _expand(weights: FloatArray, like: FloatArray) -> FloatArray:
    """weights (k,) shaped to broadcast against an array (k, ...)."""
    return weights.reshape(weights.shape + (1,) * (like.ndim - 1))
