"""The f32 path against the f64 reference, and the SIMD levels: the same numbers on every
level and thread count, the precision chosen from Python, a scenario and `--set`."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cardiokin import _core
from cardiokin.assembly import build_model, build_supports, build_timing
from cardiokin.errors import InputError
from cardiokin.geometry import lv_cylinder
from cardiokin.measures.chambers import (
    chamber_measures,
    chamber_summary,
    model_chambers,
    volume_measure_name,
)
from cardiokin.scenario import parse_scenario
from cardiokin.scenario_overrides import apply_overrides, parse_assignments
from cardiokin.simulation import Simulation

HEART = {"model": {"builtin": "four-chamber", "resolution": "A"}}


def _beat(cache: Path, precision: str) -> tuple[dict[str, dict[str, float]], np.ndarray]:
    """One whole beat of the held heart A: the chambers' summary and every frame's positions."""
    s = parse_scenario({**HEART, "solver": {"precision": precision}})
    model, _ = build_model(s, cache)
    _, kwargs, _ = build_timing(model, s)
    sim = Simulation.from_params(model, s.solver, supports=build_supports(model, s), **kwargs)
    assert sim.params.precision == precision
    for name, measure in chamber_measures(model).items():
        sim.add_measure(name, measure)
    rec = sim.run(1.0, keep_positions=True)
    volumes = {c: rec.measure(volume_measure_name(c)) for c in model_chambers(model)}
    return chamber_summary(volumes, rec.times), np.stack(rec.positions)


def test_f32_follows_f64_over_a_full_heart_beat(tmp_path: Path) -> None:
    chambers32, x32 = _beat(tmp_path, "f32")
    chambers64, x64 = _beat(tmp_path, "f64")
    distance = float(np.linalg.norm(x32 - x64, axis=2).max())
    # The targets for f32 against the f64 reference over one beat: 0.01 mm, and
    # every chamber's EF within 1e-4.
    assert distance < 0.01, distance
    assert chambers32.keys() == chambers64.keys()
    for chamber, reference in chambers64.items():
        ef = chambers32[chamber]["ejection_fraction"]
        assert abs(ef - reference["ejection_fraction"]) < 1e-4, (chamber, ef, reference)


def _cylinder_run(**solver: Any) -> np.ndarray:
    sim = Simulation(lv_cylinder(radial=3, circumferential=12, axial=4), damping=0.3, **solver)
    return np.stack(sim.run(0.3, keep_positions=True).positions)


@pytest.mark.parametrize("precision", ["f32", "f64"])
def test_either_precision_is_bit_identical_for_any_thread_count(precision: str) -> None:
    one = _cylinder_run(precision=precision, threads=1)
    assert np.array_equal(one, _cylinder_run(precision=precision, threads=2))
    # And the precision does change the numbers (the option reaches the core).
    other = "f64" if precision == "f32" else "f32"
    assert not np.array_equal(one, _cylinder_run(precision=other, threads=1))


def _levels() -> list[str]:
    """The SIMD levels this CPU runs: its widest, and every narrower one it accepts."""
    model = lv_cylinder(radial=2, circumferential=6, axial=2)
    levels = []
    for isa in ("sse2", "avx2", "avx512", "neon", "simd128", "scalar"):
        try:
            _core.Solver(model.points, model.tets, model.require_fibers(), model.masses,
                         isa=isa)
        except ValueError:
            continue
        levels.append(isa)
    return levels


@pytest.mark.parametrize("precision", ["f32", "f64"])
def test_every_simd_level_gives_the_same_numbers(precision: str) -> None:
    # No level fuses multiply-adds, so all evaluate the same IEEE operations in the same
    # order: they must agree exactly.
    levels = _levels()
    assert levels, "no level accepted"
    runs = {}
    for isa in levels:
        env = {**os.environ, "CARDIOKIN_ISA": isa}
        code = ("import sys, numpy as np; from cardiokin.simulation import Simulation; "
                "from cardiokin.geometry import lv_cylinder; "
                "sim = Simulation(lv_cylinder(radial=3, circumferential=12, axial=4), "
                f"precision={precision!r}, threads=2); assert sim.isa == {isa!r}, sim.isa; "
                "sim.run(0.2); sys.stdout.buffer.write(sim.positions.tobytes())")
        out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                             capture_output=True).stdout
        runs[isa] = out
    assert len(set(runs.values())) == 1, list(runs)


def test_isa_is_the_widest_level_and_a_bad_level_is_named() -> None:
    sim = Simulation(lv_cylinder(radial=2, circumferential=6, axial=2))
    assert sim.isa == _levels()[-1]
    assert sim.parameters()["isa"] == sim.isa and sim.parameters()["precision"] == "f64"
    model = sim.model
    with pytest.raises(ValueError, match="mmx"):
        _core.Solver(model.points, model.tets, model.require_fibers(), model.masses, isa="mmx")
    env = {**os.environ, "CARDIOKIN_ISA": "mmx"}
    code = ("from cardiokin.simulation import Simulation; from cardiokin.geometry import "
            "lv_cylinder; Simulation(lv_cylinder(radial=2, circumferential=6, axial=2))")
    failed = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                            text=True)
    assert failed.returncode != 0 and "CARDIOKIN_ISA" in failed.stderr


def test_precision_from_a_scenario_and_set() -> None:
    s = parse_scenario({"model": {"builtin": "lv-cylinder"}, "solver": {"precision": "f32"}})
    assert s.solver.precision == "f32"
    assert parse_scenario({"model": {"builtin": "lv-cylinder"}}).solver.precision == "f64"
    data = apply_overrides({"model": {"builtin": "lv-cylinder"}},
                           parse_assignments(["solver.precision=f32"]))
    assert parse_scenario(data).solver.precision == "f32"
    with pytest.raises(InputError, match=r"^solver\.precision must be one of 'f32', 'f64'"):
        parse_scenario({"model": {"builtin": "lv-cylinder"}, "solver": {"precision": "f16"}})
    with pytest.raises(InputError, match="precision"):
        Simulation(lv_cylinder(radial=2, circumferential=6, axial=2),
                   precision="half")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="precision"):
        model = lv_cylinder(radial=2, circumferential=6, axial=2)
        _core.Solver(model.points, model.tets, model.require_fibers(), model.masses,
                     precision="f16")
