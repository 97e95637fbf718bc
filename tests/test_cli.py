"""The command line through `cardiokin.cli.main(argv)`: outputs, options and error exits.

`main` returns the exit status of a command; argparse's own exits (bad option values,
--help, --version) arrive as SystemExit, which `run_cli` turns into the same status.
Small meshes (`--resolution 3 16 5`: 240 vertices, `--spacing 20`) keep every run short.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import meshio
import numpy as np
import pytest

from cardiokin.cli import main
from cardiokin.curves import ContractionCurve
from cardiokin.experiments.lv_cylinder import CSV_HEADER, LVCylinderConfig, beat, build_model
from cardiokin.experiments.lv_cylinder import summarize as summarize_beat
from cardiokin.geometry import cylinder_for_vertices, lv_cylinder

SMALL = ["--resolution", "3", "16", "5"]
CASE_KEYS = {"ejection_fraction", "max_wall_thickness_ratio", "min_length_ratio",
             "max_length_ratio", "min_volume_ratio", "max_slant_angle_deg"}
BENCH_KEYS = {"vertices", "stiffness_iterations", "threads", "ms_per_frame",
              "bytes_per_vertex", "setup_s", "mesh", "backend", "precision", "isa",
              "vertex_order", "ratio"}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def run_cli(argv: Sequence[str]) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of `cardiokin argv`."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code: Any = main(list(argv))
        except SystemExit as exc:
            code = 0 if exc.code is None else exc.code
    assert isinstance(code, int), f"exit status {code!r} is not an int"
    return code, out.getvalue(), err.getvalue()


def read_json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


def is_png(path: Path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == PNG_SIGNATURE


# -- lv-cylinder -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def lv_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, str, str]:
    out = tmp_path_factory.mktemp("lv") / "out"
    code, stdout, stderr = run_cli(["lv-cylinder", "--max-contraction", "0.3", "0.5", *SMALL,
                                    "--out", str(out), "--quiet"])
    return out, code, stdout, stderr


def test_lv_cylinder_writes_its_outputs(lv_run: tuple[Path, int, str, str]) -> None:
    out, code, stdout, _ = lv_run
    assert code == 0
    for name in ("run.json", "summary.json", "timeseries.csv", "measures.png"):
        assert (out / name).is_file(), name
    assert is_png(out / "measures.png")
    # The summary is also printed on stdout.
    assert json.loads(stdout) == read_json(out / "summary.json")


def test_lv_cylinder_run_json(lv_run: tuple[Path, int, str, str]) -> None:
    out = lv_run[0]
    run = read_json(out / "run.json")
    assert run["experiment"] == "lv-cylinder"
    assert run["config"]["max_contractions"] == [0.3, 0.5]
    assert run["config"]["resolution"] == [3, 16, 5]
    assert run["config"]["write_frames"] is True
    assert run["vertices"] == 240 and run["tets"] == 640
    assert run["simulation"]["curve"] == ContractionCurve.paper_fig5a().to_dict()
    assert run["simulation"]["threads"] >= 1  # the count actually used, not the request


def test_lv_cylinder_summary(lv_run: tuple[Path, int, str, str]) -> None:
    summary = read_json(lv_run[0] / "summary.json")
    assert summary["vertices"] == 240  # 3 x 16 x 5
    assert summary["tets"] == 640  # 5 tets x 2 x 16 x 4 cells
    assert summary["frames"] == 100  # T / h = 1 s / 0.01 s
    assert math.isfinite(summary["ms_per_frame"]) and summary["ms_per_frame"] > 0
    cases = summary["max_contraction"]
    assert set(cases) == {"0.30", "0.50"}
    for case in cases.values():
        assert set(case) >= CASE_KEYS
        assert all(math.isfinite(case[k]) for k in CASE_KEYS)
        # EF is 1 - min V / V0 by definition; both come from the same floats.
        assert case["ejection_fraction"] == pytest.approx(1 - case["min_volume_ratio"],
                                                          abs=1e-12)
        assert case["min_length_ratio"] <= 1.0 <= case["max_length_ratio"]
        assert case["max_wall_thickness_ratio"] > 1.0 and case["min_volume_ratio"] < 1.0
    assert cases["0.50"]["min_volume_ratio"] < cases["0.30"]["min_volume_ratio"]


def test_lv_cylinder_summary_is_the_experiment(lv_run: tuple[Path, int, str, str]) -> None:
    """The CLI passes its options through: the same beat run by the experiment functions
    gives the same numbers (the core is deterministic; JSON floats round-trip exactly)."""
    summary = read_json(lv_run[0] / "summary.json")
    config = LVCylinderConfig(resolution=(3, 16, 5), write_frames=False)
    rec, _ = beat(build_model(config), config, 0.3, ContractionCurve.paper_fig5a())
    direct = summarize_beat(rec)
    for key in CASE_KEYS:
        # The same deterministic beat, and JSON floats round-trip exactly: 1e-12 relative only
        # allows for another summation order.
        assert summary["max_contraction"]["0.30"][key] == pytest.approx(direct[key],
                                                                        rel=1e-12), key


def test_lv_cylinder_timeseries(lv_run: tuple[Path, int, str, str]) -> None:
    with open(lv_run[0] / "timeseries.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == CSV_HEADER
    data = np.array(rows[1:], dtype=np.float64)
    assert data.shape == (2 * 101, 6)  # t = 0 and 100 frames, per case
    for amc in (0.3, 0.5):
        case = data[data[:, 0] == amc]
        assert len(case) == 101
        # Times accumulate h = 0.01 s: a few ulp of drift over 100 frames.
        np.testing.assert_allclose(case[:, 1], np.linspace(0.0, 1.0, 101), rtol=0, atol=1e-12)
        # Rest row: W = 10 mm, L = 50 mm, no twist (exact mesh geometry, round-off only).
        np.testing.assert_allclose(case[0, [2, 3, 5]], [10.0, 50.0, 0.0], rtol=0, atol=1e-12)
    summary = read_json(lv_run[0] / "summary.json")
    half = data[data[:, 0] == 0.5]
    min_v = half[:, 4].min() / half[0, 4]
    # The same volumes divided the same way, read back from CSV text: round-off only (1e-12).
    assert min_v == pytest.approx(summary["max_contraction"]["0.50"]["min_volume_ratio"],
                                  rel=1e-12)


def test_lv_cylinder_frames_read_back(lv_run: tuple[Path, int, str, str]) -> None:
    out = lv_run[0]
    model = lv_cylinder(radial=3, circumferential=16, axial=5)
    for label in ("0.30", "0.50"):
        pvd = out / f"amc_{label}" / "series.pvd"
        assert pvd.is_file()
        datasets = ET.parse(pvd).getroot().findall("./Collection/DataSet")
        assert len(datasets) == 101
        times = [float(d.get("timestep", "nan")) for d in datasets]
        # Frame times accumulate h = 0.01 s and are written in full: a few ulps of drift over 100
        # frames (1e-12 s).
        np.testing.assert_allclose(times, np.linspace(0.0, 1.0, 101), rtol=0, atol=1e-12)
        for k in (0, 50, 100):
            mesh = meshio.read(pvd.parent / datasets[k].get("file", ""))
            assert mesh.points.shape == (240, 3)
            assert mesh.cells[0].type == "tetra"
            np.testing.assert_array_equal(mesh.cells[0].data, model.tets)
            # displacement = points - rest, both written as float64: round-off only.
            np.testing.assert_allclose(mesh.points - mesh.point_data["displacement"],
                                       model.points, rtol=0, atol=1e-12)
            c = mesh.point_data["contraction"]
            assert ((c >= 0.0) & (c <= 1.0)).all()
        first = meshio.read(pvd.parent / datasets[0].get("file", ""))
        np.testing.assert_array_equal(first.points, model.points)
        mid = meshio.read(pvd.parent / datasets[60].get("file", ""))  # plateau, c = 1
        assert np.abs(mid.point_data["displacement"]).max() > 1.0
        np.testing.assert_array_equal(mid.point_data["contraction"], 1.0)


def test_lv_cylinder_no_frames(tmp_path: Path) -> None:
    code, _, _ = run_cli(["lv-cylinder", "--max-contraction", "0.2", *SMALL, "--no-frames",
                          "--out", str(tmp_path), "--quiet"])
    assert code == 0
    assert not list(tmp_path.glob("amc_*")) and not list(tmp_path.rglob("*.vtu"))
    assert set(read_json(tmp_path / "summary.json")["max_contraction"]) == {"0.20"}
    assert (tmp_path / "timeseries.csv").is_file() and is_png(tmp_path / "measures.png")
    assert read_json(tmp_path / "run.json")["config"]["write_frames"] is False


def test_lv_cylinder_curve_file(tmp_path: Path) -> None:
    """A CSV curve replaces Fig. 5A: this one rises from t = 0, so the wall thickens at
    once, where Fig. 5A would hold it at rest until t = 0.25."""
    curve = tmp_path / "curve.csv"
    curve.write_text("phase,value\n0.0,0.0\n0.2,1.0\n0.6,1.0\n1.0,0.0\n", encoding="utf-8")
    out = tmp_path / "out"
    code, _, _ = run_cli(["lv-cylinder", "--max-contraction", "0.4", *SMALL, "--no-frames",
                          "--curve", str(curve), "--out", str(out), "--quiet"])
    assert code == 0
    run = read_json(out / "run.json")
    assert run["config"]["curve_file"] == str(curve)
    assert run["simulation"]["curve"] == {"kind": "linear", "phases": [0.0, 0.2, 0.6, 1.0],
                            "values": [0.0, 1.0, 1.0, 0.0]}
    with open(out / "timeseries.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    w = {round(float(r["time_s"]), 6): float(r["W_mm"]) for r in rows}
    assert w[0.1] > 10.5  # half way up the ramp already: a thicker wall (mm)
    # The rest wall thickness of the exact mesh geometry: round-off only (1e-12 mm).
    assert w[0.0] == pytest.approx(10.0, abs=1e-12)


BAD_LV = [
    (["--dt", "-0.01"], "--dt"),
    (["--dt", "0"], "--dt"),
    (["--dt", "nan"], "--dt"),
    (["--max-contraction", "1.0"], "--max-contraction"),
    (["--max-contraction", "0.3", "-0.1"], "--max-contraction"),
    (["--damping", "1.5"], "--damping"),
    (["--cycle", "0"], "--cycle"),
    (["--stiffness-iterations", "0"], "--stiffness-iterations"),
    (["--resolution", "3", "16"], "--resolution"),
    (["--weights", "fibrous"], "--weights"),
]


@pytest.mark.parametrize(("args", "option"), BAD_LV, ids=[" ".join(a) for a, _ in BAD_LV])
def test_lv_cylinder_bad_option_values(tmp_path: Path, args: list[str], option: str) -> None:
    argv = ["lv-cylinder", *SMALL, "--no-frames", "--out", str(tmp_path / "out"), "--quiet",
            *args]
    code, stdout, stderr = run_cli(argv)
    assert code == 2
    assert option in stderr
    assert "Traceback" not in stderr and stdout == ""
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_lv_cylinder_missing_curve_file(tmp_path: Path) -> None:
    missing = tmp_path / "no-such-curve.csv"
    code, stdout, stderr = run_cli(["lv-cylinder", *SMALL, "--no-frames", "--curve",
                                    str(missing), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 2
    assert stderr.startswith("cardiokin lv-cylinder: error:")
    assert "contraction curve" in stderr and str(missing) in stderr
    assert "Traceback" not in stderr and stdout == ""
    assert not (tmp_path / "out" / "summary.json").exists()


def test_lv_cylinder_bad_curve_file(tmp_path: Path) -> None:
    curve = tmp_path / "curve.csv"
    curve.write_text("phase,value\n0.0,0.0\n0.5,1.7\n1.0,0.0\n", encoding="utf-8")
    code, _, stderr = run_cli(["lv-cylinder", *SMALL, "--no-frames", "--curve", str(curve),
                               "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 2
    assert f"{curve}:3" in stderr and "1.7" in stderr  # file, line and value


def test_lv_cylinder_odd_circumferential_resolution(tmp_path: Path) -> None:
    code, stdout, stderr = run_cli(["lv-cylinder", "--resolution", "3", "15", "5",
                                    "--no-frames", "--out", str(tmp_path), "--quiet"])
    assert code == 2
    assert "circumferential" in stderr and "even" in stderr and "15" in stderr
    assert "Traceback" not in stderr and stdout == ""


def test_lv_cylinder_dt_longer_than_the_cycle(tmp_path: Path) -> None:
    code, _, stderr = run_cli(["lv-cylinder", *SMALL, "--no-frames", "--dt", "2",
                               "--out", str(tmp_path), "--quiet"])
    assert code == 2
    assert "dt" in stderr and "cycle" in stderr


@pytest.mark.parametrize("command", [["lv-cylinder", *SMALL, "--no-frames"],
                                     ["sheet", "--spacing", "20"]])
def test_negative_threads(tmp_path: Path, command: list[str]) -> None:
    """Exit 2 with a message, not an OverflowError traceback from the core's usize."""
    code, _, stderr = run_cli([*command, "--threads", "-1", "--out", str(tmp_path), "--quiet"])
    assert code == 2 and "--threads" in stderr and "Traceback" not in stderr


# -- sheet -------------------------------------------------------------------------------

def test_sheet_writes_summary_and_figure(tmp_path: Path) -> None:
    code, stdout, _ = run_cli(["sheet", "--spacing", "20", "--out", str(tmp_path), "--quiet"])
    assert code == 0
    summary = read_json(tmp_path / "summary.json")
    assert json.loads(stdout) == summary
    sag = summary["max_sag_mm"]
    assert set(sag) == {"horizontal", "vertical", "slanted"}
    assert all(math.isfinite(v) and v > 0 for v in sag.values())
    # Fig. 3 (see test_paper_claims): stiffer along the fibres, so vertical sags least.
    assert sag["vertical"] < sag["slanted"] < sag["horizontal"]
    for case in summary["cases"].values():
        assert case["at_rest"] is True and case["frames_to_rest"] > 0
    assert is_png(tmp_path / "rest_shapes.png")
    run = read_json(tmp_path / "run.json")
    assert run["experiment"] == "sheet" and run["config"]["spacing"] == 20.0


def test_sheet_single_fibre_case(tmp_path: Path) -> None:
    code, _, _ = run_cli(["sheet", "--spacing", "20", "--fibers", "vertical", "--out",
                          str(tmp_path), "--quiet"])
    assert code == 0
    assert set(read_json(tmp_path / "summary.json")["max_sag_mm"]) == {"vertical"}


@pytest.mark.parametrize("spacing", ["-5", "0"])
def test_sheet_bad_spacing(tmp_path: Path, spacing: str) -> None:
    code, _, stderr = run_cli(["sheet", "--spacing", spacing, "--out", str(tmp_path),
                               "--quiet"])
    assert code == 2
    assert "spacing" in stderr and "Traceback" not in stderr


def test_sheet_unknown_fibres(tmp_path: Path) -> None:
    code, _, stderr = run_cli(["sheet", "--fibers", "diagonal", "--out", str(tmp_path)])
    assert code == 2 and "--fibers" in stderr


# -- bench -------------------------------------------------------------------------------

def test_bench_json_rows(tmp_path: Path) -> None:
    target = tmp_path / "bench.json"
    code, stdout, _ = run_cli(["bench", "--sizes", "300", "--threads", "1", "--frames", "1",
                               "--no-oracle", "--heart-setup", "--json", str(target)])
    assert code == 0
    rows = read_json(target)
    # Floating on each path of bench.PATHS this machine runs apart, then held by a
    # pericardium (on the reference path).
    from cardiokin.bench import PATHS

    assert isinstance(rows, list) and 2 <= len(rows) <= len(PATHS) + 1
    row, held = rows[0], rows[-1]
    assert set(row) >= BENCH_KEYS and set(held) >= BENCH_KEYS
    radial, circumferential, axial = cylinder_for_vertices(300)
    assert row["vertices"] == radial * circumferential * axial
    assert row["stiffness_iterations"] == 10 and row["threads"] == 1
    assert row["solver"] == "core"
    # Behaviour, not speed: the numbers are there and make sense as quantities.
    assert math.isfinite(row["ms_per_frame"]) and row["ms_per_frame"] > 0
    assert math.isfinite(row["bytes_per_vertex"]) and row["bytes_per_vertex"] > 0
    assert math.isfinite(row["setup_s"]) and row["setup_s"] >= 0
    assert "| solver | vertices |" in stdout and "| core | " in stdout
    assert held["solver"] == "core+pericardium" and held["vertices"] == row["vertices"]
    assert held["bytes_per_vertex"] > row["bytes_per_vertex"]  # the surface and tracking
    assert math.isfinite(held["ms_per_frame"]) and held["ms_per_frame"] > 0
    assert "| core+pericardium | " in stdout and "Pericardium (frames alternating" in stdout


def test_bench_rows_per_size_and_thread_count(tmp_path: Path) -> None:
    target = tmp_path / "bench.json"
    code, _, _ = run_cli(["bench", "--sizes", "100", "200", "--threads", "1", "2", "--frames",
                          "1", "--stiffness-iterations", "2", "--no-oracle", "--heart-setup",
                          "--json", str(target)])
    assert code == 0
    rows = read_json(target)
    # Per size and thread count: the floating paths, then the held frame (last).
    held = [r for r in rows if r["solver"] == "core+pericardium"]
    assert [(r["vertices"], r["threads"]) for r in held] == [
        (held[0]["vertices"], 1), (held[0]["vertices"], 2),
        (held[2]["vertices"], 1), (held[2]["vertices"], 2)]
    assert held[0]["vertices"] < held[2]["vertices"]
    blocks = [i for i, r in enumerate(rows) if r["solver"] == "core+pericardium"]
    assert blocks[-1] == len(rows) - 1 and all(rows[i - 1]["solver"] == "core" for i in blocks)
    assert all(r["stiffness_iterations"] == 2 for r in rows)


def test_bench_heart_setup_rows(tmp_path: Path) -> None:
    target = tmp_path / "bench.json"
    code, stdout, _ = run_cli(["bench", "--sizes", "100", "--threads", "1", "--frames", "1",
                               "--no-oracle", "--heart-setup", "A", "--json", str(target)])
    assert code == 0 and "| heart model | vertices | meshing s |" in stdout
    assert all(set(r) >= BENCH_KEYS for r in read_json(target))  # solver rows only
    setup = read_json(tmp_path / "bench_setup.json")[0]
    assert setup["model"] == "A" and setup["vertices"] > 2000
    assert all(setup[k] > 0 for k in ("meshing_s", "fibers_s", "core_setup_s"))


@pytest.mark.parametrize("args", [["--sizes", "0"], ["--threads", "0"], ["--frames", "x"]])
def test_bench_bad_values(args: list[str]) -> None:
    code, _, stderr = run_cli(["bench", "--no-oracle", *args])
    assert code == 2 and args[0] in stderr


# -- help ----------------------------------------------------------------------------------

@pytest.mark.parametrize(("command", "units"), [
    ([], ["mm", "s", "g"]),
    (["lv-cylinder"], ["seconds", "degrees"]),
    (["sheet"], ["mm", "m/s^2"]),
    (["bench"], ["ms/frame", "bytes per vertex"]),
])
def test_help_exits_zero_and_mentions_units(command: list[str], units: list[str]) -> None:
    code, stdout, _ = run_cli([*command, "--help"])
    assert code == 0
    text = " ".join(stdout.split())  # argparse wraps lines
    assert text.startswith("usage: cardiokin")
    for unit in units:
        assert unit in text, unit


def test_version_and_unknown_command() -> None:
    code, stdout, _ = run_cli(["--version"])
    assert code == 0 and stdout.startswith("cardiokin ")
    code, _, stderr = run_cli(["beat-faster"])
    assert code == 2 and "beat-faster" in stderr
    code, _, _ = run_cli([])
    assert code == 2


def test_lv_cylinder_refuses_dt_longer_than_cycle_before_writing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "never"
    code = main(["lv-cylinder", "--dt", "2", "--resolution", "3", "16", "5", "--out", str(out),
                 "--quiet"])
    assert code == 2
    assert "dt" in capsys.readouterr().err
    assert not (out / "run.json").exists()  # nothing written for a run that cannot start
