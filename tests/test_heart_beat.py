"""Whole-heart beats end to end: scenarios, the demo, the EF sweep (coarse and short)."""

from __future__ import annotations

import json
from pathlib import Path

import meshio
import numpy as np
import pytest

from cardiokin.assembly import build_model
from cardiokin.cli import main
from cardiokin.experiments.heart_beat import run_heart
from cardiokin.scenario import parse_scenario

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "heart-meshes"


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("model-cache")


def short_heart(out: Path, **solver: object) -> dict[str, object]:
    return {"model": {"builtin": "four-chamber", "resolution": "A"},
            "solver": {"cycles": 0.6, **solver}, "output": {"dir": str(out)}}


def test_heart_beat_writes_every_output(tmp_path: Path, cache: Path) -> None:
    s = parse_scenario(short_heart(tmp_path / "run"))
    summary = run_heart(s, cache_dir=cache)
    out = tmp_path / "run"
    for name in ("run.json", "summary.json", "volumes.csv", "lv_measures.csv",
                 "rv_measures.csv", "series.pvd", "chamber_volumes.png", "lv_wall_thickness.png",
                 "contraction_curves.png", "heart_ed_es.png", "volume_time.png",
                 "aha_bulls_eye.png"):
        assert (out / name).is_file(), name
    assert summary == json.loads((out / "summary.json").read_text())
    assert set(summary["chambers"]) == {"LV", "RV", "LA", "RA"}  # type: ignore[arg-type]
    lv = summary["chambers"]["LV"]  # type: ignore[index]
    # 0.6 of a 1.1 s cycle covers systole (t1..t3 = 0.16..0.54 s): the LV must have ejected.
    assert 0.2 < lv["ejection_fraction"] < 0.95
    assert lv["edv_ml"] > lv["esv_ml"] > 0
    assert set(summary["lv"]) == {"wall_thickening", "long_axis_shortening",  # type: ignore
                                  "mapse_mm", "gls", "gcs", "twist_deg",
                                  "apex_displacement_mm", "twist_rate_deg_per_s", "grs", "aha"}
    assert summary["beats"] == 1  # a partial cycle is one beat
    assert summary["lv"]["gls"] < 0 < summary["lv"]["wall_thickening"]  # type: ignore[index]
    frame = meshio.read(sorted((out / "frames").glob("*.vtu"))[-1])
    for array in ("displacement", "fibers", "labels", "contraction", "activation"):
        assert array in frame.point_data, array
    rows = (out / "volumes.csv").read_text().splitlines()
    assert rows[0].split(",") == ["time_s", "LV_ml", "RV_ml", "LA_ml", "RA_ml"]
    assert len(rows) == 1 + 67  # t = 0 and 66 frames of 0.01 s (0.6 × 1.1 s)


def test_chamber_helix_turns_only_that_chambers_fibres(tmp_path: Path, cache: Path) -> None:
    plain, _ = build_model(parse_scenario(short_heart(tmp_path)), cache)
    turned = short_heart(tmp_path) | {"fibers": {"chamber_helix": {"RV": [90.0, -25.0]}}}
    model, info = build_model(parse_scenario(turned), cache)
    assert info["cached"] is False  # the fibres are part of the cached recipe
    moved = np.abs(np.sum(model.fibers * plain.fibers, axis=1)) < 0.999  # type: ignore[operator]
    names = np.array([model.label_names[int(label)] for label in model.labels])
    assert moved[names == "RV"].mean() > 0.5  # the RV's own rule
    assert not moved[names == "LV"].any()  # the LV keeps ±60°, bit for bit or nearly


def test_model_cache_is_reused(tmp_path: Path, cache: Path) -> None:
    s = parse_scenario(short_heart(tmp_path))
    first, _ = build_model(s, cache)
    second, info = build_model(s, cache)
    assert info["cached"] is True
    assert np.array_equal(first.fibers, second.fibers)  # type: ignore[arg-type]
    assert "depth" in second.point_data


def test_more_contraction_ejects_more(tmp_path: Path, cache: Path) -> None:
    efs = [run_heart(parse_scenario({**short_heart(tmp_path / str(a), max_contraction=a),
                                     "output": {"dir": str(tmp_path / str(a)),
                                                "frames": False, "figures": False}}),
                     cache_dir=cache)["chambers"]["LV"]["ejection_fraction"]  # type: ignore
           for a in (0.3, 0.6)]
    assert efs[1] > efs[0]


def test_a_split_expansion_thickens_the_heart_wall_more(tmp_path: Path, cache: Path) -> None:
    """[solver] transmural_share: the scenario's model gains its wall normals (kept out of
    the cache), and more of the fibre's expansion across the wall thickens it more."""
    def run(share: float) -> dict[str, float]:
        s = parse_scenario({**short_heart(tmp_path / str(share), transmural_share=share),
                            "output": {"dir": str(tmp_path / str(share)), "frames": False,
                                       "figures": False}})
        summary = run_heart(s, cache_dir=cache)
        run_json = json.loads((tmp_path / str(share) / "run.json").read_text())
        assert run_json["simulation"]["transmural_share"] == share
        return summary["lv"]  # type: ignore[return-value]

    paper, split = run(0.5), run(0.8)
    # Measured: 25 % and 57 %; 5 points apart is far beyond any rounding.
    assert split["wall_thickening"] > paper["wall_thickening"] + 0.05
    model, info = build_model(parse_scenario(short_heart(tmp_path, transmural_share=0.8)), cache)
    assert info["cached"] is True and "wall_normal" in model.point_data
    assert "wall_normal" not in build_model(parse_scenario(short_heart(tmp_path)), cache)[
        0].point_data


def test_run_command_with_a_scenario_file(tmp_path: Path, cache: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "beat.toml"
    scenario.write_text('[model]\nbuiltin = "four-chamber"\nresolution = "A"\n'
                        '[solver]\ncycles = 0.3\n[activation]\nmethod = "pacing"\n'
                        '[output]\ndir = "result"\nframes = false\nfigures = false\n')
    assert main(["run", str(scenario), "--cache", str(cache), "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["vertices"] > 2000
    run = json.loads((tmp_path / "result" / "run.json").read_text())
    assert run["scenario"]["activation"]["method"] == "pacing"
    assert run["simulation"]["activation_delay_s"]["max"] > 0.1  # atria early, ventricles late


def test_run_command_refuses_a_bad_scenario(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "bad.toml"
    scenario.write_text('[model]\nbuiltin = "four-chamber"\n[solver]\nweights = "both"\n')
    assert main(["run", str(scenario), "--quiet"]) == 2
    assert "solver.weights" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_ef_sweep_command(tmp_path: Path, cache: Path, capsys: pytest.CaptureFixture[str]
                          ) -> None:
    code = main(["ef-sweep", "--models", "A", "--max-contraction", "0.3", "0.6", "--weights",
                 "anisotropic", "--out", str(tmp_path), "--cache", str(cache), "--quiet"])
    assert code == 0
    table = capsys.readouterr().out
    assert "| anisotropic | A |" in table
    assert (tmp_path / "ef_sweep.png").is_file()
    rows = (tmp_path / "ef_sweep.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("model,vertices,weights")


@pytest.mark.skipif(not (DATA / "pyansys-heart-tets").is_dir(), reason="shared data absent")
def test_an_imported_lv_beats_through_a_scenario(tmp_path: Path) -> None:
    scenario = tmp_path / "rodero.toml"
    mesh = DATA / "pyansys-heart-tets" / "rodero01_lv_heart_model.vtu"
    # The file has 2 vertices used by no tet: dropping them is a repair, asked for explicitly.
    scenario.write_text(f'[model]\nfile = "{mesh}"\n[model.options]\n'
                        'drop_unreferenced = true\n[fibers]\nmethod = "rule"\n'
                        '[solver]\ncycles = 0.6\n[output]\ndir = "out"\nframes = false\n'
                        'figures = false\n')
    assert main(["run", str(scenario), "--quiet"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert 0.1 < summary["chambers"]["LV"]["ejection_fraction"] < 0.95


@pytest.mark.slow
def test_demo_command_end_to_end(tmp_path: Path, cache: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    # One beat (the default runs until steady, three on model B): the option reaches the run.
    assert main(["demo", "--model", "idealized", "--beats", "1", "--out", str(tmp_path),
                 "--cache", str(cache),
                 "--quiet"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads((tmp_path / "summary.json").read_text())
    assert printed["frames"] == 110 and printed["max_contraction"] == 0.5  # T/h, A^mc
    assert printed["beats"] == 1 and printed["beat_to_beat"] == {}
    for figure in ("volume_time.png", "aha_bulls_eye.png", "chamber_volumes.png"):
        assert (tmp_path / figure).is_file(), figure
    for chamber in ("LV", "RV", "LA", "RA"):
        assert set(printed["chambers"][chamber]) >= {"edv_ml", "esv_ml", "ejection_fraction"}
    assert set(printed["lv"]) >= {"wall_thickening", "long_axis_shortening", "mapse_mm", "gls",
                                  "gcs", "twist_deg", "apex_displacement_mm", "grs", "aha"}
    assert "tapse_mm" in printed["rv"]
    # Held by its pericardium (docs/decisions.md): the base descends 5.0 mm at model B (3.5 mm
    # floating, a deterministic run); 4.5 mm lies between them with margin on both sides.
    boundary = printed["boundary"]
    assert boundary["pericardium"] is True and boundary["sliding_vertices"] > 500
    assert boundary["anchors"]["venous-inlets"] > 0 and boundary["anchors"]["apex"] > 0
    assert printed["lv"]["mapse_mm"] > 4.5


@pytest.mark.slow
def test_lvef_is_stable_across_models_a_b_c(tmp_path: Path, cache: Path) -> None:
    from cardiokin.assembly import build_timing
    from cardiokin.experiments.heart_beat import run_beat_measures

    efs = {}
    for resolution in ("A", "B", "C"):
        # The paper's claim is about its floating heart (held, A/B/C give 45.7/46.8/37.8 %).
        s = parse_scenario({"model": {"builtin": "four-chamber", "resolution": resolution},
                            "solver": {"cycles": 0.6}, "boundary": {"pericardium": False},
                            "output": {"dir": str(tmp_path)}})
        model, _ = build_model(s, cache)
        _, kwargs, _ = build_timing(model, s)
        efs[resolution] = run_beat_measures(model, s, kwargs)["LV"]["ejection_fraction"]
    # The paper saw no significant difference between its models A, B, C with anisotropic
    # weights; ours differ by 5.7 points at A^mc = 0.5 (the EF sweep). 10 points bounds that
    # spread with margin while still catching a resolution-dependent failure.
    assert max(efs.values()) - min(efs.values()) < 0.10, efs
