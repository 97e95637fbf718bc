"""Resuming an interrupted beat (`--resume`) from the files it wrote.

A beat's folder holds `run.json` (written first), `series.pvd` (rewritten after every
frame, so it lists complete frames only) and one VTU per frame with the positions (the
points) and the velocities (point data "velocity", mm/s), both float64, and the PVD
gives each frame's time (written with repr, so it reads back exactly). These are the
solver's state between frames but for one thing: the core starts each region's rotation
from its previous frame's eigenvalue, and a resumed solver starts it cold, so the
rotations, and a resumed run, agree with the uninterrupted run to round-off (about 1e-13
mm in positions after a beat; docs/decisions.md), not bit for bit.
"""

from __future__ import annotations

import copy
import json
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from cardiokin.errors import InputError
from cardiokin.io.atomic import as_json_data
from cardiokin.io.series import PVD_NAME, read_vtu_points

__all__ = ["VELOCITY", "WrittenFrames", "check_same_run", "read_run_record", "written_frames"]

FloatArray = npt.NDArray[np.float64]

#: The point array of a frame that holds the velocities (mm/s).
VELOCITY = "velocity"


@dataclass
class WrittenFrames:
    """The frames a run wrote: (time s, path relative to the folder), positions (mm) of
    each, and the velocities (mm/s) of the last."""

    entries: list[tuple[float, str]]
    positions: list[FloatArray]
    velocity: FloatArray

    @property
    def times(self) -> list[float]:
        return [t for t, _ in self.entries]


def read_run_record(folder: Path) -> dict[str, Any]:
    """The run.json of an earlier run in `folder`."""
    path = folder / "run.json"
    if not path.is_file():
        raise InputError(f"--resume: {folder} holds no run to resume (no run.json)")
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise InputError(f"--resume: cannot read {path}: {exc}") from None
    if not isinstance(record, dict):
        raise InputError(f"--resume: {path} is not a run record")
    return record


def check_same_run(folder: Path, record: dict[str, Any],
                   volatile: Sequence[tuple[str, ...]]) -> None:
    """Refuses to continue the run in `folder` unless its run.json equals `record` (the
    one this run would write) but at the `volatile` key paths."""
    before = _without(read_run_record(folder), volatile)
    now = _without(as_json_data(record), volatile)
    changed = sorted(k for k in before.keys() | now.keys() if before.get(k) != now.get(k))
    if changed:
        raise InputError(f"--resume: {folder} holds a run of other parameters (they differ "
                         f"in {', '.join(changed)}); resume with the settings that started it")


def _without(record: dict[str, Any], paths: Sequence[tuple[str, ...]]) -> dict[str, Any]:
    out = copy.deepcopy(record)
    for path in paths:
        table: Any = out
        for key in path[:-1]:
            table = table.get(key) if isinstance(table, dict) else None
        if isinstance(table, dict):
            table.pop(path[-1], None)
    return out


def written_frames(folder: Path, n_vertices: int) -> WrittenFrames | None:
    """The complete frames listed in `folder`'s series.pvd (None when there are none)."""
    entries = _series_entries(folder)
    if not entries:
        return None
    positions = [_frame(folder, relative, n_vertices)[0] for _, relative in entries[:-1]]
    last, velocity = _frame(folder, entries[-1][1], n_vertices)
    if velocity is None:
        raise InputError(f"--resume: {folder / entries[-1][1]} has no {VELOCITY!r} point "
                         "data (written by an older version); run again without --resume")
    return WrittenFrames(entries, [*positions, last], velocity)


def _series_entries(folder: Path) -> list[tuple[float, str]]:
    path = folder / PVD_NAME
    if not path.is_file():
        return []
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InputError(f"--resume: cannot read {path}: {exc}") from None
    entries = []
    for item in root.iter("DataSet"):
        try:
            t = float(item.get("timestep", ""))
        except ValueError:
            raise InputError(f"--resume: {path}: a frame without a time") from None
        entries.append((t, _inside(folder, item.get("file", ""), path)))
    return entries


def _inside(folder: Path, relative: str, pvd: Path) -> str:
    """`relative` if it names a file inside `folder` (a PVD entry is never followed out)."""
    root = folder.resolve()
    target = (folder / relative).resolve()
    if not relative or not target.is_relative_to(root):
        raise InputError(f"--resume: {pvd} lists {relative!r}, which is not a frame inside "
                         f"{folder}")
    return relative


def _frame(folder: Path, relative: str, n: int) -> tuple[FloatArray, FloatArray | None]:
    path = folder / relative
    if not path.is_file():
        raise InputError(f"--resume: the frame {path} listed in {PVD_NAME} is missing")
    try:
        mesh, points = read_vtu_points(path, n, "a VTU frame")
    except InputError as error:
        raise InputError(f"--resume: {error}") from None
    velocity = mesh.point_data.get(VELOCITY)
    if velocity is not None:
        velocity = np.asarray(velocity, dtype=np.float64).reshape(n, 3)
    return points, velocity
