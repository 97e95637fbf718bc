"""`cardiokin info`: what it prints for a good file, and exit status 2 with a clear message
for each kind of bad one."""

from __future__ import annotations

import contextlib
import io
import json
from collections.abc import Sequence
from pathlib import Path

import meshio
import numpy as np
import pytest

from cardiokin.cli import main
from cardiokin.io.formats import write_model
from cardiokin.model import Model
from meshes import block_mesh
from test_formats import DATA, icosphere, write_surface, write_tetgen


def run_cli(argv: Sequence[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def box() -> tuple[np.ndarray, np.ndarray]:
    return block_mesh(2, 2, 1, spacing=3.0)


def refused(argv: Sequence[str], *needles: str) -> str:
    code, out, err = run_cli(argv)
    assert code == 2, (code, out, err)
    assert out == ""
    for needle in needles:
        assert needle in err, (needle, err)
    return err


def test_info_prints_the_report(tmp_path: Path) -> None:
    points, tets = box()
    path = tmp_path / "m.vtu"
    boundary = Model(points, tets).boundary_triangles()
    write_model(path, Model(points, tets, labels=np.ones(len(points), dtype=np.int64),
                            label_names={1: "LV"}, surfaces={"epicardium": boundary}))
    code, out, err = run_cli(["info", str(path)])
    assert (code, err) == (0, "")
    for line in ("vertices:     18", "tets:         24", "volume:       108 mm³ = 0.108 mL",
                 "labels:       LV (1): 18 vertices", "surfaces:     epicardium: 32 triangles"):
        assert line in out, line
    code, out, _ = run_cli(["info", str(path), "--json", "--scale", "2"])
    data = json.loads(out)
    assert code == 0
    assert data["volume_mm3"] == pytest.approx(8 * 108.0)  # scale 2: volume × 8
    assert data["surfaces"] == {"epicardium": 32} and data["notes"] == []


def test_info_refuses_empty_truncated_and_mislabelled_files(tmp_path: Path) -> None:
    (tmp_path / "e.vtu").write_bytes(b"")
    refused(["info", str(tmp_path / "e.vtu")], "cardiokin info: error: e.vtu: file is empty")
    points, tets = box()
    node = write_tetgen(tmp_path / "m", points, tets)
    ele = tmp_path / "m.ele"
    ele.write_text("\n".join(ele.read_text().splitlines()[:5]) + "\n")
    refused(["info", str(node)], "m.ele: truncated: expected 24 tetrahedra", "line 5")
    cells = np.arange(len(tets)) + 0.25
    meshio.write(tmp_path / "lab.vtu", meshio.Mesh(points, [("tetra", tets)],
                                                   cell_data={"tissue": [cells]}))
    refused(["info", str(tmp_path / "lab.vtu"), "--label-array", "tissue"],
            "label array 'tissue' entry 0 is 0.25, not an integer")
    refused(["info", str(tmp_path / "lab.vtu"), "--label-array", "region"],
            "label array 'region' not found; cell arrays: 'tissue'")


def test_info_refuses_bad_coordinates_indices_and_tets(tmp_path: Path) -> None:
    points, tets = box()
    bad = points.copy()
    bad[3] = [np.inf, 0, 0]
    write_tetgen(tmp_path / "nan", bad, tets)
    refused(["info", str(tmp_path / "nan.node")], "nan.node line 6: vertex 3 has a non-finite")
    wrong = tets.copy()
    wrong[2, 0] = 99
    write_tetgen(tmp_path / "idx", points, wrong, base=1)
    refused(["info", str(tmp_path / "idx.ele")], "idx.ele line 4: references vertex [100,",
            "numbered 1..18")
    flat = np.vstack([points, points[tets[0, :3]].mean(axis=0)])
    write_tetgen(tmp_path / "flat", flat, np.vstack([tets, [*tets[0, :3], len(points)]]))
    refused(["info", str(tmp_path / "flat.ele")], "flat.ele line 26 (tet 24): tet is degenerate")


def test_inverted_tets_are_refused_unless_reoriented(tmp_path: Path) -> None:
    points, tets = box()
    t = tets.copy()
    t[4] = t[4, [1, 0, 2, 3]]
    write_tetgen(tmp_path / "inv", points, t)
    refused(["info", str(tmp_path / "inv.node")],
            "inv.ele line 6 (tet 4): tet is inverted", "--reorient")
    code, out, _ = run_cli(["info", str(tmp_path / "inv.node"), "--reorient"])
    assert code == 0
    assert "note:         reoriented 1 inverted tets (first: inv.ele line 6 (tet 4))" in out
    assert "inverted:     0 tets" in out


def test_info_refuses_bad_surfaces(tmp_path: Path) -> None:
    p, t = icosphere(subdivisions=1)
    refused(["info", str(write_surface(tmp_path / "open.stl", p, t[2:]))], "open.stl: open: edge")
    q, s = icosphere(subdivisions=1, centre=(30.0, 0, 0))
    two = np.vstack([t, s + len(p)])
    two[two == s[0, 0] + len(p)] = t[0, 0]
    two[two == s[0, 1] + len(p)] = t[0, 1]
    refused(["info", str(write_surface(tmp_path / "nm.obj", np.vstack([p, q]), two))],
            "nm.obj: non-manifold: edge")
    r, u = icosphere(subdivisions=1, centre=(4.0, 0.3, 0.6))
    refused(["info", str(write_surface(tmp_path / "x.ply", np.vstack([p, r]),
                                       np.vstack([t, u + len(p)])))],
            "x.ply: self-intersecting: triangles")


def test_info_tetrahedralizes_a_closed_surface_and_a_surface_set(tmp_path: Path) -> None:
    p, t = icosphere(subdivisions=2)
    code, out, _ = run_cli(["info", str(write_surface(tmp_path / "s.obj", p, t)), "--json"])
    assert code == 0
    assert json.loads(out)["boundary_triangles"] == len(t)
    upper = p[t].mean(axis=1)[:, 2] > 0
    a = write_surface(tmp_path / "a.obj", p, t[upper])
    b = write_surface(tmp_path / "b.obj", p, t[~upper][:, ::-1])
    code, out, _ = run_cli(["info", "--surfaces", f"epicardium={a}", f"base={b}", "--json"])
    data = json.loads(out)
    assert code == 0
    assert data["surfaces"] == {"epicardium": int(upper.sum()), "base": int((~upper).sum())}
    assert [r["reversed"] for r in data["import"]["pieces"]] == [0, int((~upper).sum())]


def test_info_usage_errors(tmp_path: Path) -> None:
    refused(["info"], "give a MODEL file or --surfaces")
    refused(["info", str(tmp_path / "none.vtu")], "none.vtu: no such file")
    (tmp_path / "m.abc").write_text("x")
    refused(["info", str(tmp_path / "m.abc")], "cannot read '.abc'; supported: .ele, .elem, .face")
    points, tets = box()
    write_model(tmp_path / "m.vtu", Model(points, tets))
    refused(["info", str(tmp_path / "m.vtu"), "--edge-length", "2"],
            "does not take edge_length")
    code, _, err = run_cli(["info", "--surfaces", "epicardium"])
    assert code == 2 and "expected NAME=FILE" in err


def test_info_on_real_data() -> None:
    path = DATA / "pyansys-heart-tets" / "rodero01_lv_heart_model.vtu"
    if not path.exists():
        pytest.skip(f"{path} is absent")
    refused(["info", str(path)], "vertex 5440 is used by no tet (2 such vertices)",
            "--drop-unreferenced")
    code, out, _ = run_cli(["info", str(path), "--drop-unreferenced", "--fiber-array", "none"])
    assert code == 0
    assert "labels:       LV (1): 5440 vertices, 24206 tets" in out
    assert "fibres:       no" in out
    assert "note:         dropped 2 vertices that no tet uses" in out
