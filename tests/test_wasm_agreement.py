"""The wasm core (crates/wasm, run under Node) and the native core agree on the same model,
timing and parameters: positions frame by frame and the chamber volumes."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cardiokin.assembly import build_model, build_supports, build_timing
from cardiokin.fibers.rules import wall_normals
from cardiokin.measures.chambers import chamber_volume_ml
from cardiokin.model import Model
from cardiokin.ordering import VertexOrder
from cardiokin.params import PAPER_TRANSMURAL_SHARE, SolverParams
from cardiokin.scenario import parse_scenario
from cardiokin.simulation import WALL_NORMAL, Simulation
from cardiokin.viewer.prepare import write_web_model

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "web" / "scripts" / "run-wasm.mjs"
WASM_CANDIDATES = (ROOT / "target" / "wasm32-unknown-unknown" / "release" / "cardiokin_wasm.wasm",
                   ROOT / "web" / "public" / "cardiokin.wasm")
FRAMES = 30
#: Both cores compute in the same precision (f64, or f32 in both) with the same operations
#: in the same order and no fused multiply-add, so they agree bit for bit today; in f64 the
#: bound leaves room for one ulp of difference per operation should a platform's sqrt or
#: rounding ever differ: a few thousand operations per frame × 2.2e-16 × ~100 mm, over 30
#: frames, is below 1e-8 mm. (In f32 it holds because the two agree exactly.)
POSITION_TOLERANCE_MM = 1e-8

NODE = shutil.which("node")
WASM = next((p for p in WASM_CANDIDATES if p.is_file()), None)
pytestmark = pytest.mark.skipif(
    NODE is None or WASM is None,
    reason="needs node and the built wasm core (make web/public/cardiokin.wasm)"
    if NODE is not None else "needs node (Node.js 20) to run the wasm core")


@pytest.fixture(scope="module")
def heart(tmp_path_factory: pytest.TempPathFactory) -> tuple[Model, Any]:
    """Four-chamber model A with paced activation (non-zero delays per vertex)."""
    s = parse_scenario({"model": {"builtin": "four-chamber", "resolution": "A"},
                        "activation": {"method": "pacing"}})
    # One cache per session: the web model tests build the same model.
    model, _ = build_model(s, tmp_path_factory.getbasetemp() / "model-cache")
    return model, build_timing(model, s)


def run_wasm(folder: Path, frames: int, precision: str) -> tuple[dict[str, Any], np.ndarray]:
    out = folder / "positions.f64"
    result = subprocess.run([str(NODE), str(SCRIPT), "--wasm", str(WASM), "--model",
                             str(folder), "--frames", str(frames), "--out", str(out),
                             "--precision", precision],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout), np.fromfile(out, dtype="<f8").reshape(frames, -1, 3)


@pytest.mark.parametrize(("params", "held"), [
    (SolverParams(), False),
    (SolverParams(max_contraction=0.3, stiffness_iterations=4, dt=0.02, damping=0.6,
                  weights="isotropic", volume_preservation=False), False),
    (SolverParams(damping=0.5), True),
    (SolverParams(precision="f32"), False),
    (SolverParams(region_rings=2), True),
    (SolverParams(transmural_share=0.8), True),
    (SolverParams(transmural_share=0.8, precision="f32"), False),
    (SolverParams(max_contraction=0.4), "regional"),
    (SolverParams(max_contraction=0.4, precision="f32"), "regional"),
], ids=["defaults", "isotropic-damped-no-volume", "pericardium", "f32", "two-ring-held",
        "split-held", "split-f32", "regional-held", "regional-f32-held"])
def test_wasm_and_native_cores_agree(heart: tuple[Model, Any], params: SolverParams,
                                     held: bool | str, tmp_path: Path) -> None:
    model, (timing, kwargs, activation) = heart
    if params.transmural_share != PAPER_TRANSMURAL_SHARE:
        model = with_wall_normals(model)
    if held == "regional":  # a regional [contraction]: A^mc per vertex, the RV's higher
        rv = np.array([model.label_names[int(k)] == "RV" for k in model.labels])
        kwargs = {**kwargs, "vertex_max_contraction": np.where(rv, 0.7, 0.4)}
    assert np.ptp(kwargs["activation_delay"]) > 0.01  # the delays are exercised
    supports = build_supports(model, parse_scenario({"model": {"builtin": "four-chamber"}}))
    supports = supports if held else None
    write_web_model(tmp_path, model, timing, kwargs, activation, params, supports)
    wasm, positions = run_wasm(tmp_path, FRAMES, params.precision)
    # The web model is written in the core's vertex order; the Simulation answers in the
    # model's own.
    order = VertexOrder.of_mesh(model.n_vertices, model.tets)
    sim = Simulation(model, max_contraction=params.max_contraction, dt=params.dt,
                     stiffness_iterations=params.stiffness_iterations, weights=params.weights,
                     damping=params.damping, volume_preservation=params.volume_preservation,
                     precision=params.precision, region_rings=params.region_rings, threads=1,
                     transmural_share=params.transmural_share,
                     supports=supports, **kwargs)
    moved = 0.0
    for f in range(FRAMES):
        sim.step()
        assert wasm["times"][f + 1] == sim.time  # the same clock, added up the same way
        gap = np.abs(order.to_user(positions[f]) - sim.positions).max()
        assert gap <= POSITION_TOLERANCE_MM, f"frame {f + 1}: {gap} mm"
        moved = max(moved, float(np.abs(sim.positions - model.points).max()))
    assert moved > 1.0  # the heart did beat (mm), so the agreement is not trivial
    for chamber, series in wasm["volumes_mm3"].items():
        native = 1000.0 * chamber_volume_ml(sim.positions, model, chamber)
        # Equal positions; the volume sums run in another order: a few ulps of ~1e5 mm³.
        assert series[-1] == pytest.approx(native, rel=1e-12), chamber


def with_wall_normals(model: Model) -> Model:
    normals = wall_normals(model)
    return Model(model.points, model.tets, fibers=model.fibers, labels=model.labels,
                 label_names=model.label_names, masses=model.masses, surfaces=model.surfaces,
                 vertex_groups=model.vertex_groups,
                 point_data={**model.point_data, WALL_NORMAL: normals}, axis=model.axis,
                 name=model.name, cell_labels=model.cell_labels)


ABI_CHECK = """
const fs = require("fs");
WebAssembly.instantiate(fs.readFileSync(process.argv[1]), {}).then(({ instance }) => {
  const x = instance.exports;
  const message = () => new TextDecoder().decode(
    new Uint8Array(x.memory.buffer, x.ck_error_ptr(), x.ck_error_len()));
  const out = {};
  const past = x.memory.buffer.byteLength - 8;  // 8-aligned, but 3n numbers run past the end
  out.new_past_memory = [x.ck_heart_new(past, 10, 0, 0, 0, 0, 0, 0, 0), message()];
  out.step_made_up = [x.ck_heart_step(4096), message()];
  out.eval_unaligned = [x.ck_curve_eval(0, 4, 4, 2, 0.5), message()];
  console.log(JSON.stringify(out));
});
"""


def test_the_wasm_module_refuses_bad_pointers_and_handles_without_trapping() -> None:
    result = subprocess.run([str(NODE), "-e", ABI_CHECK, str(WASM)], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    assert out["new_past_memory"][0] == 0
    assert "run past the memory" in out["new_past_memory"][1]
    assert out["step_made_up"] == [1, "ck_heart_step: 4096 is not a live heart handle"]
    assert out["eval_unaligned"][0] is None  # NaN comes through JSON as null
    assert "not aligned" in out["eval_unaligned"][1]
