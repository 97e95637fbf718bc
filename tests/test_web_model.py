"""The browser model format (docs/web.md): what is written reads back exactly, the chamber
openings close the cavities as the native measures do, and the wall-thickness pairs give
the LV measures' wall thickness."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cardiokin import _core
from cardiokin.assembly import build_model, build_supports, build_timing
from cardiokin.curves import ContractionCurve
from cardiokin.errors import InputError
from cardiokin.fibers.rules import wall_normals
from cardiokin.io.web_model import WebModel, read_web_model
from cardiokin.measures.chambers import chamber_volume_ml
from cardiokin.measures.lv import LVMeasures
from cardiokin.measures.volume import closed_cavity_volume
from cardiokin.model import Model
from cardiokin.ordering import VertexOrder
from cardiokin.params import SolverParams
from cardiokin.scenario import parse_scenario
from cardiokin.simulation import Simulation
from cardiokin.timing import default_timing
from cardiokin.viewer.prepare import (
    NOT_VERTEX_INDEXED,
    PER_VERTEX,
    fallback_depth,
    write_web_model,
)
from meshes import block_mesh, smooth_fibers


@pytest.fixture(scope="module")
def heart(tmp_path_factory: pytest.TempPathFactory) -> tuple[Model, Path]:
    """Four-chamber model A written as a web model."""
    # One cache per session: the agreement test builds the same model.
    cache = tmp_path_factory.getbasetemp() / "model-cache"
    s = parse_scenario({"model": {"builtin": "four-chamber", "resolution": "A"}})
    model, _ = build_model(s, cache)
    timing, kwargs, activation = build_timing(model, s)
    folder = tmp_path_factory.mktemp("web") / "model"
    write_web_model(folder, model, timing, kwargs, activation)
    return model, folder


def in_model_order(web: WebModel, model: Model) -> dict[str, np.ndarray]:
    """The web model's arrays in the model's vertex numbering (it is written in the core's,
    `cardiokin.ordering`)."""
    order = VertexOrder.of_mesh(model.n_vertices, model.tets)

    def back(name: str, a: np.ndarray) -> np.ndarray:
        if name in PER_VERTEX:
            return order.to_user(a)
        return a if name in NOT_VERTEX_INDEXED else order.user_of_internal[a.astype(np.int64)]

    return {name: back(name, a) for name, a in web.arrays.items()}


def block_model() -> Model:
    points, tets = block_mesh(2, 1, 1, spacing=2.0, jitter=0.05)
    return Model(points, tets, fibers=smooth_fibers(points), labels=np.arange(12) % 3,
                 name="block")


def test_arrays_read_back_exactly_with_their_dtypes(heart: tuple[Model, Path]) -> None:
    model, folder = heart
    web = read_web_model(folder)
    a = in_model_order(web, model)
    np.testing.assert_array_equal(a["positions"], model.points)
    np.testing.assert_array_equal(a["tets"], model.tets)
    np.testing.assert_array_equal(a["fibers"], model.fibers)  # type: ignore[arg-type]
    np.testing.assert_array_equal(a["masses"], model.masses)
    np.testing.assert_array_equal(a["labels"], model.labels)
    np.testing.assert_array_equal(a["cell_labels"], model.cell_labels)  # type: ignore[arg-type]
    np.testing.assert_array_equal(a["boundary"], model.boundary_triangles())
    np.testing.assert_array_equal(a["depth"], model.point_data["depth"].astype(np.float32))
    assert {k: str(v.dtype) for k, v in web.arrays.items() if k in ("positions", "tets", "labels",
                                                           "activation")} == {
        "positions": "float64", "tets": "uint32", "labels": "uint8", "activation": "float32"}
    assert all(e["offset"] % 8 == 0 for e in web.meta["arrays"].values())
    assert web.meta["vertices"] == model.n_vertices and web.meta["tets"] == model.n_tets
    assert web.meta["label_names"]["1"] == "LV"
    assert web.meta["axis"] == pytest.approx(model.axis.tolist())  # type: ignore[union-attr]


def test_the_supports_read_back_and_a_floating_heart_says_so(heart: tuple[Model, Path],
                                                            tmp_path: Path) -> None:
    model, folder = heart
    assert read_web_model(folder).meta["boundary"] == {"pericardium": False}
    s = parse_scenario({"model": {"builtin": "four-chamber", "resolution": "A"}})
    supports = build_supports(model, s)
    assert supports is not None
    timing, kwargs, activation = build_timing(model, s)
    write_web_model(tmp_path, model, timing, kwargs, activation, supports=supports)
    web = read_web_model(tmp_path)
    arrays = in_model_order(web, model)
    b = web.meta["boundary"]
    assert b["pericardium"] is True and b["anchor_stiffness"] == supports.anchor_stiffness
    assert b["anchors"] == supports.anchors and b["stiffness_profile"] == "apex-to-base"
    np.testing.assert_array_equal(arrays[b["stiffness"]], supports.stiffness)
    np.testing.assert_array_equal(arrays[b["surface"]], supports.surface)
    np.testing.assert_array_equal(arrays[b["sliding"]], supports.sliding)
    np.testing.assert_array_equal(arrays[b["anchored"]], supports.anchored)
    assert web.arrays[b["sliding"]].dtype == np.uint32


def test_the_model_is_written_in_the_cores_vertex_order(heart: tuple[Model, Path]) -> None:
    model, folder = heart
    tets = read_web_model(folder).arrays["tets"].astype(np.int64)
    order = VertexOrder.of_mesh(model.n_vertices, model.tets)
    np.testing.assert_array_equal(tets, order.renumber(model.tets))
    assert _core.bandwidth(tets) < _core.bandwidth(model.tets)  # the point of writing it so


def test_timing_and_solver_metadata_rebuild_the_simulation_timing(
        heart: tuple[Model, Path]) -> None:
    model, folder = heart
    meta = read_web_model(folder).meta
    timing = default_timing()
    assert meta["timing"]["cycle_s"] == timing.cycle
    assert meta["timing"]["excluded_labels"] == [6]
    for label, curve in timing.curves.items():
        assert ContractionCurve.from_dict(meta["timing"]["curves"][str(label)]).to_dict() == \
            curve.to_dict()
    assert meta["solver"] == {"max_contraction": 0.5, "stiffness_iterations": 10, "dt_s": 0.01,
                              "damping": 1.0, "weights": "anisotropic",
                              "volume_preservation": True, "region_rings": 1,
                              "transmural_share": 0.5}


def test_chamber_openings_close_each_cavity_as_the_native_measure(
        heart: tuple[Model, Path]) -> None:
    model, folder = heart
    web = read_web_model(folder)
    arrays = in_model_order(web, model)
    assert set(web.meta["chambers"]) == {"LV", "RV", "LA", "RA"}
    x = model.points * np.array([1.1, 0.9, 1.05])  # a deformed state, not only the rest one
    for chamber, entry in web.meta["chambers"].items():
        tris = arrays[entry["triangles"]].astype(np.int64)
        np.testing.assert_array_equal(tris, model.surfaces[entry["triangles"]])
        loops = [arrays[o].astype(np.int64) for o in entry["openings"]]
        assert loops, chamber
        # The fan of docs/web.md, built here from the stored loops.
        lids = []
        for loop in loops:
            c = x[loop].mean(axis=0)
            lids.append(np.stack([x[np.roll(loop, -1)], x[loop],
                                  np.broadcast_to(c, (len(loop), 3))], axis=1))
        corners = np.concatenate([x[tris], *lids]) - x[tris].reshape(-1, 3).mean(axis=0)
        mine = -np.einsum("ij,ij->i", corners[:, 0],
                          np.cross(corners[:, 1], corners[:, 2])).sum() / 6.0
        # Same fan, summed in another order and about another centre: round-off only.
        assert mine == pytest.approx(1000 * chamber_volume_ml(x, model, chamber), rel=1e-12)
        assert mine == pytest.approx(closed_cavity_volume(x, tris), rel=1e-12)


def test_wall_thickness_pairs_give_the_lv_measure_at_rest_and_over_a_beat(
        heart: tuple[Model, Path]) -> None:
    model, folder = heart
    pairs = in_model_order(read_web_model(folder), model)["lv_thickness_pairs"]
    lv = LVMeasures(model)
    sim = Simulation(model, dt=0.1, stiffness_iterations=3, cycle=1.1, threads=1)
    states = [model.points]
    for _ in range(10):  # a coarse beat: h = 0.1 s over T = 1.1 s
        sim.step()
        states.append(sim.positions)
    for x in states:
        mine = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1).mean()
        # The same pairs: equal up to the order of the mean's sum.
        assert mine == pytest.approx(lv.wall_thickness_mm(x), rel=1e-14)
    thick = [np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1).mean() for x in states]
    assert max(thick) > thick[0] * 1.05  # the wall thickens in systole: the pairs measure it


def test_a_model_without_chambers_depth_or_cell_labels(tmp_path: Path) -> None:
    model = block_model()
    timing = default_timing()
    write_web_model(tmp_path, model, timing, timing.simulation_kwargs(),
                    np.zeros(model.n_vertices))
    web = read_web_model(tmp_path)
    assert web.meta["chambers"] == {}
    assert "lv_thickness_pairs" not in web.arrays
    assert web.meta["axis"] is None
    np.testing.assert_array_equal(web.arrays["depth"], 0.0)
    np.testing.assert_array_equal(web.arrays["delay"], 0.0)
    # Each tet takes its corners' most common label (smallest on ties).
    corner = model.labels[model.tets]
    for t, label in zip(corner, web.arrays["cell_labels"], strict=True):
        counts = np.bincount(t, minlength=3)
        assert label == int(np.argmax(counts))


def test_fallback_depth_runs_from_epicardium_to_endocardium() -> None:
    from cardiokin.geometry import lv_cylinder

    model = lv_cylinder()
    depth = fallback_depth(model)
    assert depth.min() >= 0.0 and depth.max() <= 1.0
    np.testing.assert_array_equal(depth[np.unique(model.surfaces["epicardium"])], 0.0)
    np.testing.assert_array_equal(depth[np.unique(model.surfaces["endocardium"])], 1.0)
    # The cylinder's own wall fraction is the radial position; the nearest-vertex ratio
    # follows it to within the radial spacing of its layers.
    spacing = 1.0 / (len(np.unique(np.round(model.point_data["wall_fraction"], 6))) - 1)
    gap = np.abs(depth - (1.0 - model.point_data["wall_fraction"]))
    assert gap.max() <= spacing


def test_delays_come_from_the_simulation_kwargs(tmp_path: Path) -> None:
    model = block_model()
    timing = default_timing()
    tau = np.linspace(0.1, 0.3, model.n_vertices)
    kwargs = timing.simulation_kwargs(model, tau)
    write_web_model(tmp_path, model, timing, kwargs, tau)
    a = in_model_order(read_web_model(tmp_path), model)
    np.testing.assert_array_equal(a["delay"], kwargs["activation_delay"])
    np.testing.assert_array_equal(a["activation"], tau.astype(np.float32))


def test_bad_inputs_are_refused_naming_them(tmp_path: Path) -> None:
    model = block_model()
    timing = default_timing()
    kwargs = timing.simulation_kwargs()
    with pytest.raises(InputError, match="activation must hold 12"):
        write_web_model(tmp_path, model, timing, kwargs, np.zeros(3))
    big = Model(model.points, model.tets, fibers=model.fibers,
                labels=np.full(model.n_vertices, 300))
    with pytest.raises(InputError, match=r"labels\[0\] is 300"):
        write_web_model(tmp_path, big, timing, kwargs, np.zeros(12))
    with pytest.raises(InputError, match="weights"):
        write_web_model(tmp_path, model, timing, kwargs, np.zeros(12),
                        SolverParams(weights="stiff"))
    assert not list(tmp_path.iterdir())  # nothing half-written


def test_read_refuses_other_formats_and_truncated_arrays(tmp_path: Path) -> None:
    model = block_model()
    timing = default_timing()
    write_web_model(tmp_path, model, timing, timing.simulation_kwargs(), np.zeros(12))
    meta_path = tmp_path / "model.json"
    meta = json.loads(meta_path.read_text())
    assert isinstance(read_web_model(tmp_path), WebModel)
    # Keep 300 bytes: the positions fit (288 bytes), the tets after them do not.
    (tmp_path / "model.bin").write_bytes((tmp_path / "model.bin").read_bytes()[:300])
    with pytest.raises(InputError, match="array 'tets'"):
        read_web_model(tmp_path)
    meta_path.write_text(json.dumps({**meta, "version": 2}))
    with pytest.raises(InputError, match="version 2"):
        read_web_model(tmp_path)
    meta_path.write_text("{}")
    with pytest.raises(InputError, match="not a cardiokin-web-model"):
        read_web_model(tmp_path)
    with pytest.raises(InputError, match="cannot read"):
        read_web_model(tmp_path / "missing")


def test_the_region_rings_reach_the_page(heart: tuple[Model, Path], tmp_path: Path) -> None:
    # The page's core builds the regions the scenario asks for (its wasm agreement with
    # two rings: tests/test_wasm_agreement.py); a model without the key keeps 1-rings.
    model, folder = heart
    assert read_web_model(folder).meta["solver"]["region_rings"] == 1
    s = parse_scenario({"model": {"builtin": "four-chamber", "resolution": "A"}})
    timing, kwargs, activation = build_timing(model, s)
    write_web_model(tmp_path, model, timing, kwargs, activation, SolverParams(region_rings=2))
    assert read_web_model(tmp_path).meta["solver"]["region_rings"] == 2


def test_the_split_expansion_reaches_the_page_with_its_wall_normals(
        heart: tuple[Model, Path], tmp_path: Path) -> None:
    # Its wasm agreement: tests/test_wasm_agreement.py ("split-held", "split-f32").
    model, folder = heart
    assert "wall_normal" not in read_web_model(folder).arrays  # the paper's split needs none
    s = parse_scenario({"model": {"builtin": "four-chamber", "resolution": "A"}})
    timing, kwargs, activation = build_timing(model, s)
    split = SolverParams(transmural_share=0.8)
    with pytest.raises(InputError, match=r"transmural_share = 0.8 needs the model's wall normals"):
        write_web_model(tmp_path, model, timing, kwargs, activation, split)
    normals = wall_normals(model)
    with_normals = Model(model.points, model.tets, fibers=model.fibers, labels=model.labels,
                         label_names=model.label_names, surfaces=model.surfaces,
                         point_data={"wall_normal": normals})
    write_web_model(tmp_path, with_normals, timing, kwargs, activation, split)
    web = read_web_model(tmp_path)
    assert web.meta["solver"]["transmural_share"] == 0.8
    np.testing.assert_array_equal(in_model_order(web, model)["wall_normal"], normals)
