"""`cardiokin bench`: the core's benchmark table (ms/frame, memory, setup)."""

from __future__ import annotations

import argparse
import platform
import shutil
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

from cardiokin.assembly import build_model, build_timing
from cardiokin.bench import (
    SIZES,
    THREADS,
    WASM_CYLINDER,
    WASM_PRECISIONS,
    BenchRow,
    format_setup,
    format_table,
    model_of_size,
    rows_as_dicts,
    run_bench,
    shuffled,
    time_heart_setup,
    time_wasm,
    with_ratios,
)
from cardiokin.cli._common import (
    cache_folder,
    frame_count,
    positive_int,
    stiffness_iterations,
    thread_count,
)
from cardiokin.errors import InputError
from cardiokin.io.atomic import write_json
from cardiokin.io.paths import check_output_folder
from cardiokin.scenario import Scenario, load_scenario, parse_scenario
from cardiokin.sweep.bench import RUNS as SWEEP_RUNS
from cardiokin.sweep.bench import format_sweep_table, run_sweep_bench
from cardiokin.viewer.export import write_model_folder
from cardiokin.viewer.prepare import write_web_model

HELP = "time the kinematic core at M = 10 on LV cylinders of 1.2k-115k vertices"


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(name, help=HELP, description=HELP + " with 1 and 2 threads; prints a "
                       "Markdown table (ms/frame, frames/s, solver bytes per vertex, setup s).")
    p.add_argument("--sizes", type=positive_int, nargs="*", default=list(SIZES),
                   metavar="N", help="approximate vertex counts")
    p.add_argument("--threads", type=_threads, nargs="+", default=list(THREADS),
                   help="thread counts, 1 up to the machine's cores")
    p.add_argument("--stiffness-iterations", type=stiffness_iterations, default=10, metavar="M")
    p.add_argument("--frames", type=frame_count, default=7, help="timed frames per row")
    p.add_argument("--no-oracle", action="store_true", help="skip the NumPy oracle frame")
    p.add_argument("--heart-setup", nargs="*", choices=["A", "B", "C"], default=["C"],
                   metavar="MODEL", help="time meshing, fibres and core setup of these "
                   "built-in heart models (default C, the 29k-vertex one; none to skip)")
    p.add_argument("--sweep-workers", type=positive_int, nargs="*", default=[], metavar="N",
                   help="also time sweeps (cardiokin.sweep) of one-beat runs of heart model "
                   "A on local Dask clusters of these worker counts, e.g. 1 2 (default: none)")
    p.add_argument("--sweep-runs", type=positive_int, default=SWEEP_RUNS, metavar="N",
                   help=f"beats per timed sweep (default {SWEEP_RUNS})")
    p.add_argument("--hearts", nargs="*", choices=["A", "B", "C"], default=[],
                   metavar="MODEL", help="also time the built-in four-chamber heart at these "
                   "resolutions (unstructured meshes), in both vertex orders")
    p.add_argument("--scenarios", nargs="*", default=[], metavar="FILE",
                   help="also time the models of these scenario files (an imported heart), "
                   "named by the file, in both vertex orders")
    p.add_argument("--shuffled", type=positive_int, nargs="*", default=[], metavar="N",
                   help="also time cylinders of about N vertices numbered at random, in both "
                   "vertex orders")
    p.add_argument("--wasm", metavar="FILE", help="also time the hearts and scenarios in this "
                   "wasm build of the core (crates/wasm) under node, one thread")
    p.add_argument("--wasm-runner", metavar="FILE", default="web/scripts/run-wasm.mjs",
                   help="the node script that runs --wasm on a web model folder (default "
                   "%(default)s)")
    p.add_argument("--cache", metavar="DIR", help="model cache folder")
    p.add_argument("--json", metavar="FILE", help="also write the rows as JSON")


def _threads(text: str) -> int:
    value = thread_count(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be at least 1 (each row times a given count)")
    return value


def _progress(line: str) -> None:
    print(line, file=sys.stderr)


def _scenarios(args: argparse.Namespace) -> list[tuple[str, Scenario]]:
    """(mesh name, scenario) of every heart and scenario file asked for."""
    out = [(f"heart-{r}", parse_scenario({"model": {"builtin": "four-chamber",
                                                     "resolution": r}})) for r in args.hearts]
    return out + [(Path(f).stem, load_scenario(f)) for f in args.scenarios]


def _wasm_tools(args: argparse.Namespace) -> tuple[str, Path, Path] | None:
    """(node, runner, wasm file), checked before any timing; None without --wasm."""
    if args.wasm is None:
        return None
    node = shutil.which("node")
    if node is None:
        raise InputError("--wasm needs node (Node.js 20) on the PATH")
    for name, value in (("--wasm", args.wasm), ("--wasm-runner", args.wasm_runner)):
        if not Path(value).is_file():
            raise InputError(f"{name} {value}: no such file")
    return node, Path(args.wasm_runner), Path(args.wasm)


def _wasm_rows(wasm: tuple[str, Path, Path], scenarios: list[tuple[str, Scenario]],
               cache: Path | None, args: argparse.Namespace) -> list[BenchRow]:
    """Each scenario's web model (as `cardiokin export-web` writes it, floating like the
    native rows it is compared with), and the WASM_CYLINDER cylinder's where the native
    rows time that size, timed in wasm."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="cardiokin-bench-") as folder:
        folders = []
        if WASM_CYLINDER in args.sizes:
            folders.append(("cylinder", _write_cylinder_folder(Path(folder) / "cylinder",
                                                               WASM_CYLINDER)))
        folders += [(mesh, _write_floating(Path(folder) / mesh, s, cache)) for mesh, s in scenarios]
        for mesh, model_folder in folders:
            for precision in WASM_PRECISIONS:
                row = time_wasm(*wasm, model_folder, mesh, args.stiffness_iterations,
                                args.frames, precision)
                _progress(f"wasm {mesh} {precision}: {row.ms_per_frame:.2f} ms/frame")
                rows.append(row)
    return rows


def _write_floating(folder: Path, s: Scenario, cache: Path | None) -> Path:
    write_model_folder(folder, replace(s, boundary=replace(s.boundary, pericardium=False)), cache)
    return folder


def _write_cylinder_folder(folder: Path, n_vertices: int) -> Path:
    """The benchmark's structured cylinder of about `n_vertices`, with the built-in
    lv-cylinder's timing, as a web model (floating, the native rows' numbering)."""
    s = parse_scenario({"model": {"builtin": "lv-cylinder"}})
    model = model_of_size(n_vertices)
    timing, kwargs, activation = build_timing(model, s)
    write_web_model(folder, model, timing, kwargs, activation, s.solver, None)
    return folder


def run(args: argparse.Namespace) -> int:
    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()}",
          file=sys.stderr)
    wasm = _wasm_tools(args)
    cache = cache_folder(args)
    scenarios = _scenarios(args)
    models = [(mesh, build_model(s, cache)[0]) for mesh, s in scenarios]
    models += [("cylinder-shuffled", shuffled(model_of_size(n))) for n in args.shuffled]
    rows = run_bench(args.sizes, args.threads, args.stiffness_iterations, args.frames,
                     None if args.no_oracle else 2500, progress=_progress, models=models)
    if wasm is not None:
        rows = with_ratios(rows + _wasm_rows(wasm, scenarios, cache, args))
    print(format_table(rows))
    setup = [time_heart_setup(m) for m in args.heart_setup]
    if setup:
        print()
        print(format_setup(setup))
    sweep = run_sweep_bench(args.sweep_workers, args.sweep_runs, progress=lambda line: print(
        line, file=sys.stderr)) if args.sweep_workers else []
    if sweep:
        print()
        print(format_sweep_table(sweep))
    if args.json:
        check_output_folder(Path(args.json).parent, "the folder of --json")
        # A list of solver rows (the oracle is one of them); the heart setup rows, which have
        # other columns, go beside it as FILE_setup.json.
        write_json(args.json, rows_as_dicts(rows))
        if setup:
            path = Path(args.json)
            write_json(path.with_name(f"{path.stem}_setup{path.suffix}"), rows_as_dicts(setup))
        if sweep:
            path = Path(args.json)
            write_json(path.with_name(f"{path.stem}_sweep{path.suffix}"),
                       [r.as_dict() for r in sweep])
    return 0
