"""One set of solver parameters: SolverParams' defaults are the Rust core's, and the
Simulation keywords, the scenario's [solver] section and the web model all go through it."""

from __future__ import annotations

from dataclasses import fields

import pytest

from cardiokin import _core
from cardiokin.errors import InputError
from cardiokin.geometry import lv_cylinder
from cardiokin.params import PAPER_TRANSMURAL_SHARE, SolverParams
from cardiokin.scenario import parse_scenario
from cardiokin.simulation import Simulation


def test_the_core_step_defaults_are_the_solver_params_defaults() -> None:
    core = _core.step_defaults()
    defaults = SolverParams()
    # Weights, threads, precision, region rings and the transmural share are the solver's
    # construction arguments, not step parameters.
    assert set(core) == {f.name for f in fields(SolverParams)} - {
        "weights", "threads", "precision", "region_rings", "transmural_share"}
    assert core == {name: getattr(defaults, name) for name in core}
    model = lv_cylinder(radial=3, circumferential=8, axial=3)
    solver = _core.Solver(model.points, model.tets, model.fibers, model.masses)
    assert solver.transmural_share == defaults.transmural_share == PAPER_TRANSMURAL_SHARE
    assert defaults.max_contraction == 0.5  # the paper's A^mc, in both languages


def test_simulation_keywords_and_from_params_make_the_same_params() -> None:
    model = lv_cylinder(radial=3, circumferential=8, axial=3)
    params = SolverParams(dt=0.02, stiffness_iterations=3, max_contraction=0.3, threads=1)
    sim = Simulation.from_params(model, params, cycle=1.2)
    assert sim.params == params and sim.cycle == 1.2
    assert Simulation(model, dt=0.02, stiffness_iterations=3, max_contraction=0.3,
                      threads=1).params == params
    assert Simulation(model).params == SolverParams()
    assert sim.parameters()["dt_s"] == 0.02 and sim.frames_per_cycle() == 60


def test_the_scenario_solver_section_is_solver_params_with_the_beats_to_run() -> None:
    s = parse_scenario({"model": {"builtin": "lv-cylinder"},
                        "solver": {"dt": 0.02, "gravity": [0, 0, -9810], "cycles": 0.5}})
    assert isinstance(s.solver, SolverParams) and s.solver.cycles == 0.5
    assert s.solver.gravity == (0.0, 0.0, -9810.0) and s.solver.dt == 0.02
    with pytest.raises(InputError, match=r"solver\.gravity must be a list of 3 numbers"):
        parse_scenario({"model": {"builtin": "lv-cylinder"}, "solver": {"gravity": [0, 1]}})
    with pytest.raises(InputError, match=r"solver\.cycles must be in \(0, 1\]"):
        parse_scenario({"model": {"builtin": "lv-cylinder"}, "solver": {"cycles": 0.0}})


@pytest.mark.parametrize(("field", "value"), [
    ("max_contraction", 1.0), ("stiffness_iterations", 0), ("dt", 0.0), ("damping", 2.0),
    ("weights", "stiff"), ("volume_preservation", "yes"), ("gravity", (0.0, float("inf"), 0.0)),
    ("threads", -1), ("threads", 1.5), ("precision", "f16"), ("precision", 32),
    ("region_rings", 0), ("region_rings", 4), ("region_rings", 1.5)])
def test_a_bad_value_is_refused_naming_its_field_first(field: str, value: object) -> None:
    with pytest.raises(InputError) as info:
        SolverParams(**{field: value})  # type: ignore[arg-type]
    assert str(info.value).startswith(field)


def test_numpy_values_are_stored_as_python_numbers() -> None:
    import numpy as np

    p = SolverParams(max_contraction=np.float64(0.4), stiffness_iterations=np.int64(7))
    assert type(p.max_contraction) is float and type(p.stiffness_iterations) is int
