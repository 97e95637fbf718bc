"""Left-ventricular measures over a beat: wall thickening, long-axis shortening, MAPSE,
global longitudinal and circumferential strain, and twist.

Every measure follows material points chosen once on the rest shape (`LVMeasures`), so it
is a Lagrangian quantity like speckle tracking, and each per-frame value is a function of
the deformed positions only. Needs Model.axis (unit, apex → base), the vertex groups
"lv_apex" (the LV epicardial apex) and "mitral_ring", and the surfaces "lv_endocardium"
and "epicardium". Heights are measured along the rest axis; L is the rest distance from
the apex to the mitral plane (the centroid of the mitral ring) along it.

- Wall thickness (the paper's Fig. 8B): mean distance between each epicardial vertex of the
  free wall at mid-ventricle and its nearest LV endocardial vertex at rest. Mid-ventricle:
  heights within ±10 % of L of the midpoint between apex and mitral plane; free wall: LV
  labelled vertices (where the model has an "LV" label) within ±45° of the direction
  opposite the septum (its label, else the RV endocardium), i.e. the wall an M-mode beam
  crosses behind the LV cavity, the posterior wall.
- Long axis: apex to mitral plane along the axis. MAPSE: the mitral-ring centroid's
  largest displacement along the axis towards the apex, in the model's frame (no tissue
  is held fixed, so this is what a transducer fixed in space would see).
- GLS: relative change of the total length of 12 endocardial meridians (the surface cut by
  half-planes through the LV centre line at 30° steps, from apex to base); GCS: relative
  change of the endocardial contour cut by the plane across the axis at mid-ventricle.
  Contour points are fixed on mesh edges at rest (edge, weight), so both are exact under any
  affine deformation.
- Twist: apical minus basal rotation about the long axis, endocardial vertices within
  ±5 % of L of the levels 0.2 L and 0.8 L above the apex; each ring's rotation is the mean
  angle of its vertices about the ring's own centroid. Sign as in echocardiography:
  counter-clockwise seen from the apex (looking towards the base) is positive, so a normal
  systole (apex counter-clockwise, base clockwise) has positive twist.

Beat summaries compare each frame with end-diastole (the frame of largest LV cavity volume,
or the `reference` frame given) and report the peak systolic value: the largest wall
thickening, long-axis shortening and MAPSE, the most negative GLS and GCS, and the twist of
largest magnitude (signed).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from cardiokin.errors import InputError
from cardiokin.measures.volume import closed_cavity_volume

if TYPE_CHECKING:
    from cardiokin.model import Model

__all__ = ["LVMeasures", "gcs", "gls", "long_axis_shortening", "lv_series", "lv_summary",
           "mapse_mm", "twist_deg", "wall_thickening"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
#: A plane cut: segments as two edge points each, (a0, b0, w0, a1, b1, w1).
Cut = tuple[IntArray, IntArray, FloatArray, IntArray, IntArray, FloatArray]

#: Series names of `LVMeasures.measures()` (Simulation measures / CSV columns).
SERIES = ("lv_volume_ml", "lv_wall_thickness_mm", "lv_long_axis_mm", "lv_mitral_height_mm",
          "lv_meridian_length_mm", "lv_circumference_mm", "lv_twist_deg")


class _Contour:
    """Points on mesh edges, (a, b, w) → x_a + w (x_b − x_a), joined in pairs into segments."""

    def __init__(self, ends: list[Cut]) -> None:
        a0, b0, w0, a1, b1, w1 = (np.concatenate(parts) for parts in zip(*ends, strict=True))
        self.a0, self.b0, self.w0 = a0.astype(np.int64), b0.astype(np.int64), w0
        self.a1, self.b1, self.w1 = a1.astype(np.int64), b1.astype(np.int64), w1

    def length(self, x: FloatArray) -> float:
        p = x[self.a0] + self.w0[:, None] * (x[self.b0] - x[self.a0])
        q = x[self.a1] + self.w1[:, None] * (x[self.b1] - x[self.a1])
        return float(np.linalg.norm(q - p, axis=1).sum())

    def __len__(self) -> int:
        return len(self.a0)


class LVMeasures:
    """LV measures of one model, sampled on its rest shape (see the module docstring)."""

    def __init__(self, model: Model, *, wall_band: float = 0.1, wall_sector_deg: float = 45.0,
                 meridians: int = 12, twist_levels: tuple[float, float] = (0.2, 0.8),
                 twist_band: float = 0.05) -> None:
        self.model = model
        self.axis = _require_axis(model)
        self.apex = int(_group(model, "lv_apex")[0])
        self.ring = _group(model, "mitral_ring")
        self.endo = _surface(model, "lv_endocardium")
        epi = _surface(model, "epicardium")
        x = model.points
        h = x @ self.axis
        self.apex_height = float(h[self.apex])
        self.length0 = float(h[self.ring].mean()) - self.apex_height
        if not self.length0 > 0:
            raise InputError(f"model {model.name!r}: the mitral ring is not above the LV apex "
                             f"along Model.axis (distance {self.length0:.6g} mm); the axis "
                             "must point from apex to base")
        self.centre = _area_centroid(x, self.endo)
        self.e1 = self._reference_direction()
        mid = self.apex_height + 0.5 * self.length0
        self.epi_pairs, self.endo_pairs = self._wall_pairs(np.unique(epi), mid, wall_band,
                                                           wall_sector_deg)
        self.meridians = self._meridians(meridians)
        self.circle = _Contour([_plane_cut(x, self.endo, self.axis, mid)])
        if len(self.circle) == 0:
            raise InputError(f"model {model.name!r}: the LV endocardium does not cross the "
                             "mid-ventricular plane")
        endo_verts = np.unique(self.endo)
        self.apical_ring, self.basal_ring = (
            self._ring_band(endo_verts, self.apex_height + f * self.length0, twist_band)
            for f in twist_levels)

    # -- rest-shape sampling ------------------------------------------------------------
    def _radial(self, x: FloatArray) -> FloatArray:
        r = x - self.centre
        return np.asarray(r - np.outer(r @ self.axis, self.axis), dtype=np.float64)

    def _reference_direction(self) -> FloatArray:
        """Unit direction across the axis away from the septum (any perpendicular if none)."""
        side = self._septal_vertices()
        if side is not None:
            u = -self._radial(self.model.points[side]).mean(axis=0)
            if np.linalg.norm(u) > 1e-9 * self.length0:
                return np.asarray(u / np.linalg.norm(u), dtype=np.float64)
        trial = np.eye(3)[int(np.argmin(np.abs(self.axis)))]
        u = trial - (trial @ self.axis) * self.axis
        return np.asarray(u / np.linalg.norm(u), dtype=np.float64)

    def _septal_vertices(self) -> IntArray | None:
        septum = _label_id(self.model, "septum")
        if septum is not None and np.any(self.model.labels == septum):
            return np.flatnonzero(self.model.labels == septum)
        rv = self.model.surfaces.get("rv_endocardium")
        if rv is not None and len(rv):
            return np.unique(rv)
        return None

    def _wall_pairs(self, epi: IntArray, mid: float, band: float,
                    sector_deg: float) -> tuple[IntArray, IntArray]:
        x = self.model.points
        lv = _label_id(self.model, "LV")
        if lv is not None and np.any(self.model.labels[epi] == lv):
            epi = epi[self.model.labels[epi] == lv]
        if self._septal_vertices() is not None:
            r = self._radial(x[epi])
            cos = (r @ self.e1) / np.maximum(np.linalg.norm(r, axis=1), 1e-300)
            epi = epi[cos >= np.cos(np.radians(sector_deg))]
        epi = _near_level(epi, x @ self.axis, mid, band * self.length0)
        if epi.size == 0:
            raise InputError(f"model {self.model.name!r} has no LV free-wall epicardial "
                             "vertex at mid-ventricle")
        endo = np.unique(self.endo)
        _, nearest = cKDTree(x[endo]).query(x[epi])
        return epi, endo[np.asarray(nearest, dtype=np.int64)]

    def _meridians(self, count: int) -> _Contour:
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise InputError(f"meridians must be a whole number >= 1, got {count!r}")
        x = self.model.points
        e2 = np.cross(self.axis, self.e1)
        cuts: list[Cut] = []
        for k in range(count):
            angle = 2.0 * np.pi * k / count
            d = np.cos(angle) * self.e1 + np.sin(angle) * e2
            a0, b0, w0, a1, b1, w1 = _plane_cut(x, self.endo, np.cross(self.axis, d),
                                                float(self.centre @ np.cross(self.axis, d)))
            p = x[a0] + w0[:, None] * (x[b0] - x[a0])
            q = x[a1] + w1[:, None] * (x[b1] - x[a1])
            half = (0.5 * (p + q) - self.centre) @ d > 0  # the half-plane on d's side
            cuts.append((a0[half], b0[half], w0[half], a1[half], b1[half], w1[half]))
        contour = _Contour(cuts)
        if len(contour) == 0:
            raise InputError(f"model {self.model.name!r}: no endocardial meridian found")
        return contour

    def _ring_band(self, verts: IntArray, level: float, band: float) -> tuple[IntArray,
                                                                              FloatArray]:
        x = self.model.points
        ring = _near_level(verts, x @ self.axis, level, band * self.length0)
        r0 = x[ring] - x[ring].mean(axis=0)
        r0 -= np.outer(r0 @ self.axis, self.axis)
        keep = np.linalg.norm(r0, axis=1) > 1e-6 * self.length0  # on the axis: no angle
        if keep.sum() < 3:
            raise InputError(f"model {self.model.name!r}: fewer than 3 LV endocardial "
                             f"vertices around the axis at height {level:.6g} mm")
        return ring[keep], r0[keep]

    # -- per-frame values ---------------------------------------------------------------
    def lv_volume_ml(self, x: FloatArray) -> float:
        return closed_cavity_volume(x, self.endo) / 1000.0

    def wall_thickness_mm(self, x: FloatArray) -> float:
        """Free-wall thickness at mid-ventricle (mm)."""
        return float(np.linalg.norm(x[self.epi_pairs] - x[self.endo_pairs], axis=1).mean())

    def long_axis_mm(self, x: FloatArray) -> float:
        """Apex to mitral plane along the rest axis (mm)."""
        return float((x[self.ring].mean(axis=0) - x[self.apex]) @ self.axis)

    def mitral_height_mm(self, x: FloatArray) -> float:
        """Height of the mitral-ring centroid along the rest axis (mm)."""
        return float(x[self.ring].mean(axis=0) @ self.axis)

    def meridian_length_mm(self, x: FloatArray) -> float:
        """Total length of the endocardial meridians (mm)."""
        return self.meridians.length(x)

    def circumference_mm(self, x: FloatArray) -> float:
        """Endocardial contour length at mid-ventricle (mm)."""
        return self.circle.length(x)

    def _rotation_deg(self, x: FloatArray, ring: tuple[IntArray, FloatArray]) -> float:
        idx, r0 = ring
        r = x[idx] - x[idx].mean(axis=0)
        r -= np.outer(r @ self.axis, self.axis)
        # Positive = counter-clockwise seen from the apex = right-handed about −axis.
        turn = -np.cross(r0, r) @ self.axis
        return float(np.degrees(np.arctan2(turn, np.einsum("ij,ij->i", r0, r))).mean())

    def twist_deg(self, x: FloatArray) -> float:
        """Apical minus basal rotation since the rest shape (degrees)."""
        return self._rotation_deg(x, self.apical_ring) - self._rotation_deg(x, self.basal_ring)

    def measures(self) -> dict[str, Callable[[FloatArray], float]]:
        """{name: per-frame measure} for `Simulation.add_measure` (names in `SERIES`)."""
        funcs = (self.lv_volume_ml, self.wall_thickness_mm, self.long_axis_mm,
                 self.mitral_height_mm, self.meridian_length_mm, self.circumference_mm,
                 self.twist_deg)
        return dict(zip(SERIES, funcs, strict=True))

    def series(self, frames: Sequence[ArrayLike] | ArrayLike,
               names: Sequence[str] = SERIES) -> dict[str, FloatArray]:
        """The named per-frame series over position frames (each (n, 3), mm)."""
        table = self.measures()
        unknown = [n for n in names if n not in table]
        if unknown:
            raise InputError(f"unknown LV series {unknown[0]!r}; known: {list(SERIES)}")
        xs = _frames(frames, self.model.n_vertices)
        return {n: np.array([table[n](x) for x in xs]) for n in names}


def summarize(series: Mapping[str, ArrayLike], reference: int | None = None) -> dict[str, float]:
    """The six beat measures from LV series over a beat (see the module docstring).

    series: the `SERIES` arrays (as recorded by a Simulation with `LVMeasures.measures()`);
    reference: the end-diastolic frame, by default the one of largest "lv_volume_ml".
    Only the measures whose series are present are returned.
    """
    s = {k: np.asarray(v, dtype=np.float64) for k, v in series.items()}
    ed = _reference(s, reference)
    out: dict[str, float] = {}
    if "lv_wall_thickness_mm" in s:
        w = s["lv_wall_thickness_mm"]
        out["wall_thickening"] = float(w.max() / w[ed] - 1.0)
    if "lv_long_axis_mm" in s:
        length = s["lv_long_axis_mm"]
        out["long_axis_shortening"] = float(1.0 - length.min() / length[ed])
    if "lv_mitral_height_mm" in s:
        m = s["lv_mitral_height_mm"]
        out["mapse_mm"] = float(m[ed] - m.min())
    if "lv_meridian_length_mm" in s:
        g = s["lv_meridian_length_mm"]
        out["gls"] = float(g.min() / g[ed] - 1.0)
    if "lv_circumference_mm" in s:
        c = s["lv_circumference_mm"]
        out["gcs"] = float(c.min() / c[ed] - 1.0)
    if "lv_twist_deg" in s:
        t = s["lv_twist_deg"] - s["lv_twist_deg"][ed]
        out["twist_deg"] = float(t[int(np.argmax(np.abs(t)))])
    return out


def lv_series(frames: Sequence[ArrayLike] | ArrayLike, model: Model) -> dict[str, FloatArray]:
    """All LV series (`SERIES`) over position frames."""
    return LVMeasures(model).series(frames)


def lv_summary(frames: Sequence[ArrayLike] | ArrayLike, model: Model,
               reference: int | None = None) -> dict[str, float]:
    """{wall_thickening, long_axis_shortening, mapse_mm, gls, gcs, twist_deg} over a beat."""
    return summarize(lv_series(frames, model), reference)


def _one(key: str, series_name: str) -> Callable[..., float]:
    def measure(frames: Sequence[ArrayLike] | ArrayLike, model: Model,
                reference: int | None = None) -> float:
        names = [series_name] if reference is not None else ["lv_volume_ml", series_name]
        return summarize(LVMeasures(model).series(frames, names), reference)[key]
    return measure


wall_thickening = _one("wall_thickening", "lv_wall_thickness_mm")
wall_thickening.__doc__ = "Peak relative free-wall thickening over a beat (unitless, > 0)."
long_axis_shortening = _one("long_axis_shortening", "lv_long_axis_mm")
long_axis_shortening.__doc__ = "Peak relative shortening of apex to mitral plane (unitless)."
mapse_mm = _one("mapse_mm", "lv_mitral_height_mm")
mapse_mm.__doc__ = "Mitral annular plane systolic excursion (mm): peak move towards the apex."
gls = _one("gls", "lv_meridian_length_mm")
gls.__doc__ = "Global longitudinal strain (unitless, negative in systole), peak."
gcs = _one("gcs", "lv_circumference_mm")
gcs.__doc__ = "Global circumferential strain at mid-ventricle (unitless, negative), peak."
twist_deg = _one("twist_deg", "lv_twist_deg")
twist_deg.__doc__ = "Peak LV twist (degrees; counter-clockwise seen from the apex positive)."


# -- helpers ----------------------------------------------------------------------------
def _plane_cut(x: FloatArray, tris: IntArray, normal: FloatArray, offset: float) -> Cut:
    """Segments where the plane normal·p = offset cuts the triangles, as two edge points.

    A vertex on the plane counts as on its positive side, so every cut triangle has exactly
    two sign-changing edges.
    """
    s = x @ normal - offset
    side = s[tris] >= 0
    a = tris
    b = np.roll(tris, -1, axis=1)
    cross = side != np.roll(side, -1, axis=1)  # edge k runs from corner k to corner k+1
    rows = np.flatnonzero(cross.sum(axis=1) == 2)
    first = np.argmax(cross[rows], axis=1)
    second = 2 - np.argmax(cross[rows][:, ::-1], axis=1)
    ends = []
    for k in (first, second):
        ea, eb = a[rows, k], b[rows, k]
        ends.append((ea, eb, s[ea] / (s[ea] - s[eb])))
    (a0, b0, w0), (a1, b1, w1) = ends
    return a0, b0, w0, a1, b1, w1


def _near_level(verts: IntArray, height: FloatArray, level: float, band: float) -> IntArray:
    """Vertices within `band` of a height, or the nearest layer if none is."""
    gap = np.abs(height[verts] - level)
    if verts.size == 0:
        return verts
    limit = max(band, float(gap.min()) * (1.0 + 1e-9))
    return verts[gap <= limit]


def _area_centroid(x: FloatArray, tris: IntArray) -> FloatArray:
    p = x[tris]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    return np.asarray((p.mean(axis=1) * area[:, None]).sum(axis=0) / area.sum(),
                      dtype=np.float64)


def _reference(series: Mapping[str, FloatArray], reference: int | None) -> int:
    lengths = {len(v) for v in series.values()}
    if len(lengths) != 1 or 0 in lengths:
        raise InputError(f"LV series must be non-empty and equally long, got lengths "
                         f"{sorted(lengths)}")
    n = lengths.pop()
    for name, v in series.items():
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise InputError(f"LV series {name!r}: frame {bad[0]} is not finite")
    if reference is None:
        if "lv_volume_ml" not in series:
            raise InputError("give the end-diastolic reference frame or the 'lv_volume_ml' "
                             "series to find it")
        return int(np.argmax(series["lv_volume_ml"]))
    if isinstance(reference, bool) or not isinstance(reference, (int, np.integer)) or not (
            -n <= reference < n):
        raise InputError(f"reference frame must be an index into the {n} frames, got "
                         f"{reference!r}")
    return int(reference) % n


def _frames(frames: Sequence[ArrayLike] | ArrayLike, n: int) -> list[FloatArray]:
    out = []
    for i, f in enumerate(frames):  # type: ignore[arg-type]
        x = np.asarray(f, dtype=np.float64)
        if x.shape != (n, 3):
            raise InputError(f"frame {i} must have shape ({n}, 3), got {x.shape}")
        if not np.isfinite(x).all():
            raise InputError(f"frame {i} has non-finite positions")
        out.append(x)
    if not out:
        raise InputError("no frames given")
    return out


def _require_axis(model: Model) -> FloatArray:
    if model.axis is None:
        raise InputError(f"model {model.name!r} has no long axis (Model.axis, apex → base); "
                         "LV measures need it")
    return model.axis


def _group(model: Model, name: str) -> IntArray:
    group = model.vertex_groups.get(name)
    if group is None or group.size == 0:
        raise InputError(f"model {model.name!r} lacks the vertex group {name!r} that the LV "
                         f"measures need (groups: {sorted(model.vertex_groups)})")
    return group.reshape(-1)


def _surface(model: Model, name: str) -> IntArray:
    tris = model.surfaces.get(name)
    if tris is None or len(tris) == 0:
        raise InputError(f"model {model.name!r} lacks the surface {name!r} that the LV "
                         f"measures need (surfaces: {sorted(model.surfaces)})")
    return tris


def _label_id(model: Model, name: str) -> int | None:
    ids = [k for k, v in model.label_names.items() if v == name]
    return ids[0] if ids else None
