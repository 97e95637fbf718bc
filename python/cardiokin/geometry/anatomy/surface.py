"""The tissue's boundary as a smooth closed triangle surface (scikit-image marching cubes).

The tissue mask is blurred by a Gaussian of ``smoothing`` mm (so the voxel staircase
becomes a smooth level set while walls of a few voxels keep their thickness: the 0.5 level
of a blurred slab moves by less than a tenth of a voxel for slabs over 2σ thick), its 0.5
level is extracted by marching cubes (Lewiner's variant: a manifold, watertight surface) and
then relaxed by Taubin's λ|μ smoothing, which removes the remaining grid ripple without
shrinking the surface. Triangles point out of the tissue.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy import ndimage as ndi

from cardiokin.errors import MeshError
from cardiokin.geometry.anatomy.voxels import Grid

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Taubin's pass factors (λ > 0 smooths, μ < −λ inflates back; pass band ≈ 0.1).
TAUBIN_LAMBDA, TAUBIN_MU = 0.5, -0.53


def tissue_surface(tissue: npt.NDArray[np.bool_], grid: Grid, smoothing: float,
                   taubin_passes: int) -> tuple[FloatArray, IntArray]:
    """Points (mm) and outward triangles of the boundary of the `tissue` voxels."""
    from skimage.measure import marching_cubes

    pad = 2 + int(np.ceil(3.0 * smoothing / grid.spacing))
    field = ndi.gaussian_filter(np.pad(tissue, pad).astype(np.float64),
                                smoothing / grid.spacing)
    verts, faces, _, _ = marching_cubes(field, 0.5, spacing=(grid.spacing,) * 3,
                                        method="lewiner", allow_degenerate=False)
    points = verts + np.asarray(grid.origin) + (0.5 - pad) * grid.spacing
    tris = faces.astype(np.int64)
    points = taubin(points, tris, taubin_passes)
    volume = _signed_volume(points, tris)
    if volume == 0:
        raise MeshError("the tissue has no volume")
    # The level set's gradient points into the tissue: orient the triangles out of it.
    return points, tris if volume > 0 else tris[:, ::-1].copy()


def taubin(points: FloatArray, tris: IntArray, passes: int) -> FloatArray:
    """Taubin λ|μ smoothing of the surface's vertices (uniform umbrella weights)."""
    edges = tris[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    n = len(points)
    adjacency = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])),
                              shape=(n, n)).tocsr()
    adjacency = ((adjacency + adjacency.T) > 0).astype(np.float64)
    mean = sp.diags(1.0 / np.maximum(np.asarray(adjacency.sum(axis=1)).ravel(), 1.0)) @ adjacency
    x = points.copy()
    for _ in range(passes):
        for factor in (TAUBIN_LAMBDA, TAUBIN_MU):
            x += factor * (mean @ x - x)
    return x


def _signed_volume(points: FloatArray, tris: IntArray) -> float:
    p = points[tris]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def curvature_sizes(points: FloatArray, tris: IntArray, per_turn: float, smallest: float,
                    largest: float, scale: float) -> FloatArray:
    """An element size (mm) at each surface vertex: a full turn of the surface's tightest
    bend there in `per_turn` elements, clamped to [smallest, largest].

    The bend is the largest turn of the normal per unit length towards vertices between
    scale/2 and `scale` mm away (shorter pairs would measure the marching-cubes ripple);
    pairs whose normals point apart are the two sides of a thin wall and are skipped."""
    from scipy.spatial import cKDTree

    face = np.cross(points[tris[:, 1]] - points[tris[:, 0]],
                    points[tris[:, 2]] - points[tris[:, 0]])
    normal = np.zeros_like(points)
    np.add.at(normal, tris.ravel(), np.repeat(face, 3, axis=0))
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    pairs = cKDTree(points).query_pairs(scale, output_type="ndarray")
    length = np.linalg.norm(points[pairs[:, 0]] - points[pairs[:, 1]], axis=1)
    cos = np.einsum("ij,ij->i", normal[pairs[:, 0]], normal[pairs[:, 1]])
    keep = (cos > 0.0) & (length >= 0.5 * scale)
    bend = np.arccos(np.clip(cos[keep], -1.0, 1.0)) / length[keep]
    curvature = np.zeros(len(points))
    for end in (0, 1):
        np.maximum.at(curvature, pairs[keep, end], bend)
    return np.clip(2.0 * np.pi / (per_turn * np.maximum(curvature, 1e-300)), smallest,
                   largest)
