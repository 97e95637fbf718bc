"""The model cache returns what was stored and rebuilds a damaged entry."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cardiokin.geometry import lv_cylinder
from cardiokin.io.cache import cache_key, cached_model, load_model, save_model


def test_round_trip_keeps_every_field(tmp_path: Path) -> None:
    model = lv_cylinder(radial=3, circumferential=12, axial=4)
    save_model(tmp_path / "m.npz", model)
    back = load_model(tmp_path / "m.npz")
    assert np.array_equal(back.points, model.points) and np.array_equal(back.tets, model.tets)
    assert back.fibers is not None and np.array_equal(back.fibers, model.fibers)
    assert back.surfaces.keys() == model.surfaces.keys()
    assert back.vertex_groups.keys() == model.vertex_groups.keys()
    assert np.array_equal(back.point_data["wall_fraction"], model.point_data["wall_fraction"])
    assert back.label_names == model.label_names and back.name == model.name


def test_cached_model_builds_once_and_survives_damage(tmp_path: Path) -> None:
    calls = []

    def build():  # type: ignore[no-untyped-def]
        calls.append(1)
        return lv_cylinder(radial=3, circumferential=12, axial=4)

    recipe = {"builtin": "lv-cylinder", "n": 1}
    _, hit = cached_model(recipe, build, tmp_path)
    _, hit2 = cached_model(recipe, build, tmp_path)
    assert (hit, hit2, len(calls)) == (False, True, 1)
    (tmp_path / f"model-{cache_key(recipe)}.npz").write_bytes(b"damaged")
    _, hit3 = cached_model(recipe, build, tmp_path)
    assert not hit3 and len(calls) == 2
    assert cache_key(recipe) != cache_key({**recipe, "n": 2})
