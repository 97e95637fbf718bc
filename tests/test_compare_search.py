"""The A^mc search of `cardiokin compare` on the sweep engine: one LV-cylinder scenario run per
candidate (the scenario keys it needs: [model.cylinder], timing.default_curve, solver.cycles,
output.end_shape; the cylinder's measures in summary.json), equal to the beats run in this
process, resumable, and a failing candidate a row with its error."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cardiokin.curves import ContractionCurve
from cardiokin.errors import InputError, SimulationError
from cardiokin.experiments.compare import DENSITY, FIBER_CASES, build_model
from cardiokin.experiments.compare_kinematic import (
    MEASURES,
    PEAK_PHASE,
    peak_shape,
)
from cardiokin.experiments.compare_search import (
    MAX_CONTRACTION,
    search_max_contraction,
    search_scenario,
)
from cardiokin.experiments.heart_beat import END_SHAPE, run_heart
from cardiokin.io.series import read_shape
from cardiokin.measures.cylinder import cylinder_measures
from cardiokin.scenario import load_scenario, parse_scenario
from cardiokin.scenario_overrides import apply_overrides
from compare_cases import CLUSTER, COARSE, QUICK

CURVE = ContractionCurve.paper_fig5a()


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("model-cache")


def candidate(case: str, amc: float, out: Path) -> dict[str, Any]:
    """The raw scenario of one search candidate of `case` on the coarse cylinder."""
    return apply_overrides(search_scenario(*FIBER_CASES[case], COARSE, DENSITY, QUICK, CURVE),
                           {MAX_CONTRACTION: amc, "output.dir": str(out)})


# -- the scenario keys ---------------------------------------------------------------------

def test_a_candidate_run_is_the_beat_run_in_this_process(tmp_path: Path, cache: Path) -> None:
    s = parse_scenario(candidate("paper", 0.4, tmp_path))
    summary = run_heart(s, cache_dir=cache)
    model = build_model("paper", COARSE)
    expected = peak_shape(model, QUICK, 0.4, CURVE)
    # Same model, curve, parameters and frames: the same numbers, bit for bit.
    assert np.array_equal(read_shape(tmp_path / END_SHAPE, model.n_vertices), expected)
    assert {m: summary["cylinder"][m] for m in MEASURES} == cylinder_measures(expected, model)
    series = summary["cylinder"]["series"]
    frames = round(PEAK_PHASE / QUICK.dt)
    assert len(series["time_s"]) == frames + 1 and series["V"][-1] == summary["cylinder"]["V"]
    # Times accumulate h = 0.05 s: a few ulps of drift (pytest's default rel 1e-6).
    assert series["time_s"][-1] == pytest.approx(PEAK_PHASE)
    assert series["W"][0] == pytest.approx(10.0)  # the rest wall: 10 mm to round-off
    assert json.loads((tmp_path / "summary.json").read_text())["cylinder"] == summary["cylinder"]
    with open(tmp_path / "cylinder_measures.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["time_s", *MEASURES] and len(rows) == frames + 1


def test_only_the_cylinder_gets_cylinder_measures(tmp_path: Path, cache: Path) -> None:
    s = parse_scenario({"model": {"builtin": "lv-ellipsoid"},
                        "fibers": {"method": "circumferential"},  # no Laplace solve: quick
                        "solver": {"cycles": 0.1, "dt": 0.05},
                        "output": {"dir": str(tmp_path), "frames": False, "figures": False}})
    assert "cylinder" not in run_heart(s, cache_dir=cache)
    assert not (tmp_path / END_SHAPE).exists() and not (tmp_path / "cylinder_measures.csv").exists()


def test_inline_and_file_curves_give_the_same_curve(tmp_path: Path) -> None:
    from cardiokin.assembly import scenario_curve

    (tmp_path / "c.csv").write_text("phase,value\n0,0\n0.25,0\n0.5,1\n0.75,1\n1,0\n")
    text = ('[model]\nbuiltin = "lv-cylinder"\n[timing]\ndefault_curve = "c.csv"\n'
            '[timing.curves]\nLV = { phases = [0, 0.5, 1], values = [0, 1, 0], '
            'kind = "smooth" }\n')
    (tmp_path / "s.toml").write_text(text)
    s = load_scenario(tmp_path / "s.toml")
    assert s.timing.default_curve == tmp_path / "c.csv"
    assert scenario_curve(s.timing.default_curve).to_dict() == CURVE.to_dict()
    assert scenario_curve(s.timing.curves["LV"]).kind == "smooth"


@pytest.mark.parametrize(("change", "named"), [
    ({"model.cylinder.radius": 3}, "model.cylinder: unknown key 'radius'"),
    ({"model.cylinder.radial": 2.5}, "model.cylinder.radial must be a whole number"),
    ({"model.cylinder.axial": 1}, "model.cylinder.axial must be a whole number of vertices"),
    ({"model.cylinder.density": 0}, "model.cylinder.density must be > 0"),
    ({"model.cylinder.length": "long"}, "model.cylinder.length must be a number"),
    ({"model.cylinder": 3}, "model.cylinder must be a table"),
    ({"model.builtin": "lv-ellipsoid"}, "model.cylinder sizes the built-in lv-cylinder"),
    ({"timing.default_curve": 3}, "timing.default_curve must be a CSV path or a table"),
    ({"timing.default_curve": {"phases": [0, 1]}}, "timing.default_curve: a curve dict"),
    ({"timing.default_curve": {"phases": [0, 1], "values": [0, 2]}},
     "timing.default_curve: .*values"),
    ({"timing.default_curve": {"phases": [0, 1], "values": [0, 1], "knd": "linear"}},
     "timing.default_curve: unknown key 'knd'"),
    ({"timing.default_curve": "missing.csv"}, "missing.csv"),
    ({"timing.curves.LV": {"phases": [0, 1], "values": [0, 1], "kind": "cubic"}},
     "timing.curves.LV: curve kind"),
    ({"output.end_shape": "yes"}, "output.end_shape must be true or false"),
    ({"solver.cycles": 0.0}, "solver.cycles must be in"),
])
def test_new_keys_are_validated_naming_the_key(tmp_path: Path, change: dict[str, Any],
                                               named: str) -> None:
    with pytest.raises(InputError, match=named):
        parse_scenario(apply_overrides(candidate("paper", 0.4, tmp_path), change),
                       base=tmp_path)


def test_sizes_the_grid_refuses_fail_the_run_naming_the_key(tmp_path: Path,
                                                             cache: Path) -> None:
    s = parse_scenario(apply_overrides(candidate("paper", 0.4, tmp_path),
                                       {"model.cylinder.circumferential": 5}))
    with pytest.raises(InputError, match="model.cylinder: circumferential needs an even"):
        run_heart(s, cache_dir=cache)


# -- the search on the engine --------------------------------------------------------------

def test_the_search_runs_each_candidate_once_and_a_rerun_skips_them(tmp_path: Path,
                                                                    cache: Path) -> None:
    model = build_model("paper", COARSE)
    grid = (0.2, 0.3, 0.4)
    target = cylinder_measures(peak_shape(model, QUICK, 0.3, CURVE), model)
    scenario = search_scenario(*FIBER_CASES["paper"], COARSE, DENSITY, QUICK, CURVE)
    found = search_max_contraction(scenario, model, target, tmp_path, grid, CLUSTER, cache)
    assert found.max_contraction == 0.3 and found.statuses == ["ok"] * 3
    # Each candidate's measures are those of the same beat run in this process, bit for bit.
    for tried in found.tried:
        shape = peak_shape(model, QUICK, tried["max_contraction"], CURVE)
        assert tried == {"max_contraction": tried["max_contraction"],
                         **cylinder_measures(shape, model)}
    assert np.array_equal(found.positions, peak_shape(model, QUICK, 0.3, CURVE))
    with open(tmp_path / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [float(r[MAX_CONTRACTION]) for r in rows] == list(grid)
    assert len(list((tmp_path / "runs").iterdir())) == 3

    again = search_max_contraction(scenario, model, target, tmp_path, grid, CLUSTER, cache)
    assert again.statuses == ["skipped-cached"] * 3
    assert again.tried == found.tried and np.array_equal(again.positions, found.positions)


def test_a_failing_candidate_is_a_row_and_fails_the_search(tmp_path: Path, cache: Path) -> None:
    model = build_model("paper", COARSE)
    scenario = apply_overrides(
        search_scenario(*FIBER_CASES["paper"], COARSE, DENSITY, QUICK, CURVE),
        {"model.cylinder.circumferential": 5})  # an odd ring: the grid cannot be built
    target = cylinder_measures(model.points, model)
    with pytest.raises(SimulationError, match=r"2 of 2 candidates failed.*A\^mc = 0.2"):
        search_max_contraction(scenario, model, target, tmp_path, (0.2, 0.3), CLUSTER, cache)
    with open(tmp_path / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["status"] for r in rows} == {"failed"}
    assert all("circumferential" in r["error"] for r in rows)


def test_an_empty_grid_is_refused(tmp_path: Path) -> None:
    model = build_model("paper", COARSE)
    scenario = search_scenario(*FIBER_CASES["paper"], COARSE, DENSITY, QUICK, CURVE)
    with pytest.raises(InputError, match="grid is empty"):
        search_max_contraction(scenario, model, {}, tmp_path, ())
