"""Clinical measures on prescribed motions with known answers: AHA segments and their
strains, TAPSE, apex displacement, radial strain, twist rate; the bull's-eye figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from cardiokin.assembly import build_model
from cardiokin.errors import InputError
from cardiokin.figures.clinical import plot_bulls_eye, plot_volume_time
from cardiokin.geometry import lv_cylinder
from cardiokin.labels import SEPTUM
from cardiokin.landmarks import tricuspid_ring
from cardiokin.measures.aha import (
    N_SEGMENTS,
    AHASegments,
    SegmentStrains,
    _thickness_ratio,
    lv_tissue,
)
from cardiokin.measures.clinical import ClinicalMeasures, peak_twist_rate
from cardiokin.measures.lv import LVMeasures
from cardiokin.model import Model
from cardiokin.scenario import parse_scenario
from test_lv_measures import cylinder_lv, scaled

#: Strains of linear cells under an affine map are exact up to float64 round-off on
#: ~100 mm coordinates (~1e-14 relative); 1e-10 is far below every strain tested (>= 1e-2).
REL = 1e-10


@pytest.fixture(scope="module")
def heart_a(tmp_path_factory: pytest.TempPathFactory) -> Model:
    s = parse_scenario({"model": {"builtin": "four-chamber", "resolution": "A"}})
    model, _ = build_model(s, tmp_path_factory.mktemp("cache"))
    return model


def frame_series(clinical: ClinicalMeasures, frames: list[NDArray[np.float64]]
                 ) -> dict[str, NDArray[np.float64]]:
    table = {**clinical.lv.measures(), **clinical.measures()}
    return {name: np.array([f(x) for x in frames]) for name, f in table.items()}


def summary_of(clinical: ClinicalMeasures, frames: list[NDArray[np.float64]]
               ) -> dict[str, dict[str, object]]:
    """The clinical summary of frames whose first is both ED and the reference."""
    series = frame_series(clinical, frames)
    times = 0.1 * np.arange(len(frames))
    return clinical.summary(series, times, 0, 0, frames[0], frames[-1])


# -- AHA segmentation -----------------------------------------------------------------
def test_segment_layout_from_the_septum() -> None:
    frame = AHASegments(axis=np.array([0.0, 0.0, 1.0]), centre=np.zeros(3),
                        septal=np.array([-1.0, 0.0, 0.0]),
                        anterior=np.cross([0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]),
                        cavity_apex_height=0.0, mitral_height=90.0)
    # Seen from the apex (looking along +z) with the septum (-x) on the left, anterior is
    # up: z × (-x) = -y. Angles from anterior towards the septum.
    assert np.allclose(frame.anterior, [0.0, -1.0, 0.0])
    ring = {0: (0.0, -1.0), 60: (-np.sqrt(3) / 2, -0.5), 120: (-np.sqrt(3) / 2, 0.5),
            180: (0.0, 1.0), 240: (np.sqrt(3) / 2, 0.5), 300: (np.sqrt(3) / 2, -0.5)}
    heights = {"basal": (80.0, 1), "mid": (45.0, 7)}
    for z, first in heights.values():
        pts = [(20 * x, 20 * y, z) for x, y in ring.values()]
        # Sector centres: anterior, anteroseptal, inferoseptal, inferior, inferolateral,
        # anterolateral.
        assert frame.segment_of(pts).tolist() == list(range(first, first + 6))
    apical = [(0.0, -20.0, 15.0), (-20.0, 0.0, 15.0), (0.0, 20.0, 15.0), (20.0, 0.0, 15.0)]
    assert frame.segment_of(apical).tolist() == [13, 14, 15, 16]
    # The cap: beyond the cavity and its last tenth.
    assert frame.segment_of([(5.0, 0.0, -3.0), (5.0, 0.0, 8.0)]).tolist() == [17, 17]


def test_every_lv_vertex_gets_one_of_17_segments(heart_a: Model) -> None:
    strains = SegmentStrains(LVMeasures(heart_a))
    lv_vertices, _ = lv_tissue(heart_a)
    seg = strains.vertex_segment
    assert set(seg[lv_vertices].tolist()) == set(range(1, N_SEGMENTS + 1))
    others = np.setdiff1d(np.arange(heart_a.n_vertices), lv_vertices)
    assert (seg[others] == 0).all()
    counts = np.bincount(seg[lv_vertices], minlength=N_SEGMENTS + 1)[1:17]
    # Sane sizes: the 16 wall segments are equal slices of a near-symmetric LV, so none
    # holds under half or over twice the mean (model A: 38 to 54 vertices each).
    assert counts.min() > 0.5 * counts.mean() and counts.max() < 2.0 * counts.mean()
    # Oriented from the septum: almost all septal vertices fall in the septal segments
    # (model A: 205 of 219; the rest lie at the insertions).
    septal = seg[heart_a.labels == SEPTUM]
    assert np.isin(septal, [2, 3, 8, 9, 14]).mean() > 0.9


def test_too_coarse_a_mesh_is_refused() -> None:
    cyl = lv_cylinder(axial=3)  # rows at z = 0, 25, 50: no endocardium in the cap
    inner, outer = cyl.vertex_groups["inner_grid"], cyl.vertex_groups["outer_grid"]
    model = Model(cyl.points, cyl.tets, surfaces={"lv_endocardium": cyl.surfaces["endocardium"],
                                                  "epicardium": cyl.surfaces["epicardium"]},
                  vertex_groups={"lv_apex": [outer[0, 0]], "mitral_ring": inner[:, -1]},
                  axis=[0.0, 0.0, 1.0], name="coarse")
    with pytest.raises(InputError, match=r"coarse.*segments \[17\].*too coarse"):
        SegmentStrains(LVMeasures(model))


def test_bad_positions_are_named() -> None:
    model = cylinder_lv()
    strains = SegmentStrains(LVMeasures(model))
    with pytest.raises(InputError, match="reference positions must have shape"):
        strains.segment_strains(model.points[:-1], model.points)
    bad = model.points.copy()
    bad[0, 0] = np.inf
    with pytest.raises(InputError, match="deformed positions are not all finite"):
        strains.radial_strain(model.points, bad)


# -- segment strains under affine maps ------------------------------------------------
def test_uniform_scaling_strains_every_segment_alike(heart_a: Model) -> None:
    strains = SegmentStrains(LVMeasures(heart_a))
    s = 0.9
    out = strains.segment_strains(heart_a.points, scaled(heart_a.points, np.zeros(3), s))
    for key in ("gls", "gcs", "grs"):  # every length, and the thickness, scale by s
        assert np.allclose(out[key], s - 1.0, rtol=0.0, atol=REL), key


def test_cylinder_affine_strains() -> None:
    model = cylinder_lv(septum=True)
    strains = SegmentStrains(LVMeasures(model))
    s = 1.2  # thicker and narrower across, volume-preserving along the axis
    x = scaled(model.points, np.zeros(3), (s, s, 1.0 / s**2))
    out = strains.segment_strains(model.points, x)
    # The endocardium's meridians are vertical lines (scaled by 1/s²), its circumference
    # horizontal (by s), and the wall normal horizontal (the thickness scales by s).
    assert np.allclose(out["gls"], 1.0 / s**2 - 1.0, atol=REL)
    assert np.allclose(out["gcs"], s - 1.0, atol=REL)
    assert np.allclose(out["grs"], s - 1.0, atol=REL)
    assert strains.global_radial_strain(model.points, x) == pytest.approx(s - 1.0, rel=REL)


def test_shear_does_not_count_as_thickening() -> None:
    model = cylinder_lv()
    strains = SegmentStrains(LVMeasures(model))
    x = model.points.copy()
    x[:, 2] += 0.3 * x[:, 0]  # a shear: x-lines tilt and lengthen, x-layers keep their gap
    radial = strains.radial_strain(model.points, x)
    # Tets whose wall normal is ±x (on the x axis) keep their thickness exactly.
    normal_x = np.abs(strains.tet_normal[:, 0]) > 1.0 - 1e-12
    assert normal_x.any()
    assert np.allclose(radial[normal_x], 0.0, atol=REL)


def test_a_wall_flattened_to_no_volume_has_radial_strain_minus_one_instead_of_failing() -> None:
    # Every point pressed onto the plane z = 0: each tet's F is singular (the inverse the
    # definition uses does not exist), and a tet of no volume is a layer of no thickness.
    model = cylinder_lv()
    strains = SegmentStrains(LVMeasures(model))
    x = model.points.copy()
    x[:, 2] = 0.0
    assert np.array_equal(strains.radial_strain(model.points, x), np.full(len(strains.tets), -1.0))


def test_thickness_ratio_is_one_over_the_inverse_transpose_on_the_normal() -> None:
    # The cofactor form against its definition 1/|F⁻ᵀ n|, on random invertible F.
    rng = np.random.default_rng(7)
    f = rng.normal(size=(50, 3, 3)) + 2.0 * np.eye(3)
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    direct = 1.0 / np.linalg.norm(np.einsum("kij,kj->ki", np.linalg.inv(f).transpose(0, 2, 1), n),
                                  axis=1)
    assert np.allclose(_thickness_ratio(f, n), direct, rtol=1e-12, atol=0.0)


# -- TAPSE, apex displacement, twist rate ---------------------------------------------
def test_translation_moves_tapse_and_apex_only(heart_a: Model) -> None:
    clinical = ClinicalMeasures(LVMeasures(heart_a))
    assert clinical.rv_direction is not None
    shift = 7.0 * clinical.rv_direction
    out = summary_of(clinical, [heart_a.points, heart_a.points + shift])
    # A rigid shift by 7 mm along the lateral annulus → RV apex line: the annulus advances
    # 7 mm along it, the ring's centroid by the shift's share of its own line, the LV apex
    # moves 7 mm, no tissue strains.
    assert out["rv"]["tapse_mm"] == pytest.approx(7.0, rel=REL)
    assert clinical.ring_direction is not None
    assert out["rv"]["tricuspid_ring_excursion_mm"] == pytest.approx(
        7.0 * float(clinical.rv_direction @ clinical.ring_direction), rel=REL)
    assert out["lv"]["apex_displacement_mm"] == pytest.approx(7.0, rel=REL)
    assert out["lv"]["grs"] == pytest.approx(0.0, abs=REL)
    aha = out["lv"]["aha"]
    assert isinstance(aha, dict) and len(aha["gls"]) == N_SEGMENTS
    assert np.allclose(aha["gls"], 0.0, atol=REL) and np.allclose(aha["gcs"], 0.0, atol=REL)


def test_tapse_of_a_shrinking_rv(heart_a: Model) -> None:
    clinical = ClinicalMeasures(LVMeasures(heart_a))
    ring = tricuspid_ring(heart_a)
    assert ring is not None
    x = heart_a.points
    centre = x[ring].mean(axis=0)
    rv = np.unique(heart_a.surfaces["rv_endocardium"])
    apex = x[rv[np.argmin(x[rv] @ LVMeasures(heart_a).axis)]]  # lowest along the long axis
    assert clinical.lateral is not None
    lateral = x[clinical.lateral].mean(axis=0)
    s = 0.8
    # Scaling about the RV apex pulls every point straight towards it by (1 - s) of its
    # distance: the lateral annulus and the ring's centroid alike.
    out = summary_of(clinical, [x, scaled(x, apex, s)])
    assert out["rv"]["tapse_mm"] == pytest.approx((1 - s) * np.linalg.norm(lateral - apex),
                                                  rel=REL)
    assert out["rv"]["tricuspid_ring_excursion_mm"] == pytest.approx(
        (1 - s) * np.linalg.norm(centre - apex), rel=REL)


def test_the_lateral_annulus_is_the_rings_free_wall_side(heart_a: Model) -> None:
    clinical = ClinicalMeasures(LVMeasures(heart_a))
    ring, lateral = tricuspid_ring(heart_a), clinical.lateral
    assert ring is not None and lateral is not None
    assert len(lateral) == round(len(ring) / 6) and set(lateral) <= set(ring)
    lv = LVMeasures(heart_a)
    r = heart_a.points - heart_a.points[lv.apex]
    off_axis = np.linalg.norm(r - np.outer(r @ lv.axis, lv.axis), axis=1)
    rest = np.setdiff1d(ring, lateral)
    assert off_axis[lateral].min() >= off_axis[rest].max()  # the sixth farthest from the axis
    # Farther from the septum than the ring's centroid: the RV free wall's side.
    septum = heart_a.points[heart_a.labels == SEPTUM].mean(axis=0)
    centre = heart_a.points[ring].mean(axis=0)
    assert np.linalg.norm(heart_a.points[lateral].mean(axis=0) - septum) > \
        np.linalg.norm(centre - septum)


def test_tricuspid_ring_is_the_larger_rv_valve_loop(heart_a: Model) -> None:
    ring = heart_a.vertex_groups["tricuspid_ring"]
    assert np.array_equal(tricuspid_ring(heart_a), ring)  # a given group wins
    groups = {k: v for k, v in heart_a.vertex_groups.items() if k != "tricuspid_ring"}
    bare = Model(heart_a.points, heart_a.tets, surfaces=heart_a.surfaces, vertex_groups=groups)
    inferred = tricuspid_ring(bare)
    assert inferred is not None and np.isin(inferred, ring).all()
    assert tricuspid_ring(cylinder_lv()) is None


def test_twist_rate_of_a_sine() -> None:
    t = np.linspace(0.0, 1.0, 201)
    twist = 12.0 * np.sin(np.pi * t)  # peak 12° at 0.5 s, fastest at the start: 12π °/s
    # Central differences on h = 5 ms err by (πh)²/6 relative, ~4e-5: 1e-3 bounds it.
    assert peak_twist_rate(t, twist) == pytest.approx(12.0 * np.pi, rel=1e-3)
    assert peak_twist_rate(t, -twist) == pytest.approx(-12.0 * np.pi, rel=1e-3)
    with pytest.raises(InputError, match="twist rate"):
        peak_twist_rate(t[::-1], twist)


# -- figures --------------------------------------------------------------------------
def test_bulls_eye_and_volume_time_figures(tmp_path: Path) -> None:
    values = np.linspace(-0.3, -0.1, N_SEGMENTS)
    values[16] = np.nan  # a segment without a value is drawn grey
    path = plot_bulls_eye({"GLS": values, "GCS": values}, tmp_path / "eye.png")
    assert path.stat().st_size > 10_000
    with pytest.raises(InputError, match="17 segment values"):
        plot_bulls_eye({"GLS": values[:16]}, tmp_path / "bad.png")
    t = np.linspace(0.0, 1.0, 11)
    v = 100.0 - 40.0 * np.sin(np.pi * t)
    chambers = {"LV": {"edv_ml": 100.0, "esv_ml": 60.0, "ejection_fraction": 0.4,
                       "t_ed_s": 0.0, "t_es_s": 0.5}}
    out = plot_volume_time(t, {"LV": v}, chambers, tmp_path / "vt.png", {"peak": 0.5})
    assert out.stat().st_size > 10_000
