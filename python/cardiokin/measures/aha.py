"""The AHA 17-segment model of the left ventricle and the strain of each segment.

Segments (Cerqueira et al., Circulation 2002;105:539–542): the LV cavity, from its
endocardial apex to the mitral plane along the rest long axis, is cut into equal thirds
across the axis: basal (segments 1–6), mid-cavity (7–12) and apical (13–16); the apical
cap, segment 17, is the tissue beyond the end of the cavity (below the endocardial apex)
and, so that it has an endocardium to measure, the cavity's last tenth (its tip, where the
endocardium turns across the axis). The basal and mid thirds are split into six 60°
sectors, the apical third into four 90° sectors, counted from the anterior direction
towards the septum (the bull's-eye seen from the apex, septum on the left):

- basal/mid: 1/7 anterior, 2/8 anteroseptal, 3/9 inferoseptal, 4/10 inferior,
  5/11 inferolateral, 6/12 anterolateral; apical: 13 anterior, 14 septal, 15 inferior,
  16 lateral.

Orientation from the septum: the septal direction s is the mean direction, across the
axis, of the septum's vertices (of the RV endocardium where the model has no septum
label), the one `LVMeasures` uses. The septum spans segments 2 and 3, so the anterior RV
insertion lies 60° from s on the anterior side; the anterior direction is a × s for the
long axis a (apex → base): seen from the apex with the septum on the left, the anterior
wall is at the top (a heart of normal situs; a mirrored mesh swaps anterior and inferior).

Strains of a segment, between a reference shape (end-diastole) and a deformed one
(end-systole), Lagrangian ((L − L0)/L0, as speckle tracking reports them), along unit rest
directions of the wall: c circumferential about the axis, l = n × c longitudinal (along
the meridian), n the wall normal:

- GLS and GCS on the LV endocardium, like the global GLS and GCS of `cardiokin.measures.lv`:
  each endocardial triangle of LV tissue stretches a tangent vector by |F t| with its
  surface deformation gradient (exact for the linear triangle); a segment's value is the
  area-weighted mean over the triangles whose centroid it holds.
- GRS (radial strain, wall thickening) through the whole wall: each LV tet's deformation
  gradient F = Ds·Dm⁻¹ changes the layer thickness by t/t0 = 1/|F⁻ᵀ n| (n from the nearest
  endocardial vertex), which a twist's shear does not change, unlike |F n|; a segment's
  value is the volume-weighted mean over the tets whose centroid it holds.

LV tissue: labels LV and septum (the whole model where it has no LV label). Triangles
within 1e-3 of the LV length of the axis have no circumferential direction and are left
out of GLS and GCS.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from cardiokin.errors import InputError

if TYPE_CHECKING:
    from cardiokin.measures.lv import LVMeasures
    from cardiokin.model import Model

__all__ = ["N_SEGMENTS", "SEGMENT_NAMES", "AHASegments", "SegmentStrains", "lv_tissue"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

N_SEGMENTS = 17
SEGMENT_NAMES = (
    "basal anterior", "basal anteroseptal", "basal inferoseptal", "basal inferior",
    "basal inferolateral", "basal anterolateral",
    "mid anterior", "mid anteroseptal", "mid inferoseptal", "mid inferior",
    "mid inferolateral", "mid anterolateral",
    "apical anterior", "apical septal", "apical inferior", "apical lateral", "apex")

#: Angle (degrees, from the anterior direction towards the septum) where segment 1 begins:
#: segments 2 and 3 (60° each) are centred on the septum at 90°.
_BASAL_START_DEG = -30.0
#: Segment 14 (apical septal, 90° wide) is centred on the septum.
_APICAL_START_DEG = -45.0
#: Relative to the LV length: closer to the axis, a point has no circumferential direction.
_ON_AXIS = 1e-3
#: The fraction of the cavity length, from its apex, that belongs to the apical cap.
CAP_FRACTION = 0.1


def lv_tissue(model: Model) -> tuple[IntArray, IntArray]:
    """(vertices, tets) of the LV myocardium: labels LV and septum, else the whole model."""
    names = {v: k for k, v in model.label_names.items()}
    ids = [names[n] for n in ("LV", "septum") if n in names]
    if not ids or not np.isin(model.labels, ids).any():
        return np.arange(model.n_vertices), np.arange(model.n_tets)
    vertices = np.flatnonzero(np.isin(model.labels, ids))
    cell_labels = model.cell_labels
    if cell_labels is None:  # a tet is LV tissue when most of its vertices are
        cell_votes = np.isin(model.labels[model.tets], ids).sum(axis=1) >= 3
        return vertices, np.flatnonzero(cell_votes)
    return vertices, np.flatnonzero(np.isin(cell_labels, ids))


@dataclass(frozen=True)
class AHASegments:
    """The LV's rest frame for segmentation (mm): long axis a (apex → base), a point on the
    LV centre line, the septal and anterior unit directions across the axis, and the
    heights along a of the endocardial apex and the mitral plane."""

    axis: FloatArray
    centre: FloatArray
    septal: FloatArray
    anterior: FloatArray
    cavity_apex_height: float
    mitral_height: float

    @classmethod
    def from_lv(cls, lv: LVMeasures) -> AHASegments:
        x = lv.model.points
        septal = -lv.e1
        heights = x[np.unique(lv.endo)] @ lv.axis
        return cls(axis=lv.axis, centre=lv.centre, septal=septal,
                   anterior=np.cross(lv.axis, septal), cavity_apex_height=float(heights.min()),
                   mitral_height=lv.apex_height + lv.length0)

    def angle_deg(self, points: ArrayLike) -> FloatArray:
        """Angle about the axis (degrees in [0, 360)), 0 anterior, 90 septal."""
        r = np.asarray(points, dtype=np.float64) - self.centre
        return np.mod(np.degrees(np.arctan2(r @ self.septal, r @ self.anterior)), 360.0)

    def segment_of(self, points: ArrayLike) -> IntArray:
        """The AHA segment (1–17) of each position (k, 3), mm."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        level = (p @ self.axis - self.cavity_apex_height) / (
            self.mitral_height - self.cavity_apex_height)
        angle = self.angle_deg(p)
        six = np.floor(np.mod(angle - _BASAL_START_DEG, 360.0) / 60.0).astype(np.int64)
        four = np.floor(np.mod(angle - _APICAL_START_DEG, 360.0) / 90.0).astype(np.int64)
        segment = np.where(level >= 2.0 / 3.0, 1 + six,
                           np.where(level >= 1.0 / 3.0, 7 + six, 13 + four))
        return np.asarray(np.where(level < CAP_FRACTION, 17, segment), dtype=np.int64)


class SegmentStrains:
    """GLS, GCS and GRS of the 17 segments (see the module docstring)."""

    def __init__(self, lv: LVMeasures) -> None:
        model = lv.model
        self.frame = AHASegments.from_lv(lv)
        self.n_vertices = model.n_vertices
        self.vertices, tets = lv_tissue(model)
        rest = model.points
        self.tets = model.tets[tets]
        self.triangles = lv.endo[np.isin(lv.endo, self.vertices).all(axis=1)]
        self.vertex_segment = np.zeros(model.n_vertices, dtype=np.int64)
        self.vertex_segment[self.vertices] = self.frame.segment_of(rest[self.vertices])
        self.tet_segment = self.frame.segment_of(rest[self.tets].mean(axis=1))
        self.triangle_segment = self.frame.segment_of(rest[self.triangles].mean(axis=1))
        for what, seg in (("LV tet", self.tet_segment),
                          ("LV endocardial triangle", self.triangle_segment)):
            counts = np.bincount(seg, minlength=N_SEGMENTS + 1)[1:]
            if not counts.all():
                empty = [int(i) + 1 for i in np.flatnonzero(counts == 0)]
                raise InputError(f"model {model.name!r}: AHA segments {empty} hold no "
                                 f"{what}; the mesh is too coarse for the 17 segments")
        self.tet_volume = np.abs(np.linalg.det(_edges(rest, self.tets))) / 6.0
        self.tet_normal = _nearest_normal(lv, rest[self.tets].mean(axis=1))
        self.triangle_area = 0.5 * np.linalg.norm(_triangle_normal(rest, self.triangles),
                                                  axis=1)
        self.circumferential, self.longitudinal, on_axis = _surface_directions(
            lv, rest, self.triangles)
        self.wall_area = np.where(on_axis, 0.0, self.triangle_area)

    def surface_strains(self, reference: ArrayLike, deformed: ArrayLike
                        ) -> dict[str, FloatArray]:
        """Per LV endocardial triangle: {"longitudinal", "circumferential"} strain from the
        reference positions to the deformed ones (each (n, 3), mm)."""
        e0 = _edges(_positions(reference, self.n_vertices, "reference"), self.triangles)
        e1 = _edges(_positions(deformed, self.n_vertices, "deformed"), self.triangles)
        # A rest tangent t is the material vector E α of the reference triangle, α = E⁺ t;
        # it becomes e α, so its stretch is |e α| / |E α|.
        pinv = np.linalg.pinv(e0)
        out = {}
        for name, t in (("longitudinal", self.longitudinal),
                        ("circumferential", self.circumferential)):
            alpha = np.einsum("kij,kj->ki", pinv, t)
            out[name] = _norm(e1, alpha) / _norm(e0, alpha) - 1.0
        return out

    def radial_strain(self, reference: ArrayLike, deformed: ArrayLike) -> FloatArray:
        """Per LV tet: the wall-thickness change t/t0 − 1 (see the module docstring)."""
        dm = _edges(_positions(reference, self.n_vertices, "reference"), self.tets)
        ds = _edges(_positions(deformed, self.n_vertices, "deformed"), self.tets)
        return _thickness_ratio(ds @ np.linalg.inv(dm), self.tet_normal) - 1.0

    def segment_strains(self, reference: ArrayLike, deformed: ArrayLike
                        ) -> dict[str, FloatArray]:
        """{"gls", "gcs", "grs"}: 17 values each (segment k at index k − 1); NaN for a
        segment all on the axis."""
        surface = self.surface_strains(reference, deformed)
        return {"gls": _mean(self.triangle_segment, surface["longitudinal"], self.wall_area),
                "gcs": _mean(self.triangle_segment, surface["circumferential"],
                             self.wall_area),
                "grs": _mean(self.tet_segment, self.radial_strain(reference, deformed),
                             self.tet_volume)}

    def global_radial_strain(self, reference: ArrayLike, deformed: ArrayLike) -> float:
        """Radial strain averaged over the whole LV myocardium (volume-weighted)."""
        radial = self.radial_strain(reference, deformed)
        return float((radial * self.tet_volume).sum() / self.tet_volume.sum())


def _mean(segment: IntArray, values: FloatArray, weights: FloatArray) -> FloatArray:
    """Weighted mean per segment 1–17; NaN where a segment has no weight."""
    total = np.bincount(segment, weights=weights, minlength=N_SEGMENTS + 1)[1:]
    summed = np.bincount(segment, weights=weights * values, minlength=N_SEGMENTS + 1)[1:]
    return np.where(total > 0, summed / np.where(total > 0, total, 1.0), np.nan)


def _edges(x: FloatArray, cells: IntArray) -> FloatArray:
    """Edge matrices (k, 3, c − 1) of triangles or tets: columns x1 − x0, x2 − x0, ..."""
    p = x[cells]
    return np.asarray((p[:, 1:] - p[:, :1]).transpose(0, 2, 1), dtype=np.float64)


def _thickness_ratio(f: FloatArray, normal: FloatArray) -> FloatArray:
    """t/t0 = 1/|F⁻ᵀ n| = |det F| / |cof(F) n| of a layer with unit normal n, per matrix F.

    Written with the cofactor matrix (F⁻ᵀ = cof F / det F), so that a tet the beat has
    flattened to no volume (det F = 0, where F has no inverse) counts as a layer of no
    thickness (ratio 0) instead of stopping the summary. (Where det F ≠ 0, cof F n ≠ 0.)
    """
    a, b, c = f[:, :, 0], f[:, :, 1], f[:, :, 2]
    cof = np.stack([np.cross(b, c), np.cross(c, a), np.cross(a, b)], axis=2)
    det = np.abs(np.einsum("ki,ki->k", a, cof[:, :, 0]))
    length = _norm(cof, normal)
    flat = det == 0.0
    return np.where(flat, 0.0, det / np.where(flat, 1.0, length))


def _norm(matrices: FloatArray, vectors: FloatArray) -> FloatArray:
    """|M_k v_k| for each matrix and vector."""
    return np.asarray(np.linalg.norm(np.einsum("kij,kj->ki", matrices, vectors), axis=1),
                      dtype=np.float64)


def _triangle_normal(x: FloatArray, tris: IntArray) -> FloatArray:
    p = x[tris]
    return np.asarray(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), dtype=np.float64)


def _nearest_normal(lv: LVMeasures, points: FloatArray) -> FloatArray:
    """The unit normal of the LV endocardium (area-weighted at its vertices) nearest each
    point."""
    x = lv.model.points
    face = _triangle_normal(x, lv.endo)
    summed = np.zeros_like(x)
    for k in range(3):
        np.add.at(summed, lv.endo[:, k], face)
    endo = np.unique(lv.endo)
    _, nearest = cKDTree(x[endo]).query(points)
    n = summed[endo[np.asarray(nearest, dtype=np.int64)]]
    return np.asarray(n / np.linalg.norm(n, axis=1)[:, None], dtype=np.float64)


def _surface_directions(lv: LVMeasures, x: FloatArray, tris: IntArray
                        ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Unit circumferential and longitudinal tangents of each triangle at rest, and whether
    it lies on the axis (where they do not exist)."""
    n = _triangle_normal(x, tris)
    n /= np.linalg.norm(n, axis=1)[:, None]
    c = np.cross(lv.axis, x[tris].mean(axis=1) - lv.centre)  # the axial part drops out
    c -= np.einsum("ij,ij->i", c, n)[:, None] * n
    length = np.linalg.norm(c, axis=1)
    on_axis = length <= _ON_AXIS * lv.length0
    c /= np.where(on_axis, 1.0, length)[:, None]
    return c, np.cross(n, c), on_axis


def _positions(x: ArrayLike, n: int, name: str) -> FloatArray:
    p = np.asarray(x, dtype=np.float64)
    if p.shape != (n, 3):
        raise InputError(f"{name} positions must have shape ({n}, 3), got {p.shape}")
    if not np.isfinite(p).all():
        raise InputError(f"{name} positions are not all finite")
    return p
