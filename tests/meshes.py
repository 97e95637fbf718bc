"""Small test meshes shared by the tests."""

from __future__ import annotations

import itertools

import numpy as np

from cardiokin.oracle import Array, IntArray, tet_volume


def block_mesh(nx: int, ny: int, nz: int, spacing: float = 1.0, jitter: float = 0.0,
               seed: int = 0) -> tuple[Array, IntArray]:
    """A box of nx×ny×nz cubes, each split into 6 tets around its main diagonal (Kuhn).

    The split is conforming across cubes. ``jitter`` moves every vertex by up to that
    fraction of ``spacing`` per axis, to make the geometry generic. Tets are positive.
    """
    def index(i: int, j: int, k: int) -> int:
        return (k * (ny + 1) + j) * (nx + 1) + i

    grid = np.array([(i, j, k) for k in range(nz + 1) for j in range(ny + 1)
                     for i in range(nx + 1)], dtype=np.float64)
    rng = np.random.default_rng(seed)
    points = (grid + rng.uniform(-jitter, jitter, grid.shape)) * spacing
    tets = []
    for i, j, k in itertools.product(range(nx), range(ny), range(nz)):
        for order in itertools.permutations(range(3)):
            corner = [i, j, k]
            path = [index(*corner)]
            for axis in order:  # walk from (0,0,0) to (1,1,1) one axis at a time
                corner[axis] += 1
                path.append(index(*corner))
            if tet_volume(*(points[p] for p in path)) < 0:
                path[2], path[3] = path[3], path[2]
            tets.append(path)
    tet_array = np.array(tets, dtype=np.int64)
    assert all(tet_volume(*(points[p] for p in t)) > 0 for t in tet_array), "jitter too big"
    return points, tet_array


def smooth_fibers(points: Array, seed: int = 0) -> Array:
    """A smooth, generic unit fibre field (a helix-like twist plus a random tilt)."""
    rng = np.random.default_rng(seed)
    tilt = rng.normal(size=3)
    angle = 0.7 * points[:, 2] / max(np.ptp(points[:, 2]), 1e-12) + 0.3 * points[:, 0]
    f = np.stack([np.cos(angle), np.sin(angle), 0.3 * np.ones_like(angle)], axis=1) + 0.2 * tilt
    return np.asarray(f / np.linalg.norm(f, axis=1, keepdims=True), dtype=np.float64)
