"""Tetrahedra from structured hexahedral grids, and boundary triangles of tet meshes.

Each hexahedral cell is split into five tetrahedra: one central tet on four alternate
corners and four corner tets. The two mirror variants alternate in a checkerboard by the
parity of (i + j + k), so neighbouring cells pick the same diagonal on their shared face
(a conforming mesh) and the split has no handedness: a mirror image of the grid is
meshed as the mirror image of the mesh.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cardiokin.errors import MeshError
from cardiokin.model import signed_tet_volumes

# Cell corners as (di, dj, dk) offsets; variant A uses the even corners as central tet.
_EVEN = ((0, 0, 0), (1, 1, 0), (1, 0, 1), (0, 1, 1))
_ODD = ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1))


def _split(central: tuple[tuple[int, int, int], ...],
           others: tuple[tuple[int, int, int], ...]) -> list[tuple[tuple[int, int, int], ...]]:
    """Central tet plus, for each other corner, the tet of that corner and its 3 neighbours."""
    tets = [central]
    for corner in others:
        near = tuple(c for c in central if _distance(c, corner) == 1)
        tets.append((corner, *near))
    return tets


def _distance(a: tuple[int, int, int], b: tuple[int, int, int]) -> int:
    """Number of axes along which two cell corners differ."""
    return sum(abs(x - y) for x, y in zip(a, b, strict=True))


_VARIANT_A = _split(_EVEN, _ODD)
_VARIANT_B = _split(_ODD, _EVEN)


def orient_positive(points: NDArray[np.float64], tets: NDArray[np.int64]) -> NDArray[np.int64]:
    """Copy of `tets` with every tet ordered to positive volume (points in mm).

    Raises MeshError naming the first tet whose volume is zero (degenerate).
    """
    out = np.array(tets, dtype=np.int64, copy=True)
    vol = signed_tet_volumes(points, out)
    scale = float(np.ptp(points, axis=0).max()) if len(points) else 1.0
    flat = np.abs(vol) <= 1e-12 * scale**3
    if flat.any():
        bad = int(np.argmax(flat))
        raise MeshError(f"tet {bad} with vertices {out[bad].tolist()} has zero volume")
    neg = vol < 0
    out[neg, 2:4] = out[neg, 3:1:-1]  # swapping two vertices flips the sign
    return out


def hex_grid_tets(index: ArrayLike, points: ArrayLike,
                  periodic_axis: int | None = None) -> NDArray[np.int64]:
    """Split a structured hexahedral grid into conforming, positively oriented tets.

    index: (ni, nj, nk) int array, the vertex index of each grid node.
    points: (n, 3) vertex coordinates (any length unit, typically mm), used to orient.
    periodic_axis: axis (0, 1 or 2) along which the grid wraps around (last nodes connect
    to the first ones); it needs an even node count so the checkerboard closes.
    Returns (m, 4) int64 tets, 5 per cell.
    """
    idx = np.asarray(index, dtype=np.int64)
    pts = np.asarray(points, dtype=np.float64)
    if idx.ndim != 3:
        raise MeshError(f"grid index must have 3 dimensions, got shape {idx.shape}")
    cells = [n - 1 for n in idx.shape]
    if periodic_axis is not None:
        if periodic_axis not in (0, 1, 2):
            raise MeshError(f"periodic_axis must be 0, 1 or 2, got {periodic_axis}")
        n = idx.shape[periodic_axis]
        if n % 2 or n < 4:
            raise MeshError(f"a periodic axis needs an even cell count >= 4 (its node "
                            f"count), got {n}")
        cells[periodic_axis] = n
    if min(cells) < 1:
        raise MeshError(f"grid of shape {idx.shape} has no cells")
    ci, cj, ck = np.meshgrid(*(np.arange(c) for c in cells), indexing="ij")
    ci, cj, ck = ci.ravel(), cj.ravel(), ck.ravel()
    odd = (ci + cj + ck) % 2 == 1

    def corner(off: tuple[int, int, int]) -> NDArray[np.int64]:
        return idx[(ci + off[0]) % idx.shape[0], (cj + off[1]) % idx.shape[1],
                   (ck + off[2]) % idx.shape[2]]

    blocks = []
    for tet_a, tet_b in zip(_VARIANT_A, _VARIANT_B, strict=True):
        a = np.stack([corner(c) for c in tet_a], axis=1)
        b = np.stack([corner(c) for c in tet_b], axis=1)
        blocks.append(np.where(odd[:, None], b, a))
    tets = np.stack(blocks, axis=1).reshape(-1, 4)
    return orient_positive(pts, tets)


def tet_faces(tets: NDArray[np.int64]) -> NDArray[np.int64]:
    """(4m, 3) faces of positively oriented tets, each ordered with its normal outward."""
    a, b, c, d = (tets[:, i] for i in range(4))
    faces = np.stack([np.stack(f, axis=1) for f in
                      ((b, c, d), (a, d, c), (a, b, d), (a, c, b))], axis=1)
    return faces.reshape(-1, 3)


def boundary_triangles(tets: ArrayLike) -> NDArray[np.int64]:
    """Boundary triangles of a positively oriented tet mesh, normals outward from the tissue.

    A boundary face is one that belongs to exactly one tet; the result is (k, 3) int64 in
    the order of the tets that own the faces.
    """
    faces = tet_faces(np.asarray(tets, dtype=np.int64).reshape(-1, 4))
    _, inverse, counts = np.unique(_face_keys(faces), return_inverse=True,
                                   return_counts=True)
    return faces[counts[inverse] == 1]


def _face_keys(faces: NDArray[np.int64]) -> NDArray[np.int64]:
    """One int64 per face, equal for faces with the same vertex set (fast 1-D sorting)."""
    a = np.sort(faces, axis=1)
    n = int(a.max(initial=0)) + 1
    if n <= 2_000_000:  # n^3 < 2^63
        return (a[:, 0] * n + a[:, 1]) * n + a[:, 2]
    _, inverse = np.unique(a, axis=0, return_inverse=True)  # slow row sort, any size
    return np.asarray(inverse.ravel(), dtype=np.int64)
