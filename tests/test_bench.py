"""`cardiokin bench --json`: every row names its mesh, backend, precision, SIMD level and
vertex order, and its ratio is its ms/frame over the reference path's on the same mesh in
the same run. Behaviour only: no test here depends on how fast anything is."""

from __future__ import annotations

import contextlib
import io
import json
import math
import shutil
from pathlib import Path
from typing import Any

import pytest

from cardiokin.bench import (
    REFERENCE_PRECISION,
    WASM_CYLINDER,
    WASM_ISA,
    WASM_PRECISIONS,
    BenchRow,
    is_reference,
    time_core,
    with_ratios,
)
from cardiokin.cli import main
from cardiokin.geometry import lv_cylinder
from cardiokin.io.formats import write_model
from cardiokin.supports import Supports

ROOT = Path(__file__).resolve().parents[1]
WASM = ROOT / "web" / "public" / "cardiokin.wasm"
RUNNER = ROOT / "web" / "scripts" / "run-wasm.mjs"
STORY = {"mesh", "backend", "precision", "isa", "vertex_order", "ratio"}


def bench(tmp_path: Path, *args: str) -> tuple[list[dict[str, Any]], str]:
    target = tmp_path / "bench.json"
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(["bench", "--frames", "1", "--stiffness-iterations", "2", "--no-oracle",
                     "--heart-setup", *args, "--json", str(target)])
    assert code == 0
    rows: list[dict[str, Any]] = json.loads(target.read_text())
    return rows, out.getvalue()


def reference_of(row: dict[str, Any], rows: list[dict[str, Any]]) -> dict[str, Any]:
    [ref] = [r for r in rows if is_reference(BenchRow(**r)) and r["mesh"] == row["mesh"]
             and r["vertices"] == row["vertices"]]
    return ref


def check_ratios(rows: list[dict[str, Any]]) -> None:
    for r in rows:
        ref = reference_of(r, rows)
        # The same division of the same two numbers: exact.
        assert r["ratio"] == r["ms_per_frame"] / ref["ms_per_frame"], r
    assert all(r["ratio"] == 1.0 for r in rows if is_reference(BenchRow(**r)))


def test_rows_carry_the_story_columns_and_consistent_ratios(tmp_path: Path) -> None:
    rows, table = bench(tmp_path, "--sizes", "300", "--threads", "1", "2", "--shuffled", "400")
    assert all(set(r) >= STORY for r in rows)
    assert {r["mesh"] for r in rows} == {"cylinder", "cylinder-shuffled"}
    assert {r["backend"] for r in rows} == {"native"}
    assert {r["precision"] for r in rows} == {"f32", "f64"}  # every path of PATHS is timed
    assert all(r["isa"] for r in rows)  # the level each path ran on, named
    given = [r["threads"] for r in rows
             if r["mesh"] != "cylinder" and r["vertex_order"] == "given"]
    assert given == [1, 2]  # the model's own order, at the reference path only
    check_ratios(rows)
    assert all(0 < r["ms_fastest"] <= r["ms_per_frame"] for r in rows)  # a median's floor
    assert any(r["ratio"] != 1.0 for r in rows)  # the check above compared real pairs
    assert "| ratio |" in table and "Vertex order, the model's own -> reverse" in table


def test_a_row_without_a_reference_has_no_ratio() -> None:
    lone = BenchRow(100, 10, 2, 3.0, 800.0, 0.01, 12.0, mesh="heart-A")
    [row] = with_ratios([lone])
    assert math.isnan(row.ratio)


def test_a_held_frame_is_timed_with_the_supports_given() -> None:
    model = lv_cylinder(radial=2, circumferential=16, axial=4)
    free = time_core(model, 1, 2, 1)
    held = time_core(model, 1, 2, 1, supports=Supports.pericardium(model))
    assert (free.solver, held.solver) == ("core", "core+pericardium")
    assert held.bytes_per_vertex > free.bytes_per_vertex  # the surface and its tracking


@pytest.mark.skipif(shutil.which("node") is None or not WASM.is_file(),
                    reason="needs node and the built wasm core (make web-app)")
def test_wasm_rows_are_timed_under_node_against_the_native_reference(tmp_path: Path) -> None:
    write_model(tmp_path / "cylinder.vtu", lv_cylinder(radial=2, circumferential=16, axial=4))
    scenario = tmp_path / "small.toml"
    scenario.write_text(f'[model]\nfile = "{tmp_path / "cylinder.vtu"}"\n'
                        '[fibers]\nmethod = "model"\n')
    rows, _ = bench(tmp_path, "--sizes", "100", "--threads", "1", "--scenarios", str(scenario),
                    "--wasm", str(WASM), "--wasm-runner", str(RUNNER))
    wasms = [r for r in rows if r["backend"] == "wasm"]
    assert [r["precision"] for r in wasms] == list(WASM_PRECISIONS)
    wasm = wasms[-1]
    assert wasm["mesh"] == "small" and wasm["isa"] == WASM_ISA and wasm["threads"] == 1
    assert wasm["precision"] == REFERENCE_PRECISION
    assert wasm["vertices"] == lv_cylinder(radial=2, circumferential=16, axial=4).n_vertices
    assert math.isfinite(wasm["ms_per_frame"]) and wasm["ms_per_frame"] > 0
    check_ratios(rows)


@pytest.mark.skipif(shutil.which("node") is None or not WASM.is_file(),
                    reason="needs node and the built wasm core (make web-app)")
def test_the_7k_cylinder_is_timed_in_wasm_where_the_native_rows_time_it(tmp_path: Path) -> None:
    rows, _ = bench(tmp_path, "--sizes", str(WASM_CYLINDER), "--threads", "1",
                    "--wasm", str(WASM), "--wasm-runner", str(RUNNER))
    wasms = [r for r in rows if r["backend"] == "wasm"]
    expected = [("cylinder", p) for p in WASM_PRECISIONS]
    assert [(r["mesh"], r["precision"]) for r in wasms] == expected
    native = [r for r in rows if r["backend"] == "native" and r["mesh"] == "cylinder"]
    assert {r["vertices"] for r in wasms} == {r["vertices"] for r in native}
    assert all(math.isfinite(r["ratio"]) for r in wasms)  # against the native reference
