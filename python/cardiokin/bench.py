"""The benchmark of the kinematic core: ms/frame at M = 10 on structured LV cylinders of
about 1.2k–115k vertices, with 1 and 2 threads, floating and held by a pericardium (its
epicardium sliding on the rest epicardium, `cardiokin.supports`), solver memory per vertex,
setup time, and the same frame by the NumPy oracle for the speed-up ratio. Any other model
(the built-in hearts, imported or shuffled meshes) is timed in both vertex orders (the
core's reverse Cuthill–McKee and the model's own), and a wasm build under node.

Every floating frame in the RCM order is timed on each of PATHS (f64 at the target's
baseline SIMD level, f64 and f32 at the widest level the CPU has). Every row carries its
mesh, backend, precision and SIMD level, and its `ratio`: its ms/frame over that of the
reference path (native, f64, the baseline level, one thread, RCM order) on the same mesh in
the same run, which holds on a loaded machine where the times themselves do not.

A benchmark, never a test: numbers depend on the machine and on what else runs on it, so
each timing is the median of several frames after a warm-up frame.
"""

from __future__ import annotations

import json
import math
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from cardiokin import _core, limits
from cardiokin.errors import InputError
from cardiokin.geometry import cylinder_for_vertices, lv_cylinder
from cardiokin.model import Model
from cardiokin.ordering import VertexOrder
from cardiokin.params import Precision
from cardiokin.simulation import core_solver, hold, vertex_order
from cardiokin.supports import Supports

SIZES = (1200, 2500, 7000, 29000, 115000)
THREADS = (1, 2)

#: The native paths a floating frame is timed on: (precision, SIMD level), the level
#: "baseline" (the target's: SSE2 on x86-64) or None (the widest the CPU has). The first is
#: the reference every ratio is taken against; a path the CPU runs as another (no wider
#: level than the baseline) is timed once.
PATHS: tuple[tuple[Precision, str | None], ...] = (("f64", "baseline"), ("f64", None),
                                                   ("f32", None))
REFERENCE_PRECISION = PATHS[0][0]  # at the baseline level, _core.BASELINE_ISA
#: The wasm build's SIMD level (.cargo/config.toml: 128-bit lanes) and the precisions its
#: rows are timed in (the viewer's f32 default first).
WASM_ISA = "simd128"
WASM_PRECISIONS = ("f32", "f64")
#: The structured cylinder the wasm rows time besides the hearts (issue 12's 7k mesh), a
#: size the native rows time too, so its wasm rows get ratios.
WASM_CYLINDER = 7000
#: The two vertex orders a row may time (`cardiokin.ordering`).
ORDERS = {"rcm": True, "given": False}


@dataclass
class BenchRow:
    vertices: int
    stiffness_iterations: int
    threads: int
    ms_per_frame: float
    bytes_per_vertex: float
    setup_s: float
    pairs_per_vertex: float
    solver: str = "core"
    mesh: str = "cylinder"
    backend: str = "native"
    precision: str = REFERENCE_PRECISION
    isa: str = ""
    vertex_order: str = "rcm"
    #: ms_per_frame over the reference row's (module docstring); NaN without one.
    ratio: float = math.nan
    #: The fastest timed frame (ms): the closest to the cost on an idle machine.
    ms_fastest: float = math.nan


def model_of_size(n_target: int) -> Model:
    radial, circumferential, axial = cylinder_for_vertices(n_target)
    return lv_cylinder(radial=radial, circumferential=circumferential, axial=axial)


def shuffled(model: Model, seed: int = 0) -> Model:
    """The same mesh with its vertices numbered at random (what an unordered file gives)."""
    o = VertexOrder.from_order(np.random.default_rng(seed).permutation(model.n_vertices))
    return Model(o.to_internal(model.points), o.renumber(model.tets),
                 fibers=o.to_internal(model.require_fibers()), labels=o.to_internal(model.labels),
                 masses=o.to_internal(model.masses), label_names=model.label_names,
                 name=f"{model.name} (shuffled)")


def time_core(model: Model, threads: int, iterations: int, frames: int,
              reorder: bool = True, supports: Supports | None = None) -> BenchRow:
    """The model's frame (see `time_cores`), floating, or held by `supports`."""
    if supports is not None:
        return time_cores(model, threads, iterations, frames, pericardium=True, orders=(),
                          supports=supports)[0]
    order = "rcm" if reorder else "given"
    return time_cores(model, threads, iterations, frames, orders=(order,))[0]


def time_cores(model: Model, threads: int, iterations: int, frames: int,
               pericardium: bool = False, orders: Sequence[str] = ("rcm",),
               mesh: str = "cylinder", supports: Supports | None = None) -> list[BenchRow]:
    """ms/frame of the core on `model` in each vertex order of `orders` (ORDERS), and with
    `pericardium` also of the same model held by `supports` (default
    `Supports.pericardium(model)`; RCM order); their frames alternate, so that a load on
    the machine slows them alike and the cost of the supports or of an order is their
    difference. The setup time includes the vertex order."""
    threads = limits.thread_count(threads)
    iterations = limits.stiffness_iterations(iterations)
    limits.check_frame_work(model.n_vertices, iterations)
    variants = [("core", False, order, path) for order in orders
                for path in (PATHS if order == "rcm" else PATHS[:1])]
    variants += [("core+pericardium", True, "rcm", PATHS[0])] if pericardium else []
    solvers, rows, seen = [], [], set()
    for name, held, order_name, (precision, level) in variants:
        start = time.perf_counter()
        order = vertex_order(model, ORDERS[order_name])
        solver = core_solver(model, order, threads=threads, precision=precision, isa=level)
        if held:
            hold(solver, supports or Supports.pericardium(model), order)
        if (name, order_name, solver.precision, solver.isa) not in seen:
            seen.add((name, order_name, solver.precision, solver.isa))
            solvers.append((solver, time.perf_counter() - start, name, order_name))
    contraction = np.full(model.n_vertices, 0.8)
    times: list[list[float]] = [[] for _ in solvers]
    for _ in range(frames + 1):  # the first frame warms caches and the thread pool
        for (solver, *_), spent in zip(solvers, times, strict=True):
            start = time.perf_counter()
            solver.step(contraction, 0.5, iterations, 0.01)
            spent.append(time.perf_counter() - start)
    pairs = len(solvers[0][0].region_members) / model.n_vertices
    for (solver, setup, name, order_name), spent in zip(solvers, times, strict=True):
        rows.append(BenchRow(model.n_vertices, iterations, threads,
                             1e3 * float(np.median(spent[1:])),
                             solver.memory_bytes / model.n_vertices, setup, pairs, name,
                             mesh=mesh, precision=solver.precision, isa=solver.isa,
                             vertex_order=order_name, ms_fastest=1e3 * min(spent[1:])))
    return rows


def time_wasm(node: str, runner: Path, wasm: Path, model_folder: Path, mesh: str,
              iterations: int, frames: int, precision: str = WASM_PRECISIONS[0]) -> BenchRow:
    """ms/frame (median) of the wasm core (one thread) on a web model folder under node, by
    `web/scripts/run-wasm.mjs`: the page's model (RCM-ordered by the export) and timing."""
    command = [node, str(runner), "--wasm", str(wasm), "--model", str(model_folder),
               "--frames", str(frames), "--iterations", str(iterations),
               "--warmup", str(WASM_WARMUP_FRAMES), "--precision", precision]
    done = subprocess.run(command, capture_output=True, text=True, timeout=3600)
    if done.returncode != 0:
        raise InputError(f"the wasm run of {mesh} failed: {done.stderr.strip()[-500:]}")
    out = json.loads(done.stdout)
    return BenchRow(int(out["vertices"]), iterations, 1, float(out["ms_per_frame"]),
                    math.nan, math.nan, math.nan, mesh=mesh, backend="wasm", isa=WASM_ISA,
                    precision=precision,
                    ms_fastest=float(out["ms_fastest"]))


#: V8 runs new wasm on its baseline compiler until the optimised code is ready
#: (run-wasm.mjs): frames stepped before timing.
WASM_WARMUP_FRAMES = 20


def is_reference(r: BenchRow) -> bool:
    return (r.solver == "core" and r.backend == "native" and r.threads == 1
            and r.precision == REFERENCE_PRECISION and r.isa == _core.BASELINE_ISA
            and r.vertex_order == "rcm")


def with_ratios(rows: Sequence[BenchRow]) -> list[BenchRow]:
    """The rows with `ratio` set: ms/frame over the reference row's of the same mesh,
    vertex count and M (NaN where the run has none)."""
    reference = {(r.mesh, r.vertices, r.stiffness_iterations): r.ms_per_frame
                 for r in rows if is_reference(r)}
    for r in rows:
        ref = reference.get((r.mesh, r.vertices, r.stiffness_iterations))
        r.ratio = r.ms_per_frame / ref if ref else math.nan
    return list(rows)


def time_oracle(model: Model, iterations: int) -> BenchRow | None:
    """One frame of the NumPy transcription, or None where it is not importable."""
    try:
        from cardiokin import oracle
    except ImportError:
        return None
    start = time.perf_counter()
    solver = oracle.OracleSolver(model.points, model.tets, model.require_fibers(), model.masses)
    setup = time.perf_counter() - start
    start = time.perf_counter()
    solver.step(np.full(model.n_vertices, 0.8), 0.5, iterations, 0.01, 1.0, (0.0, 0.0, 0.0),
                True)
    elapsed = time.perf_counter() - start
    return BenchRow(model.n_vertices, iterations, 1, 1e3 * elapsed, float("nan"), setup,
                    float("nan"), solver="numpy-oracle", backend="numpy", vertex_order="given",
                    ms_fastest=1e3 * elapsed)


def run_bench(sizes: Sequence[int] = SIZES, threads: Sequence[int] = THREADS,
              iterations: int = 10, frames: int = 7, oracle_size: int | None = 2500,
              progress: Callable[[str], None] | None = None,
              models: Sequence[tuple[str, Model]] = ()) -> list[BenchRow]:
    """The cylinders of `sizes` (floating and held), then each of `models` (mesh name,
    model) in both vertex orders, each at every thread count; then the oracle's frame."""
    rows: list[BenchRow] = []

    def add(new: Sequence[BenchRow]) -> None:
        rows.extend(new)
        if progress is not None:
            for r in new:
                progress(format_row(r))

    for n in sizes:
        model = model_of_size(n)
        for t in threads:
            add(time_cores(model, t, iterations, frames, pericardium=True))
    for mesh, model in models:
        for t in threads:
            add(time_cores(model, t, iterations, frames, orders=tuple(ORDERS), mesh=mesh))
    if oracle_size is not None:
        row = time_oracle(model_of_size(oracle_size), iterations)
        add([row] if row is not None else [])
    return with_ratios(rows)


def oracle_ratio(rows: Sequence[BenchRow]) -> float | None:
    """Oracle ms/frame over core ms/frame (1 thread) on the oracle's mesh."""
    ratios = [r.ratio for r in rows if r.solver == "numpy-oracle" and math.isfinite(r.ratio)]
    return ratios[0] if ratios else None


HEADER = ("| solver | vertices | mesh | backend | precision | isa | order | pairs/vertex | M "
          "| threads | ms/frame | fastest ms | ratio | frames/s | bytes/vertex | setup s |")


def format_row(r: BenchRow) -> str:
    fps = 1e3 / r.ms_per_frame if r.ms_per_frame > 0 else float("inf")
    return (f"| {r.solver} | {r.vertices} | {r.mesh} | {r.backend} | {r.precision} | {r.isa} "
            f"| {r.vertex_order} | {r.pairs_per_vertex:.1f} | {r.stiffness_iterations} "
            f"| {r.threads} | {r.ms_per_frame:.2f} | {r.ms_fastest:.2f} | {r.ratio:.2f} "
            f"| {fps:.1f} "
            f"| {r.bytes_per_vertex:.0f} | {r.setup_s:.3f} |")


def order_gains(rows: Sequence[BenchRow]) -> list[str]:
    """(mesh, threads): the RCM order's ms/frame against the model's own, frames alternating
    (medians, then the fastest frames)."""
    given = {_path_key(r): r for r in rows
             if r.solver == "core" and r.backend == "native" and r.vertex_order == "given"}
    out = []
    for r in rows:
        key = _path_key(r)
        if r.solver != "core" or r.backend != "native" or r.vertex_order != "rcm" or \
                key not in given:
            continue
        g = given[key]
        out.append(f"{r.mesh} ({r.vertices} vertices, {r.threads} thread"
                   f"{'s' * (r.threads > 1)}): median {g.ms_per_frame:.2f} -> "
                   f"{r.ms_per_frame:.2f} ms ({100 * (r.ms_per_frame / g.ms_per_frame - 1):+.0f}"
                   f" %), fastest {g.ms_fastest:.2f} -> {r.ms_fastest:.2f} ms "
                   f"({100 * (r.ms_fastest / g.ms_fastest - 1):+.0f} %)")
    return out


def pericardium_costs(rows: Sequence[BenchRow]) -> list[float]:
    """(held − floating) / floating ms/frame for every (vertices, threads) timed both ways."""
    free = {_path_key(r): r.ms_per_frame for r in rows
            if r.solver == "core" and r.backend == "native" and r.vertex_order == "rcm"}
    return [r.ms_per_frame / free[key] - 1.0 for r in rows
            if r.solver == "core+pericardium" and (key := _path_key(r)) in free]


def _path_key(r: BenchRow) -> tuple[str, int, int, str, str]:
    """Rows compared with each other (orders, held against floating) share this key: the
    same mesh, thread count, precision and SIMD level."""
    return (r.mesh, r.vertices, r.threads, r.precision, r.isa)


def format_table(rows: Sequence[BenchRow]) -> str:
    lines = [HEADER, "|" + "---|" * 16] + [format_row(r) for r in rows]
    costs = pericardium_costs(rows)
    if costs:
        lines.append(f"\nPericardium (frames alternating with the floating model's): "
                     f"{100 * min(costs):+.1f} % to {100 * max(costs):+.1f} % of the frame time")
    gains = order_gains(rows)
    if gains:
        lines.append("\nVertex order, the model's own -> reverse Cuthill-McKee (frames "
                     "alternating):\n" + "\n".join(f"- {g}" for g in gains))
    ratio = oracle_ratio(rows)
    if ratio is not None:
        lines.append(f"\nNumPy oracle / core (1 thread), same mesh and frame: {ratio:.0f}x")
    return "\n".join(lines)


@dataclass
class SetupRow:
    """Seconds to get the built-in heart ready to beat, by stage."""

    model: str
    vertices: int
    meshing_s: float
    fibers_s: float
    core_setup_s: float

    @property
    def total_s(self) -> float:
        return self.meshing_s + self.fibers_s + self.core_setup_s


def time_heart_setup(resolution: str = "C") -> SetupRow:
    """Meshing (gmsh model A, then subdivision), rule-based fibres and the core's setup."""
    from cardiokin.fibers.rules import rule_fibers
    from cardiokin.geometry.heart import heart_models

    start = time.perf_counter()
    model = heart_models((resolution,))[resolution]
    meshing = time.perf_counter() - start
    start = time.perf_counter()
    fibers = rule_fibers(model, conflicts="mean").fibers
    fiber_s = time.perf_counter() - start
    start = time.perf_counter()
    _core.Solver(model.points, model.tets, fibers, model.masses, "anisotropic", 0)
    core_s = time.perf_counter() - start
    return SetupRow(resolution, model.n_vertices, meshing, fiber_s, core_s)


def format_setup(rows: Sequence[SetupRow]) -> str:
    lines = ["| heart model | vertices | meshing s | fibres s | core setup s | total s |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r.model} | {r.vertices} | {r.meshing_s:.2f} | {r.fibers_s:.2f} "
              f"| {r.core_setup_s:.3f} | {r.total_s:.2f} |" for r in rows]
    return "\n".join(lines)


def rows_as_dicts(rows: Sequence[BenchRow | SetupRow]) -> list[dict[str, object]]:
    return [asdict(r) for r in rows]
