"""Every real dataset in ../shared/data/heart-meshes beats through a scenario (skipped where
the data is absent). Short beats (a fraction of the 1.1 s cycle, covering the contraction of
the chambers involved) keep the suite fast; the full beat is `cardiokin run` on the same
scenario."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cardiokin.cli import main

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "heart-meshes"


def beat(tmp_path: Path, model_toml: str, fibers: str, cycles: float) -> dict[str, object]:
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(f'{model_toml}\n[fibers]\nmethod = "{fibers}"\n[solver]\n'
                        f'cycles = {cycles}\n[output]\ndir = "out"\nframes = false\n'
                        'figures = false\n')
    assert main(["run", str(scenario), "--quiet"]) == 0
    summary: dict[str, object] = json.loads((tmp_path / "out" / "summary.json").read_text())
    return summary


def needs(*parts: str) -> pytest.MarkDecorator:
    return pytest.mark.skipif(not DATA.joinpath(*parts).exists(), reason="shared data absent")


def ef(summary: dict[str, object], chamber: str) -> float:
    return float(summary["chambers"][chamber]["ejection_fraction"])  # type: ignore[index]


@needs("pyansys-heart-tets", "strocchi01_la_input.vtu")
@pytest.mark.parametrize(("name", "label"), [("la", "LA"), ("ra", "RA")])
def test_strocchi_atria_beat(tmp_path: Path, name: str, label: str) -> None:
    # Tet meshes with neither labels nor tagged surfaces: one label for the whole mesh,
    # circumferential fibres, no chamber volumes to measure.
    mesh = DATA / "pyansys-heart-tets" / f"strocchi01_{name}_input.vtu"
    summary = beat(tmp_path, f'[model]\nfile = "{mesh}"\nlabel = "{label}"', "circumferential",
                   0.3)  # the atria contract in 0..0.16 s and relax to 0.54 s
    assert summary["vertices"] > 10_000 and summary["chambers"] == {}


@needs("chaste-ucsd-rabbit", "epi.tri")
def test_ucsd_rabbit_surface_set_beats(tmp_path: Path) -> None:
    d = DATA / "chaste-ucsd-rabbit"
    model = (f'[model]\nsurfaces = {{ epicardium = "{d / "epi.tri"}", lv_endocardium = '
             f'"{d / "lv.tri"}", rv_endocardium = "{d / "rv.tri"}" }}\nscale = 10.0\n'
             f'[model.options]\nnodes = "{d / "UCSD_heart.node"}"\nedge_length = 2.5')
    summary = beat(tmp_path, model, "rule", 0.6)  # cm → mm; remeshed coarse for speed
    assert 0.2 < ef(summary, "LV") < 0.95


@needs("bivme-patient1")
def test_bivme_patient_surfaces_beat(tmp_path: Path) -> None:
    d = DATA / "bivme-patient1"
    model = (f'[model]\nsurfaces = {{ epicardium = "{d / "patient1_EPICARDIAL_000.obj"}", '
             f'lv_endocardium = "{d / "patient1_LV_ENDOCARDIAL_000.obj"}", '
             f'rv_endocardium = "{d / "patient1_RV_ENDOCARDIAL_000.obj"}" }}')
    summary = beat(tmp_path, model + "\n[boundary]\npericardium = false", "rule", 0.6)
    assert 0.2 < ef(summary, "LV") < 0.95
    # Unlabelled on input: split into LV, RV and septum, so the RV gets its own fibres.
    assert 0.2 < ef(summary, "RV") < 0.95
    assert set(summary["chambers"]) == {"LV", "RV"}  # type: ignore[arg-type]
    # Held by its pericardium (on request for an imported heart; docs/decisions.md): the
    # apex places the heart, so it stays (0.0 against 14.7 mm floating) and the base takes
    # the shortening (MAPSE 27.4 against 9.8 mm: with no atria, nothing tethers this base).
    (tmp_path / "held").mkdir()
    held = beat(tmp_path / "held", model + "\n[boundary]\npericardium = true", "rule", 0.6)
    assert held["boundary"]["pericardium"] is True  # type: ignore[index]
    assert 0.2 < ef(held, "LV") < 0.95
    lv, floating = held["lv"], summary["lv"]
    assert lv["apex_displacement_mm"] < 1.0 < floating["apex_displacement_mm"]  # type: ignore[index]
    assert lv["mapse_mm"] > floating["mapse_mm"]  # type: ignore[index]


@needs("heartdeformnets-wholeheart", "wh_template.vtp")
def test_whole_heart_template_lv_myocardium_beats(tmp_path: Path) -> None:
    # Region 1 is the LV myocardium; coordinates are normalised to the image cube, about
    # 250 mm a unit (the dataset's SOURCE.md), hence the scale.
    mesh = DATA / "heartdeformnets-wholeheart" / "wh_template.vtp"
    model = f'[model]\nfile = "{mesh}"\nscale = 250.0\nlabel = "LV"\n[model.options]\nregion = 1'
    summary = beat(tmp_path, model, "circumferential", 0.6)
    assert summary["vertices"] > 1000
