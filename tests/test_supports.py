"""The pericardium and anchors (cardiokin.supports, docs/algorithm.md "Supports"): which
vertices the rules pick on a heart, refusals, unconditional stability under extreme forces,
determinism, the scenario's [boundary] section and what a heart run reports."""

from __future__ import annotations

import json
import os
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cardiokin.errors import InputError, SimulationError
from cardiokin.geometry import lv_cylinder
from cardiokin.geometry.heart import four_chamber_heart
from cardiokin.labels import ATRIAL_LABELS, VENTRICULAR_LABELS
from cardiokin.model import Model
from cardiokin.scenario import parse_scenario
from cardiokin.simulation import Simulation
from cardiokin.supports import ROOF_FRACTION, Supports

#: Round-off of positions ≤ ~100 mm after a frame of sums: ~1e-13 mm; 1e-9 mm is four orders
#: above it and far below any motion the supports allow or stop (≥ 1e-3 mm).
POSITION_TOL = 1e-9


@cache
def heart() -> Model:
    return four_chamber_heart("A")  # 2.5k vertices, every label, surface and landmark


@cache
def small_cylinder() -> Model:
    return lv_cylinder(radial=3, circumferential=16, axial=5)


def held_cylinder(model: Model, **kw: float) -> Supports:
    """The cylinder's epicardium slides; its bottom ring is anchored (a tube alone lets the
    cylinder slide along its axis)."""
    return Supports.pericardium(model, anchors=["bottom"], **kw)


def distance_to_surface(p: np.ndarray, x: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Distance from every point p to the triangle surface (x, tris), by brute force."""
    a, b, c = (x[tris[:, k]][None] for k in range(3))
    q = p[:, None, :]
    n = np.cross(b - a, c - a)
    h = np.einsum("ptk,ptk->pt", q - a, n) / np.einsum("ptk,ptk->pt", n, n)
    foot = q - h[..., None] * n
    inside = np.ones(h.shape, dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):  # the foot is on the inner side of every edge
        inside &= np.einsum("ptk,ptk->pt", np.cross(v - u, foot - u), n) >= 0
    best = np.where(inside, np.abs(h) * np.sqrt(np.einsum("ptk,ptk->pt", n, n)), np.inf)
    for u, v in ((a, b), (b, c), (c, a)):
        t = np.clip(np.einsum("ptk,ptk->pt", q - u, v - u) / np.einsum("ptk,ptk->pt", v - u, v - u),
                    0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(q - (u + t[..., None] * (v - u)), axis=2))
    return np.asarray(best.min(axis=1))


# ------------------------------------------------------------------------ the rules
def test_the_heart_slides_its_ventricles_and_anchors_inlets_and_apex() -> None:
    model = heart()
    s = Supports.pericardium(model)
    epi = np.unique(model.surfaces["epicardium"])
    assert np.array_equal(s.surface, model.surfaces["epicardium"])
    assert np.isin(s.sliding, epi).all() and np.isin(s.anchored, epi).all()
    assert not np.intersect1d(s.sliding, s.anchored).size
    assert np.isin(model.labels[s.sliding], VENTRICULAR_LABELS).all()
    assert s.anchors["venous-inlets"] > 0 and s.anchors["apex"] > 0
    assert s.anchors["great-vessels"] == 0  # the idealized heart has no vessel stubs
    assert int(model.vertex_groups["lv_apex"][0]) in s.anchored
    z = model.points[:, 2]
    for label in ATRIAL_LABELS:
        atrium = epi[model.labels[epi] == label]
        roof = np.intersect1d(s.anchored, atrium)
        top, bottom = z[atrium].max(), z[atrium].min()
        assert len(roof) and (z[roof] >= top - ROOF_FRACTION * (top - bottom) - 1e-9).all()
    # The atria and the atrioventricular plane stay free to move.
    free_epi = np.setdiff1d(epi, np.concatenate([s.sliding, s.anchored]))
    assert len(free_epi) > 0
    # Held hardest at the apex, let go towards the base: k = (1 − h)², h apex 0 .. base 1.
    assert s.profile == "apex-to-base"
    k, height = s.sliding_stiffness, z[s.sliding]
    assert k.max() <= 1.0 and k.min() >= 0.0
    order = np.argsort(height)
    assert np.all(np.diff(k[order]) <= 1e-15)  # never stiffer higher up
    uniform = Supports.pericardium(model, profile="uniform", stiffness=0.6)
    assert np.array_equal(uniform.sliding, s.sliding) and (uniform.sliding_stiffness == 0.6).all()


def test_vertex_groups_name_the_anchors() -> None:
    model = small_cylinder()
    inlets = Model(model.points, model.tets, fibers=model.fibers, surfaces=model.surfaces,
                   vertex_groups={**model.vertex_groups, "venous_inlets": [0, 1, 2]})
    s = Supports.pericardium(inlets)
    assert s.anchors == {"venous-inlets": 3, "great-vessels": 0, "apex": 0}
    assert set(s.anchored.tolist()) == {0, 1, 2}
    # Without heart labels every epicardial vertex slides.
    top = Supports.pericardium(model, anchors=["top"])
    assert len(top.sliding) + len(np.intersect1d(top.anchored, top.surface)) == len(
        np.unique(model.surfaces["epicardium"]))


def test_bad_supports_are_refused_with_a_reason() -> None:
    model = small_cylinder()
    good = held_cylinder(model)
    with pytest.raises(InputError, match=r"stiffness must be in \[0, 1\].*vertex 0 has 1.5"):
        Supports(good.surface, good.sliding, good.anchored, stiffness=1.5)
    with pytest.raises(InputError, match="expected one per sliding vertex"):
        Supports(good.surface, good.sliding, good.anchored, stiffness=[1.0, 0.5])
    with pytest.raises(InputError, match="profile must be one of apex-to-base, uniform"):
        Supports.pericardium(model, profile="basal")
    with pytest.raises(InputError, match="anchor_stiffness"):
        Supports(good.surface, good.sliding, good.anchored, anchor_stiffness=float("nan"))
    with pytest.raises(InputError, match=r"surface must have shape \(k, 3\)"):
        Supports(good.surface[:, :2], good.sliding, good.anchored)
    with pytest.raises(InputError, match="negative vertex index"):
        Supports(good.surface, -good.sliding, good.anchored)
    with pytest.raises(InputError, match="integers"):
        Supports(good.surface, good.sliding.astype(float), good.anchored)
    with pytest.raises(InputError, match="neither a rule"):
        Supports.pericardium(model, anchors=["aorta"])
    bare = Model(model.points, model.tets, fibers=model.fibers)
    with pytest.raises(InputError, match="no 'epicardium' surface"):
        Supports.pericardium(bare)
    with pytest.raises(InputError, match="the model has 240 vertices"):
        Simulation(model, supports=Supports(good.surface, [240], []))
    inner = np.unique(model.surfaces["endocardium"])[:1]
    with pytest.raises(InputError, match="not a vertex of the pericardial surface"):
        Simulation(model, supports=Supports(good.surface, inner, []))
    with pytest.raises(InputError, match="listed twice"):
        Simulation(model, supports=Supports(good.surface, good.sliding[:2], good.sliding[:1]))


# ------------------------------------------------------------------------ stability
@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), max_contraction=st.floats(0.0, 0.99),
       damping=st.floats(0.0, 1.0), dt=st.sampled_from([0.001, 0.01, 0.1]),
       stiffness=st.floats(0.0, 1.0), anchor_stiffness=st.floats(0.0, 1.0),
       magnitude=st.floats(3.0, 15.0), volume_preservation=st.booleans(),
       share=st.sampled_from([0.5, 0.0, 1.0]) | st.floats(0.0, 1.0))
def test_extreme_forces_leave_a_finite_state(seed: int, max_contraction: float, damping: float,
                                             dt: float, stiffness: float,
                                             anchor_stiffness: float, magnitude: float,
                                             volume_preservation: bool, share: float) -> None:
    """Any forces (up to 1e15 µN on a ~1e-3 g vertex), A^mc, ζ, h, stiffness and transmural
    share: every frame either leaves finite positions or is refused with the state kept
    (which is finite)."""
    model = small_cylinder()
    sim = Simulation(model, max_contraction=max_contraction, damping=damping, dt=dt,
                     volume_preservation=volume_preservation, threads=1,
                     transmural_share=share,
                     supports=held_cylinder(model, stiffness=stiffness,
                                            anchor_stiffness=anchor_stiffness))
    rng = np.random.default_rng(seed)
    forces = np.zeros((model.n_vertices, 3))
    picked = rng.choice(model.n_vertices, 8, replace=False)
    forces[picked] = rng.normal(size=(8, 3)) * 10.0 ** magnitude
    sim.set_forces(forces)
    for _ in range(15):
        before = sim.positions
        try:
            sim.step()
        except SimulationError:
            np.testing.assert_array_equal(sim.positions, before)
        assert np.isfinite(sim.positions).all()


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000), max_contraction=st.floats(0.0, 0.99),
       magnitude=st.floats(3.0, 9.0), share=st.floats(0.0, 1.0))
def test_the_pericardium_bounds_what_any_force_can_do(seed: int, max_contraction: float,
                                                       magnitude: float, share: float) -> None:
    """At k = 1 and ζ = 1 a frame lands on g + h² f/m with the held goals g on the rest surface
    (sliding) or at rest (anchored): however large the force, a held vertex is never further
    from its support than h² |f|/m, and once the force stops it is back on it at once."""
    model = small_cylinder()
    supports = held_cylinder(model)
    sim = Simulation(model, max_contraction=max_contraction, threads=1, supports=supports,
                     transmural_share=share)
    rng = np.random.default_rng(seed)
    forces = rng.normal(size=(model.n_vertices, 3)) * 10.0 ** magnitude
    sim.set_forces(forces)
    push = sim.params.dt ** 2 * np.linalg.norm(forces, axis=1) / model.masses
    x0, tris = model.points, supports.surface
    for frames in (6, 1):
        for _ in range(frames):
            sim.step()
            x = sim.positions
            off = distance_to_surface(x[supports.sliding], x0, tris)
            assert (off <= push[supports.sliding] * (1 + 1e-9) + POSITION_TOL).all()
            away = np.linalg.norm(x[supports.anchored] - x0[supports.anchored], axis=1)
            assert (away <= push[supports.anchored] * (1 + 1e-9) + POSITION_TOL).all()
        sim.set_forces(np.zeros_like(forces))
        push = np.zeros(model.n_vertices)  # the frame after the force: back on the supports


def test_supports_are_bit_identical_for_any_thread_count() -> None:
    model = lv_cylinder(radial=3, circumferential=40, axial=8)  # 320 sliding: two chunks
    runs = []
    # Simulation refuses more threads than cores (cardiokin.limits): 1, 2 and, where the
    # machine has them, 3 (the bare core's 3-way split is tested in test_properties.py).
    for threads in sorted({1, min(2, os.cpu_count() or 1), min(3, os.cpu_count() or 1)}):
        sim = Simulation(model, max_contraction=0.6, damping=0.3, threads=threads,
                         activation_delay=np.linspace(0, 0.5, model.n_vertices),
                         supports=held_cylinder(model, stiffness=0.7))
        for _ in range(12):
            sim.step()
        runs.append((sim.positions, sim.velocities, sim.boundary()))
    for other in runs[1:]:
        np.testing.assert_array_equal(other[0], runs[0][0])
        np.testing.assert_array_equal(other[1], runs[0][1])
        assert other[2] == runs[0][2]


def test_the_boundary_report() -> None:
    model = small_cylinder()
    floating = Simulation(model, threads=1)
    assert floating.boundary() == {"pericardium": False, "sliding_vertices": 0,
                                   "anchored_vertices": 0}
    supports = held_cylinder(model)
    sim = Simulation(model, threads=1, supports=supports)
    sim.run(0.3)
    b = sim.boundary()
    assert b["pericardium"] is True and b["stiffness"] == 1.0
    assert b["stiffness_profile"] == "uniform"  # a cylinder has no LV apex and mitral ring
    assert b["sliding_vertices"] == len(supports.sliding) > 0
    assert b["anchored_vertices"] == len(supports.anchored) > 0
    assert 0 < b["mean_normal_correction_mm"] <= b["max_normal_correction_mm"] < 10
    assert sim.parameters()["supports"]["anchors"] == {"bottom": len(supports.anchored)}
    # The held cylinder shortens and twists less than the floating one, but still beats.
    floating.run(0.3)
    assert 0 < np.abs(sim.positions - model.points).max() < np.abs(
        floating.positions - model.points).max()


# ------------------------------------------------------------------ scenario and runs
def test_boundary_section_is_validated() -> None:
    base = {"model": {"builtin": "lv-cylinder"}}
    s = parse_scenario({**base, "boundary": {"pericardium": True, "stiffness": 0.5,
                                             "anchors": ["bottom"]}})
    assert s.boundary.pericardium is True and s.boundary.stiffness == 0.5
    assert parse_scenario(base).boundary.pericardium is None  # decided by the model
    for bad, key in (({"pericardium": "yes"}, "boundary.pericardium"),
                     ({"stiffness": 1.5}, "boundary.stiffness"),
                     ({"profile": "basal"}, "boundary.profile"),
                     ({"anchor_stiffness": -0.1}, "boundary.anchor_stiffness"),
                     ({"anchors": "apex"}, "boundary.anchors"),
                     ({"sliding": True}, "unknown key 'sliding'")):
        with pytest.raises(InputError, match=key):
            parse_scenario({**base, "boundary": bad})


def test_heart_runs_are_held_and_the_paper_cylinder_floats(tmp_path: Path) -> None:
    from cardiokin.assembly import build_model, build_supports

    cylinder = parse_scenario({"model": {"builtin": "lv-cylinder"}})
    model, _ = build_model(cylinder)
    assert build_supports(model, cylinder) is None  # the paper's experiment floats
    held = parse_scenario({"model": {"builtin": "lv-cylinder"},
                           "boundary": {"pericardium": True, "anchors": ["bottom"]}})
    supports = build_supports(model, held)
    assert supports is not None and supports.anchors == {"bottom": 120}  # 4 × 30 vertices
    bare = Model(model.points, model.tets, fibers=model.fibers)
    with pytest.raises(InputError, match=r"\[boundary\].*no 'epicardium' surface"):
        build_supports(bare, held)


def test_a_scenario_run_reports_its_boundary(tmp_path: Path) -> None:
    """The pericardium holds the apex of the built-in heart (model A, 0.6 of a beat)."""
    from cardiokin.cli import main

    apex = {}
    for on in (True, False):
        scenario = tmp_path / f"held_{on}.toml"
        out = tmp_path / f"out_{on}"
        scenario.write_text(
            '[model]\nbuiltin = "four-chamber"\nresolution = "A"\n'
            f'[boundary]\npericardium = {str(on).lower()}\n[solver]\ncycles = 0.6\n'
            f'[output]\ndir = "{out}"\nframes = false\nfigures = false\n',
            encoding="utf-8")
        assert main(["run", str(scenario), "--cache", str(tmp_path / "cache"), "--quiet"]) == 0
        summary = json.loads((out / "summary.json").read_text())
        run = json.loads((out / "run.json").read_text())
        assert summary["boundary"]["pericardium"] is on
        assert run["scenario"]["boundary"]["pericardium"] is on
        assert (run["simulation"]["supports"] is None) is not on
        rows = np.loadtxt(out / "lv_measures.csv", delimiter=",", skiprows=1)
        assert rows.shape[0] == 67
        apex[on] = summary["lv"]["apex_displacement_mm"]
    # Floating, the apex rises with the shortening (centre of mass kept); held, the apical
    # cap places the heart and stays at rest (to the anchors' round-off).
    assert apex[True] < 1e-6 < 1.0 < apex[False]


def test_demo_without_pericardium_floats(tmp_path: Path) -> None:
    from cardiokin.cli import main

    out = tmp_path / "demo"
    assert main(["demo", "--model", "idealized", "--beats", "1", "--out", str(out),
                 "--cache", str(tmp_path / "cache"), "--quiet", "--no-pericardium"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["boundary"] == {"pericardium": False, "sliding_vertices": 0,
                                   "anchored_vertices": 0}
