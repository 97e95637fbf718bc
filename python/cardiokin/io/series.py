"""ParaView time series: one VTU file per frame plus a PVD index, both written atomically.

Layout under ``out_dir``::

    series.pvd              # rewritten after every frame: always lists complete frames
    frames/frame_00000.vtu  # deformed tetra mesh (mm) with point data
    frames/frame_00001.vtu
    ...

Open ``series.pvd`` in ParaView. Each frame carries ``displacement`` (mm, from rest, for
"Warp By Vector" on the rest mesh), ``labels``, ``fibers`` (rest fibres, when the model
has them), ``contraction`` (when given) and the model's ``point_data``, plus any extra
arrays passed to :meth:`SeriesWriter.write_frame`.
"""

from __future__ import annotations

import math
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import meshio
import numpy as np
import numpy.typing as npt

from cardiokin.documents import meshio_read
from cardiokin.errors import InputError
from cardiokin.io.atomic import atomic_path, write_bytes
from cardiokin.model import Model
from cardiokin.signals import uninterrupted

__all__ = ["SeriesWriter", "read_shape", "write_shape"]

FRAMES_DIR = "frames"
PVD_NAME = "series.pvd"


def _point_array(name: str, value: npt.ArrayLike, n: int) -> np.ndarray:
    """A per-vertex array in a form the VTU writer accepts (numeric, at most 2-D)."""
    arr = np.asarray(value)
    if arr.ndim == 0 or arr.shape[0] != n:
        raise InputError(f"point array {name!r} must have leading dimension n_vertices = {n}, "
                         f"got shape {arr.shape}")
    if arr.dtype == bool:
        arr = arr.astype(np.uint8)  # VTK has no boolean arrays
    if arr.dtype.kind not in "iuf":
        raise InputError(f"point array {name!r} must be numeric, got dtype {arr.dtype}")
    return arr.reshape(n, -1) if arr.ndim > 2 else arr


def write_shape(path: str | os.PathLike[str], model: Model, positions: npt.ArrayLike,
                **point_arrays: npt.ArrayLike) -> Path:
    """One shape of `model` (positions in mm) as a VTU file, atomically, with the point data
    of a series frame; `read_shape` reads its positions back exactly (float64)."""
    points = _checked_positions(positions, model.n_vertices)
    mesh = meshio.Mesh(points, [("tetra", model.tets)],
                       point_data=_frame_data(model, points, None, point_arrays))
    target = Path(path)
    with atomic_path(target) as tmp:
        meshio.write(tmp, mesh, file_format="vtu")
    return target


def read_shape(path: str | os.PathLike[str], n_vertices: int) -> np.ndarray:
    """The positions (mm) of a shape written by `write_shape`, checked against the model's
    vertex count."""
    source = Path(path)
    if not source.is_file():
        raise InputError(f"{source}: no such shape file")
    return read_vtu_points(source, n_vertices, "a VTU shape")[1]


def read_vtu_points(
    path: Path, n_vertices: int, what: str
) -> tuple[meshio.Mesh, npt.NDArray[np.float64]]:
    """A VTU file and its points (mm), refused unless it has the model's `n_vertices`."""
    mesh = meshio_read(path, "vtu", what)
    points = np.asarray(mesh.points, dtype=np.float64)
    if points.shape != (n_vertices, 3):
        raise InputError(f"{path} has {len(points)} points; the model has {n_vertices}")
    return mesh, points


def _checked_positions(positions: npt.ArrayLike, n: int) -> np.ndarray:
    points = np.asarray(positions, dtype=np.float64)
    if points.shape != (n, 3):
        raise InputError(f"positions must have shape (n_vertices, 3) = ({n}, 3), "
                         f"got {points.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(points), axis=1))
    if bad.size:
        raise InputError(f"positions: vertex {bad[0]} is not finite: {points[bad[0]]}")
    return points


def _frame_data(model: Model, points: np.ndarray, contraction: npt.ArrayLike | None,
                extra: dict[str, npt.ArrayLike]) -> dict[str, Any]:
    """A frame's point data: displacement (mm), labels, fibres, contraction and extras."""
    n = model.n_vertices
    data: dict[str, np.ndarray] = {"displacement": points - model.points,
                                   "labels": model.labels}
    if model.fibers is not None:
        data["fibers"] = model.fibers
    if contraction is not None:
        c = np.asarray(contraction, dtype=np.float64)
        if c.shape != (n,):
            raise InputError(f"contraction must have shape (n_vertices,) = ({n},), "
                             f"got {c.shape}")
        data["contraction"] = c
    for name, value in {**model.point_data, **extra}.items():
        data[name] = _point_array(name, value, n)
    return data


class SeriesWriter:
    """Write simulation frames as a ParaView VTU/PVD series; usable as a context manager.

    ``every``: keep one frame in ``every`` calls to :meth:`write_frame` (the first call
    is always kept). Frames are numbered consecutively as written. ``frames``: the
    (time s, relative path) entries of a series written before, which this one continues
    (a resumed run; ``every`` must then be 1).
    """

    def __init__(self, out_dir: str | os.PathLike[str], model: Model, every: int = 1,
                 frames: Sequence[tuple[float, str]] = ()) -> None:
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise InputError(f"every must be an integer ≥ 1, got {every!r}")
        if frames and every != 1:
            raise InputError("a series continues only with every = 1")
        self.out_dir = Path(out_dir)
        self.model = model
        self.every = every
        # (time in s, path relative to out_dir)
        self.frames: list[tuple[float, str]] = [(float(t), str(f)) for t, f in frames]
        self._calls = len(self.frames)
        self._closed = False
        (self.out_dir / FRAMES_DIR).mkdir(parents=True, exist_ok=True)
        self._write_pvd()  # a valid (empty) series from the start

    @property
    def pvd_path(self) -> Path:
        return self.out_dir / PVD_NAME

    def write_frame(self, time: float, positions: npt.ArrayLike,
                    contraction: npt.ArrayLike | None = None,
                    **point_arrays: npt.ArrayLike) -> Path | None:
        """Write the frame at ``time`` (s) with current ``positions`` (n,3) in mm.

        ``contraction`` (n,) and ``point_arrays`` (leading dimension n) are stored as
        point data; an extra array overrides a default one of the same name. Returns the
        VTU path, or None when the frame was skipped by ``every``.
        """
        if self._closed:
            raise InputError(f"SeriesWriter for {self.out_dir} is closed")
        with uninterrupted():  # a signal waits until the frame is written and listed
            return self._write_frame(time, positions, contraction, point_arrays)

    def _write_frame(self, time: float, positions: npt.ArrayLike,
                     contraction: npt.ArrayLike | None,
                     point_arrays: dict[str, npt.ArrayLike]) -> Path | None:
        call = self._calls
        self._calls += 1
        if call % self.every:
            return None
        t = float(time)
        if not math.isfinite(t):
            raise InputError(f"time must be finite, got {time!r}")
        points = _checked_positions(positions, self.model.n_vertices)
        data = _frame_data(self.model, points, contraction, point_arrays)
        relative = f"{FRAMES_DIR}/frame_{len(self.frames):05d}.vtu"
        mesh = meshio.Mesh(points, [("tetra", self.model.tets)], point_data=data)
        with atomic_path(self.out_dir / relative) as tmp:
            meshio.write(tmp, mesh, file_format="vtu")
        self.frames.append((t, relative))
        self._write_pvd()
        return self.out_dir / relative

    def close(self) -> None:
        """Finish the series (the PVD is already complete after every frame)."""
        self._closed = True

    def __enter__(self) -> SeriesWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def _write_pvd(self) -> None:
        byte_order = "LittleEndian" if sys.byteorder == "little" else "BigEndian"
        root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order=byte_order)
        collection = ET.SubElement(root, "Collection")
        for t, relative in self.frames:
            ET.SubElement(collection, "DataSet", timestep=repr(t), group="", part="0",
                          file=relative)
        ET.indent(root)
        write_bytes(self.pvd_path, ET.tostring(root, encoding="utf-8", xml_declaration=True)
                    + b"\n")
