"""The browser viewer's model format (docs/web.md): `model.json` (metadata) beside
`model.bin` (little-endian arrays, each at a multiple of 8 bytes).

`write_web_files` writes both atomically (the binary first, so a reader that finds the
JSON finds the arrays it describes); `read_web_model` reads and checks them back. The arrays
themselves are prepared by the viewer (`cardiokin.viewer.prepare`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cardiokin.errors import InputError
from cardiokin.io.atomic import write_bytes, write_json
from cardiokin.model import Model
from cardiokin.params import SolverParams
from cardiokin.timing import Timing

__all__ = ["FORMAT", "VERSION", "DEFAULT_CURVE_LABEL", "WebModel", "read_web_model",
           "write_web_files"]

FORMAT = "cardiokin-web-model"
VERSION = 1
JSON_NAME, BIN_NAME = "model.json", "model.bin"
#: The label number that addresses the default curve in the wasm interface (so model
#: labels must stay below it).
DEFAULT_CURVE_LABEL = 255
ALIGN = 8
DTYPES: dict[str, np.dtype[Any]] = {"float64": np.dtype("<f8"), "float32": np.dtype("<f4"),
                                    "uint32": np.dtype("<u4"), "uint8": np.dtype("u1")}


@dataclass
class WebModel:
    """A model folder read back: the metadata and the arrays by name."""

    meta: dict[str, Any]
    arrays: dict[str, np.ndarray]


# -- writing ----------------------------------------------------------------------------
def write_web_files(folder: str | Path, model: Model, arrays: Mapping[str, np.ndarray],
                    chambers: Mapping[str, Any], timing: Timing, solver: SolverParams,
                    boundary: Mapping[str, Any]) -> Path:
    """Writes `model.json` + `model.bin` into `folder`; returns the JSON path.

    `arrays` (name → array, in the dtypes of docs/web.md) go to `model.bin`, each at an
    8-byte offset; `model.json` holds the model's name, counts, label names and axis, the
    array table, `chambers` (name → its triangles and openings, by array name), the timing,
    the solver parameters the page starts with and `boundary` (what holds the heart: the
    supports' array names and stiffness, or {"pericardium": false}).
    """
    blob, table = _pack(arrays)
    meta = {
        "format": FORMAT, "version": VERSION, "name": model.name,
        "units": {"length": "mm", "time": "s", "mass": "g"},
        "vertices": model.n_vertices, "tets": model.n_tets,
        "label_names": {str(k): v for k, v in sorted(model.label_names.items())},
        "axis": None if model.axis is None else model.axis.tolist(),
        "arrays": table, "chambers": dict(chambers),
        "timing": _timing_json(timing), "solver": _solver_json(solver),
        "boundary": dict(boundary),
    }
    out = Path(folder)
    write_bytes(out / BIN_NAME, blob)
    return write_json(out / JSON_NAME, meta)


def _timing_json(timing: Timing) -> dict[str, Any]:
    return {"cycle_s": timing.cycle, "default_curve": timing.default_curve.to_dict(),
            "curves": {str(k): c.to_dict() for k, c in sorted(timing.curves.items())},
            "excluded_labels": sorted(int(k) for k in timing.excluded_labels)}


def _solver_json(s: SolverParams) -> dict[str, Any]:
    """The step parameters the page starts with (gravity and threads are not the page's)."""
    return {"max_contraction": s.max_contraction, "stiffness_iterations": s.stiffness_iterations,
            "dt_s": s.dt, "damping": s.damping, "weights": s.weights,
            "volume_preservation": s.volume_preservation, "region_rings": s.region_rings,
            "transmural_share": s.transmural_share}


def _dtype_name(arr: np.ndarray) -> str:
    kind = arr.dtype.kind
    if kind == "f":
        return "float32" if arr.dtype.itemsize == 4 else "float64"
    if arr.dtype == np.uint8:
        return "uint8"
    if kind in "iu":
        return "uint32"
    raise InputError(f"cannot store dtype {arr.dtype} in the web model")


def _pack(arrays: Mapping[str, np.ndarray]) -> tuple[bytes, dict[str, Any]]:
    """One blob with every array at an 8-byte boundary, and the table that finds them."""
    parts: list[bytes] = []
    table: dict[str, Any] = {}
    offset = 0
    for name, arr in arrays.items():
        dtype = _dtype_name(arr)
        if dtype == "uint32" and arr.size and (arr.min() < 0 or arr.max() > 0xFFFFFFFF):
            raise InputError(f"array {name!r} does not fit uint32")
        data = np.ascontiguousarray(arr, dtype=DTYPES[dtype]).tobytes()
        table[name] = {"dtype": dtype, "shape": list(arr.shape), "offset": offset}
        pad = -len(data) % ALIGN
        parts.append(data + b"\0" * pad)
        offset += len(data) + pad
    return b"".join(parts), table


# -- reading ----------------------------------------------------------------------------
def read_web_model(folder: str | Path) -> WebModel:
    """Reads a model folder back (arrays read-only), checking the format, version and every
    array's extent."""
    path = Path(folder) / JSON_NAME
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
        blob = (Path(folder) / BIN_NAME).read_bytes()
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        reason = "nested too deeply" if isinstance(exc, RecursionError) else exc
        raise InputError(f"cannot read the web model in {folder}: {reason}") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise InputError(f"{path}: not a {FORMAT} file")
    if meta.get("version") != VERSION:
        raise InputError(f"{path}: version {meta.get('version')!r}, this reader knows "
                         f"{VERSION}")
    table = meta.get("arrays")
    if not isinstance(table, dict):
        raise InputError(f"{path}: 'arrays' must be a table of the arrays in {BIN_NAME}")
    arrays = {name: _array(path, name, entry, blob) for name, entry in table.items()}
    return WebModel(meta, arrays)


def _array(path: Path, name: str, entry: Mapping[str, Any], blob: bytes) -> np.ndarray:
    if not isinstance(entry, dict):
        raise InputError(f"{path}: array {name!r} must be a table (dtype, shape, offset)")
    dtype = DTYPES.get(str(entry.get("dtype")))
    if dtype is None:
        raise InputError(f"{path}: array {name!r} has unknown dtype {entry.get('dtype')!r}")
    try:
        shape = tuple(int(s) for s in entry["shape"])
        offset = int(entry["offset"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{path}: array {name!r} needs a shape (list of whole numbers) and "
                         f"an offset: {exc!r}") from exc
    if any(s < 0 for s in shape):
        raise InputError(f"{path}: array {name!r} has a negative extent in shape {shape}")
    size = int(np.prod(shape)) * dtype.itemsize
    if offset % ALIGN or offset < 0 or offset + size > len(blob):
        raise InputError(f"{path}: array {name!r} at offset {offset} ({size} bytes) lies "
                         f"outside {BIN_NAME} ({len(blob)} bytes) or off the 8-byte grid")
    return np.frombuffer(blob, dtype=dtype, count=int(np.prod(shape)),
                         offset=offset).reshape(shape)
