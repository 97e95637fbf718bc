"""The quadratic (P2) displacement / linear (P1) pressure discretization of a linear tet mesh.

P2 nodes are the mesh vertices (indices 0..n−1, so they double as the P1 pressure nodes)
followed by one node per edge. Elements may be curved (isoparametric): `curve` moves edge
nodes onto the true boundary, which the straight-sided mesh only approximates. The
reference element and the quadrature rules are scikit-fem's (ElementTetP2, ElementTriP2,
local node order: vertices, then edges 01, 12, 02, 03, 13, 23); the geometry (Jacobians,
physical gradients at every quadrature point) is computed here, vectorized over elements.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from skfem import ElementTetP2, ElementTriP2
from skfem.quadrature import get_quadrature

from cardiokin.errors import MeshError

__all__ = ["P2Mesh", "TET_EDGES", "TRI_EDGES"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Local vertex pairs of the edge nodes (skfem's order).
TET_EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))
TRI_EDGES = ((0, 1), (1, 2), (0, 2))

#: Quadrature degree: exact for the P2 mass matrix, enough for the P2 stiffness (degree 2).
QUADRATURE_ORDER = 4

#: Moves edge-node positions (k, 3) of some triangles onto the true surface (mm).
Curve = Callable[[FloatArray], FloatArray]


def _reference(element: ElementTetP2 | ElementTriP2, order: int
               ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Quadrature weights (nq,), shape values (nq, nb) and reference gradients (nq, nb, d)."""
    points, weights = get_quadrature(element.refdom, order)
    values, grads = [], []
    for i in range(len(element.doflocs)):
        v, g = element.lbasis(points, i)
        values.append(v)
        grads.append(g.T)
    return weights, np.stack(values, axis=1), np.stack(grads, axis=1)


@dataclass
class P2Mesh:
    """P2 nodes, element tables and the quadrature geometry of a tet mesh (mm)."""

    points: FloatArray          # (n, 3) vertices
    tets: IntArray              # (m, 4)
    nodes: FloatArray           # (N, 3) P2 nodes: vertices, then edge nodes
    elements: IntArray          # (m, 10) P2 nodes of each tet (skfem local order)
    edge_index: dict[tuple[int, int], int]  # sorted vertex pair -> P2 node
    shape: FloatArray           # (nq, 10) P2 values at the quadrature points
    shape_p: FloatArray         # (nq, 4) P1 values
    grad: FloatArray            # (m, nq, 10, 3) physical gradients
    dv: FloatArray              # (m, nq) quadrature weight × |det J| (mm³)

    @classmethod
    def build(cls, points: ArrayLike, tets: ArrayLike,
              curved: list[tuple[IntArray, Curve]] | None = None) -> P2Mesh:
        """From vertices (n, 3) and tets (m, 4). `curved`: (triangles, curve) pairs whose edge
        nodes `curve` places on the true surface."""
        pts = np.asarray(points, dtype=np.float64)
        tet = np.asarray(tets, dtype=np.int64)
        if pts.ndim != 2 or pts.shape[1] != 3 or tet.ndim != 2 or tet.shape[1] != 4:
            raise MeshError(f"points must be (n, 3) and tets (m, 4), got {pts.shape} and "
                            f"{tet.shape}")
        if len(tet) == 0 or tet.min() < 0 or tet.max() >= len(pts):
            raise MeshError(f"tets must index the {len(pts)} points, got indices "
                            f"{tet.min(initial=0)}..{tet.max(initial=0)}")
        unused = np.setdiff1d(np.arange(len(pts)), tet)
        if unused.size:
            raise MeshError(f"vertex {int(unused[0])} is in no tet ({unused.size} such); "
                            "drop unreferenced vertices first")
        pairs = np.sort(tet[:, np.array(TET_EDGES)], axis=2).reshape(-1, 2)
        edges, inverse = np.unique(pairs, axis=0, return_inverse=True)
        elements = np.hstack([tet, len(pts) + inverse.reshape(-1, 6)])
        nodes = np.vstack([pts, 0.5 * (pts[edges[:, 0]] + pts[edges[:, 1]])])
        edge_index = {(int(a), int(b)): len(pts) + k for k, (a, b) in enumerate(edges.tolist())}
        mesh = cls(pts, tet, nodes, elements, edge_index, np.zeros(0), np.zeros(0),
                   np.zeros(0), np.zeros(0))
        for triangles, curve in curved or []:
            ids = np.unique(mesh.face_nodes(triangles)[:, 3:])
            mesh.nodes[ids] = curve(mesh.nodes[ids])
        mesh._geometry()
        return mesh

    def _geometry(self) -> None:
        weights, shape, dref = _reference(ElementTetP2(), QUADRATURE_ORDER)
        self.shape = shape
        self.shape_p = _shape_p1()
        x = self.nodes[self.elements]                                 # (m, 10, 3)
        jac = np.einsum("mai,qaj->mqij", x, dref)                     # dx/dξ
        det = np.linalg.det(jac)
        sign = np.sign(det[:, :1])
        if (det * sign <= 0).any():
            bad = int(np.argmax((det * sign <= 0).any(axis=1)))
            raise MeshError(f"tet {bad} with vertices {self.tets[bad].tolist()} is "
                            "degenerate or inverted by the curved boundary")
        self.dv = np.abs(det) * weights
        self.grad = np.einsum("qaj,mqji->mqai", dref, np.linalg.inv(jac))

    @property
    def n_vertices(self) -> int:
        return len(self.points)

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    def edge_nodes(self, a: IntArray, b: IntArray) -> IntArray:
        """P2 nodes of the edges (a_k, b_k); MeshError for a pair that is no mesh edge."""
        out = np.empty(len(a), dtype=np.int64)
        for k, (i, j) in enumerate(zip(np.asarray(a).tolist(), np.asarray(b).tolist(),
                                       strict=True)):
            node = self.edge_index.get((min(i, j), max(i, j)))
            if node is None:
                raise MeshError(f"vertices {i} and {j} are not joined by a mesh edge")
            out[k] = node
        return out

    def face_nodes(self, triangles: ArrayLike) -> IntArray:
        """(k, 6) P2 nodes of linear-mesh triangles: vertices, then edges 01, 12, 02."""
        tri = np.asarray(triangles, dtype=np.int64)
        if tri.ndim != 2 or tri.shape[1] != 3:
            raise MeshError(f"triangles must be (k, 3), got shape {tri.shape}")
        if tri.size and (tri.min() < 0 or tri.max() >= self.n_vertices):
            raise MeshError(f"triangles must index the {self.n_vertices} vertices")
        mids = [self.edge_nodes(tri[:, i], tri[:, j]) for i, j in TRI_EDGES]
        return np.column_stack([tri, *mids])

    def to_quadrature(self, vertex_values: FloatArray) -> FloatArray:
        """P1 interpolation of per-vertex values (n, ...) to (m, nq, ...)."""
        return np.einsum("qa,ma...->mq...", self.shape_p, vertex_values[self.tets])


def _shape_p1() -> FloatArray:
    """(nq, 4) barycentric coordinates of the quadrature points (the P1 shape values)."""
    points, _ = get_quadrature(ElementTetP2().refdom, QUADRATURE_ORDER)
    x, y, z = points
    return np.stack([1.0 - x - y - z, x, y, z], axis=1)


def triangle_reference(order: int = QUADRATURE_ORDER) -> tuple[FloatArray, FloatArray,
                                                                FloatArray]:
    """Weights (nq,), P2 triangle values (nq, 6) and reference gradients (nq, 6, 2)."""
    return _reference(ElementTriP2(), order)
