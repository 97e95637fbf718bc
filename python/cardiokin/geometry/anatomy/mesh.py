"""From the tissue's tet mesh to a heart Model: labels, named surfaces, rings, landmarks.

- Tet labels: the voxel label at each tet's centroid (the nearest tissue voxel's where the
  centroid falls just outside the voxel tissue). Vertex labels follow
  :data:`cardiokin.geometry.heart.LABEL_PRIORITY` (excluded first: the annuli stay still).
- Surfaces: the boundary is one outer shell, the epicardium, and one shell per blood space
  (left: LV, LA, aortic stub; right: RV, RA, pulmonary stub). A blood-space triangle belongs
  to the pool nearest to a point ``PROBE`` spacings beyond its centroid along its normal,
  giving ``lv_endocardium``, ``la_endocardium``, ``rv_endocardium``, ``ra_endocardium``,
  ``aortic_lumen`` and ``pulmonary_lumen``. The patches are then made clean: one connected
  patch per pool, no triangle cut off by two neighbours of another pool, no patch touching
  itself at a single vertex (so each opening of a cavity is one simple loop, which
  :func:`cardiokin.measures.volume.closed_cavity_volume` caps).
- Rings (vertex groups): the vertices two patches share, where a valve joins two pools:
  ``mitral_ring`` (LV | LA), ``tricuspid_ring`` (RV | RA), ``aortic_ring`` (LV | aortic
  lumen), ``pulmonary_ring`` (RV | pulmonary lumen); ``base`` is all four. ``lv_apex`` is the
  LV-labelled epicardial vertex farthest from the mitral ring's centroid, and ``Model.axis`` points
  from it to that centroid (the rule of :mod:`cardiokin.landmarks`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
from scipy import ndimage as ndi
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from cardiokin.errors import MeshError
from cardiokin.geometry.anatomy.tissue import POOLS, Tissue, is_tissue
from cardiokin.labels import HEART_LABEL_NAMES, LV
from cardiokin.mesh import boundary_loops, boundary_triangles, vertex_labels_by_priority
from cardiokin.model import Model

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Surface name of each pool's triangles.
POOL_SURFACES = {"lv": "lv_endocardium", "rv": "rv_endocardium", "la": "la_endocardium",
                 "ra": "ra_endocardium", "aorta": "aortic_lumen",
                 "pulmonary_artery": "pulmonary_lumen"}
#: Ring groups: name → the two surfaces whose shared vertices it is.
RINGS = {"mitral_ring": ("lv_endocardium", "la_endocardium"),
         "tricuspid_ring": ("rv_endocardium", "ra_endocardium"),
         "aortic_ring": ("lv_endocardium", "aortic_lumen"),
         "pulmonary_ring": ("rv_endocardium", "pulmonary_lumen")}
#: A blood-space triangle is classified at this many voxel spacings beyond its centroid.
PROBE = 2.0
#: Rounds of patch cleaning before giving up.
_CLEANING_ROUNDS = 50


def heart_model(points: FloatArray, tets: IntArray, tissue: Tissue, density: float,
                name: str) -> Model:
    """The heart Model of a tet mesh of `tissue`'s tissue (module docstring)."""
    cell_labels = _cell_labels(points, tets, tissue)
    surfaces = _surfaces(points, boundary_triangles(tets), tissue)
    groups = _rings(surfaces)
    labels = vertex_labels_by_priority(tets, cell_labels, len(points))
    ring = points[groups["mitral_ring"]].mean(axis=0)
    epi = np.unique(surfaces["epicardium"])
    epi = epi[labels[epi] == LV]
    apex = int(epi[np.argmax(np.linalg.norm(points[epi] - ring, axis=1))])
    groups["lv_apex"] = np.array([apex])
    groups["base"] = np.unique(np.concatenate([groups[r] for r in RINGS]))
    return Model(points, tets, labels=labels, label_names=HEART_LABEL_NAMES, density=density,
                 surfaces=surfaces, vertex_groups=groups,
                 axis=(ring - points[apex]) / np.linalg.norm(ring - points[apex]), name=name,
                 cell_labels=cell_labels)


def _cell_labels(points: FloatArray, tets: IntArray, tissue: Tissue) -> IntArray:
    codes = tissue.codes
    _, nearest = ndi.distance_transform_edt(~is_tissue(codes), return_indices=True)
    where = tissue.grid.index_of(points[tets].mean(axis=1))
    return codes[tuple(n[where] for n in nearest)].astype(np.int64)


def _surfaces(points: FloatArray, tris: IntArray, tissue: Tissue) -> dict[str, IntArray]:
    from cardiokin.geometry.closed_surface import shells

    count, shell = shells(tris)
    outer = shell[np.argmin(points[tris[:, 0], 0])]  # the leftmost vertex is on the outside
    surfaces = {"epicardium": tris[shell == outer]}
    inner = tris[shell != outer]
    pool = _nearest_pool(points, inner, tissue)
    for s in np.unique(shell[shell != outer]):
        rows = shell[shell != outer] == s
        pool[rows] = _clean_patches(inner[rows], pool[rows])
    names = {code: POOL_SURFACES[p] for p, code in POOLS.items()}
    for code, surface in names.items():
        surfaces[surface] = inner[pool == code]
    missing = [s for s in POOL_SURFACES.values() if len(surfaces[s]) == 0]
    if missing or count != 3:
        raise MeshError(f"the heart's boundary has {count} shells (expected the epicardium and "
                        f"two blood spaces); surfaces without triangles: {missing}")
    return surfaces


def _nearest_pool(points: FloatArray, tris: IntArray, tissue: Tissue) -> IntArray:
    """The pool code nearest a point PROBE spacings beyond each triangle's centroid."""
    codes = tissue.codes
    _, nearest = ndi.distance_transform_edt(codes < min(POOLS.values()), return_indices=True)
    p = points[tris]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    probe = p.mean(axis=1) + PROBE * tissue.grid.spacing * normal
    where = tissue.grid.index_of(probe)
    return codes[tuple(n[where] for n in nearest)].astype(np.int64)


def _clean_patches(tris: IntArray, patch: IntArray) -> IntArray:
    """Patch ids on a closed shell made clean (module docstring), by moving triangles to a
    neighbouring patch: those outvoted by their neighbours, the pieces of a patch other than
    its largest, and a patch's triangles round a vertex where it touches itself."""
    patch = patch.copy()
    neighbours = _triangle_neighbours(tris)
    for _ in range(_CLEANING_ROUNDS):
        before = patch.copy()
        _outvoted(patch, neighbours)
        _stray_pieces(patch, neighbours)
        _pinches(tris, patch)
        if np.array_equal(before, patch):
            return patch
    raise MeshError("the endocardial patches could not be made clean (each one connected, "
                    "with simple openings)")


def _triangle_neighbours(tris: IntArray) -> IntArray:
    """(k, 3): the triangle across each edge (v_i, v_i+1) of a closed manifold surface."""
    edges = np.sort(tris[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    order = np.lexsort(edges.T[::-1])
    pairs = order.reshape(-1, 2)  # every edge is in exactly two triangles
    if not np.array_equal(edges[pairs[:, 0]], edges[pairs[:, 1]]):
        raise MeshError("a blood-space shell is not a closed manifold surface")
    across = np.empty(len(edges), dtype=np.int64)
    across[pairs[:, 0]], across[pairs[:, 1]] = pairs[:, 1] // 3, pairs[:, 0] // 3
    return across.reshape(-1, 3)


def _outvoted(patch: IntArray, neighbours: IntArray) -> None:
    """A triangle with two neighbours of one other patch joins it (one at a time, in
    order, so that two such neighbours do not swap back and forth)."""
    shared = _shared_by_two(patch[neighbours])
    for t in np.flatnonzero((shared >= 0) & (shared != patch)):
        now = _shared_by_two(patch[neighbours[t]][None])[0]
        if now >= 0:
            patch[t] = now


def _shared_by_two(around: IntArray) -> IntArray:
    """Per row of three neighbours' patches: the patch two of them share, else −1."""
    a, b, c = around.T
    return np.where((a == b) | (a == c), a, np.where(b == c, b, -1))


def _stray_pieces(patch: IntArray, neighbours: IntArray) -> None:
    """Every piece of a patch but its largest joins the patch most of its rim borders."""
    k = len(patch)
    rows = np.repeat(np.arange(k), 3)
    cols = neighbours.ravel()
    same = patch[rows] == patch[cols]
    graph = coo_matrix((np.ones(int(same.sum())), (rows[same], cols[same])), shape=(k, k))
    _, piece = connected_components(graph, directed=False)
    size = np.bincount(piece)
    for code in np.unique(patch):
        pieces = np.unique(piece[patch == code])
        largest = pieces[np.argmax(size[pieces])]
        for p in pieces[pieces != largest]:
            members = piece == p
            rim = patch[neighbours[members]].ravel()
            rim = rim[rim != code]
            if rim.size:
                patch[members] = np.bincount(rim).argmax()


def _pinches(tris: IntArray, patch: IntArray) -> None:
    """Where a patch touches itself at a vertex (two of its fans meet there), its triangles
    round that vertex join the patch most common round it."""
    for code in np.unique(patch):
        mine = tris[patch == code]
        if len(mine) == len(patch):
            continue
        try:
            boundary_loops(mine)
        except MeshError:
            for v in _pinched_vertices(mine):
                at = np.flatnonzero((tris == v).any(axis=1))
                others = patch[at][patch[at] != code]
                if others.size:
                    patch[at[patch[at] == code]] = np.bincount(others).argmax()


def _pinched_vertices(tris: IntArray) -> IntArray:
    """Vertices with more than one outgoing boundary edge in an oriented triangle patch."""
    edges = tris[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    n = int(edges.max()) + 1
    code = edges[:, 0] * n + edges[:, 1]
    boundary = edges[~np.isin(code, edges[:, 1] * n + edges[:, 0])]
    starts, counts = np.unique(boundary[:, 0], return_counts=True)
    return starts[counts > 1]


def _rings(surfaces: Mapping[str, IntArray]) -> dict[str, IntArray]:
    groups = {}
    for ring, (a, b) in RINGS.items():
        shared = np.intersect1d(surfaces[a], surfaces[b])
        if shared.size < 3:
            raise MeshError(f"the {a} and {b} patches share {shared.size} vertices; the "
                            f"{ring} needs a loop")
        groups[ring] = shared.astype(np.int64)
    return groups
