"""Volumes of cavities bounded by open tissue surfaces (LV cylinder, heart chambers)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cardiokin.errors import MeshError


def boundary_loops(triangles: ArrayLike) -> list[NDArray[np.int64]]:
    """Boundary loops of an oriented triangle surface, as vertex index arrays.

    A boundary edge is a directed triangle edge whose reverse is in no triangle; each
    loop follows the triangles' edge direction (v0 -> v1 -> ... -> v0). Raises MeshError
    where the boundary is not a set of simple loops (a vertex with two boundary exits).
    """
    tris = _triangles(triangles)
    edges = tris[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    n = int(edges.max(initial=-1)) + 1
    code = edges[:, 0] * n + edges[:, 1]
    reverse = edges[:, 1] * n + edges[:, 0]
    boundary = edges[~np.isin(code, reverse)]
    nxt: dict[int, int] = {}
    for a, b in boundary.tolist():
        if a in nxt:
            raise MeshError(f"surface boundary is not manifold at vertex {a} "
                            "(two boundary edges leave it)")
        nxt[a] = b
    loops = []
    while nxt:
        start = v = next(iter(nxt))
        loop = []
        while True:
            if v not in nxt:
                raise MeshError(f"surface boundary is open at vertex {v}")
            loop.append(v)
            v = nxt.pop(v)
            if v == start:
                break
        loops.append(np.array(loop, dtype=np.int64))
    return loops


def closed_cavity_volume(points: ArrayLike, triangles: ArrayLike) -> float:
    """Volume (mm^3 for points in mm) of the cavity a tissue surface bounds.

    triangles (k, 3) are oriented outward from the tissue, i.e. their normals point into
    the cavity (as the endocardium of a cylinder or a chamber). Each boundary loop is
    closed by a fan of triangles to the loop's centroid (a flat lid for a planar loop).
    Positive for a normal cavity; negative if the surface is turned inside out.
    """
    pts = np.asarray(points, dtype=np.float64)
    tris = _triangles(triangles)
    lids = [_fan(pts, loop) for loop in boundary_loops(tris)]
    corners = np.concatenate([pts[tris]] + lids, axis=0)  # (k, 3, 3)
    corners = corners - corners.reshape(-1, 3).mean(axis=0)  # near the origin: less round-off
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    # Divergence theorem: outward-normal closed surface gives +V; these normals point in.
    return -float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0


def _fan(points: NDArray[np.float64], loop: NDArray[np.int64]) -> NDArray[np.float64]:
    """Lid triangles (corner coordinates) closing a loop, oriented like the surface."""
    centroid = points[loop].mean(axis=0)
    nxt = np.roll(loop, -1)
    # The surface runs each boundary edge v_i -> v_(i+1); the lid must run it backwards.
    return np.stack([points[nxt], points[loop], np.broadcast_to(centroid, (len(loop), 3))],
                    axis=1)


def _triangles(triangles: ArrayLike) -> NDArray[np.int64]:
    tris = np.asarray(triangles, dtype=np.int64)
    if tris.ndim != 2 or tris.shape[1] != 3 or len(tris) == 0:
        raise MeshError(f"triangles must be a non-empty (k, 3) array, got shape {tris.shape}")
    return tris
