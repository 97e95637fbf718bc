"""Scenario files: defaults, paths, and an error naming the bad key for every mistake."""

from __future__ import annotations

from pathlib import Path

import pytest

from cardiokin.errors import InputError
from cardiokin.scenario import load_scenario, parse_scenario


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "scenario.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_minimal_builtin_scenario_gets_the_defaults(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, '[model]\nbuiltin = "four-chamber"\n'))
    assert s.model.builtin == "four-chamber" and s.model.resolution == "B"
    assert s.fibers.method == "rule" and s.fibers.helix_endo == 60.0
    assert s.timing.cycle == 1.1 and s.timing.excluded == ["excluded"]
    assert s.solver.max_contraction == 0.5 and s.solver.stiffness_iterations == 10
    assert s.solver.dt == 0.01 and s.output.frames


def test_relative_paths_resolve_against_the_scenario_folder(tmp_path: Path) -> None:
    (tmp_path / "heart.vtu").write_text("")
    (tmp_path / "lv.csv").write_text("0,0\n1,1\n")
    s = load_scenario(write(tmp_path, '[model]\nfile = "heart.vtu"\nscale = 10\n'
                                      '[timing.curves]\nLV = "lv.csv"\n'))
    assert s.model.file == tmp_path / "heart.vtu" and s.model.scale == 10.0
    assert s.timing.curves == {"LV": tmp_path / "lv.csv"}


@pytest.mark.parametrize(("text", "named"), [
    ('[model]\nbuiltin = "four-chamber"\n[solver]\nmax_contractoin = 0.5\n', "max_contractoin"),
    ('[model]\nbuiltin = "four-chamber"\n[solvr]\n', "solvr"),
    ('[model]\nbuiltin = "sphere"\n', "model.builtin"),
    ('[model]\nbuiltin = "four-chamber"\nresolution = "D"\n', "model.resolution"),
    ('[model]\nbuiltin = "four-chamber"\n[solver]\nmax_contraction = 1.0\n',
     "solver.max_contraction"),
    ('[model]\nbuiltin = "four-chamber"\n[solver]\nstiffness_iterations = 2.5\n',
     "solver.stiffness_iterations"),
    ('[model]\nbuiltin = "four-chamber"\n[solver]\ndt = -0.01\n', "solver.dt"),
    ('[model]\nbuiltin = "four-chamber"\n[solver]\nweights = "iso"\n', "solver.weights"),
    ('[model]\nbuiltin = "four-chamber"\n[fibers]\nmethod = "file"\n', "fibers.file"),
    ('[model]\nbuiltin = "four-chamber"\n[solver]\nvolume_preservation = 1\n',
     "solver.volume_preservation"),
    ('[model]\nfile = "missing.vtu"\n', "missing.vtu"),
    ('[fibers]\nmethod = "rule"\n', "[model]"),
    ('[model]\nbuiltin = "four-chamber"\nfile = "x.vtu"\n', "[model]"),
    ('[model]\nbuiltin = "four-chamber"\n[solver]\ndt = 2.0\n', "timing.cycle"),
    ('[model]\nbuiltin = "four-chamber"\n[solver]\nregion_rings = 4\n', "solver.region_rings"),
    ('[model]\nbuiltin = "four-chamber"\n[fibers]\nchamber_helix = { LA = [60, -60] }\n',
     "fibers.chamber_helix: unknown key 'LA'"),
    ('[model]\nbuiltin = "four-chamber"\n[fibers]\nchamber_helix = { RV = [90] }\n',
     "fibers.chamber_helix.RV must be"),
    ('[model]\nbuiltin = "four-chamber"\n[fibers]\nchamber_helix = { RV = [90, "x"] }\n',
     r"fibers.chamber_helix.RV \(epi\)"),
])
def test_errors_name_the_bad_key(tmp_path: Path, text: str, named: str) -> None:
    with pytest.raises(InputError, match=named.replace("[", r"\[").replace("]", r"\]")):
        load_scenario(write(tmp_path, text))


def test_invalid_toml_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not valid TOML"):
        load_scenario(write(tmp_path, "[model\n"))
    with pytest.raises(InputError, match="does not exist"):
        load_scenario(tmp_path / "nope.toml")


def test_sections_must_be_tables() -> None:
    with pytest.raises(InputError, match=r"\[solver\] must be a table"):
        parse_scenario({"model": {"builtin": "lv-cylinder"}, "solver": 3})


def test_the_anatomical_heart_takes_its_calibrated_defaults_under_what_the_scenario_sets(
        ) -> None:
    from cardiokin.scenario import ANATOMICAL_CALIBRATION

    s = parse_scenario({"model": {"builtin": "anatomical"}})
    assert s.model.calibrated is True
    solver = ANATOMICAL_CALIBRATION["solver"]
    assert (s.solver.max_contraction, s.solver.transmural_share) == (
        solver["max_contraction"], solver["transmural_share"])
    assert s.contraction.amc == ANATOMICAL_CALIBRATION["contraction"]["amc"]
    assert s.fibers.chamber_helix == ANATOMICAL_CALIBRATION["fibers"]["chamber_helix"]
    mine = parse_scenario({"model": {"builtin": "anatomical"}, "solver": {"max_contraction": 0.5},
                           "contraction": {"amc": {"LV": 0.4}},
                           "fibers": {"chamber_helix": {"RV": [80.0, -80.0]}}})
    assert mine.solver.max_contraction == 0.5  # the scenario's key wins
    assert mine.solver.transmural_share == solver["transmural_share"]  # the unset one is filled
    assert mine.contraction.amc == {"LV": 0.4, "RV": 0.75}  # tables merge key by key
    assert mine.fibers.chamber_helix == {"RV": [80.0, -80.0]}
    paper = parse_scenario({"model": {"builtin": "anatomical", "calibrated": False}})
    assert paper.solver == parse_scenario({"model": {"builtin": "four-chamber"}}).solver
    assert paper.contraction.amc == {} and paper.fibers.chamber_helix == {}
    assert parse_scenario({"model": {"builtin": "four-chamber"}}).model.calibrated is False
    with pytest.raises(InputError, match="only the built-in anatomical heart has calibrated"):
        parse_scenario({"model": {"builtin": "four-chamber", "calibrated": True}})
    with pytest.raises(InputError, match="model.calibrated must be true or false"):
        parse_scenario({"model": {"builtin": "anatomical", "calibrated": "yes"}})
