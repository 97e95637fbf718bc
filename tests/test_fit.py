"""Fitting the beat to an observed heart (cardiokin.fit): per-vertex A^mc in the simulation,
and the recovery of a known beat from noisy synthetic surfaces (examples/fit_synthetic.py)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from cardiokin.errors import InputError, MeshError
from cardiokin.fit import (
    FitSettings,
    ParameterChoice,
    build_problem,
    fit_motion,
    no_motion_beat,
    simulate,
)
from cardiokin.geometry import lv_cylinder
from cardiokin.io.observed import ObservedMotion, read_obj_frames
from cardiokin.scenario import load_scenario
from cardiokin.simulation import Simulation
from cardiokin.sweep import ClusterSettings

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "fit_synthetic.py"


def _example(path: Path = EXAMPLE) -> ModuleType:
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _beat(model: object, **kwargs: object) -> np.ndarray:
    sim = Simulation(model, cycle=0.2, dt=0.02, threads=1, **kwargs)  # type: ignore[arg-type]
    sim.run(1.0)
    return sim.positions


def test_uniform_vertex_contraction_is_the_scalar_one() -> None:
    model = lv_cylinder()
    scalar = _beat(model, max_contraction=0.4)
    per_vertex = _beat(model, vertex_max_contraction=np.full(model.n_vertices, 0.4))
    # c·(A/max A) = c·1 exactly: the same numbers reach the core.
    np.testing.assert_array_equal(per_vertex, scalar)
    still = _beat(model, vertex_max_contraction=np.zeros(model.n_vertices))
    np.testing.assert_allclose(still, model.points, atol=1e-9)  # no contraction: round-off


def test_vertex_contraction_is_checked() -> None:
    model = lv_cylinder()
    with pytest.raises(InputError, match="one value per vertex"):
        Simulation(model, vertex_max_contraction=np.zeros(3))
    bad = np.full(model.n_vertices, 0.3)
    bad[5] = 1.0
    with pytest.raises(InputError, match="vertex 5 must be in"):
        Simulation(model, vertex_max_contraction=bad)


def test_synthetic_beat_is_recovered(tmp_path: Path) -> None:
    example = _example()
    # The end-diastolic frame clean: it is the model, so its noise would be the model's
    # shape error (a noisy ED frame moves 0.57 mm from the truth, docs/fit.md).
    result, clean = example.main(tmp_path, frames=12, noisy_ed=False)
    for name, truth in example.TRUTH.items():
        # The targets: A^mc within 0.03, onsets within 20 ms.
        tolerance = 0.03 if name.startswith("amc") else 0.02
        assert abs(result.parameters[name] - truth) < tolerance, name
    assert result.beats_evaluated <= 100
    # The motion (displacement from end-diastole) within 0.5 mm of the noise-free truth.
    moved = [np.linalg.norm((result.beat.surfaces[k] - result.beat.surfaces[k][:1])
                            - (clean.surfaces[k] - clean.surfaces[k][:1]), axis=2)
             for k in clean.surfaces]
    assert np.mean(np.concatenate(moved, axis=None)) < 0.5
    summary = json.loads((tmp_path / "fit" / "summary.json").read_text())
    for name, residual in summary["residual_mm"].items():
        assert residual["mean"] < summary["baseline_residual_mm"][name]["mean"], name
    assert set(summary["chambers"]) == {"LV", "RV"}
    fitted = load_scenario(tmp_path / "fit" / "fitted.toml")
    assert fitted.contraction.amc == {c: result.parameters[f"amc.{c}"] for c in ("LV", "RV")}
    assert abs(summary["chambers"]["LV"]["ef_simulated"]
               - summary["chambers"]["LV"]["ef_observed"]) < 0.03  # noise on the volumes
    # Resuming from the log: its beats count, the search restarts at their best (one new
    # beat), and a budget too small for a Jacobian stops there.
    log = tmp_path / "fit" / "fit_log.jsonl"
    logged = len(log.read_text().splitlines())
    again = fit_motion(read_obj_frames(tmp_path / "observed", example.CYCLE_S),
                       settings=FitSettings(max_beats=logged + 2,
                                            cluster=ClusterSettings(workers=1)), log=log)
    assert again.beats_evaluated == logged + 1
    assert again.stopped == "max_beats"
    for name, value in result.parameters.items():
        assert again.parameters[name] == pytest.approx(value, abs=1e-12), name


def test_fit_log_of_other_parameters_is_refused(tmp_path: Path) -> None:
    from cardiokin.fit.engine import read_log

    log = tmp_path / "fit_log.jsonl"
    log.write_text(json.dumps({"beat": 1, "cost": 1.0, "parameters": {"amc.LV": 0.4}}) + "\n")
    with pytest.raises(InputError, match="line 1: its parameters"):
        read_log(log, ["amc.LV", "amc.RV"])
    assert read_log(log, ["amc.LV"])[0] == 1


def test_fit_command_names_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                     ) -> None:
    from cardiokin.cli import main

    assert main(["fit", str(tmp_path / "nothing"), "--out", str(tmp_path / "out")]) == 2
    assert "not a folder of surface frames" in capsys.readouterr().err
    assert main(["fit", str(tmp_path), "--max-beats", "0"]) == 2  # argparse: not positive
    capsys.readouterr()
    assert main(["fit", str(tmp_path), "--params", "segments,twist"]) == 2
    assert "--params: unknown 'twist'" in capsys.readouterr().err
    assert main(["fit", str(tmp_path / "v.csv"), "--ed-frame", "3"]) == 2
    assert "ed_frame is for surface frames" in capsys.readouterr().err


def test_fitted_scenario_replays_the_fit(tmp_path: Path) -> None:
    """`cardiokin run` of the fitted scenario beats the fit's beat: the same [contraction]
    code path (cardiokin.regional), per RV region and with shifted peaks too."""
    from cardiokin.experiments.heart_beat import run_heart
    from cardiokin.fit.outputs import fitted_scenario
    from cardiokin.io.toml_file import write_toml

    example = _example()
    example.synthetic_observation(tmp_path / "observed", example.TRUTH, frames=10)
    observed = read_obj_frames(tmp_path / "observed", example.CYCLE_S)
    problem = build_problem(observed, choice=ParameterChoice(rv_regions=True, peaks=True))
    values = {"amc.LV": 0.35, "amc.RV.inflow": 0.4, "amc.RV.apex": 0.5,
              "amc.RV.outflow": 0.45, "onset.LV": 0.03, "onset.RV": 0.01, "peak.LV": 0.02,
              "peak.RV": -0.02}
    beat = simulate(problem, [values[n] for n in problem.names])
    path = write_toml(tmp_path / "fitted.toml", fitted_scenario(problem, values))
    run_heart(load_scenario(path, {"output.figures": False}))
    rows = np.loadtxt(tmp_path / "replay" / "volumes.csv", delimiter=",", skiprows=1)
    steps = observed.times / 0.01  # the default dt
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)  # frames on solver frames
    for column, chamber in enumerate(("LV", "RV"), start=1):
        replayed = np.interp(observed.times, rows[:, 0], rows[:, column])
        # The same computation at the solver's frames (the frame times are multiples of
        # dt): only the CSV's printing and the interpolation weights' round-off remain.
        np.testing.assert_allclose(replayed, beat.volumes_ml[chamber], rtol=1e-9)
    assert not np.allclose(beat.volumes_ml["LV"], beat.volumes_ml["LV"][0])  # it beats


def _volume_csv(path: Path, truth: dict[str, float], frames: int = 10) -> None:
    """The volume curves of the built-in ellipsoid beating with `truth`, as a CSV (mL)."""
    from cardiokin.io.atomic import write_csv

    times = np.arange(frames) / frames
    probe = ObservedMotion(times, {}, {}, 1.0, {})  # frame times only: the forward problem
    problem = build_problem(probe, {"model": {"builtin": "biv-ellipsoid"}})
    beat = simulate(problem, [truth[n] for n in problem.names])
    write_csv(path, [[float(t), *(float(beat.volumes_ml[c][k]) for c in ("LV", "RV"))]
                     for k, t in enumerate(times)], ["time_s", "LV_ml", "RV_ml"])


def test_volume_curves_alone_are_fitted(tmp_path: Path) -> None:
    from cardiokin.cli import main

    truth = {"amc.LV": 0.35, "amc.RV": 0.45, "onset.LV": 0.03, "onset.RV": 0.01}
    _volume_csv(tmp_path / "volumes.csv", truth)
    scenario = tmp_path / "heart.toml"
    scenario.write_text('[model]\nbuiltin = "biv-ellipsoid"\n')
    assert main(["fit", str(tmp_path / "volumes.csv"), "--scenario", str(scenario),
                 "--out", str(tmp_path / "fit"), "--workers", "2", "--max-beats", "60",
                 "--no-figures"]) == 0
    summary = json.loads((tmp_path / "fit" / "summary.json").read_text())
    for name, value in truth.items():
        # The targets (A^mc within 0.03, onsets within 20 ms); noise-free curves
        # of the same model land far closer (1e-7 measured).
        assert abs(summary["parameters"][name] - value) < (0.03 if "amc" in name else 0.02)
    assert summary["residual_mm"] == {}  # no surfaces observed
    assert summary["beats_evaluated"] <= 60
    # The frame times are the CSV's: ten rows 0.1 s apart, the cycle 1 s (last + step).
    rows = np.loadtxt(tmp_path / "fit" / "volumes.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[:, 0], np.arange(10) / 10)


@pytest.mark.parametrize(("text", "message"), [
    ("t,LV\n0,100\n", "needs a time column"),
    ("time,LV,RV\n0,100,90\n0.1,x,80\n0.2,70,60\n", "line 3: LV 'x' is not a number"),
    ("time,LV\n0,100\n0.1,90\n0.1,80\n", "line 4: time 0.1 does not increase"),
    ("time,LV\n0,100\n0.1,-5\n0.2,80\n", "line 3: LV must be a finite volume > 0 mL"),
    ("time,LV\n0,100\n0.1,90,1\n0.2,80\n", "line 3: 3 cells, the header has 2"),
    ("# ED first\ntime,LV\n0,100\n0.5,90\n", "at least 3 rows"),
])
def test_volume_curve_rows_are_named(tmp_path: Path, text: str, message: str) -> None:
    from cardiokin.io.observed import read_volume_curves

    path = tmp_path / "volumes.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        read_volume_curves(path)


def test_volume_curve_cycle_must_hold_the_rows(tmp_path: Path) -> None:
    from cardiokin.io.observed import read_volume_curves

    path = tmp_path / "volumes.csv"
    path.write_text("Time_s,lv_ml\n0.2,100\n0.4,80\n0.6,90\n")
    curves = read_volume_curves(path)
    np.testing.assert_allclose(curves.times, [0.0, 0.2, 0.4])  # from the first row
    assert curves.cycle == pytest.approx(0.6)  # the last time plus the mean step
    with pytest.raises(InputError, match="must be longer than the last time"):
        read_volume_curves(path, cycle=0.3)


def _write_vtp(path: Path, points: np.ndarray, triangles: np.ndarray,
               surface: np.ndarray | None = None) -> None:
    """An ASCII VTK PolyData file of triangles (a conversion of the OBJ frames)."""
    def array(name: str, kind: str, values: np.ndarray, components: int = 1) -> str:
        text = " ".join(repr(float(v)) if kind == "Float64" else str(int(v))
                        for v in values.ravel())
        return (f'<DataArray type="{kind}" Name="{name}" NumberOfComponents="{components}" '
                f'format="ascii">{text}</DataArray>')

    cells = "" if surface is None else f"<CellData>{array('surface', 'Int32', surface)}</CellData>"
    path.write_text(
        '<?xml version="1.0"?><VTKFile type="PolyData" version="1.0"><PolyData>'
        f'<Piece NumberOfPoints="{len(points)}" NumberOfPolys="{len(triangles)}">'
        f"<Points>{array('Points', 'Float64', points, 3)}</Points><Polys>"
        f"{array('connectivity', 'Int64', triangles)}"
        f"{array('offsets', 'Int64', 3 * np.arange(1, len(triangles) + 1))}</Polys>"
        f"{cells}</Piece></PolyData></VTKFile>")


def _one_file(vertices: dict[str, np.ndarray], triangles: dict[str, np.ndarray], k: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frame k of every surface as one mesh: points, triangles, each triangle's surface id."""
    from cardiokin.io.observed import SURFACE_IDS

    names = list(vertices)
    offsets = np.cumsum([0, *[vertices[n].shape[1] for n in names]])
    return (np.concatenate([vertices[n][k] for n in names]),
            np.concatenate([triangles[n] + o for n, o in zip(names, offsets, strict=False)]),
            np.concatenate([np.full(len(triangles[n]), SURFACE_IDS.index(n)) for n in names]))


def _vtk_series(tmp_path: Path) -> ObservedMotion:
    """The example's OBJ frames (6) converted: per-surface VTP files, one-file VTP frames,
    and a PVD (its datasets in reverse order, times 0.5 + k/8 s) of the project's own surface
    VTUs, in per_surface/, per_frame/ and pvd/beat.pvd; returns the OBJ frames."""
    from cardiokin.io.observed import write_surface_values_vtu

    example = _example()
    example.synthetic_observation(tmp_path / "observed", example.TRUTH, frames=6)
    obj = read_obj_frames(tmp_path / "observed", example.CYCLE_S)
    tags = {"epicardium": "EPICARDIAL", "lv_endocardium": "LV_ENDOCARDIAL",
            "rv_endocardium": "RV_ENDOCARDIAL"}
    for folder in ("per_surface", "per_frame", "pvd"):
        (tmp_path / folder).mkdir()
    datasets = []
    for k in range(obj.n_frames):
        for name, frames in obj.vertices.items():
            _write_vtp(tmp_path / "per_surface" / f"heart_{tags[name]}_{k:03d}.vtp",
                       frames[k], obj.triangles[name])
        _write_vtp(tmp_path / "per_frame" / f"beat{k}.vtp",
                   *_one_file(dict(obj.vertices), dict(obj.triangles), k))
        write_surface_values_vtu(tmp_path / "pvd" / f"f{k}.vtu",
                                 {n: v[k] for n, v in obj.vertices.items()}, obj.triangles,
                                 {n: np.zeros(v.shape[1]) for n, v in obj.vertices.items()},
                                 "zero")
        datasets.append(f'<DataSet timestep="{0.5 + 0.125 * k}" file="f{k}.vtu"/>')
    (tmp_path / "pvd" / "beat.pvd").write_text(
        '<VTKFile type="Collection"><Collection>' + "".join(reversed(datasets))
        + "</Collection></VTKFile>")
    return obj


def test_vtk_series_read_as_the_obj_frames(tmp_path: Path) -> None:
    """VTP frames (one per surface by file name, or one per frame with cell data surface),
    and a PVD of the project's own surface VTUs, read as the OBJ frames they came from; the
    fit's model of a series without surface files is the same as of the OBJ folder."""
    from cardiokin.io.observed import SURFACE_IDS, read_observed

    obj = _vtk_series(tmp_path)
    series = {"per_surface": read_observed(tmp_path / "per_surface"),
              "per_frame": read_observed(tmp_path / "per_frame"),
              "pvd": read_observed(tmp_path / "pvd" / "beat.pvd", ed_frame=2)}
    for how, seen in series.items():
        roll = 2 if how == "pvd" else 0  # the PVD's end-diastole is its third dataset
        assert list(seen.vertices) == list(SURFACE_IDS), how
        for name, frames in obj.vertices.items():
            # The same numbers: VTP writes repr (exact), VTU binary float64.
            np.testing.assert_array_equal(seen.vertices[name],
                                          np.roll(frames, -roll, axis=0), err_msg=how)
            np.testing.assert_array_equal(seen.triangles[name], obj.triangles[name])
    # The PVD's times from its end-diastole, wrapping round its cycle (span + one step).
    np.testing.assert_allclose(series["pvd"].times, 0.125 * np.arange(6))  # round-off
    assert series["pvd"].cycle == pytest.approx(0.75)
    expected = build_problem(obj)
    problem = build_problem(series["per_frame"], ed_folder=tmp_path / "ed")
    np.testing.assert_array_equal(problem.model.points, expected.model.points)
    for name, index in expected.vertex_index.items():
        np.testing.assert_array_equal(problem.vertex_index[name], index)


def test_fit_command_takes_a_pvd(tmp_path: Path) -> None:
    """The command's contract for a PVD: its end-diastolic surfaces written as the model's
    files, the outputs and a fitted scenario naming them; a budget of 2 beats stops it."""
    from cardiokin.cli import main

    _vtk_series(tmp_path)
    out = tmp_path / "fit"
    assert main(["fit", str(tmp_path / "pvd" / "beat.pvd"), "--out", str(out),
                 "--max-beats", "2", "--workers", "1", "--no-figures"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped"] == "max_beats" and summary["beats_evaluated"] == 1
    fitted = load_scenario(out / "fitted.toml")
    assert {p.parent for p in fitted.model.surfaces.values()} == {out.resolve() / "end_diastole"}
    assert set(summary["residual_mm"]) == {"epicardium", "lv_endocardium", "rv_endocardium"}
    assert (out / "surface_error_es.vtu").is_file()


def test_one_file_frames_need_their_surface_ids(tmp_path: Path) -> None:
    from cardiokin.io.observed import read_observed

    points = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    tris = np.array([[0, 1, 2], [0, 1, 3]])
    for k in range(2):
        _write_vtp(tmp_path / f"frame{k}.vtp", points, tris)
    with pytest.raises(InputError, match="frame0.vtp: no cell data 'surface'"):
        read_observed(tmp_path)
    _write_vtp(tmp_path / "frame0.vtp", points, tris, np.array([0, 7]))
    with pytest.raises(InputError, match="must give each triangle a surface: 0 epicardium"):
        read_observed(tmp_path)
    _write_vtp(tmp_path / "frame0.vtp", points, tris, np.array([0, 1]))
    _write_vtp(tmp_path / "frame1.vtp", points, tris[:1], np.array([0]))
    with pytest.raises(MeshError, match="frame1.vtp: its topology differs"):
        read_observed(tmp_path)


def test_rv_regions_and_peaks_are_recovered(tmp_path: Path) -> None:
    """A^mc per RV region and each ventricle's peak shift, from noise-free surfaces (with
    1 mm noise the 1339-vertex ellipsoid's three RV regions land within 0.03: docs/fit.md)."""
    example = _example()
    choice = ParameterChoice(rv_regions=True, onsets=False, peaks=True)
    truth = {"amc.LV": 0.35, "amc.RV.inflow": 0.4, "amc.RV.apex": 0.5,
             "amc.RV.outflow": 0.45, "peak.LV": 0.03, "peak.RV": -0.02}
    example.synthetic_observation(tmp_path / "observed", truth, noise_mm=0.0, frames=8,
                                  choice=choice)
    result = fit_motion(read_obj_frames(tmp_path / "observed", example.CYCLE_S),
                        settings=FitSettings(parameters=choice, max_beats=80,
                                             cluster=ClusterSettings(workers=2)))
    assert result.problem.names == list(truth)
    for name, value in truth.items():
        # The targets (A^mc 0.03, times 20 ms); noise-free, the smoothness penalty
        # between the RV regions is what remains (0.008 on the apex, measured).
        assert abs(result.parameters[name] - value) < (0.03 if "amc" in name else 0.02), name


def _edge_midpoints(triangles: np.ndarray) -> np.ndarray:
    """The unique edges (a, b) of a triangle list."""
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    return np.unique(np.sort(edges, axis=1), axis=0)


def test_other_topology_is_fitted_by_nearest_points() -> None:
    """Observed surfaces with vertices the model lacks (the ellipsoid's surfaces with every
    edge's midpoint added) fit the built-in model by symmetric nearest-point distance."""
    from dataclasses import replace

    truth = {"amc.LV": 0.35, "amc.RV": 0.45, "onset.LV": 0.03, "onset.RV": 0.01}
    times = np.arange(10) / 10
    base = {"model": {"builtin": "biv-ellipsoid"}}
    problem = build_problem(ObservedMotion(times, {}, {}, 1.0, {}), base)
    every = replace(problem, vertex_index={"all": np.arange(problem.model.n_vertices)})
    x = simulate(every, [truth[n] for n in problem.names]).surfaces["all"]
    vertices, triangles = {}, {}
    for name in ("epicardium", "lv_endocardium", "rv_endocardium"):
        tris = problem.model.surfaces[name]
        used, edges = np.unique(tris), _edge_midpoints(tris)
        vertices[name] = np.concatenate([x[:, used], 0.5 * (x[:, edges[:, 0]]
                                                             + x[:, edges[:, 1]])], axis=1)
        triangles[name] = np.searchsorted(used, tris)  # over the vertices, as the model's
    observed = ObservedMotion(times, vertices, triangles, 1.0, {})
    result = fit_motion(observed, base, FitSettings(scenario_model=True, max_beats=60,
                                                    cluster=ClusterSettings(workers=2)))
    assert not result.problem.corresponding
    for name, value in truth.items():
        # The issue's targets; the midpoints' distance to the nearest vertex (half an edge)
        # biases the fit a little (0.006 of A^mc and 1.3 ms measured).
        assert abs(result.parameters[name] - value) < (0.03 if "amc" in name else 0.02), name
    no_motion = result.objective.distances(no_motion_beat(
        result.problem, observed, dict(result.objective.observed_volumes_ml)))
    fitted = result.objective.distances(result.beat)
    for name in vertices:
        assert fitted.distance[name].mean() < no_motion.distance[name].mean(), name


def test_the_regional_recovery_example_fits_what_its_truth_names(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """examples/fit_regional_synthetic.py (its measured run is in docs/fit.md): the truth
    gives a value to every parameter of the fit's choice, no more, no fewer."""
    monkeypatch.syspath_prepend(str(EXAMPLE.parent))  # its sibling import, as when run
    module = _example(EXAMPLE.parent / "fit_regional_synthetic.py")
    assert module.end_diastole(tmp_path, None) == "synthetic"
    problem = build_problem(read_obj_frames(tmp_path, 1.0), choice=module.CHOICE)
    assert sorted(problem.names) == sorted(module.truth())
    assert len(problem.names) == 17 + 3 + 2
