"""Model construction: validation messages name the offending item; derived quantities."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cardiokin.errors import CardiokinError, InputError, MeshError
from cardiokin.model import DEFAULT_DENSITY, Model
from cardiokin.oracle import boundary_faces, enclosed_volume, lumped_masses
from meshes import block_mesh

UNIT_TET = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])


def block(**kwargs: Any) -> dict[str, Any]:
    """Keyword arguments for a valid 2×1×1 block model (12 vertices, 12 tets)."""
    points, tets = block_mesh(2, 1, 1, spacing=2.0, jitter=0.05, seed=3)
    args: dict[str, Any] = {"points": points, "tets": tets}
    args.update(kwargs)
    return args


def raises(error: type[Exception], *patterns: str, **kwargs: Any) -> str:
    """Build a Model from block(**kwargs), expect `error`, check every pattern is in it."""
    with pytest.raises(error) as info:
        Model(**block(**kwargs))
    message = str(info.value)
    for pattern in patterns:
        assert re.search(pattern, message), f"{pattern!r} not in {message!r}"
    return message


def test_error_hierarchy() -> None:
    assert issubclass(MeshError, InputError)
    assert issubclass(InputError, ValueError)
    assert issubclass(InputError, CardiokinError)


def test_valid_block_defaults() -> None:
    args = block()
    model = Model(**args)
    assert model.n_vertices == 12 and model.n_tets == 12
    assert model.points.dtype == np.float64 and model.tets.dtype == np.int64
    assert model.fibers is None
    np.testing.assert_array_equal(model.labels, np.zeros(12, dtype=np.int64))
    assert model.labels.dtype == np.int64
    assert model.label_names == {0: "myocardium"}
    assert model.density == DEFAULT_DENSITY
    assert model.surfaces == {} and model.vertex_groups == {} and model.point_data == {}
    assert model.axis is None and model.name == ""
    assert np.all(model.tet_volumes() > 0)
    # A 2 × 1 × 1 block of 2 mm cubes is 16 mm³; the vertex jitter (5 % of the spacing) moves it by
    # a few percent at most (16.02 here), so 10 % checks the volume without fixing the jitter.
    assert model.total_volume() == pytest.approx(16.0, rel=0.1)
    assert "12 vertices" in repr(model)


def test_inputs_are_copied() -> None:
    args = block(labels=np.zeros(12, dtype=np.int32))
    model = Model(**args)
    args["points"][0, 0] = 99.0
    args["labels"][0] = 5
    assert model.points[0, 0] != 99.0
    assert model.labels[0] == 0


def test_masses_lumped_from_tet_volumes() -> None:
    args = block(density=2e-3)
    model = Model(**args)
    expected = lumped_masses(args["points"], args["tets"], 2e-3)
    # The same lumped masses computed twice: bit-identical in practice, 1e-13 relative for the
    # sum's order.
    np.testing.assert_allclose(model.masses, expected, rtol=1e-13)
    assert model.masses.sum() == pytest.approx(2e-3 * model.total_volume(), rel=1e-13)


def test_masses_of_single_tet() -> None:
    model = Model(UNIT_TET, [[0, 1, 2, 3]], density=6.0)
    # A unit tet's mass split four ways: round-off only (assert_allclose's default rtol 1e-7).
    np.testing.assert_allclose(model.masses, np.full(4, 6.0 / 6 / 4))


def test_given_masses_are_kept() -> None:
    model = Model(**block(masses=np.arange(1, 13)))
    np.testing.assert_array_equal(model.masses, np.arange(1, 13, dtype=float))


def test_fibers_are_normalised() -> None:
    fibers = np.tile([3.0, 0.0, 4.0], (12, 1))
    model = Model(**block(fibers=fibers))
    assert model.fibers is not None
    # (3, 0, 4) / 5 and (0, 2, 0) / 2: one rounding each (default rtol 1e-7).
    np.testing.assert_allclose(model.fibers, np.tile([0.6, 0.0, 0.8], (12, 1)))


def test_with_fibers_returns_copy() -> None:
    model = Model(**block(name="b", labels=np.arange(12) % 2, label_names={0: "a", 1: "b"}))
    other = model.with_fibers(np.tile([0.0, 2.0, 0.0], (12, 1)))
    assert model.fibers is None
    assert other.fibers is not None
    np.testing.assert_allclose(other.fibers[:, 1], 1.0)
    np.testing.assert_array_equal(other.labels, model.labels)
    np.testing.assert_array_equal(other.masses, model.masses)
    assert other.name == "b" and other.label_names == {0: "a", 1: "b"}
    assert other.points is not model.points


def test_require_fibers() -> None:
    with pytest.raises(InputError, match="no fibers.*with_fibers"):
        Model(**block(name="lv")).require_fibers()
    fibers = np.tile([1.0, 0, 0], (12, 1))
    np.testing.assert_array_equal(Model(**block(fibers=fibers)).require_fibers(), fibers)


def test_optional_parts_are_stored() -> None:
    model = Model(**block(surfaces={"top": [[0, 1, 2]]}, vertex_groups={"base": [[0, 1]]},
                          point_data={"t": np.linspace(0, 1, 12), "v": np.ones((12, 3))},
                          axis=[0, 0, 2], name="blk"))
    assert model.surfaces["top"].dtype == np.int64
    assert model.vertex_groups["base"].shape == (1, 2)
    assert model.point_data["v"].shape == (12, 3)
    np.testing.assert_array_equal(model.axis, [0.0, 0.0, 1.0])


def test_empty_surface_is_allowed() -> None:
    assert Model(**block(surfaces={"none": []})).surfaces["none"].shape == (0, 3)


# ------------------------------------------------------------------ point errors
def test_points_wrong_shape() -> None:
    raises(MeshError, r"points", r"\(n, 3\)", r"\(12, 2\)", points=np.zeros((12, 2)))


def test_points_non_numeric() -> None:
    raises(MeshError, r"points must be numeric", points=np.full((12, 3), "a"))


def test_points_ragged() -> None:
    raises(MeshError, r"points", points=[[0, 0, 0], [1, 0]])


def test_points_empty() -> None:
    raises(MeshError, r"points is empty", points=np.zeros((0, 3)), tets=np.zeros((0, 4), int))


def test_points_non_finite_names_vertex() -> None:
    points = block()["points"].copy()
    points[7, 1] = np.nan
    points[9, 0] = np.inf
    raises(MeshError, r"vertex 7 is not finite", r"2 non-finite", points=points)


# -------------------------------------------------------------------- tet errors
def test_tets_wrong_shape() -> None:
    raises(MeshError, r"tets", r"\(m, 4\)", r"\(12, 3\)", tets=block()["tets"][:, :3])


def test_tets_float_refused() -> None:
    raises(MeshError, r"tets must hold integers", r"float64",
           tets=block()["tets"].astype(float))


def test_tets_empty() -> None:
    raises(MeshError, r"tets is empty", tets=np.zeros((0, 4), dtype=int))


@pytest.mark.parametrize("value", [12, -1])
def test_tet_index_out_of_range_names_tet(value: int) -> None:
    tets = block()["tets"].copy()
    tets[5, 2] = value
    raises(MeshError, r"tet 5 references vertex " + str(value), r"only 12 vertices",
           r"0\.\.11", tets=tets)


def test_tet_repeated_vertex_names_tet() -> None:
    tets = block()["tets"].copy()
    tets[4, 3] = tets[4, 0]
    raises(MeshError, r"tet 4 repeats a vertex", tets=tets)


def test_inverted_tet_names_tet_and_volume() -> None:
    tets = block()["tets"].copy()
    tets[6, [2, 3]] = tets[6, [3, 2]]
    raises(MeshError, r"tet 6 is inverted", r"signed volume -\d", r"1 bad tets", tets=tets)


def test_zero_volume_tet_names_tet_and_threshold() -> None:
    points = np.vstack([UNIT_TET, [[0.3, 0.3, 0.0]]])  # vertex 4 lies in the z = 0 face
    tets = [[0, 1, 2, 3], [0, 1, 2, 4]]
    with pytest.raises(MeshError, match=r"tet 1 is degenerate.*1e-09 × \(longest edge"):
        Model(points, tets)


def test_nearly_flat_tet_is_degenerate() -> None:
    points = np.vstack([UNIT_TET, [[0.3, 0.3, 1e-10]]])
    with pytest.raises(MeshError, match=r"tet 1 is degenerate"):
        Model(points, [[0, 1, 2, 3], [0, 1, 2, 4]])


def test_unreferenced_vertices_first_index_and_count() -> None:
    points = np.vstack([block()["points"], [[9.0, 9, 9], [8.0, 8, 8]]])
    raises(MeshError, r"2 vertices are not referenced", r"first: vertex 12", points=points)


# ------------------------------------------------------------------ fibre errors
def test_fibers_wrong_length() -> None:
    raises(InputError, r"fibers", r"\(12, 3\)", r"\(11, 3\)", fibers=np.ones((11, 3)))


def test_zero_fiber_names_vertex() -> None:
    fibers = np.ones((12, 3))
    fibers[3] = 0.0
    raises(InputError, r"fibers: vertex 3 has zero length", fibers=fibers)


def test_non_finite_fiber_names_vertex() -> None:
    fibers = np.ones((12, 3))
    fibers[8, 2] = np.nan
    raises(InputError, r"fibers: vertex 8 is not finite", fibers=fibers)


# ---------------------------------------------------------- labels, masses, etc.
def test_labels_wrong_length() -> None:
    raises(InputError, r"labels", r"\(12,\)", r"\(13,\)", labels=np.zeros(13, dtype=int))


def test_labels_must_be_integers() -> None:
    raises(InputError, r"labels must hold integers", labels=np.zeros(12))


def test_unknown_labels_are_fine() -> None:
    model = Model(**block(labels=np.full(12, 7), label_names={0: "lv"}))
    assert model.labels[0] == 7


@pytest.mark.parametrize("names, pattern", [({"a": "lv"}, r"key 'a' is not an integer"),
                                            ({1: 2}, r"label_names\[1\] must be a str"),
                                            ([1, 2], r"label_names must be a dict")])
def test_bad_label_names(names: Any, pattern: str) -> None:
    raises(InputError, pattern, label_names=names)


def test_masses_wrong_length() -> None:
    raises(InputError, r"masses", r"\(12,\)", r"\(3,\)", masses=np.ones(3))


@pytest.mark.parametrize("value", [0.0, -1.0, np.nan, np.inf, 1e-310])  # 1e-310: subnormal
def test_bad_mass_names_vertex(value: float) -> None:
    masses = np.ones(12)
    masses[10] = value
    raises(InputError, r"masses: vertex 10 has mass", r"positive and finite", masses=masses)


@pytest.mark.parametrize("value", [0.0, -1e-3, np.nan, np.inf])
def test_bad_density(value: float) -> None:
    raises(InputError, r"density must be positive and finite", density=value)


def test_density_beyond_the_float_range_is_refused() -> None:
    raises(InputError, r"density 10{309} is beyond the floating-point range", density=10**309)


def test_density_whose_masses_overflow_is_refused() -> None:
    # Finite, but density times a tet's volume is not: the lumped masses would be infinite.
    raises(InputError, r"gives vertex \d+ an infinite mass", r"the masses overflow", density=1e308)


@pytest.mark.parametrize("density", [5e-324, 1e-310])
def test_density_whose_masses_underflow_is_refused(density: float) -> None:
    # Positive, but density times a tet's volume rounds to 0 (a fuzz find: 5e-324, the
    # smallest subnormal) or to a subnormal mass, whose weight sums overflow in the core
    # (1e-310 made the first frame leave the finite range).
    raises(InputError, r"gives vertex \d+ no mass", r"the masses underflow", density=density)


@pytest.mark.parametrize("value", ["1e-3", None, True])
def test_density_must_be_number(value: Any) -> None:
    raises(InputError, r"density must be a number", density=value)


def test_surface_out_of_range_names_triangle() -> None:
    raises(MeshError, r"surfaces\['epi'\]: triangle 1 references vertex 40",
           surfaces={"epi": [[0, 1, 2], [3, 4, 40]]})


def test_surface_wrong_shape() -> None:
    raises(MeshError, r"surfaces\['epi'\]", r"\(k, 3\)", r"\(2, 4\)",
           surfaces={"epi": [[0, 1, 2, 3], [3, 4, 5, 6]]})


def test_surface_repeated_vertex() -> None:
    raises(MeshError, r"surfaces\['epi'\]: triangle 0 repeats", surfaces={"epi": [[0, 1, 1]]})


def test_surface_key_must_be_str() -> None:
    raises(InputError, r"surfaces: key 3 is not a str", surfaces={3: [[0, 1, 2]]})


def test_vertex_group_out_of_range_names_entry() -> None:
    raises(InputError, r"vertex_groups\['apex'\]: entry 2 references vertex -4",
           vertex_groups={"apex": [0, 1, -4]})


def test_vertex_group_float_refused() -> None:
    raises(InputError, r"vertex_groups\['apex'\] must hold integers",
           vertex_groups={"apex": [0.5]})


def test_point_data_leading_dimension() -> None:
    raises(InputError, r"point_data\['t'\]", r"n_vertices = 12", r"\(11, 2\)",
           point_data={"t": np.zeros((11, 2))})


def test_point_data_scalar_refused() -> None:
    raises(InputError, r"point_data\['t'\]", point_data={"t": 1.0})


@pytest.mark.parametrize("axis, pattern", [([0, 0, 0], r"axis must be a finite non-zero"),
                                           ([0, 1], r"axis must have shape \(3,\)"),
                                           ([np.nan, 0, 1], r"axis must be a finite")])
def test_bad_axis(axis: Any, pattern: str) -> None:
    raises(InputError, pattern, axis=axis)


def test_name_must_be_str() -> None:
    raises(InputError, r"name must be a str", name=3)


# ----------------------------------------------------------- boundary triangles
def test_boundary_of_single_tet_is_outward() -> None:
    tris = Model(UNIT_TET, [[0, 1, 2, 3]]).boundary_triangles()
    np.testing.assert_array_equal(tris, [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])
    centre = UNIT_TET.mean(axis=0)
    for tri in tris:
        a, b, c = UNIT_TET[tri]
        assert np.dot(np.cross(b - a, c - a), a - centre) > 0


def check_closed_outward_surface(points: np.ndarray, tris: np.ndarray, volume: float) -> None:
    # Closed and consistently oriented: every directed edge appears once, its reverse once.
    directed = {(int(t[i]), int(t[(i + 1) % 3])) for t in tris for i in range(3)}
    assert len(directed) == 3 * len(tris)
    assert all((b, a) in directed for a, b in directed)
    # Outward: the divergence theorem gives the (positive) tissue volume.
    assert enclosed_volume(points, tris) == pytest.approx(volume, rel=1e-12)


def test_boundary_of_block_is_closed_and_outward() -> None:
    args = block()
    model = Model(**args)
    tris = model.boundary_triangles()
    assert tris.dtype == np.int64 and tris.shape == (4 * (2 + 1 + 2), 3)
    np.testing.assert_array_equal(tris, boundary_faces(args["tets"]))
    check_closed_outward_surface(model.points, tris, model.total_volume())


@settings(max_examples=20, deadline=None)
@given(st.integers(1, 3), st.integers(1, 3), st.integers(1, 3), st.integers(0, 10_000))
def test_boundary_property(nx: int, ny: int, nz: int, seed: int) -> None:
    points, tets = block_mesh(nx, ny, nz, jitter=0.1, seed=seed)
    model = Model(points, tets)
    tris = model.boundary_triangles()
    assert len(tris) == 4 * (nx * ny + ny * nz + nx * nz)
    check_closed_outward_surface(points, tris, model.total_volume())
