"""A regular voxel grid and the inside of closed triangle surfaces on it.

Voxel (i, j, k) is the cube of side ``spacing`` (mm) centred at
``origin + spacing · ((i, j, k) + ½)``. A voxel is inside a closed surface
when a ray from its centre along +z crosses the surface an odd number of times (scanline
parity): each triangle is rasterized onto the column centres it covers, and the crossings
are counted up each column. Column centres are nudged off the grid by an irrational
fraction of the spacing, so that no ray passes exactly through a mesh edge or vertex (where
one crossing would count twice).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from cardiokin.errors import InputError, MeshError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

#: Column centres sit this fraction of the spacing off the grid (irrational, so no mesh
#: vertex of a surface given in round numbers lies on a ray).
_RAY_NUDGE = 1e-6 * np.array([np.sqrt(2.0) - 1.0, np.sqrt(3.0) - 1.0])


@dataclass(frozen=True)
class Grid:
    """Voxel centres origin + spacing · (index + ½), shape (nx, ny, nz); mm."""

    origin: tuple[float, float, float]
    spacing: float
    shape: tuple[int, int, int]

    @classmethod
    def around(cls, points: FloatArray, spacing: float, margin: float) -> Grid:
        """The grid covering `points` with `margin` (mm) on every side."""
        if not (np.isfinite(spacing) and spacing > 0):
            raise InputError(f"voxel spacing must be a positive length in mm, got {spacing}")
        lo = points.min(axis=0) - margin
        size = np.ceil((points.max(axis=0) + margin - lo) / spacing).astype(np.int64)
        return cls((float(lo[0]), float(lo[1]), float(lo[2])), float(spacing),
                   (int(size[0]), int(size[1]), int(size[2])))

    def centres(self, mask: BoolArray | None = None) -> FloatArray:
        """Centres (mm) of all voxels (C order) or of those in `mask`."""
        index = (np.indices(self.shape).reshape(3, -1).T if mask is None
                 else np.argwhere(mask))
        return np.asarray(np.asarray(self.origin) + self.spacing * (index + 0.5),
                          dtype=np.float64)

    def index_of(self, points: FloatArray) -> tuple[IntArray, IntArray, IntArray]:
        """The voxel holding each point, clipped to the grid."""
        ijk = np.floor((np.asarray(points) - np.asarray(self.origin)) / self.spacing)
        ijk = np.clip(ijk.astype(np.int64), 0, np.asarray(self.shape) - 1)
        return ijk[:, 0], ijk[:, 1], ijk[:, 2]


def voxelize(points: FloatArray, tris: IntArray, grid: Grid) -> BoolArray:
    """Voxels whose centre lies inside the closed surface (points mm, triangles (k, 3))."""
    nx, ny, nz = grid.shape
    corner = points[tris]  # (k, 3, 3)
    # Triangle corners in column coordinates: column (i, j) has its centre at (i, j).
    u = (corner[:, :, 0] - grid.origin[0]) / grid.spacing - 0.5 - _RAY_NUDGE[0]
    v = (corner[:, :, 1] - grid.origin[1]) / grid.spacing - 0.5 - _RAY_NUDGE[1]
    tri, ci, cj, weights = _covered_columns(u, v, (nx, ny))
    z = np.einsum("ij,ij->i", weights, corner[tri, :, 2])
    kz = np.clip(np.ceil((z - grid.origin[2]) / grid.spacing - 0.5), 0, nz).astype(np.int64)
    crossings = np.zeros((nx, ny, nz + 1), dtype=np.int32)
    np.add.at(crossings, (ci, cj, kz), 1)  # a crossing flips every voxel centre above it
    parity = np.cumsum(crossings, axis=2, dtype=np.int32) % 2
    if np.any(parity[:, :, -1]):
        raise MeshError("the surface is not closed: a ray crosses it an odd number of times")
    return np.asarray(parity[:, :, :nz] == 1)


def _covered_columns(u: FloatArray, v: FloatArray, size: tuple[int, int]
                     ) -> tuple[IntArray, IntArray, IntArray, FloatArray]:
    """(triangle, column i, column j, barycentric weights) of every column centre inside a
    triangle's projection (corners u, v in column coordinates, (k, 3) each)."""
    lo_i = np.clip(np.ceil(u.min(axis=1)), 0, size[0]).astype(np.int64)
    hi_i = np.clip(np.floor(u.max(axis=1)), -1, size[0] - 1).astype(np.int64)
    lo_j = np.clip(np.ceil(v.min(axis=1)), 0, size[1]).astype(np.int64)
    hi_j = np.clip(np.floor(v.max(axis=1)), -1, size[1] - 1).astype(np.int64)
    ni, nj = np.maximum(hi_i - lo_i + 1, 0), np.maximum(hi_j - lo_j + 1, 0)
    count = ni * nj
    tri = np.repeat(np.arange(len(u)), count)
    k = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    ci, cj = lo_i[tri] + k // nj[tri], lo_j[tri] + k % nj[tri]
    (ax, bx, cx), (ay, by, cy) = u[tri].T, v[tri].T
    det = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
    flat = det == 0  # a triangle seen edge-on covers no column centre
    safe = np.where(flat, 1.0, det)
    w0 = ((by - cy) * (ci - cx) + (cx - bx) * (cj - cy)) / safe
    w1 = ((cy - ay) * (ci - cx) + (ax - cx) * (cj - cy)) / safe
    w = np.stack([w0, w1, 1.0 - w0 - w1], axis=1)
    hit = ~flat & np.all(w >= 0.0, axis=1)
    return tri[hit], ci[hit], cj[hit], w[hit]
