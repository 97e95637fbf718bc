"""Observed heart motion: a series of surface frames of one topology, or volume curves.

`read_observed(path)` picks the reader by what `path` is:

- a folder of surface frames in biv-me's fitted-model layout, one file per surface per
  frame: ``NAME_EPICARDIAL_NNN.obj``, ``NAME_LV_ENDOCARDIAL_NNN.obj``,
  ``NAME_RV_ENDOCARDIAL_NNN.obj`` (NNN the frame number; ``.vtp`` or ``.vtu`` in place of
  ``.obj`` too);
- a folder of one-file frames ``NAMENNN.vtp`` or ``.vtu`` (NNN the frame number), each
  holding all surfaces as triangles with the cell data ``surface`` naming each triangle's
  surface: 0 epicardium, 1 lv_endocardium, 2 rv_endocardium (`SURFACE_IDS`; the layout
  `write_surface_values_vtu` writes);
- a ParaView collection (``.pvd``) of such one-file frames, whose ``timestep`` attributes
  are the frame times (s).

Every frame of a series has the same vertices and triangles. Frame files carry no times:
the frames are spread evenly over one cycle of ``cycle`` seconds (default 1), frame k at
k·cycle/n. A PVD's times count from the end-diastolic frame; its cycle is ``cycle``, by
default the span of its times plus their mean step. The first frame (or ``ed_frame``: the
frame number NNN, or the dataset's position in a PVD from 0) is end-diastole; the series
then wraps round the cycle.
- a CSV of volume curves (`read_volume_curves`): a header naming the columns ``time`` (s)
  and ``LV`` and/or ``RV`` (mL; case-insensitive, ``LV_ml`` and ``RV_ml`` too), one row per
  frame, the first end-diastole; blank lines and ``#`` comments skipped. Times count from
  the first row; the cycle is ``cycle``, by default the last time plus the mean step (the
  rows spread over one cycle).
"""

from __future__ import annotations

import csv
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from cardiokin import limits
from cardiokin.checks import parses_as_number
from cardiokin.documents import read_document
from cardiokin.errors import InputError, MeshError
from cardiokin.io.atomic import atomic_path, write_text
from cardiokin.io.formats.surface import read_surface_arrays

__all__ = ["OBJ_SURFACES", "SURFACE_ARRAY", "SURFACE_IDS", "VOLUME_COLUMNS", "ObservedMotion",
           "read_obj_frames", "read_observed", "read_one_file_frames", "read_pvd_frames",
           "read_volume_curves", "write_obj_frames", "write_surface_values_vtu"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: biv-me's file tag of each surface → the project's surface name.
OBJ_SURFACES = {"EPICARDIAL": "epicardium", "LV_ENDOCARDIAL": "lv_endocardium",
                "RV_ENDOCARDIAL": "rv_endocardium"}
_FRAME_FILE = re.compile(r"^(?P<name>.+?)_(?P<tag>" + "|".join(OBJ_SURFACES)
                         + r")_(?P<frame>\d+)\.(obj|vtp|vtu)$", re.IGNORECASE)
_ONE_FILE_FRAME = re.compile(r"^(?P<name>.*?)(?P<frame>\d+)\.(vtp|vtu)$", re.IGNORECASE)
#: The cell data of a one-file frame naming each triangle's surface, and its values.
SURFACE_ARRAY = "surface"
SURFACE_IDS = ("epicardium", "lv_endocardium", "rv_endocardium")
_SURFACE_CODES = ", ".join(f"{i} {name}" for i, name in enumerate(SURFACE_IDS))


@dataclass(frozen=True)
class ObservedMotion:
    """`times` (s, n frames, the first end-diastole), `vertices[surface]` (n, m, 3) mm,
    `triangles[surface]` (k, 3), `files[surface]` the frame files (frame order) where each
    is one surface's OBJ; or only `volumes_ml[chamber]` (n,) for observed volume curves."""

    times: FloatArray
    vertices: Mapping[str, FloatArray]
    triangles: Mapping[str, IntArray]
    cycle: float
    files: Mapping[str, list[Path]]
    volumes_ml: Mapping[str, FloatArray] | None = None

    @property
    def n_frames(self) -> int:
        return len(self.times)

    def ed_files(self, folder: Path | None = None) -> dict[str, Path]:
        """The end-diastolic frame's file of every surface (the model's geometry): the OBJ
        frames' own, else OBJ copies of the first frame written into `folder`."""
        if self.files:
            return {name: paths[0] for name, paths in self.files.items()}
        if folder is None:
            raise InputError("the observed frames are no surface files: name a folder for "
                             "the end-diastolic surfaces")
        first = {name: frames[:1] for name, frames in self.vertices.items()}
        written = write_obj_frames(folder, "end_diastole", first, self.triangles)
        return dict(zip(first, written, strict=True))


#: The chambers a volume-curve CSV may give (column LV or LV_ml, mL).
VOLUME_COLUMNS = ("LV", "RV")
#: OBJ frames carry no times: they spread over a cycle of this length (s) unless told.
DEFAULT_OBJ_CYCLE_S = 1.0


def read_observed(path: str | Path, cycle: float | None = None, ed_frame: int | None = None
                  ) -> ObservedMotion:
    """The observation at `path` (module doc: an OBJ folder or a volume-curve CSV)."""
    p = Path(path)
    if p.suffix.lower() == ".csv":
        if ed_frame is not None:
            raise InputError(f"{p}: volume curves start at end-diastole (their first row); "
                             "ed_frame is for surface frames")
        return read_volume_curves(p, cycle)
    if p.suffix.lower() == ".pvd":
        return read_pvd_frames(p, cycle, ed_frame)
    spread = DEFAULT_OBJ_CYCLE_S if cycle is None else cycle
    if p.is_dir() and not any(_FRAME_FILE.match(f.name) for f in p.iterdir()):
        return read_one_file_frames(p, spread, ed_frame)
    return read_obj_frames(p, spread, ed_frame)


def read_volume_curves(path: str | Path, cycle: float | None = None) -> ObservedMotion:
    """Volume curves (mL) of the ventricles from a CSV file (module doc)."""
    p = Path(path)
    rows = list(csv.reader(read_document(p, "volume curves").splitlines()))
    numbered = [(k, [c.strip() for c in r]) for k, r in enumerate(rows, start=1)
                if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not numbered:
        raise InputError(f"{p}: no header; expected columns time, LV, RV")
    header_line, header = numbered[0]
    columns = _volume_columns(p, header_line, header)
    values = []
    for line, cells in numbered[1:]:
        if len(cells) != len(header):
            raise InputError(f"{p}, line {line}: {len(cells)} cells, the header has "
                             f"{len(header)}")
        row = []
        for name, index in columns.items():
            if not parses_as_number(cells[index]):
                raise InputError(f"{p}, line {line}: {name} {cells[index]!r} is not a number")
            row.append(float(cells[index]))
        values.append((line, row))
    return _volume_motion(p, columns, values, cycle)


def _volume_columns(path: Path, line: int, header: list[str]) -> dict[str, int]:
    names = [h.lower().removesuffix("_ml").removesuffix("_s") for h in header]
    wanted = ["time", *[c.lower() for c in VOLUME_COLUMNS]]
    columns = {h: names.index(h) for h in wanted if h in names}
    if "time" not in columns or len(columns) < 2:
        raise InputError(f"{path}, line {line}: the header {header} needs a time column and "
                         f"an LV or RV column (mL)")
    return {("time" if k == "time" else k.upper()): i for k, i in columns.items()}


def _volume_motion(path: Path, columns: dict[str, int], values: list[tuple[int, list[float]]],
                   cycle: float | None) -> ObservedMotion:
    if len(values) < 3:
        raise InputError(f"{path}: volume curves need at least 3 rows, got {len(values)}")
    if len(values) > limits.MAX_FRAMES:
        raise InputError(f"{path}: {len(values)} rows; at most {limits.MAX_FRAMES}")
    table = np.array([row for _, row in values])
    for k, (line, row) in enumerate(values):
        bad = [n for n, x in zip(columns, row, strict=True) if not np.isfinite(x)
               or (n != "time" and x <= 0)]
        if bad:
            raise InputError(f"{path}, line {line}: {bad[0]} must be a finite "
                             f"{'time' if bad[0] == 'time' else 'volume > 0 mL'}")
        if k and not row[0] > values[k - 1][1][0]:
            raise InputError(f"{path}, line {line}: time {row[0]} does not increase")
    times = table[:, 0] - table[0, 0]
    span = float(times[-1] + times[-1] / (len(times) - 1)) if cycle is None else cycle
    if not (np.isfinite(span) and span > times[-1]):
        raise InputError(f"{path}: the cycle ({span} s) must be longer than the last time "
                         f"({times[-1]} s after the first row)")
    volumes = {n: table[:, i] for i, n in enumerate(columns) if n != "time"}
    return ObservedMotion(times, {}, {}, span, {}, volumes)


def read_obj_frames(folder: str | Path, cycle: float, ed_frame: int | None = None
                    ) -> ObservedMotion:
    """The OBJ frames of a folder (module doc); frames renumbered from `ed_frame` (the
    smallest frame number by default), so that frame 0 is end-diastole."""
    _check_cycle(cycle)
    paths = _frame_files(Path(folder))
    numbers = sorted({n for per in paths.values() for n in per})
    for name, per in paths.items():
        missing = sorted(set(numbers) - set(per))
        if missing:
            raise InputError(f"{folder}: {name} has no frame {missing[0]:03d} (the other "
                             f"surfaces have it)")
    order = _frame_order(Path(folder), numbers, ed_frame)
    vertices, triangles, files = {}, {}, {}
    for name, per in paths.items():
        files[name] = [per[n] for n in order]
        vertices[name], triangles[name] = _surface_frames(files[name])
    return ObservedMotion(_spread(len(order), cycle), vertices, triangles, float(cycle), files)


def read_one_file_frames(folder: str | Path, cycle: float, ed_frame: int | None = None
                         ) -> ObservedMotion:
    """A folder of one-file VTP/VTU frames NAMENNN (module doc), spread over `cycle`."""
    _check_cycle(cycle)
    where = Path(folder)
    if not where.is_dir():
        raise InputError(f"{where}: not a folder of surface frames")
    numbered: dict[int, Path] = {}
    names = set()
    for path in sorted(where.iterdir()):
        m = _ONE_FILE_FRAME.match(path.name)
        if m is not None:
            names.add(m["name"])
            numbered[int(m["frame"])] = path
    if not numbered:
        raise InputError(f"{where}: no surface frames: NAME_<{'|'.join(OBJ_SURFACES)}>_NNN.obj "
                         f"(or .vtp, .vtu) per surface, or NAMENNN.vtp/.vtu per frame")
    if len(names) > 1:
        raise InputError(f"{where}: frames of several series ({sorted(names)}); keep one")
    order = _frame_order(where, sorted(numbered), ed_frame)
    paths = [numbered[n] for n in order]
    return _one_file_series(paths, _spread(len(paths), cycle), cycle)


def read_pvd_frames(path: str | Path, cycle: float | None = None, ed_frame: int | None = None
                    ) -> ObservedMotion:
    """The one-file frames a ParaView collection lists, at its times (module doc)."""
    pvd = Path(path)
    try:
        root = ET.fromstring(read_document(pvd, "ParaView collection"))
    except ET.ParseError as exc:
        raise InputError(f"{pvd}: not a ParaView collection ({exc})") from None
    frames = []
    for k, item in enumerate(root.iter("DataSet")):
        step, file = item.get("timestep"), item.get("file")
        if step is None or file is None or not parses_as_number(step):
            raise InputError(f"{pvd}: DataSet {k} needs a numeric timestep and a file")
        frames.append((float(step), pvd.parent / file))
    if len(frames) < 2:
        raise InputError(f"{pvd}: lists {len(frames)} DataSet; a series needs at least 2")
    frames.sort(key=lambda f: f[0])
    times = np.array([t for t, _ in frames])
    if not (np.all(np.isfinite(times)) and np.all(np.diff(times) > 0)):
        raise InputError(f"{pvd}: the timesteps must be finite and distinct, got {times}")
    k = 0 if ed_frame is None else ed_frame
    if not 0 <= k < len(frames):
        raise InputError(f"{pvd}: no DataSet {k} to be end-diastole; it lists {len(frames)}")
    span = float(times[-1] - times[0])
    period = span + span / (len(times) - 1) if cycle is None else _check_cycle(cycle)
    if not period > span:
        raise InputError(f"{pvd}: the cycle ({period} s) must be longer than the span of the "
                         f"timesteps ({span} s)")
    order = list(range(k, len(frames))) + list(range(k))
    relative = np.mod(times[order] - times[k], period)
    return _one_file_series([frames[i][1] for i in order], relative, period)


def _check_cycle(cycle: float) -> float:
    if not (np.isfinite(cycle) and cycle > 0):
        raise InputError(f"cycle must be a positive number of seconds, got {cycle}")
    return float(cycle)


def _spread(n: int, cycle: float) -> FloatArray:
    """n frame times spread evenly over one cycle from 0."""
    return np.arange(n, dtype=np.float64) * (cycle / n)


def _frame_order(folder: Path, numbers: list[int], ed_frame: int | None) -> list[int]:
    """The frame numbers from the end-diastolic one round the cycle; no gaps allowed."""
    gaps = sorted(set(range(numbers[0], numbers[-1] + 1)) - set(numbers))
    if gaps:
        raise InputError(f"{folder}: frame {gaps[0]:03d} is missing (frames run from "
                         f"{numbers[0]:03d} to {numbers[-1]:03d})")
    start = numbers[0] if ed_frame is None else ed_frame
    if start not in numbers:
        raise InputError(f"{folder}: no frame {start:03d} to be end-diastole; frames run from "
                         f"{numbers[0]:03d} to {numbers[-1]:03d}")
    k = numbers.index(start)
    return numbers[k:] + numbers[:k]


def _one_file_series(paths: list[Path], times: FloatArray, cycle: float) -> ObservedMotion:
    """The surfaces of one-file frames, each frame's the same vertices and triangles."""
    if len(paths) > limits.MAX_FRAMES:
        raise InputError(f"{paths[0].parent}: {len(paths)} frames; at most {limits.MAX_FRAMES}")
    first_points, tris, surface = _one_file_frame(paths[0])
    frames = [first_points]
    for path in paths[1:]:
        points, t, s = _one_file_frame(path)
        if (points.shape != first_points.shape or not np.array_equal(t, tris)
                or not np.array_equal(s, surface)):
            raise MeshError(f"{path.name}: its topology differs from {paths[0].name} "
                            f"({len(points)} vertices, {len(t)} triangles against "
                            f"{len(first_points)}, {len(tris)}, or other surfaces)")
        frames.append(points)
    stacked = np.stack(frames)
    vertices, triangles = {}, {}
    for code in np.unique(surface):
        name = SURFACE_IDS[int(code)]
        used = np.unique(tris[surface == code])
        vertices[name] = stacked[:, used]
        triangles[name] = np.searchsorted(used, tris[surface == code])
    return ObservedMotion(times, vertices, triangles, cycle, {})


def _one_file_frame(path: Path) -> tuple[FloatArray, IntArray, IntArray]:
    """Points, triangles and each triangle's surface id of a one-file frame."""
    if not path.is_file():
        raise InputError(f"{path}: frame file does not exist")
    points, tris, _, cells = read_surface_arrays(path)
    if SURFACE_ARRAY not in cells:
        raise InputError(f"{path.name}: no cell data {SURFACE_ARRAY!r} naming each "
                         f"triangle's surface ({_SURFACE_CODES})")
    surface = np.asarray(cells[SURFACE_ARRAY]).ravel()
    if len(surface) != len(tris) or not np.isin(surface, np.arange(len(SURFACE_IDS))).all():
        raise InputError(f"{path.name}: cell data {SURFACE_ARRAY!r} must give each triangle "
                         f"a surface: {_SURFACE_CODES}")
    if len(tris) == 0 or tris.min() < 0 or tris.max() >= len(points):
        raise MeshError(f"{path.name}: no triangles, or one references a vertex beyond the "
                        f"{len(points)} given")
    if not np.all(np.isfinite(points)):
        raise MeshError(f"{path.name}: a vertex has a non-finite coordinate")
    return np.asarray(points, dtype=np.float64), tris, surface.astype(np.int64)


def _frame_files(folder: Path) -> dict[str, dict[int, Path]]:
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder of surface frames")
    out: dict[str, dict[int, Path]] = {}
    names = set()
    for path in sorted(folder.iterdir()):
        m = _FRAME_FILE.match(path.name)
        if m is None:
            continue
        names.add(m["name"])
        out.setdefault(OBJ_SURFACES[m["tag"].upper()], {})[int(m["frame"])] = path
    if not out:
        raise InputError(f"{folder}: no surface frames NAME_<{'|'.join(OBJ_SURFACES)}>_NNN.obj")
    if len(names) > 1:
        raise InputError(f"{folder}: frames of several hearts ({sorted(names)}); keep one")
    return out


def _surface_frames(paths: list[Path]) -> tuple[FloatArray, IntArray]:
    """(frames, vertices, 3) and the triangles, the same in every frame."""
    first_points, tris = _read_surface(paths[0])
    frames = [first_points]
    for path in paths[1:]:
        points, t = _read_surface(path)
        if points.shape != first_points.shape or not np.array_equal(t, tris):
            raise MeshError(f"{path.name}: its topology differs from {paths[0].name} "
                            f"({len(points)} vertices, {len(t)} triangles against "
                            f"{len(first_points)}, {len(tris)})")
        frames.append(points)
    return np.stack(frames), tris


def _read_surface(path: Path) -> tuple[FloatArray, IntArray]:
    """Vertices (the file's order) and triangles of one surface's frame file."""
    if path.suffix.lower() == ".obj":
        return _read_obj(path)
    points, tris, _, _ = read_surface_arrays(path)
    if len(tris) == 0 or tris.min() < 0 or tris.max() >= len(points):
        raise MeshError(f"{path.name}: no triangles, or one references a vertex beyond the "
                        f"{len(points)} given")
    return np.asarray(points, dtype=np.float64), tris


def _read_obj(path: Path) -> tuple[FloatArray, IntArray]:
    """Vertices and triangles of an OBJ file (polygons fanned; texture/normal indices
    dropped), in the file's order so that vertex i is the same point in every frame."""
    points: list[list[float]] = []
    tris: list[list[int]] = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        words = line.split()
        try:
            if words[:1] == ["v"]:
                points.append([float(w) for w in words[1:4]])
            elif words[:1] == ["f"]:
                face = [int(w.split("/")[0]) - 1 for w in words[1:]]
                tris += [[face[0], face[i], face[i + 1]] for i in range(1, len(face) - 1)]
        except ValueError:
            raise InputError(f"{path.name}, line {number}: cannot read {line.strip()!r}"
                             ) from None
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
    if len(t) == 0:
        raise MeshError(f"{path.name}: has no faces")
    if t.min() < 0 or t.max() >= len(p):
        raise MeshError(f"{path.name}: a face references a vertex beyond the {len(p)} given")
    if not np.all(np.isfinite(p)):
        raise MeshError(f"{path.name}: a vertex has a non-finite coordinate")
    return p, t


def write_obj_frames(folder: str | Path, name: str, vertices: Mapping[str, FloatArray],
                     triangles: Mapping[str, IntArray]) -> list[Path]:
    """Writes `vertices[surface]` (frames, m, 3) in the layout `read_obj_frames` reads."""
    tags = {v: k for k, v in OBJ_SURFACES.items()}
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for surface, frames in vertices.items():
        if surface not in tags:
            raise InputError(f"surface {surface!r} has no OBJ tag; known: {sorted(tags)}")
        faces = "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in triangles[surface])
        for k, points in enumerate(np.asarray(frames, dtype=np.float64)):
            text = "".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in points) + faces
            written.append(write_text(out / f"{name}_{tags[surface]}_{k:03d}.obj", text))
    return written


def write_surface_values_vtu(path: str | Path, vertices: Mapping[str, FloatArray],
                             triangles: Mapping[str, IntArray],
                             values: Mapping[str, FloatArray], name: str) -> Path:
    """The surfaces (m, 3 each) in one VTU of triangles, with point data `name` (a value per
    vertex) and cell data ``surface`` (each triangle's surface id of `SURFACE_IDS`): a
    one-file frame `read_one_file_frames` reads."""
    import meshio

    surfaces = list(vertices)
    unknown = [k for k in surfaces if k not in SURFACE_IDS]
    if unknown:
        raise InputError(f"surface {unknown[0]!r} has no id; known: {', '.join(SURFACE_IDS)}")
    offsets = np.cumsum([0, *[len(vertices[k]) for k in surfaces]])
    cells = np.concatenate([triangles[k] + o for k, o in zip(surfaces, offsets, strict=False)])
    surface_id = np.concatenate([np.full(len(triangles[k]), SURFACE_IDS.index(k))
                                 for k in surfaces])
    mesh = meshio.Mesh(np.concatenate([vertices[k] for k in surfaces]), [("triangle", cells)],
                       point_data={name: np.concatenate([values[k] for k in surfaces])},
                       cell_data={"surface": [surface_id]})
    out = Path(path)
    with atomic_path(out) as tmp:
        meshio.write(tmp, mesh, file_format="vtu")
    return out
