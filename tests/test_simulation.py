"""The Simulation driver: recording, contraction timing, parameter checks, constraints,
external forces, failure handling and the parameter record (run.json).

Small meshes only (a 240-vertex cylinder, a 72-vertex sheet): these are API tests, the
paper's numbers are in test_paper_claims.py.
"""

from __future__ import annotations

import inspect
import json
import math
from typing import Any

import numpy as np
import pytest

from cardiokin import _core
from cardiokin.curves import ContractionCurve
from cardiokin.errors import InputError, SimulationError
from cardiokin.geometry import lv_cylinder, thick_sheet
from cardiokin.model import Model
from cardiokin.params import DEFAULT_DAMPING
from cardiokin.simulation import Recording, Simulation

SMALL = {"radial": 3, "circumferential": 16, "axial": 5}

#: Float64 round-off of a rigid shape matching at the ~100 mm scale of these meshes is
#: ~1e-14 mm per frame; 1e-9 mm leaves five orders of magnitude for accumulation over tens
#: of frames while staying far below every displacement the tests look at (>= 0.1 mm).
POSITION_TOL = 1e-9

#: Piecewise-linear curves have slopes <= 4 per unit phase; phases computed by different
#: but equivalent float expressions ((t - tau) mod T / T) differ by a few ulp, so the
#: contraction values agree to ~1e-15. 1e-12 is a safe margin that still catches any
#: wrong shift (a delay error of 1 ms changes c by up to 4e-3).
CURVE_TOL = 1e-12


@pytest.fixture(scope="module")
def cylinder() -> Model:
    return lv_cylinder(**SMALL)


@pytest.fixture(scope="module")
def sheet() -> Model:
    return thick_sheet(spacing=20.0)


@pytest.fixture(scope="module")
def layered(cylinder: Model) -> Model:
    """The small cylinder with labels 0, 1, 2 for its three radial layers (by depth)."""
    depth = cylinder.point_data["wall_fraction"]
    labels = np.rint(2 * depth).astype(np.int64)
    return Model(cylinder.points, cylinder.tets, fibers=cylinder.fibers, labels=labels,
                 label_names={0: "endo", 1: "mid", 2: "epi"}, surfaces=cylinder.surfaces,
                 vertex_groups=cylinder.vertex_groups, point_data=cylinder.point_data,
                 axis=cylinder.axis)


def constant(value: float) -> ContractionCurve:
    return ContractionCurve.piecewise_linear([0.0, 1.0], [value, value])


# -- recording ---------------------------------------------------------------------------

def test_run_records_t0_and_every_frame(cylinder: Model) -> None:
    sim = Simulation(cylinder, dt=0.1, cycle=1.0, threads=1)
    sim.add_measure("x00", lambda x: float(x[0, 0]))
    sim.add_measure("spread", lambda x: float(np.ptp(x[:, 2])))
    calls: list[tuple[int, int]] = []
    rec = sim.run(1.0, keep_positions=True, progress=lambda d, t: calls.append((d, t)))

    assert isinstance(rec, Recording)
    assert len(rec.times) == 11 and len(rec.positions) == 11 and len(rec.step_seconds) == 10
    assert rec.times[0] == 0.0
    # Times are accumulated by repeated += 0.1: a few ulp of drift over 10 frames.
    np.testing.assert_allclose(rec.times, 0.1 * np.arange(11), rtol=0, atol=1e-12)
    assert calls == [(k, 10) for k in range(1, 11)]
    assert sim.frame == 10
    # t = 0 is the rest shape, untouched.
    np.testing.assert_array_equal(rec.positions[0], cylinder.points)
    for name in ("x00", "spread"):
        assert len(rec.measures[name]) == 11
    for k, x in enumerate(rec.positions):
        # The recorded measure is the measure of the recorded shape (same function, same
        # array), so exact equality.
        assert rec.measures["x00"][k] == float(x[0, 0])
        assert rec.measures["spread"][k] == float(np.ptp(x[:, 2]))
    # The kept positions are snapshots, not views of the live state: mid-beat (c = 1 at
    # t = 0.5) differs from the rest shape and from the end of the beat.
    assert np.abs(rec.positions[5] - rec.positions[0]).max() > 0.1
    np.testing.assert_array_equal(rec.positions[-1], sim.positions)
    np.testing.assert_array_equal(rec.measure("x00"), np.asarray(rec.measures["x00"]))


def test_run_without_keep_positions_and_partial_cycles(cylinder: Model) -> None:
    sim = Simulation(cylinder, dt=0.1, threads=1)
    sim.add_measure("z", lambda x: float(x[:, 2].mean()))
    calls: list[tuple[int, int]] = []
    rec = sim.run(0.5, progress=lambda d, t: calls.append((d, t)))
    assert rec.positions == []
    assert len(rec.times) == 6 and len(rec.measures["z"]) == 6
    assert calls == [(k, 5) for k in range(1, 6)]
    # A second run continues from where the first stopped, starting with that frame.
    rec2 = sim.run(0.5)
    assert rec2.times[0] == pytest.approx(rec.times[-1], abs=1e-15)
    assert rec2.measures["z"][0] == rec.measures["z"][-1]
    assert sim.frame == 10


def test_on_frame_sees_every_recorded_state(cylinder: Model) -> None:
    sim = Simulation(cylinder, dt=0.25, threads=1)
    seen: list[tuple[int, float]] = []
    rec = sim.run(1.0, on_frame=lambda s: seen.append((s.frame, s.time)))
    assert [f for f, _ in seen] == [0, 1, 2, 3, 4]
    assert [t for _, t in seen] == rec.times


def test_step_is_the_core_step_at_the_end_of_the_frame(cylinder: Model) -> None:
    """step() passes c(t + h) and every parameter to the core unchanged (bit-identical)."""
    curve = ContractionCurve.smooth([0.0, 0.3, 0.6, 1.0], [0.0, 0.8, 0.4, 0.0])
    kwargs: dict[str, Any] = {"max_contraction": 0.3, "stiffness_iterations": 3, "dt": 0.05,
                              "damping": 0.5, "gravity": (0.0, -100.0, 50.0),
                              "volume_preservation": False, "weights": "isotropic"}
    # Unreordered: the reordered core sums in another order (tests/test_ordering.py).
    sim = Simulation(cylinder, curve=curve, threads=1, reorder_vertices=False, **kwargs)
    core = _core.Solver(cylinder.points, cylinder.tets, cylinder.fibers, cylinder.masses,
                        "isotropic", 1)
    t = 0.0
    for _ in range(4):
        sim.step()
        t += 0.05  # accumulated like Simulation.time, so the phases are bit-identical
        c = curve(np.full(cylinder.n_vertices, (t % 1.0) / 1.0))
        core.step(c, 0.3, 3, 0.05, 0.5, (0.0, -100.0, 50.0), False)
        np.testing.assert_array_equal(sim.positions, np.asarray(core.positions))
        np.testing.assert_array_equal(sim.velocities, np.asarray(core.velocities))
    # Four additions of 0.05: a few ulps of 0.2.
    assert sim.time == pytest.approx(0.2, abs=1e-15)


# -- contraction timing ------------------------------------------------------------------

def test_contraction_at_follows_the_curve_over_the_cycle(cylinder: Model) -> None:
    curve = ContractionCurve.paper_fig5a()
    sim = Simulation(cylinder, curve=curve, cycle=2.0, dt=0.01)
    for t in (0.0, 0.3, 0.75, 1.0, 1.2, 2.7, 5.1, -0.4):
        c = sim.contraction_at(t)
        assert c.shape == (cylinder.n_vertices,)
        expected = float(curve((t % 2.0) / 2.0))
        np.testing.assert_allclose(c, expected, rtol=0, atol=CURVE_TOL)
    # Spot values of Fig. 5A over a 2 s cycle: rest, half way up, plateau, half way down.
    for t, value in ((0.25, 0.0), (0.75, 0.5), (1.2, 1.0), (1.75, 0.5)):
        np.testing.assert_allclose(sim.contraction_at(t), value, rtol=0, atol=CURVE_TOL)


def test_per_label_curves(layered: Model) -> None:
    ramp = ContractionCurve.piecewise_linear([0.0, 1.0], [0.0, 1.0])
    default = ContractionCurve.paper_fig5a()
    sim = Simulation(layered, curve=default, curves={1: constant(0.25), 2: ramp})
    labels = layered.labels
    assert set(np.unique(labels)) == {0, 1, 2}
    for t in (0.1, 0.4, 0.6, 0.9):
        c = sim.contraction_at(t)
        np.testing.assert_allclose(c[labels == 0], float(default(t)), rtol=0, atol=CURVE_TOL)
        np.testing.assert_allclose(c[labels == 1], 0.25, rtol=0, atol=CURVE_TOL)
        np.testing.assert_allclose(c[labels == 2], t, rtol=0, atol=CURVE_TOL)


def test_excluded_labels_never_contract(layered: Model) -> None:
    always = constant(1.0)
    sim = Simulation(layered, curve=always, curves={2: always}, excluded_labels=(0, 2),
                     activation_delay=np.linspace(0.0, 0.7, layered.n_vertices))
    labels = layered.labels
    for t in np.linspace(-1.0, 3.0, 17):
        c = sim.contraction_at(float(t))
        assert np.all(c[labels == 0] == 0.0)
        assert np.all(c[labels == 2] == 0.0)
        assert np.all(c[labels == 1] == 1.0)


def test_excluding_every_label_keeps_the_rest_shape(layered: Model) -> None:
    """Excluding every label makes the beat a no-op: the shape stays the rest shape."""
    sim = Simulation(layered, curve=constant(1.0), excluded_labels=(0, 1, 2), dt=0.1)
    sim.run(0.5)
    np.testing.assert_allclose(sim.positions, layered.points, rtol=0, atol=POSITION_TOL)


def test_activation_delay_shifts_the_curve(layered: Model) -> None:
    """c_i(t) = curve_i(((t - tau_i) mod T) / T), per-label curves included."""
    rng = np.random.default_rng(7)
    n = layered.n_vertices
    tau = rng.uniform(-1.5, 2.5, n)
    cycle = 0.8
    default = ContractionCurve.paper_fig5a()
    label_curve = ContractionCurve.smooth([0.0, 0.2, 0.7, 1.0], [0.1, 0.9, 0.3, 0.0])
    sim = Simulation(layered, curve=default, curves={2: label_curve}, activation_delay=tau,
                     cycle=cycle)
    plain = Simulation(layered, curve=default, curves={2: label_curve}, cycle=cycle)
    epi = layered.labels == 2
    for t in (0.0, 0.13, 0.5, 0.77, 1.9):
        phase = np.mod(t - tau, cycle) / cycle
        expected = np.where(epi, label_curve(phase), default(phase))
        c = sim.contraction_at(t)
        np.testing.assert_allclose(c, expected, rtol=0, atol=CURVE_TOL)
        # Same thing seen from the undelayed model: vertex i at t is vertex i at t - tau_i.
        for i in (0, n // 3, n - 1):
            np.testing.assert_allclose(c[i], plain.contraction_at(t - tau[i])[i], rtol=0,
                                       atol=CURVE_TOL)
    # A delay of whole cycles is no delay.
    whole = Simulation(layered, curve=default, activation_delay=np.full(n, 2 * cycle),
                       cycle=cycle)
    base = Simulation(layered, curve=default, cycle=cycle)
    for t in (0.1, 0.3, 0.55):
        np.testing.assert_allclose(whole.contraction_at(t), base.contraction_at(t), rtol=0,
                                   atol=CURVE_TOL)


def test_delayed_vertices_start_later(cylinder: Model) -> None:
    """With half the vertices delayed by half a beat, they are at rest while the others
    are at the plateau, and the other way round half a beat later."""
    n = cylinder.n_vertices
    tau = np.where(np.arange(n) % 2 == 0, 0.0, 0.5)
    sim = Simulation(cylinder, activation_delay=tau)
    c = sim.contraction_at(0.6)  # phase 0.6 (plateau) and 0.1 (rest)
    assert np.all(c[::2] == 1.0) and np.all(c[1::2] == 0.0)
    c = sim.contraction_at(1.1)  # phase 0.1 and 0.6
    assert np.all(c[::2] == 0.0) and np.all(c[1::2] == 1.0)


# -- parameter checks --------------------------------------------------------------------

BAD_PARAMETERS = [
    ({"dt": -0.01}, "dt"),
    ({"dt": 0.0}, "dt"),
    ({"dt": math.nan}, "dt"),
    ({"dt": math.inf}, "dt"),
    ({"dt": 2.0, "cycle": 1.0}, "dt"),
    ({"cycle": 0.0}, "cycle"),
    ({"cycle": -1.0}, "cycle"),
    ({"max_contraction": 1.0}, "max_contraction"),
    ({"max_contraction": 1.5}, "max_contraction"),
    ({"max_contraction": -0.1}, "max_contraction"),
    ({"max_contraction": math.nan}, "max_contraction"),
    ({"stiffness_iterations": 0}, "stiffness_iterations"),
    ({"stiffness_iterations": -3}, "stiffness_iterations"),
    ({"stiffness_iterations": 2.5}, "stiffness_iterations"),
    ({"damping": -0.1}, "damping"),
    ({"damping": 1.5}, "damping"),
    ({"damping": math.nan}, "damping"),
    ({"weights": "fibrous"}, "weights"),
    ({"excluded_labels": np.array(0.0)}, "excluded_labels"),  # a 0-d array (a fuzz find)
    ({"excluded_labels": "1"}, "excluded_labels"),
]


@pytest.mark.parametrize(("kwargs", "name"), BAD_PARAMETERS,
                         ids=[f"{k}" for k, _ in BAD_PARAMETERS])
def test_bad_parameters_raise_input_error_naming_them(cylinder: Model, kwargs: dict[str, Any],
                                                      name: str) -> None:
    with pytest.raises(InputError, match=name):
        Simulation(cylinder, **kwargs)


@pytest.mark.parametrize("delay", [np.zeros(239), np.zeros(241), np.zeros((240, 1)),
                                   np.zeros(0)], ids=["short", "long", "2d", "empty"])
def test_activation_delay_of_wrong_length(cylinder: Model, delay: np.ndarray) -> None:
    assert cylinder.n_vertices == 240
    with pytest.raises(InputError, match="activation_delay"):
        Simulation(cylinder, activation_delay=delay)


def test_activation_delay_not_finite(cylinder: Model) -> None:
    tau = np.zeros(cylinder.n_vertices)
    tau[17] = np.nan
    with pytest.raises(InputError, match=r"activation_delay of vertex 17"):
        Simulation(cylinder, activation_delay=tau)


def test_model_without_fibers(cylinder: Model) -> None:
    bare = Model(cylinder.points, cylinder.tets)
    with pytest.raises(InputError, match="fibers"):
        Simulation(bare)


def test_limits_are_accepted(cylinder: Model) -> None:
    """The closed ends of the ranges are valid: A^mc = 0, damping 0 and 1, M = 1, dt = T."""
    for kwargs in ({"max_contraction": 0.0}, {"damping": 0.0}, {"damping": 1.0},
                   {"stiffness_iterations": 1}, {"dt": 1.0, "cycle": 1.0},
                   {"max_contraction": 0.999}):
        sim = Simulation(cylinder, **kwargs)
        sim.step()
        assert np.isfinite(sim.positions).all()


def test_negative_threads_is_an_input_error(cylinder: Model) -> None:
    with pytest.raises(InputError, match="threads"):
        Simulation(cylinder, threads=-1)


def test_non_finite_gravity_is_an_input_error(cylinder: Model) -> None:
    """Refused at construction, not at the first step (as a SimulationError)."""
    with pytest.raises(InputError, match="gravity"):
        Simulation(cylinder, gravity=(0.0, 0.0, math.nan))


# -- fixed vertices, gravity and forces --------------------------------------------------

def hanging(model: Model, **kwargs: Any) -> Simulation:
    """The Fig. 3 set-up: gravity along -z, no activation, M = 3, h = 5 ms."""
    args: dict[str, Any] = {"max_contraction": 0.0, "dt": 0.005, "cycle": 1.0,
                            "stiffness_iterations": 3, "gravity": (0.0, 0.0, -9800.0),
                            "volume_preservation": False, "threads": 1}
    args.update(kwargs)
    return Simulation(model, **args)


def test_fix_holds_vertices_under_gravity(sheet: Model) -> None:
    sim = hanging(sheet)
    top = sheet.vertex_groups["top_band"]
    sim.fix(top)
    for _ in range(40):
        sim.step()
    x, v = sim.positions, sim.velocities
    # A fixed axis is copied, never integrated: exact.
    np.testing.assert_array_equal(x[top], sheet.points[top])
    np.testing.assert_array_equal(v[top], 0.0)
    free = np.setdiff1d(np.arange(sheet.n_vertices), top)
    sag = sheet.points[free, 2] - x[free, 2]
    assert sag.min() > 0.0  # every free vertex hangs lower than at rest
    bottom = sheet.vertex_groups["bottom"]
    assert (sheet.points[bottom, 2] - x[bottom, 2]).min() > 0.1  # a visible sag (mm)
    assert np.isfinite(x).all()


def test_fix_single_axis(sheet: Model) -> None:
    """Holding z only: a sideways force moves the vertex in x, z stays exactly."""
    sim = hanging(sheet, gravity=(0.0, 0.0, 0.0))
    held = sheet.vertex_groups["bottom"]
    sim.fix(held, axes="z")
    forces = np.zeros((sheet.n_vertices, 3))
    forces[held, 0] = 50.0  # µN along +x
    forces[held, 2] = -50.0  # µN along -z, resisted by the fixed axis
    sim.set_forces(forces)
    for _ in range(10):
        sim.step()
    x = sim.positions
    np.testing.assert_array_equal(x[held, 2], sheet.points[held, 2])
    np.testing.assert_array_equal(sim.velocities[held, 2], 0.0)
    assert (x[held, 0] - sheet.points[held, 0]).min() > 1e-3


def test_fix_rejects_unknown_axes(sheet: Model) -> None:
    sim = hanging(sheet)
    with pytest.raises(InputError, match="axes"):
        sim.fix([0, 1], axes="xw")


def test_fix_rejects_out_of_range_vertices(sheet: Model) -> None:
    sim = hanging(sheet)
    with pytest.raises(InputError, match="vert"):
        sim.fix([0, sheet.n_vertices])
    with pytest.raises(InputError, match="vert"):
        sim.fix([-1])  # not NumPy's "last vertex"


@pytest.mark.parametrize("damping", [1.0, 0.0])
def test_free_fall_is_equation_8(sheet: Model, damping: float) -> None:
    """A free rest shape under gravity stays rigid and falls as eq. 8 says.

    The goal of a translated rest shape is the shape itself (g = x), so
    v' = (1 - zeta) v + h gravity: zeta = 1 moves h^2 g every frame, zeta = 0 is
    semi-implicit Euler, x_n = x_0 + h^2 g n (n + 1) / 2.
    """
    h, g, frames = 0.005, -9800.0, 20
    sim = hanging(sheet, damping=damping, volume_preservation=True)
    for _ in range(frames):
        sim.step()
    k = frames if damping == 1.0 else frames * (frames + 1) / 2
    expected = sheet.points + np.array([0.0, 0.0, h * h * g * k])
    np.testing.assert_allclose(sim.positions, expected, rtol=0, atol=POSITION_TOL)
    v_expected = h * g * (1 if damping == 1.0 else frames)
    # Velocities are (x' - x) / h: the position tolerance divided by h.
    np.testing.assert_allclose(sim.velocities[:, 2], v_expected, rtol=0, atol=POSITION_TOL / h)


def test_set_forces_accelerates_by_f_over_m(sheet: Model) -> None:
    """A uniform force density f_i = m_i a is gravity in disguise: the same free fall."""
    a = np.array([30.0, -20.0, 10.0])  # mm/s²
    with_forces = hanging(sheet, gravity=(0.0, 0.0, 0.0))
    with_forces.set_forces(sheet.masses[:, None] * a[None, :])
    with_gravity = hanging(sheet, gravity=tuple(a))
    for _ in range(5):
        with_forces.step()
        with_gravity.step()
    # f / m re-divides what was multiplied: equal up to one rounding of the acceleration.
    np.testing.assert_allclose(with_forces.positions, with_gravity.positions, rtol=0,
                               atol=POSITION_TOL)
    assert np.abs(with_forces.positions - sheet.points).max() > 1e-4


@pytest.mark.parametrize("shape", [(72, 2), (71, 3), (73, 3), (0, 3)])
def test_set_forces_bad_shape(sheet: Model, shape: tuple[int, int]) -> None:
    sim = hanging(sheet)
    with pytest.raises(InputError, match="forces"):
        sim.set_forces(np.zeros(shape))


@pytest.mark.parametrize("shape", [(216,), (72, 3, 1)])
def test_set_forces_wrong_dimensions(sheet: Model, shape: tuple[int, ...]) -> None:
    sim = hanging(sheet)
    with pytest.raises(InputError, match="forces"):
        sim.set_forces(np.zeros(shape))


def test_set_forces_not_finite(sheet: Model) -> None:
    sim = hanging(sheet)
    f = np.zeros((sheet.n_vertices, 3))
    f[5, 1] = np.inf
    with pytest.raises(InputError, match="vertex 5"):
        sim.set_forces(f)


# -- failure -----------------------------------------------------------------------------

def test_failing_step_raises_and_keeps_the_state(cylinder: Model) -> None:
    sim = Simulation(cylinder, dt=0.1, damping=0.0, threads=1)
    sim.step()
    sim.step()
    x, v, t, frame = sim.positions, sim.velocities, sim.time, sim.frame
    assert np.abs(v).max() > 0  # a non-trivial state to keep
    forces = np.zeros((cylinder.n_vertices, 3))
    forces[11] = [1e308, 0.0, 0.0]  # finite, but f/m overflows to inf
    sim.set_forces(forces)
    with pytest.raises(SimulationError, match=r"frame 3") as info:
        sim.step()
    assert isinstance(info.value, RuntimeError)
    np.testing.assert_array_equal(sim.positions, x)
    np.testing.assert_array_equal(sim.velocities, v)
    assert sim.time == t and sim.frame == frame
    # The simulation goes on once the cause is removed.
    sim.set_forces(np.zeros((cylinder.n_vertices, 3)))
    sim.step()
    assert sim.frame == frame + 1 and np.isfinite(sim.positions).all()


def test_failure_inside_run_propagates(cylinder: Model) -> None:
    sim = Simulation(cylinder, dt=0.1, threads=1)
    forces = np.zeros((cylinder.n_vertices, 3))
    forces[0, 2] = 1e308
    sim.set_forces(forces)
    calls: list[tuple[int, int]] = []
    with pytest.raises(SimulationError):
        sim.run(1.0, progress=lambda d, t: calls.append((d, t)))
    assert calls == [] and sim.frame == 0
    np.testing.assert_array_equal(sim.positions, cylinder.points)


# -- parameters --------------------------------------------------------------------------

#: Simulation keyword -> run.json key (model is the mesh, recorded separately).
RECORDED = {"max_contraction": "max_contraction", "curve": "curve", "curves": "curves_by_label",
            "excluded_labels": "excluded_labels", "activation_delay": "activation_delay_s",
            "vertex_max_contraction": "vertex_max_contraction",
            "cycle": "cycle_s", "dt": "dt_s", "stiffness_iterations": "stiffness_iterations",
            "weights": "weights", "damping": "damping", "gravity": "gravity_mm_s2",
            "volume_preservation": "volume_preservation", "threads": "threads",
            "precision": "precision", "region_rings": "region_rings",
            "transmural_share": "transmural_share", "supports": "supports",
            "reorder_vertices": "reorder_vertices"}


def test_parameters_are_json_and_complete(layered: Model) -> None:
    signature = set(inspect.signature(Simulation.__init__).parameters) - {"self", "model"}
    assert signature == set(RECORDED), "a Simulation parameter is not recorded"

    curve = ContractionCurve.smooth([0.0, 0.4, 1.0], [0.0, 1.0, 0.0])
    tau = np.linspace(0.0, 0.125, layered.n_vertices)
    sim = Simulation(layered, max_contraction=0.35, curve=curve, curves={2: constant(0.5)},
                     excluded_labels=(1,), activation_delay=tau, cycle=0.9, dt=0.015,
                     stiffness_iterations=4, weights="isotropic", damping=0.25,
                     gravity=(0.0, -1.0, 2.5), volume_preservation=False, threads=2,
                     precision="f32", region_rings=2,
                     vertex_max_contraction=np.full(layered.n_vertices, 0.3))
    params = sim.parameters()
    # Besides the parameters, the SIMD level the core ran on (the machine's, not a choice).
    assert set(params) == set(RECORDED.values()) | {"isa"}
    text = json.dumps(params, allow_nan=False)  # strict JSON: no NaN/inf, no numpy types
    back = json.loads(text)
    assert back == params
    assert back["max_contraction"] == 0.35
    assert back["cycle_s"] == 0.9 and back["dt_s"] == 0.015
    assert back["stiffness_iterations"] == 4 and back["weights"] == "isotropic"
    assert back["damping"] == 0.25 and back["gravity_mm_s2"] == [0.0, -1.0, 2.5]
    assert back["volume_preservation"] is False
    assert back["precision"] == "f32" and back["isa"] == sim.isa
    assert back["region_rings"] == 2
    assert back["excluded_labels"] == [1]
    assert back["activation_delay_s"]["max"] == 0.125
    assert len(back["activation_delay_s"]["sha256"]) == 64
    assert back["vertex_max_contraction"]["max"] == 0.3
    assert back["threads"] == 2
    assert back["supports"] is None  # floating (tests/test_supports.py records held ones)
    restored = ContractionCurve.from_dict(back["curve"])
    phases = np.linspace(0.0, 1.0, 41)
    np.testing.assert_array_equal(restored(phases), curve(phases))
    assert set(back["curves_by_label"]) == {"2"}
    np.testing.assert_array_equal(ContractionCurve.from_dict(back["curves_by_label"]["2"])
                                  (phases), 0.5)


def test_default_parameters(cylinder: Model) -> None:
    params = Simulation(cylinder, threads=1).parameters()
    assert params["damping"] == DEFAULT_DAMPING == 1.0
    assert params["max_contraction"] == 0.5 and params["stiffness_iterations"] == 10
    assert params["dt_s"] == 0.01 and params["cycle_s"] == 1.0
    assert params["weights"] == "anisotropic" and params["volume_preservation"] is True
    assert params["curves_by_label"] == {} and params["excluded_labels"] == []
    assert params["activation_delay_s"] is None and params["threads"] == 1
    assert params["curve"] == ContractionCurve.paper_fig5a().to_dict()
    json.dumps(params, allow_nan=False)


# -- the orthotropic contraction (transmural share) ---------------------------------------
def wall_thickness(x: np.ndarray, depth: np.ndarray) -> float:
    """Mean epicardial minus mean endocardial radius (mm) of a cylinder about z."""
    r = np.linalg.norm(x[:, :2], axis=1)
    return float(r[depth == 1.0].mean() - r[depth == 0.0].mean())


def test_the_split_expansion_thickens_the_wall_more(cylinder: Model) -> None:
    model = cylinder  # lv_cylinder carries its radial wall normals
    np.testing.assert_allclose(model.point_data["wall_normal"],
                               model.points * [1, 1, 0] / np.linalg.norm(model.points[:, :2],
                                                                          axis=1)[:, None])
    depth = cylinder.point_data["wall_fraction"]
    rest = wall_thickness(model.points, depth)
    thickness = {}
    for share in (0.0, 0.5, 1.0):
        sim = Simulation(model, curve=constant(1.0), max_contraction=0.3,
                         transmural_share=share)
        sim.run(0.3)
        assert sim.parameters()["transmural_share"] == share
        thickness[share] = wall_thickness(sim.positions, depth) / rest
    # s^-β along the wall normal: the more of the expansion goes into the thickness, the
    # thicker the wall (measured 1.17, 1.35, 1.53 times the rest thickness for β = 0, 0.5,
    # 1, more than s^-β as the cavity closes too); the ordering is what the split must give.
    assert thickness[0.0] < thickness[0.5] < thickness[1.0], thickness


def test_a_split_without_wall_normals_is_refused(cylinder: Model) -> None:
    bare = Model(cylinder.points, cylinder.tets, fibers=cylinder.fibers)
    with pytest.raises(InputError, match=r"transmural_share = 0.8 .* wall normals"):
        Simulation(bare, transmural_share=0.8)
    with pytest.raises(InputError, match="transmural_share"):
        Simulation(cylinder, transmural_share=1.5)
    normals = cylinder.points * [1.0, 1.0, 0.0]
    normals[37] = cylinder.fibers[37]  # one along its fibre, named in the model's numbering
    along = Model(cylinder.points, cylinder.tets, fibers=cylinder.fibers,
                  point_data={"wall_normal": normals})
    with pytest.raises(InputError, match=r"wall normal of vertex 37 .* not along its fibre"):
        Simulation(along, transmural_share=0.8)
