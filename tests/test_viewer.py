"""`cardiokin export-web` and `cardiokin view` through cardiokin.cli.main: the static
folder, the model sources, the local server, and the message when the app is not built."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from cardiokin.cli import main
from cardiokin.io.formats import write_model
from cardiokin.io.web_model import read_web_model
from cardiokin.model import Model
from cardiokin.ordering import VertexOrder
from meshes import block_mesh, smooth_fibers

ROOT = Path(__file__).resolve().parents[1]


def stand_in_app(folder: Path) -> Path:
    """A stand-in for the built app (what `npm run build` puts in viewer/app) in `folder`."""
    (folder / "assets").mkdir(parents=True)
    (folder / "index.html").write_text("<!doctype html><title>cardiokin</title>\n")
    (folder / "assets" / "index.js").write_text("export {};\n")
    (folder / "cardiokin.wasm").write_bytes(b"\0asm\1\0\0\0")
    return folder


@pytest.fixture
def app(tmp_path: Path) -> Path:
    return stand_in_app(tmp_path / "app")


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    """A scenario of the small built-in LV cylinder (1.2k vertices)."""
    path = tmp_path / "cylinder.toml"
    path.write_text('[model]\nbuiltin = "lv-cylinder"\n\n[solver]\nmax_contraction = 0.3\n')
    return path


def test_export_web_writes_a_self_contained_folder(tmp_path: Path, app: Path, scenario: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "site"
    code = main(["export-web", str(out), "--model", str(scenario), "--app", str(app),
                 "--cache", str(tmp_path / "cache")])
    assert code == 0
    info = json.loads(capsys.readouterr().out)
    assert info["model"] == "lv_cylinder" and info["vertices"] == 1200
    assert (out / "index.html").read_text() == (app / "index.html").read_text()
    assert (out / "assets" / "index.js").is_file()
    assert (out / "cardiokin.wasm").read_bytes() == b"\0asm\1\0\0\0"
    web = read_web_model(out / "model")  # where the page looks by default
    assert web.meta["solver"]["max_contraction"] == 0.3  # the scenario's, not the default
    assert web.meta["vertices"] == 1200


def test_export_web_model_only_needs_no_app(tmp_path: Path, scenario: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export-web", str(tmp_path), "--model-only", "--model", str(scenario),
                 "--cache", str(tmp_path / "cache")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache", "cylinder.toml", "model"]
    assert read_web_model(tmp_path / "model").meta["name"] == "lv_cylinder"


def test_a_model_file_is_accepted_with_its_fibres(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    points, tets = block_mesh(3, 2, 2, spacing=2.0, jitter=0.05)
    fibers = smooth_fibers(points)
    write_model(tmp_path / "block.vtu", Model(points, tets, fibers=fibers, name="block"))
    assert main(["export-web", str(tmp_path / "site"), "--model-only", "--model",
                 str(tmp_path / "block.vtu")]) == 0
    web = read_web_model(tmp_path / "site" / "model")
    order = VertexOrder.of_mesh(len(points), tets)  # the core's numbering, as written
    # Positions written as float64 and read back: equal up to round-off (default rtol 1e-7).
    np.testing.assert_allclose(order.to_user(web.arrays["positions"]), points)
    # The file's own fibres (as written, in float64), not rule-based ones.
    np.testing.assert_allclose(order.to_user(web.arrays["fibers"]), fibers, atol=1e-12)


def test_without_the_built_app_both_commands_say_how_to_build_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "no-app"
    empty.mkdir()
    assert main(["export-web", str(tmp_path / "site"), "--app", str(empty)]) == 2
    assert "make web-app" in capsys.readouterr().err
    assert main(["view", "--no-browser", "--app", str(empty)]) == 2
    assert "make web-app" in capsys.readouterr().err
    assert not (tmp_path / "site" / "model").exists()  # refused before any work


def test_a_missing_model_source_is_named(tmp_path: Path, app: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export-web", str(tmp_path / "site"), "--model-only", "--model",
                 str(tmp_path / "nope.vtu")]) == 2
    assert "nope.vtu" in capsys.readouterr().err


def fetch(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status, r.headers.get("Content-Type", ""), r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, "", b""


def test_view_serves_app_and_model_on_localhost_and_stops_on_ctrl_c(
        tmp_path: Path, app: Path, scenario: Path) -> None:
    code = ("import sys; from cardiokin.cli import main; sys.exit(main(sys.argv[1:]))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "python"),
                                                        os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-c", code, "view", "--no-browser", "--port", "0",
                             "--model", str(scenario), "--app", str(app), "--cache",
                             str(tmp_path / "cache")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        match = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert match, line
        url = match.group(0)
        status, _, body = fetch(url)
        assert status == 200 and b"cardiokin" in body
        status, kind, _ = fetch(url + "cardiokin.wasm")
        assert (status, kind) == (200, "application/wasm")
        status, kind, body = fetch(url + "model/model.json")
        assert status == 200 and json.loads(body)["vertices"] == 1200
        assert fetch(url + "model/model.bin")[0] == 200
        assert fetch(url + "model/../cylinder.toml")[0] == 404
        assert fetch(url + "model/%2e%2e/cylinder.toml")[0] == 404
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
        assert proc.returncode == 0, err
        assert "stopped" in err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
