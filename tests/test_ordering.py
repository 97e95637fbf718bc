"""The core's vertex order (reverse Cuthill–McKee, `cardiokin.ordering`) stays inside the
Simulation: every getter and setter speaks the model's numbering, and a reordered run is the
unreordered run up to rounding."""

from __future__ import annotations

import numpy as np
import pytest

from cardiokin import _core
from cardiokin.assembly import build_model, build_supports, build_timing
from cardiokin.bench import shuffled
from cardiokin.errors import MeshError
from cardiokin.geometry import lv_cylinder
from cardiokin.model import Model
from cardiokin.ordering import VertexOrder
from cardiokin.scenario import parse_scenario
from cardiokin.simulation import Simulation

#: The two runs do the same arithmetic with each region's members summed in another order
#: (members are stored by internal index): a few ulps of ~50 mm per operation, compounded
#: over the frames run; 1e-9 mm is far above that and far below any real difference.
ROUNDING_MM = 1e-9


@pytest.fixture(scope="module")
def cylinder() -> Model:
    return shuffled(lv_cylinder(radial=2, circumferential=16, axial=4), seed=3)


def test_the_order_is_a_bijection_its_inverse_undoes(cylinder: Model) -> None:
    o = VertexOrder.of_mesh(cylinder.n_vertices, cylinder.tets)
    assert sorted(o.user_of_internal.tolist()) == list(range(cylinder.n_vertices))
    np.testing.assert_array_equal(o.to_user(o.to_internal(cylinder.points)), cylinder.points)
    np.testing.assert_array_equal(o.user_of_internal[o.renumber(cylinder.tets)], cylinder.tets)
    again = VertexOrder.of_mesh(cylinder.n_vertices, cylinder.tets)
    np.testing.assert_array_equal(again.user_of_internal, o.user_of_internal)


def test_the_order_narrows_a_shuffled_mesh(cylinder: Model) -> None:
    o = VertexOrder.of_mesh(cylinder.n_vertices, cylinder.tets)
    shuffled_width = _core.bandwidth(cylinder.tets)
    ordered_width = _core.bandwidth(o.renumber(cylinder.tets))
    # A random numbering spans nearly all vertices; a band order spans about one ring of
    # the cylinder (circumferential × radial vertices, a few times over): 4× narrower is a
    # loose floor for both.
    assert 4 * ordered_width < shuffled_width


def test_a_vertex_in_no_tet_is_a_mesh_error() -> None:
    with pytest.raises(MeshError, match="vertex 4 belongs to no tetrahedron"):
        VertexOrder.of_mesh(5, np.array([[0, 1, 2, 3]]))


def run_both(model: Model, frames: int, setup: object = None, **kwargs: object) -> float:
    """The worst position or velocity gap (mm, mm/s · 1 s) between the reordered and the
    unreordered run of `frames` frames after `setup(sim)`."""
    sims = [Simulation(model, threads=1, reorder_vertices=r, **kwargs)  # type: ignore[arg-type]
            for r in (True, False)]
    for sim in sims:
        if callable(setup):
            setup(sim)
    worst = 0.0
    for _ in range(frames):
        for sim in sims:
            sim.step()
        worst = max(worst, float(np.abs(sims[0].positions - sims[1].positions).max()),
                    float(np.abs(sims[0].velocities - sims[1].velocities).max()) * 0.01)
    moved = float(np.abs(sims[1].positions - model.points).max())
    assert moved > 0.5, f"the model moved only {moved} mm: the comparison would be trivial"
    return worst


def test_a_reordered_run_is_the_unreordered_run_on_a_shuffled_mesh(cylinder: Model) -> None:
    n = cylinder.n_vertices
    rng = np.random.default_rng(5)
    forces = rng.normal(scale=5.0, size=(n, 3))
    bottom = np.flatnonzero(cylinder.points[:, 2] < 1e-9)

    def setup(sim: Simulation) -> None:
        sim.fix(bottom, "z")
        sim.set_forces(forces)
        # A state to restore from, in user order: rest positions nudged, some velocity.
        sim.restore(0, 0.0, cylinder.points + 0.01 * forces, 0.1 * forces)

    gap = run_both(cylinder, 12, setup, gravity=(0.0, 0.0, -9810.0), damping=0.3,
                   vertex_max_contraction=rng.uniform(0.1, 0.5, n),
                   activation_delay=rng.uniform(0.0, 0.2, n), dt=0.05)
    assert gap <= ROUNDING_MM


@pytest.fixture(scope="module")
def heart(tmp_path_factory: pytest.TempPathFactory) -> tuple[Model, dict[str, object], object]:
    """Four-chamber model A with paced activation, held by its pericardium."""
    s = parse_scenario({"model": {"builtin": "four-chamber", "resolution": "A"},
                        "activation": {"method": "pacing"}})
    model, _ = build_model(s, tmp_path_factory.getbasetemp() / "model-cache")
    _, kwargs, _ = build_timing(model, s)
    return model, kwargs, build_supports(model, s)


def test_a_reordered_run_is_the_unreordered_run_on_the_heart(
        heart: tuple[Model, dict[str, object], object]) -> None:
    model, kwargs, supports = heart
    assert supports is not None  # the pericardium's indices are mapped too
    gap = run_both(model, 25, supports=supports, **kwargs)
    assert gap <= ROUNDING_MM


def test_fixed_vertices_stay_put_in_the_users_numbering(cylinder: Model) -> None:
    sim = Simulation(cylinder, threads=1)
    held = np.arange(0, cylinder.n_vertices, 7)
    sim.fix(held)
    sim.run(0.3)
    np.testing.assert_array_equal(sim.positions[held], cylinder.points[held])
    assert np.abs(sim.positions - cylinder.points).max() > 0.5  # the rest did move
