"""Chamber volumes (mL) from the endocardial surfaces, and EDV, ESV, SV and EF per chamber.

Each chamber's cavity is bounded by its endocardial surface ("lv_endocardium",
"rv_endocardium", "la_endocardium", "ra_endocardium"; triangles oriented outward from the
tissue, i.e. into the cavity). Every opening of the surface (valve rings, a cut base) is
closed by a fan from the opening's centroid (`closed_cavity_volume`), so a planar opening is
capped exactly. 1 mL = 1000 mm³.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cardiokin.errors import InputError, MeshError
from cardiokin.measures.volume import closed_cavity_volume
from cardiokin.units import MM3_PER_ML

if TYPE_CHECKING:
    from cardiokin.model import Model

__all__ = ["CHAMBER_SURFACES", "chamber_measures", "chamber_summary", "chamber_volume_ml",
           "chamber_volumes_ml", "model_chambers", "volume_measure_name"]

#: Chamber name → the endocardial surface that bounds its cavity.
CHAMBER_SURFACES = {"LV": "lv_endocardium", "RV": "rv_endocardium",
                    "LA": "la_endocardium", "RA": "ra_endocardium"}



def volume_measure_name(chamber: str) -> str:
    """The Simulation measure (and CSV column) name of a chamber volume, e.g. "LV_volume_ml"."""
    return f"{chamber}_volume_ml"


def model_chambers(model: Model) -> list[str]:
    """The chambers whose endocardial surface the model has, in LV, RV, LA, RA order."""
    return [c for c, s in CHAMBER_SURFACES.items() if len(model.surfaces.get(s, ()))]


def chamber_volume_ml(points: ArrayLike, model: Model, chamber: str) -> float:
    """Cavity volume (mL) of one chamber at positions `points` (n, 3) in mm.

    Signed: negative only if the surface is turned inside out.
    """
    tris = _surface(model, chamber)
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape != (model.n_vertices, 3):
        raise InputError(f"points must have shape ({model.n_vertices}, 3), got {pts.shape}")
    try:
        return closed_cavity_volume(pts, tris) / MM3_PER_ML
    except MeshError as exc:
        raise MeshError(f"surface {CHAMBER_SURFACES[chamber]!r} of the {chamber}: "
                        f"{exc}") from exc


def chamber_volumes_ml(points: ArrayLike, model: Model,
                       chambers: Sequence[str] | None = None) -> dict[str, float]:
    """{chamber: volume mL} for the given chambers (default: all the model has)."""
    names = _chambers(model, chambers)
    return {c: chamber_volume_ml(points, model, c) for c in names}


def chamber_measures(model: Model, chambers: Sequence[str] | None = None
                     ) -> dict[str, Callable[[NDArray[np.float64]], float]]:
    """Per-frame volume measures for `Simulation.add_measure`, named by
    `volume_measure_name`, after checking every cavity is positive at rest."""
    names = _chambers(model, chambers)
    for c in names:
        rest = chamber_volume_ml(model.points, model, c)
        if not rest > 0:
            raise MeshError(f"the {c} cavity bounded by {CHAMBER_SURFACES[c]!r} has volume "
                            f"{rest:.6g} mL at rest: its triangles must point into the cavity "
                            "(outward from the tissue)")

    def measure(chamber: str) -> Callable[[NDArray[np.float64]], float]:
        return lambda x: chamber_volume_ml(x, model, chamber)

    return {volume_measure_name(c): measure(c) for c in names}


def chamber_summary(volumes_by_chamber_over_time: Mapping[str, ArrayLike],
                    times: ArrayLike | None = None) -> dict[str, dict[str, float]]:
    """{chamber: {edv_ml, esv_ml, stroke_volume_ml, ejection_fraction}} over one beat.

    volumes (mL) per chamber over the frames of a cycle. EDV is the largest and ESV the
    smallest volume of the cycle: a chamber is fullest when relaxed and emptiest at the end
    of its own contraction, and the extremes need no valve timing, which a kinematic model
    does not have (each chamber gets its own, so the atria's are their emptying over their
    contraction). SV = EDV − ESV, EF = SV / EDV. With `times` (s, one per frame) the
    summary also gives t_ed_s and t_es_s, the times of those extremes.
    """
    t = None if times is None else _series(times, "times")
    out: dict[str, dict[str, float]] = {}
    for chamber, series in volumes_by_chamber_over_time.items():
        v = _series(series, f"volumes of {chamber}")
        if t is not None and len(t) != len(v):
            raise InputError(f"{len(v)} volumes of {chamber} but {len(t)} times")
        edv, esv = float(v.max()), float(v.min())
        if not edv > 0:
            raise InputError(f"the {chamber}'s largest volume is {edv} mL; an ejection "
                             "fraction needs a positive end-diastolic volume")
        row = {"edv_ml": edv, "esv_ml": esv, "stroke_volume_ml": edv - esv,
               "ejection_fraction": (edv - esv) / edv}
        if t is not None:
            row["t_ed_s"] = float(t[int(np.argmax(v))])
            row["t_es_s"] = float(t[int(np.argmin(v))])
        out[chamber] = row
    return out


def _series(values: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        v = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a sequence of numbers: {exc}") from exc
    if v.ndim != 1 or v.size == 0:
        raise InputError(f"{name} must be a non-empty 1-D sequence, got shape {v.shape}")
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        raise InputError(f"{name}: frame {bad[0]} is {v[bad[0]]}; every value must be finite")
    return v


def _chambers(model: Model, chambers: Sequence[str] | None) -> list[str]:
    if chambers is None:
        names = model_chambers(model)
        if not names:
            raise InputError(f"model {model.name!r} has no endocardial surface "
                             f"({', '.join(CHAMBER_SURFACES.values())}); its surfaces are "
                             f"{sorted(model.surfaces)}")
        return names
    for c in chambers:
        _surface(model, c)
    return list(chambers)


def _surface(model: Model, chamber: str) -> NDArray[np.int64]:
    if chamber not in CHAMBER_SURFACES:
        raise InputError(f"unknown chamber {chamber!r}; chambers are "
                         f"{list(CHAMBER_SURFACES)}")
    name = CHAMBER_SURFACES[chamber]
    tris = model.surfaces.get(name)
    if tris is None or len(tris) == 0:
        raise InputError(f"model {model.name!r} has no surface {name!r} for the {chamber} "
                         f"volume; its surfaces are {sorted(model.surfaces)}")
    return tris
