"""A cache of built models (meshing and fibre solves take seconds; a demo should not
repeat them). A model is stored as one compressed NumPy archive keyed by a hash of
everything that built it; a stale or unreadable entry is rebuilt, never trusted."""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cardiokin.io.atomic import atomic_path
from cardiokin.model import Model

#: Part of every key: raised when what a recipe builds changes (2: atrial fibres in the
#: wall), so entries built by older code are not reused.
FORMAT_VERSION = 2


def default_cache_dir() -> Path:
    """$CARDIOKIN_CACHE, else $XDG_CACHE_HOME/cardiokin, else ~/.cache/cardiokin."""
    if "CARDIOKIN_CACHE" in os.environ:
        return Path(os.environ["CARDIOKIN_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "cardiokin"


def cache_key(recipe: dict[str, Any]) -> str:
    text = json.dumps({"format": FORMAT_VERSION, **recipe}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def cached_model(recipe: dict[str, Any], build: Callable[[], Model],
                 cache_dir: Path | None = None) -> tuple[Model, bool]:
    """The model for `recipe` from the cache, or `build()` stored there; (model, was_cached)."""
    folder = cache_dir if cache_dir is not None else default_cache_dir()
    path = folder / f"model-{cache_key(recipe)}.npz"
    if path.is_file():
        try:
            return load_model(path), True
        except (OSError, ValueError, KeyError, zipfile.BadZipFile):
            pass  # a damaged entry is rebuilt below
    model = build()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        save_model(path, model)
    except OSError:
        pass  # a cache that cannot be written only costs the next run the build
    return model, False


def save_model(path: Path, model: Model) -> None:
    arrays: dict[str, np.ndarray] = {"points": model.points, "tets": model.tets,
                                     "labels": model.labels, "masses": model.masses}
    if model.fibers is not None:
        arrays["fibers"] = model.fibers
    if model.cell_labels is not None:
        arrays["cell_labels"] = model.cell_labels
    if model.axis is not None:
        arrays["axis"] = model.axis
    for prefix, table in (("surface", model.surfaces), ("group", model.vertex_groups),
                          ("point", model.point_data)):
        for name, value in table.items():
            arrays[f"{prefix}:{name}"] = value
    meta = {"name": model.name, "density": model.density,
            "label_names": {str(k): v for k, v in model.label_names.items()}}
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **arrays)  # type: ignore[arg-type]  # numpy stub: allow_pickle


def load_model(path: Path) -> Model:
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(bytes(data.pop("meta")).decode())
    tables: dict[str, dict[str, np.ndarray]] = {"surface": {}, "group": {}, "point": {}}
    for key in [k for k in data if ":" in k]:
        prefix, name = key.split(":", 1)
        tables[prefix][name] = data.pop(key)
    return Model(data["points"], data["tets"], fibers=data.get("fibers"), labels=data["labels"],
                 label_names={int(k): v for k, v in meta["label_names"].items()},
                 masses=data["masses"], density=meta["density"], surfaces=tables["surface"],
                 vertex_groups=tables["group"], point_data=tables["point"],
                 axis=data.get("axis"), name=meta["name"], cell_labels=data.get("cell_labels"))
