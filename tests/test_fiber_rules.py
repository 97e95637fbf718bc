"""Rule-based fibres: the LV cylinder against its analytic helix field, a biventricular
slab (gmsh) against the analytic frames of its cylindrical cavities, the atrial ring rule.

Angles of axes: the angle between fibres f and g is that between the lines, 0°..90°.
"""

from __future__ import annotations

import gmsh
import numpy as np
import pytest

from cardiokin.errors import InputError
from cardiokin.fibers import helix_fibers
from cardiokin.fibers.rules import (
    DEPTH_VALUES,
    chamber_of_vertices,
    depth_field,
    rule_fibers,
    wall_normals,
)
from cardiokin.geometry import lv_cylinder, thick_sheet
from cardiokin.mesh import boundary_triangles
from cardiokin.model import Model
from test_laplace import compact

R_IN, R_OUT = 22.5, 32.5  # the default LV cylinder (mm)
# Biventricular slab: a disk of radius 32 mm, 30 mm tall, with an LV cavity (radius 12,
# centre x = -8) and an RV cavity (radius 8, centre x = 17): LV wall 12 mm, septum 5 mm,
# RV wall 7 mm, both cavities open at top (base) and bottom.
BIV_R, BIV_H = 32.0, 30.0
LV_C, LV_R = np.array([-8.0, 0.0]), 12.0
RV_C, RV_R = np.array([17.0, 0.0]), 8.0


def axis_angle_deg(f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Angle between axes, atan2(|f × g|, |f·g|): accurate near 0° (unlike arccos)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(f, g), axis=-1),
                                 np.abs(np.sum(f * g, axis=-1))))


def cylinder_model(**kw: float) -> tuple[Model, Model]:
    """(the LV cylinder, a copy with 'endocardium' renamed 'lv_endocardium', no fibres)."""
    m = lv_cylinder(**kw)  # type: ignore[arg-type]
    surfaces = dict(m.surfaces)
    surfaces["lv_endocardium"] = surfaces.pop("endocardium")
    return m, Model(m.points, m.tets, surfaces=surfaces, vertex_groups=m.vertex_groups,
                    axis=m.axis)


def log_depth(points: np.ndarray) -> np.ndarray:
    """Analytic Laplace depth of a cylindrical shell: 1 inside (endo) .. 0 outside (epi)."""
    r = np.linalg.norm(points[:, :2], axis=1)
    return np.asarray(np.log(R_OUT / r) / np.log(R_OUT / R_IN))


def cylinder_helix_deg(points: np.ndarray, fibers: np.ndarray) -> np.ndarray:
    """Helix angle of axes about +z: atan2(f·e_z, f·e_θ) with f·e_θ ≥ 0."""
    theta = np.arctan2(points[:, 1], points[:, 0])
    e_theta = np.stack([-np.sin(theta), np.cos(theta), np.zeros_like(theta)], axis=1)
    f = fibers * np.where(np.sum(fibers * e_theta, axis=1) < 0, -1.0, 1.0)[:, None]
    return np.degrees(np.arctan2(f[:, 2], np.sum(f * e_theta, axis=1)))


@pytest.fixture(scope="module")
def cylinder() -> tuple[Model, Model]:
    return cylinder_model()


def test_cylinder_helix_matches_the_analytic_field(cylinder: tuple[Model, Model]) -> None:
    analytic, model = cylinder
    result = rule_fibers(model, apex=model.vertex_groups["bottom"],
                         base=model.vertex_groups["top"])
    assert result.notes == []
    # Unit fibres by construction: round-off of the normalisation (1e-12).
    assert np.allclose(np.linalg.norm(result.fibers, axis=1), 1.0, atol=1e-12)
    exact = log_depth(model.points)
    depth_error = np.abs(result.depth - exact)
    # P1 nodal error with 4 layers through the wall (O(h²), test_laplace): measured 1.1e-4.
    assert depth_error.max() < 5e-4
    helix = cylinder_helix_deg(model.points, result.fibers)
    # By the mesh's mirror symmetry the frame is exact (∇ψ = e_z, ∇φ radial: measured
    # radial fibre component 1e-15), so the helix error is 120° times the depth error.
    assert np.all(np.abs(helix - (-60.0 + 120.0 * exact)) <= 120.0 * depth_error + 1e-6)
    # lv_cylinder's own field is linear in r, the Laplace depth logarithmic: they differ
    # by 120° · |d_log - d_lin| (≤ 5.1° here) plus the discretization above.
    d_lin = 1.0 - analytic.point_data["wall_fraction"]  # 0 endo .. 1 epi
    bound = 120.0 * (np.abs(exact - d_lin) + depth_error) + 1e-6
    assert np.all(axis_angle_deg(result.fibers, analytic.require_fibers()) <= bound)
    assert 5.0 < bound.max() < 5.5


def test_model_axis_serves_when_there_is_no_apex(cylinder: tuple[Model, Model]) -> None:
    _, model = cylinder
    with_apex = rule_fibers(model, apex=model.vertex_groups["bottom"],
                            base=model.vertex_groups["top"])
    from_axis = rule_fibers(model)
    assert from_axis.apicobasal is None and "model axis" in from_axis.notes[0]
    # ψ = z / L exactly (linear, so P1-exact), hence ∇ψ = e_z/L = the axis direction.
    assert np.allclose(from_axis.fibers, with_apex.fibers, atol=1e-12)
    assert with_apex.apicobasal is not None
    z = model.points[:, 2]
    # ψ = z / L is linear, so P1-exact: round-off of the solve (1e-12).
    assert np.allclose(with_apex.apicobasal, z / z.max(), atol=1e-12)


def test_cylinder_field_is_smooth(cylinder: tuple[Model, Model]) -> None:
    _, model = cylinder
    fibers = rule_fibers(model).fibers
    edges = model.tets[:, [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]].reshape(-1, 2)
    a, b = edges[:, 0], edges[:, 1]
    p = model.points
    d_theta = np.abs(np.angle(np.exp(1j * (np.arctan2(p[a, 1], p[a, 0])
                                           - np.arctan2(p[b, 1], p[b, 0])))))
    d_helix = 120.0 * np.abs(log_depth(p[a]) - log_depth(p[b]))
    # Along an edge the analytic field turns by at most the helix change plus the frame's
    # rotation about the axis (triangle inequality for angles); 0.1° covers the depth's
    # discretization (≤ 2 × 120° × 1.1e-4 = 0.03°).
    bound = d_helix + np.degrees(d_theta) + 0.1
    assert np.all(axis_angle_deg(fibers[a], fibers[b]) <= bound)
    # The bound itself is tight enough to mean something: below 60° for every edge.
    assert bound.max() < 60.0


def test_transverse_angle_follows_the_analytic_convention(cylinder: tuple[Model, Model]) -> None:
    _, model = cylinder
    result = rule_fibers(model, helix_endo=45.0, helix_epi=-30.0, transverse=20.0)
    expected = helix_fibers(model.points, 1.0 - result.depth, 45.0, -30.0, transverse=20.0)
    # Same depth, exact frame (see above): the fields agree to round-off.
    assert np.all(axis_angle_deg(result.fibers, expected) < 1e-5)


# -- biventricular slab ---------------------------------------------------------------------

def biventricular_slab(size: float = 4.0) -> Model:
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        occ = gmsh.model.occ
        occ.cut([(3, occ.addCylinder(0, 0, 0, 0, 0, BIV_H, BIV_R))],
                [(3, occ.addCylinder(*LV_C, 0, 0, 0, BIV_H, LV_R)),
                 (3, occ.addCylinder(*RV_C, 0, 0, 0, BIV_H, RV_R))])
        occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMin", size)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.model.mesh.generate(3)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, _, nodes = gmsh.model.mesh.getElements(3, -1)
    finally:
        gmsh.finalize()
    points, tets = compact(tags, coords, nodes[0])
    tris = boundary_triangles(tets)
    c = points[tris].mean(axis=1)
    gap = np.stack([np.abs(np.linalg.norm(c[:, :2], axis=1) - BIV_R),
                    np.abs(np.linalg.norm(c[:, :2] - LV_C, axis=1) - LV_R),
                    np.abs(np.linalg.norm(c[:, :2] - RV_C, axis=1) - RV_R)])
    which = np.argmin(gap, axis=0)
    cap = (np.abs(c[:, 2]) < 1e-6) | (np.abs(c[:, 2] - BIV_H) < 1e-6)
    surfaces = {name: tris[(which == i) & ~cap] for i, name in
                enumerate(("epicardium", "lv_endocardium", "rv_endocardium"))}
    surfaces["base"] = tris[np.abs(c[:, 2] - BIV_H) < 1e-6]
    d_lv = np.linalg.norm(points[:, :2] - LV_C, axis=1) - LV_R
    d_rv = np.linalg.norm(points[:, :2] - RV_C, axis=1) - RV_R
    labels = np.where((d_lv < 5.5) & (d_rv < 5.5), 3, np.where(d_rv < d_lv, 2, 1))
    return Model(points, tets, labels=labels, label_names={1: "LV", 2: "RV", 3: "septum"},
                 surfaces=surfaces, axis=[0.0, 0.0, 1.0],
                 vertex_groups={"bottom": np.flatnonzero(np.abs(points[:, 2]) < 1e-6)})


@pytest.fixture(scope="module")
def biv() -> Model:
    return biventricular_slab()  # 1674 vertices, 6432 tets


def side_wall_vertices(model: Model, surface: str) -> np.ndarray:
    """A surface's vertices off the two cut planes (where the tets are one-sided in z)."""
    idx = np.unique(model.surfaces[surface])
    z = model.points[idx, 2]
    return idx[(z > 1e-6) & (z < BIV_H - 1e-6)]


def helix_about(model: Model, idx: np.ndarray, fibers: np.ndarray, centre: np.ndarray,
                into: float) -> np.ndarray:
    """Helix angle (deg) in the analytic frame e_t = into · (radial from the axis through
    centre), e_c = e_t × e_z, e_l = e_z."""
    radial = np.zeros((len(idx), 3))
    radial[:, :2] = model.points[idx, :2] - centre
    e_t = into * radial / np.linalg.norm(radial, axis=1, keepdims=True)
    e_c = np.cross(e_t, [0.0, 0.0, 1.0])
    f = fibers[idx] * np.where(np.sum(fibers[idx] * e_c, axis=1) < 0, -1.0, 1.0)[:, None]
    return np.degrees(np.arctan2(f[:, 2], np.sum(f * e_c, axis=1)))


@pytest.mark.parametrize("mode", ["paper", "chamber"])
def test_biventricular_surfaces_carry_the_end_helix(biv: Model, mode: str) -> None:
    result = rule_fibers(biv, apex=biv.vertex_groups["bottom"],
                         depth_mode=mode)  # type: ignore[arg-type]
    # Unit fibres by construction: round-off of the normalisation (1e-12).
    assert np.allclose(np.linalg.norm(result.fibers, axis=1), 1.0, atol=1e-12)
    for surface, value in (("epicardium", 0.0), ("lv_endocardium", 1.0),
                           ("rv_endocardium", 0.5)):
        assert np.all(result.depth[np.unique(biv.surfaces[surface])] == value)
    assert result.depth.min() >= 0.0 and result.depth.max() <= 1.0
    # Endocardia: +60° in the frame pointing into their own cavity, the RV's septal part
    # included (the septum's -60° in the LV frame is +60° seen from the RV); epicardium
    # -60° in the frame pointing into the tissue. The frame comes from volume-averaged
    # P1 gradients, first-order accurate at boundary vertices: with 4 mm tets on cavities
    # of radius 8-12 mm they tilt it by up to ~1.3° (measured); 2.5° allows mesh changes.
    checks = (("lv_endocardium", LV_C, -1.0, 60.0), ("rv_endocardium", RV_C, -1.0, 60.0),
              ("epicardium", np.zeros(2), -1.0, -60.0))
    for surface, centre, into, expected in checks:
        idx = side_wall_vertices(biv, surface)
        helix = helix_about(biv, idx, result.fibers, centre, into)
        assert np.abs(helix - expected).max() < 2.5, (surface, mode)
    septal = side_wall_vertices(biv, "rv_endocardium")
    assert {2, 3} <= set(biv.labels[septal].tolist())  # both RV and septum vertices checked


def test_septum_depth_runs_from_rv_to_lv(biv: Model) -> None:
    result = rule_fibers(biv, apex=biv.vertex_groups["bottom"])
    sep = biv.labels == 3
    on_rv = np.isin(np.arange(biv.n_vertices), biv.surfaces["rv_endocardium"])
    on_lv = np.isin(np.arange(biv.n_vertices), biv.surfaces["lv_endocardium"])
    assert np.all(result.relative_depth[sep & on_rv] == 0.0)  # (0.5 - 0.5) / 0.5
    assert np.all(result.relative_depth[sep & on_lv] == 1.0)
    assert np.all(result.relative_depth[(biv.labels == 2) & on_rv] == 1.0)
    assert list(chamber_of_vertices(biv)[[0]]) in (["LV"], ["RV"], ["septum"])


def test_per_chamber_helix_override(biv: Model) -> None:
    result = rule_fibers(biv, apex=biv.vertex_groups["bottom"],
                         chamber_helix={"RV": (30.0, -30.0)})
    idx = side_wall_vertices(biv, "rv_endocardium")
    idx = idx[biv.labels[idx] == 2]
    helix = helix_about(biv, idx, result.fibers, RV_C, -1.0)
    assert np.abs(helix - 30.0).max() < 2.5  # same frame accuracy as above
    lv = side_wall_vertices(biv, "lv_endocardium")
    assert np.abs(helix_about(biv, lv, result.fibers, LV_C, -1.0) - 60.0).max() < 2.5


# -- atria, excluded tissue, undefined frames ---------------------------------------------

def test_ring_rule_circles_the_ring_axis() -> None:
    m, _ = cylinder_model(radial=3, circumferential=16, axial=5)
    grid = m.vertex_groups["inner_grid"]
    labels = np.where(np.isin(np.arange(m.n_vertices), m.vertex_groups["top"]), 6, 4)
    model = Model(m.points + [0.0, 0.0, 3.0], m.tets, labels=labels,
                  label_names={4: "LA", 6: "excluded"},
                  surfaces={"epicardium": m.surfaces["epicardium"],
                            "la_endocardium": m.surfaces["endocardium"]},
                  vertex_groups={"mitral_ring": grid[:, -1]})
    result = rule_fibers(model)
    assert result.notes == []
    theta = np.arctan2(model.points[:, 1], model.points[:, 0])
    e_theta = np.stack([-np.sin(theta), np.cos(theta), np.zeros_like(theta)], axis=1)
    # The ring is a circle about +z: its plane's normal is e_z and its centroid is on the
    # axis, so a × (x - c) is exactly ±e_θ (LA and, by the nearest ring, excluded).
    assert np.all(axis_angle_deg(result.fibers, e_theta) < 1e-6)


def test_ring_rule_without_ring_uses_the_model_axis() -> None:
    m, _ = cylinder_model(radial=3, circumferential=16, axial=5)
    model = Model(m.points, m.tets, labels=np.full(m.n_vertices, 5), label_names={5: "RA"},
                  surfaces={"epicardium": m.surfaces["epicardium"],
                            "ra_endocardium": m.surfaces["endocardium"]}, axis=[0, 0, 1.0])
    result = rule_fibers(model)
    assert any("no ring group" in note for note in result.notes)
    assert np.all(np.abs(result.fibers[:, 2]) < 1e-12)  # circumferential about +z


def test_undefined_frames_take_their_neighbours_axis() -> None:
    sheet = thick_sheet(width=20, height=20, thickness=10, spacing=5)
    p = sheet.points
    centre = np.array([10.0, 5.0, 10.0])
    ring = np.flatnonzero((np.abs(np.linalg.norm(p[:, [0, 2]] - centre[[0, 2]], axis=1)
                                  - 5.0) < 1e-9) & (p[:, 1] == 5.0))
    tris = boundary_triangles(sheet.tets)
    y = p[tris, 1]
    model = Model(p, sheet.tets, labels=np.full(len(p), 4), label_names={4: "LA"},
                  surfaces={"epicardium": tris[(y == 0).all(axis=1)],
                            "la_endocardium": tris[(y == 10).all(axis=1)]},
                  vertex_groups={"mitral_ring": ring})  # a circle in the x-z plane: a = e_y
    result = rule_fibers(model)
    on_axis = np.flatnonzero(np.linalg.norm(p[:, [0, 2]] - centre[[0, 2]], axis=1) < 1e-9)
    assert on_axis.size == 3 and any(f"{on_axis.size} vertices" in n for n in result.notes)
    # Unit fibres by construction: round-off only (allclose's defaults).
    assert np.allclose(np.linalg.norm(result.fibers, axis=1), 1.0)
    # Every defined fibre is ⟂ e_y, so the neighbours' axis average is too.
    assert np.all(np.abs(result.fibers[:, 1]) < 1e-12)


def test_rule_inputs_are_checked(cylinder: tuple[Model, Model]) -> None:
    analytic, model = cylinder
    with pytest.raises(InputError, match="'epicardium'.*the model has: .*endocardium"):
        rule_fibers(analytic)
    with pytest.raises(InputError, match="unknown chamber 'LA'"):
        rule_fibers(model, chamber_helix={"LA": (1.0, 2.0)})
    with pytest.raises(InputError, match="depth_mode"):
        rule_fibers(model, depth_mode="bayer")  # type: ignore[arg-type]
    no_axis = Model(model.points, model.tets, surfaces=model.surfaces)
    with pytest.raises(InputError, match="need an apex"):
        rule_fibers(no_axis)
    with pytest.raises(InputError, match="need a base"):
        rule_fibers(no_axis, apex=[0])
    rv = Model(model.points, model.tets, labels=np.full(model.n_vertices, 2),
               label_names={2: "RV"}, surfaces=model.surfaces, axis=[0, 0, 1.0])
    with pytest.raises(InputError, match="RV rule need the surface 'rv_endocardium'"):
        rule_fibers(rv)


def test_vertices_on_two_depth_surfaces(cylinder: tuple[Model, Model]) -> None:
    _, model = cylinder
    surfaces = dict(model.surfaces)
    surfaces["rv_endocardium"] = model.surfaces["epicardium"][:1]  # shares 3 vertices
    shared = Model(model.points, model.tets, surfaces=surfaces, axis=[0, 0, 1.0])
    with pytest.raises(InputError, match="Dirichlet set 'epicardium'.*'rv_endocardium'"):
        depth_field(shared)
    result = rule_fibers(shared, conflicts="mean")
    assert any("3 vertices lie on surfaces of different depth" in n for n in result.notes)
    # The mean of the conflicting depths (0 and 0.5) on a shared vertex: exact up to round-off
    # (defaults).
    assert np.allclose(result.depth[model.surfaces["epicardium"][0]], 0.25)


def test_built_in_four_chamber_heart() -> None:
    heart = pytest.importorskip("cardiokin.geometry.heart")
    model = heart.four_chamber_heart("A")  # 2.5k vertices, every label and surface
    result = rule_fibers(model)
    assert result.notes == []  # lv_apex, base and both rings are there: no fallback
    # Unit fibres by construction: round-off of the normalisation (1e-12).
    assert np.allclose(np.linalg.norm(result.fibers, axis=1), 1.0, atol=1e-12)
    chamber = chamber_of_vertices(model)
    for surface, tris in model.surfaces.items():
        idx = np.unique(tris)
        assert np.all(result.depth[idx] == DEPTH_VALUES[surface])
        p = model.points[tris]
        normals = np.zeros((model.n_vertices, 3))
        np.add.at(normals, tris.ravel(), np.repeat(np.cross(p[:, 1] - p[:, 0],
                                                            p[:, 2] - p[:, 0]), 3, axis=0))
        n = normals[idx] / np.linalg.norm(normals[idx], axis=1, keepdims=True)
        off = np.abs(np.sum(result.fibers[idx] * n, axis=1))
        # With no transverse angle every fibre lies in the wall's tangent plane, up to
        # the tilt between ∇φ (first-order at boundary vertices) and the vertex normal:
        # measured medians 0.000-0.008 and 90th percentiles ≤ 0.06 (3.4°); the largest
        # values sit on creases (the base rim) where the vertex normal is not defined.
        assert np.median(off) < 0.02 and np.percentile(off, 90) < 0.1, surface
    for region, ring in (("LA", "mitral_ring"), ("RA", "tricuspid_ring")):
        q = model.points[model.vertex_groups[ring]]
        normal = np.linalg.svd(q - q.mean(axis=0))[2][2]
        # The ring rule a × (x - c) is perpendicular to a by construction.
        assert np.abs(result.fibers[chamber == region] @ normal).max() < 1e-12


def test_wall_normals_are_radial_unit_and_across_the_fibres(
        cylinder: tuple[Model, Model]) -> None:
    analytic, bare = cylinder
    model = Model(bare.points, bare.tets, fibers=analytic.require_fibers(),
                  surfaces=bare.surfaces, vertex_groups=bare.vertex_groups, axis=bare.axis)
    normals = wall_normals(model)
    # Unit and ⊥ the fibre by construction: round-off (1e-12).
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)
    assert np.abs(np.sum(normals * model.require_fibers(), axis=1)).max() < 1e-12
    # The depth of a cylindrical shell is radial, and by the mesh's mirror symmetry so is its
    # P1 vertex gradient (measured: 4e-14° off): round-off of the angle (1e-9°).
    radial = model.points * [1.0, 1.0, 0.0]
    assert axis_angle_deg(normals, radial).max() < 1e-9
    # The depth the rule fibres stored is used where the model has it (here the same).
    with_depth = Model(model.points, model.tets, fibers=model.fibers, surfaces=model.surfaces,
                       point_data={"depth": depth_field(model)})
    np.testing.assert_allclose(wall_normals(with_depth), normals, atol=1e-12)


def test_wall_normals_need_fibres_and_a_depth(cylinder: tuple[Model, Model]) -> None:
    _, bare = cylinder
    with pytest.raises(InputError, match="has no fibers"):
        wall_normals(bare)
    lonely = Model(bare.points, bare.tets, fibers=np.tile([0.0, 0.0, 1.0], (bare.n_vertices, 1)))
    with pytest.raises(InputError, match="epicardium"):
        wall_normals(lonely)
