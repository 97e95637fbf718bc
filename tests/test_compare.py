"""`cardiokin compare`: the kinematic solver against the physics-based one on the LV cylinder.

The end-to-end run uses the coarse cylinder (3 x 16 x 5 = 240 vertices) and 8 frames per
beat (dt = 0.125 s): the Fig. 5A activation then takes the levels 0, 1/2 and 1 only, so the
physics side solves twice per mesh.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cardiokin.cli import main
from cardiokin.curves import ContractionCurve
from cardiokin.errors import InputError, SimulationError
from cardiokin.experiments.compare import (
    DENSITY,
    FIBER_CASES,
    CompareConfig,
    build_model,
    coarser,
    frame_activation,
    run_compare,
)
from cardiokin.experiments.compare_kinematic import (
    SEARCH_GRID,
    KinematicConfig,
    curve_differences,
    peak_shape,
)
from cardiokin.experiments.compare_physics import (
    PhysicsBeat,
    PhysicsConfig,
    rigid_constraints,
)
from cardiokin.experiments.compare_search import search_max_contraction, search_scenario
from cardiokin.figures.compare import ShapePair, plot_contracted_shapes
from cardiokin.measures.cylinder import cylinder_measures
from cardiokin.model import Model
from cardiokin.simulation import Simulation
from compare_cases import CLUSTER, COARSE, QUICK

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def is_png(path: Path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == PNG_SIGNATURE


# -- the command end to end (physics solver included) --------------------------------------

@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The model cache of the search's runs (kept out of the user's cache)."""
    return tmp_path_factory.mktemp("model-cache")


@pytest.fixture(scope="module")
def compared(tmp_path_factory: pytest.TempPathFactory, cache: Path
             ) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("compare")
    code, stdout, stderr = run_cli(["compare", "--fibers", "paper", "--resolution", "coarse",
                                    "--dt", "0.125", "--max-contraction", "0.3", "0.5",
                                    "--workers", "2", "--cache", str(cache),
                                    "--out", str(out), "--quiet"])
    assert code == 0, stderr
    return out, json.loads(stdout)


@pytest.mark.slow
def test_compare_writes_every_output(compared: tuple[Path, dict[str, Any]]) -> None:
    out, summary = compared
    assert json.loads((out / "summary.json").read_text()) == summary
    for name in ("fig6_shapes.png", "paper/fig5_same_curve.png",
                 "paper/fig5_fitted_curve.png", "paper/shapes.png"):
        assert is_png(out / name), name
    with open(out / "timeseries.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    # 9 frames each: the physics beat, 2 A^mc with the Fig. 5A curve, 2 with the fitted one.
    assert len(rows) == 9 * 5
    assert {r["solver"] for r in rows} == {"physics", "kinematic"}
    fitted = ContractionCurve.from_csv(out / "paper" / "fitted_curve.csv")
    # The fitted curve is normalised to [0, 1] by construction: round-off (pytest's default rel
    # 1e-6).
    assert fitted(0.0) == pytest.approx(0.0) and fitted.values.max() == pytest.approx(1.0)
    assert "| same" in (out / "timing.md").read_text()


@pytest.mark.slow
def test_both_solvers_thicken_the_wall_and_shorten_the_cylinder(
        compared: tuple[Path, dict[str, Any]]) -> None:
    case = compared[1]["cases"]["paper"]
    rest = case["rest"]
    for solver in ("physics", "kinematic"):
        shape = case[solver]
        assert shape["W"] > 1.05 * rest["W"], solver  # at least 5 % thicker: a real beat
        assert shape["L"] < rest["L"], solver
        assert shape["V"] < rest["V"], solver


@pytest.mark.slow
def test_best_max_contraction_is_on_the_grid_and_closest_by_volume(
        compared: tuple[Path, dict[str, Any]]) -> None:
    case = compared[1]["cases"]["paper"]
    best = case["best_max_contraction"]
    assert best in SEARCH_GRID
    assert case["search_metric"] == "V"
    misses = {t["max_contraction"]: abs(t["V"] - case["physics"]["V"])
              for t in case["search"]}
    assert misses[best] == min(misses.values())
    # The chosen case's volume is the search's own number, through JSON: round-off at most
    # (pytest's default rel 1e-6).
    assert case["kinematic"]["V"] == pytest.approx(
        next(t["V"] for t in case["search"] if t["max_contraction"] == best))


@pytest.mark.slow
def test_fitted_curve_brings_the_wall_thickness_curves_closer(
        compared: tuple[Path, dict[str, Any]]) -> None:
    case = compared[1]["cases"]["paper"]
    for amc in ("0.30", "0.50"):
        same, fitted = case["same_curve"][amc]["W"], case["fitted_curve"][amc]["W"]
        assert fitted["rms"] < same["rms"], amc


@pytest.mark.slow
def test_timing_reports_both_meshes(compared: tuple[Path, dict[str, Any]]) -> None:
    timing = compared[1]["timing"]["meshes"]
    assert timing["same"]["vertices"] == 240
    assert timing["coarser"]["vertices"] == int(np.prod(coarser(COARSE)))
    for row in timing.values():
        assert row["kinematic_ms_per_frame"] > 0 and row["physics_ms_per_frame"] > 0
        # The ratio of the two reported timings, rounded once (pytest's default rel 1e-6).
        assert row["physics_to_kinematic"] == pytest.approx(
            row["physics_ms_per_frame"] / row["kinematic_ms_per_frame"])


# -- the parts, without the physics solver -------------------------------------------------

def test_rigid_constraints_remove_exactly_the_six_rigid_motions() -> None:
    model = build_model("paper", COARSE)
    fixed = rigid_constraints(model)
    assert sum(len(v) for v in fixed.values()) == 6
    # Rows: the constrained displacement components of a rigid motion u = t + w x p.
    rows = []
    for component, vertices in fixed.items():
        axis = "xyz".index(component)
        for v in vertices:
            p = model.points[v]
            cross = np.cross(np.eye(3), p)  # row j: e_j x p, the motion of rotation j
            rows.append(np.concatenate([np.eye(3)[axis], cross[:, axis]]))
    # Full rank: no rigid motion survives; six rows: none is redundant (zero reactions).
    assert np.linalg.matrix_rank(np.array(rows)) == 6


def test_coarser_mesh_halves_elements_around_and_along() -> None:
    assert coarser((4, 30, 10)) == (4, 16, 5)  # 30 -> 15 elements around, rounded to even
    assert coarser(COARSE) == (3, 8, 3)


def test_curve_differences_ignore_scale_and_offset() -> None:
    t = np.linspace(0.0, 1.0, 21)
    shape = {m: np.sin(np.pi * t) for m in ("W", "L", "V", "S_ext")}
    scaled = {m: 3.0 * v + 7.0 for m, v in shape.items()}
    diff = curve_differences(shape, scaled)
    # An affine change of a curve normalises away exactly up to round-off (1e-12).
    assert all(d["max"] == pytest.approx(0.0, abs=1e-12) for d in diff.values())
    shifted = {m: np.sin(np.pi * t) ** 2 for m in shape}
    diff = curve_differences(shape, shifted)
    expected = np.abs(np.sin(np.pi * t) - np.sin(np.pi * t) ** 2)
    # The same differences computed here in closed form: round-off only (1e-12 relative).
    assert diff["W"]["max"] == pytest.approx(expected.max(), rel=1e-12)
    assert diff["W"]["rms"] == pytest.approx(np.sqrt(np.mean(expected**2)), rel=1e-12)
    flat = {**shape, "S_ext": np.zeros_like(t)}
    assert curve_differences(shape, flat)["S_ext"] == {"max": None, "rms": None}


def search(case: str, config: KinematicConfig, target: dict[str, float], folder: Path,
           cache: Path, grid: tuple[float, ...] = SEARCH_GRID) -> Any:
    """The A^mc search of `case` on the coarse cylinder, its runs on CLUSTER."""
    scenario = search_scenario(*FIBER_CASES[case], COARSE, DENSITY, config,
                               ContractionCurve.paper_fig5a())
    return search_max_contraction(scenario, build_model(case, COARSE), target, folder, grid,
                                  CLUSTER, cache)


def test_search_recovers_the_max_contraction_that_made_the_target(tmp_path: Path,
                                                                  cache: Path) -> None:
    model = build_model("paper", COARSE)
    curve = ContractionCurve.paper_fig5a()
    target = cylinder_measures(peak_shape(model, QUICK, 0.35, curve), model)
    found = search("paper", QUICK, target, tmp_path / "search", cache)
    # The kinematic solver is deterministic, so the grid point 0.35 hits the volume exactly.
    assert found.max_contraction == 0.35 and found.metric == "V"
    assert cylinder_measures(found.positions, model)["V"] == pytest.approx(target["V"],
                                                                          rel=1e-12)
    assert [t["max_contraction"] for t in found.tried] == list(SEARCH_GRID)
    volumes = [t["V"] for t in found.tried if t["max_contraction"] <= 0.75]
    assert all(b < a for a, b in zip(volumes, volumes[1:], strict=False))  # more = emptier

    # Past the smallest volume the cavity turns inside out; a target volume met again there
    # still picks the falling branch. The same folder: every candidate is a finished run.
    volumes = [t["V"] for t in found.tried]
    turn = int(np.argmin(volumes))
    assert 0 < turn < len(volumes) - 1
    again = search("paper", QUICK, {**target, "V": volumes[turn + 1]}, tmp_path / "search",
                   cache)
    assert again.max_contraction <= SEARCH_GRID[turn]
    assert set(again.statuses) == {"skipped-cached"} and again.tried == found.tried


def test_search_uses_wall_and_length_where_the_volume_cannot_choose(tmp_path: Path,
                                                                    cache: Path) -> None:
    # Axial fibres shorten and widen the cavity at constant volume (r^2 L is kept).
    model = build_model("helix90", COARSE)
    curve = ContractionCurve.paper_fig5a()
    grid, settled = (0.2, 0.3, 0.4), KinematicConfig(dt=0.01)  # 75 frames: homogeneous
    target = cylinder_measures(peak_shape(model, settled, 0.3, curve), model)
    found = search("helix90", settled, target, tmp_path, cache, grid)
    assert np.ptp([t["V"] for t in found.tried]) < 1e-3 * target["V"]
    assert found.metric == "W+L" and found.max_contraction == 0.3


def _kinematic_stand_in(model: Model, activations: np.ndarray, config: PhysicsConfig,
                        progress: Any = None) -> PhysicsBeat:
    """Frames of the kinematic solver at A^mc = 0.4 in place of the physics solver."""
    if np.abs(model.require_fibers()[:, 2]).max() < 1e-12:  # helix0: circumferential
        raise SimulationError("stand-in failure for the helix0 case")
    curve = ContractionCurve.piecewise_linear(np.linspace(0, 1, len(activations)), activations)
    sim = Simulation(model, max_contraction=0.4, curve=curve, dt=1.0 / (len(activations) - 1))
    rec = sim.run(1.0, keep_positions=True)
    return PhysicsBeat(positions=rec.positions, activations=activations, t_max_kpa=1.0,
                       solve_seconds=[1e-3])


def test_a_failed_case_keeps_the_finished_ones(tmp_path: Path, cache: Path) -> None:
    config = CompareConfig(cases=("paper", "helix0"), max_contractions=(0.4,),
                           resolution="coarse", kinematic=KinematicConfig(dt=0.125),
                           timing=False, cluster=CLUSTER)
    summary = run_compare(config, tmp_path, physics=_kinematic_stand_in, cache_dir=cache)
    assert list(summary["cases"]) == ["paper"]
    assert "stand-in failure" in summary["failures"]["helix0"]
    assert json.loads((tmp_path / "summary.json").read_text())["cases"].keys() == {"paper"}
    with open(tmp_path / "timeseries.csv", newline="") as f:
        assert {r["case"] for r in csv.DictReader(f)} == {"paper"}
    # The stand-in is the kinematic solver at A^mc 0.4: the search must find 0.4 again.
    assert summary["cases"]["paper"]["best_max_contraction"] == 0.4
    assert summary["cases"]["paper"]["same_curve"]["0.40"]["W"]["max"] == pytest.approx(
        0.0, abs=1e-12)  # same solver, same curve: identical frames


def test_frame_activation_follows_fig5a() -> None:
    times, a = frame_activation(QUICK)
    # Times accumulate h = 0.05 s: a few ulps of drift (pytest's default rel 1e-6).
    assert len(times) == 21 and times[-1] == pytest.approx(1.0)
    assert a[times <= 0.25].max() == 0.0 and a[(times >= 0.5) & (times <= 0.75)].min() == 1.0


def test_unknown_fibre_case_is_a_usage_error(tmp_path: Path) -> None:
    code, _, err = run_cli(["compare", "--fibers", "helix45", "--out", str(tmp_path)])
    assert code == 2 and "helix45" in err


def test_shape_figure_names_the_case_with_bad_positions(tmp_path: Path) -> None:
    model = build_model("paper", (2, 8, 2))
    tris = model.boundary_triangles()
    bad = ShapePair(model.points, model.points[:5], tris, 0.5)
    with pytest.raises(InputError, match=r"cases\['odd'\]\.kinematic"):
        plot_contracted_shapes({"odd": bad}, tmp_path / "x.png")
    good = ShapePair(model.points, model.points + [0.0, 0.0, 9.0], tris, 0.5)
    assert is_png(plot_contracted_shapes({"ok": good}, tmp_path / "ok.png"))
