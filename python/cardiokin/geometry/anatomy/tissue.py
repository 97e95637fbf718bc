"""The heart's tissue on a voxel grid: the template's LV myocardium, walls grown round the
blood pools, closed great-vessel stubs and valve annuli, each voxel labelled.

Codes of the labelled volume: 0 outside the heart; the heart label ids of
:mod:`cardiokin.labels` (LV, RV, septum, LA, RA, excluded) for tissue; ``POOL_BASE`` +
label id for the LV, RV, LA and RA blood pools; ``AORTIC_LUMEN`` and ``PULMONARY_LUMEN``
for the lumens of the two great-vessel stubs. Steps (thicknesses in :class:`Walls`, mm):

1. Pools and myocardium: each template surface voxelized; where two overlap, the first of
   LV pool, LV myocardium, RV, LA, RA, aorta, pulmonary artery keeps the voxel (so the
   template's septum keeps its thickness against the RV pool).
2. Stubs: the aorta and the pulmonary artery are kept for ``stub`` mm along the vessel from
   their valve (a geodesic distance inside the vessel, one voxel step at a time); beyond
   that they are outside the heart.
3. Septa: two pools keep at least their two walls between them, except near the orifice
   of a valve joining them (the largest patch where they touch); pool voxels nearer the
   other pool than that become their own pool's wall (the interatrial septum, the atria
   against the aorta).
4. Walls: every voxel outside the pools and the myocardium, within a pool's wall thickness
   of it, becomes that pool's wall (the nearest pool wins): RV free wall ``rv``, atria
   ``atria``, the LV ``lv`` where the template's myocardium leaves its pool uncovered, the
   vessel stubs ``vessel`` (labelled excluded). Walls close over the ends of the stubs and
   of the template's cut veins, so every blood pool is enclosed by tissue and the only
   openings of a chamber are its valves.
5. Septum: ventricular tissue nearer to both ventricular pools than to the outside.
6. Annuli: tissue within ``annulus`` mm of a valve orifice (the voxels where the two pools
   a valve joins touch) is excluded, as are the stubs.
7. Only the largest connected piece of tissue is kept, and outside voxels enclosed by the
   heart are filled.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt
from scipy import ndimage as ndi

from cardiokin.errors import InputError, MeshError
from cardiokin.geometry.anatomy.template import Template
from cardiokin.geometry.anatomy.voxels import Grid, voxelize
from cardiokin.labels import EXCLUDED, LA, LV, RA, RV, SEPTUM

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]
Int8Array = npt.NDArray[np.int8]

POOL_BASE = 10
AORTIC_LUMEN, PULMONARY_LUMEN = 16, 17
#: Pool code of each chamber and lumen.
POOLS = {"lv": POOL_BASE + LV, "rv": POOL_BASE + RV, "la": POOL_BASE + LA,
         "ra": POOL_BASE + RA, "aorta": AORTIC_LUMEN, "pulmonary_artery": PULMONARY_LUMEN}
#: Valves: name → the two pools they join.
VALVES = {"mitral": ("lv", "la"), "tricuspid": ("rv", "ra"), "aortic": ("lv", "aorta"),
          "pulmonary": ("rv", "pulmonary_artery")}
#: The tissue label of each pool's wall.
WALL_LABEL = {"lv": LV, "rv": RV, "la": LA, "ra": RA, "aorta": EXCLUDED,
              "pulmonary_artery": EXCLUDED}
#: Which structure keeps a voxel two template surfaces share (first wins).
_PRIORITY = ("lv", "lv_myocardium", "rv", "la", "ra", "aorta", "pulmonary_artery")
#: Voxels whose centres are at most this many spacings apart touch (face, edge or corner).
_TOUCH = np.sqrt(3.0) * 1.01


@dataclass(frozen=True)
class Walls:
    """Wall thicknesses and lengths (mm) of the grown tissue (module docstring)."""

    rv: float = 4.0
    atria: float = 2.5
    lv: float = 2.5
    vessel: float = 2.0
    annulus: float = 4.0
    stub: float = 15.0

    def of(self, pool: str) -> float:
        """The wall thickness grown round a pool."""
        return {"lv": self.lv, "rv": self.rv, "la": self.atria, "ra": self.atria}.get(
            pool, self.vessel)

    def check(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    np.isfinite(value) and value > 0):
                raise InputError(f"walls.{f.name} must be a positive length in mm, got "
                                 f"{value!r}")


@dataclass
class Tissue:
    """The labelled volume (codes in the module docstring) on its grid."""

    grid: Grid
    codes: Int8Array
    notes: list[str]

    def is_tissue(self) -> BoolArray:
        return is_tissue(self.codes)


def is_tissue(codes: Int8Array) -> BoolArray:
    return np.asarray((codes > 0) & (codes < POOL_BASE))


def heart_tissue(template: Template, spacing: float, walls: Walls) -> Tissue:
    """The labelled voxel volume of the heart built from `template` (module docstring)."""
    walls.check()
    thickest = max(walls.of(name) for name in POOLS)
    grid = Grid.around(template.points, spacing, margin=2.0 * thickest + 2.0 * spacing)
    inside = _structures(template, grid)
    pools = {name: inside[name] for name in POOLS}
    for vessel in ("aorta", "pulmonary_artery"):
        ventricle = next(a for a, b in VALVES.values() if b == vessel)
        pools[vessel] = _stub(pools[vessel], pools[ventricle], walls.stub, grid.spacing)
    codes = np.zeros(grid.shape, dtype=np.int8)
    codes[inside["lv_myocardium"]] = LV
    _separate(codes, pools, grid, walls)
    distance = {name: _distance(mask, grid, 2.0 * thickest) for name, mask in pools.items()}
    _grow_walls(codes, pools, distance, walls, grid.spacing)
    for name, mask in pools.items():
        codes[mask] = POOLS[name]
    _label_septum(codes, distance, grid)
    _exclude_annuli(codes, pools, distance, grid, walls.annulus)
    notes: list[str] = []
    _keep_largest_piece(codes, notes)
    return Tissue(grid, codes, notes)


def _structures(template: Template, grid: Grid) -> dict[str, BoolArray]:
    """Voxelized template structures, overlaps resolved by `_PRIORITY`."""
    taken = np.zeros(grid.shape, dtype=bool)
    out = {}
    for name in _PRIORITY:
        mask = voxelize(template.points, template.surfaces[name], grid) & ~taken
        if not mask.any():
            raise MeshError(f"the template's {name} covers no voxel of {grid.spacing:g} mm")
        taken |= mask
        out[name] = mask
    return out


def _distance(mask: BoolArray, grid: Grid, reach: float) -> FloatArray:
    """Distance (mm) from every voxel centre to the nearest voxel centre in `mask`, exact
    up to `reach` mm (beyond it: at least `reach`, or infinity)."""
    out = np.full(grid.shape, np.inf)
    box = _box(mask, int(np.ceil(reach / grid.spacing)) + 1)
    if box is not None:
        out[box] = ndi.distance_transform_edt(~mask[box], sampling=grid.spacing)
    return out


def _depth(mask: BoolArray, grid: Grid) -> FloatArray:
    """Distance (mm) from each voxel centre in `mask` to the nearest centre outside it."""
    out = np.zeros(grid.shape)
    box = _box(mask, 1)
    if box is not None:
        out[box] = ndi.distance_transform_edt(mask[box], sampling=grid.spacing)
    return out


def _box(mask: BoolArray, margin: int) -> tuple[slice, ...] | None:
    """The bounding box of `mask` grown by `margin` voxels, clipped to the grid."""
    found = ndi.find_objects(mask.astype(np.int8))
    if not found or found[0] is None:
        return None
    return tuple(slice(max(s.start - margin, 0), min(s.stop + margin, n))
                 for s, n in zip(found[0], mask.shape, strict=True))


def _stub(vessel: BoolArray, ventricle: BoolArray, length: float,
          spacing: float) -> BoolArray:
    """The vessel voxels within `length` (mm, geodesic inside the vessel) of its valve."""
    seed = vessel & ndi.binary_dilation(ventricle, iterations=2)
    if not seed.any():
        raise MeshError("a great vessel does not touch its ventricle in the template")
    steps = max(1, int(round(length / spacing)))
    return np.asarray(ndi.binary_dilation(seed, iterations=steps, mask=vessel))


def _separate(codes: Int8Array, pools: dict[str, BoolArray], grid: Grid,
              walls: Walls) -> None:
    """Pool voxels too near another pool, away from a valve joining them, become their own
    pool's wall.

    For a voxel in pool A, its depth in A plus its distance to pool B is twice its distance
    to the surface midway between the pools; below the two walls' thickness it becomes A's
    wall, so at least both walls separate the pools (distances between voxel centres, hence
    the one spacing added). Two pools a valve joins are separated too, away from its
    orifice (the largest patch where they touch) by more than the walls' thickness."""
    gap = {(a, b): walls.of(a) + walls.of(b) + grid.spacing for a in POOLS for b in POOLS
           if a != b}
    reach = max(gap.values())
    depth = {name: _depth(mask, grid) for name, mask in pools.items()}
    distance = {name: _distance(mask, grid, reach) for name, mask in pools.items()}
    orifices = {frozenset(pair): _orifice(pools, distance, grid, pair)
                for pair in VALVES.values()}
    wall_of = {name: np.zeros(grid.shape, dtype=bool) for name in pools}
    for (own, other), width in gap.items():
        near = pools[own] & (depth[own] + distance[other] < width)
        orifice = orifices.get(frozenset((own, other)))
        if orifice is not None:  # near its valve orifice a pool meets the other
            near &= _distance(orifice, grid, width) > width
        wall_of[own] |= near
    for name, mask in wall_of.items():
        codes[mask] = WALL_LABEL[name]
        pools[name] &= ~mask


def _orifice(pools: dict[str, BoolArray], distance: dict[str, FloatArray], grid: Grid,
             pair: tuple[str, str]) -> BoolArray:
    """The largest patch of voxels where the two pools of a valve touch."""
    a, b = pair
    touch = _TOUCH * grid.spacing
    contact = (pools[a] & (distance[b] <= touch)) | (pools[b] & (distance[a] <= touch))
    pieces, count = ndi.label(contact, structure=np.ones((3, 3, 3)))
    if count == 0:
        name = next(v for v, p in VALVES.items() if p == pair)
        raise MeshError(f"the {name} valve: the template's {a} and {b} pools do not touch")
    return np.asarray(pieces == np.argmax(np.bincount(pieces.ravel())[1:]) + 1)


def _grow_walls(codes: Int8Array, pools: dict[str, BoolArray],
                distance: dict[str, FloatArray], walls: Walls, spacing: float) -> None:
    """Each free voxel within a pool's wall thickness becomes the nearest such pool's wall
    (distances between voxel centres: a wall of t holds the voxels within t + spacing/2)."""
    free = codes == 0
    for mask in pools.values():
        free &= ~mask
    best = np.full(codes.shape, np.inf)
    for name in POOLS:
        d = distance[name]
        near = free & (d <= walls.of(name) + 0.5 * spacing) & (d < best)
        best[near] = d[near]
        codes[near] = WALL_LABEL[name]


def _label_septum(codes: Int8Array, distance: dict[str, FloatArray], grid: Grid) -> None:
    ventricular = (codes == LV) | (codes == RV)
    outside = np.full(grid.shape, np.inf)
    box = _box(ventricular, 1)
    if box is None:
        raise MeshError("the template gives no ventricular tissue")
    # The pool distances are exact up to twice the thickest wall: enough, as the septum
    # lies within one septal thickness of both pools.
    outside[box] = ndi.distance_transform_edt(codes[box] != 0, sampling=grid.spacing)
    codes[ventricular & (np.maximum(distance["lv"], distance["rv"]) < outside)] = SEPTUM


def _exclude_annuli(codes: Int8Array, pools: dict[str, BoolArray],
                    distance: dict[str, FloatArray], grid: Grid, radius: float) -> None:
    tissue = is_tissue(codes)
    for pair in VALVES.values():
        orifice = _orifice(pools, distance, grid, pair)
        codes[tissue & (_distance(orifice, grid, radius) <= radius)] = EXCLUDED


def _keep_largest_piece(codes: Int8Array, notes: list[str]) -> None:
    """Tissue apart from the largest piece, and outside voxels enclosed by the heart, take
    the code of the nearest voxel of another kind."""
    tissue = is_tissue(codes)
    pieces, count = ndi.label(tissue)
    if count > 1:
        sizes = np.bincount(pieces.ravel())[1:]
        loose = tissue & (pieces != int(np.argmax(sizes)) + 1)
        _take_nearest(codes, loose, ~tissue)
        notes.append(f"{count - 1} loose tissue pieces ({int(loose.sum())} voxels) left out")
    voids, count = ndi.label(codes == 0)
    border = np.unique(np.concatenate([voids[[0, -1]].ravel(), voids[:, [0, -1]].ravel(),
                                       voids[:, :, [0, -1]].ravel()]))
    enclosed = (voids > 0) & ~np.isin(voids, border)
    if enclosed.any():
        _take_nearest(codes, enclosed, codes != 0)
        notes.append(f"{int(enclosed.sum())} enclosed outside voxels filled")


def _take_nearest(codes: Int8Array, where: BoolArray, source: BoolArray) -> None:
    """codes[where] = the code of the nearest voxel in `source`."""
    _, nearest = ndi.distance_transform_edt(~source, return_indices=True)
    codes[where] = codes[tuple(n[where] for n in nearest)]
