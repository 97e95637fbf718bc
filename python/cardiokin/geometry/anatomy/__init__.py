"""An anatomical four-chamber heart built from a real heart's surfaces.

Pipeline (``docs/anatomy.md``): the whole-heart template (:mod:`.template`, LV myocardium
and blood pools, scaled to mm and turned into the heart frame) → a labelled voxel volume
with the RV and atrial walls grown round the pools (:mod:`.tissue`) → the tissue's smooth
boundary (:mod:`.surface`, marching cubes) → gmsh tets at each resolution → labels,
surfaces, rings and landmarks (:mod:`.mesh`): the contract of the idealized heart of
:mod:`cardiokin.geometry.heart`, so every measure, fibre rule and viewer works on it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from cardiokin.errors import InputError, MeshError
from cardiokin.geometry.anatomy.mesh import heart_model
from cardiokin.geometry.anatomy.surface import curvature_sizes, tissue_surface
from cardiokin.geometry.anatomy.template import read_template
from cardiokin.geometry.anatomy.tissue import Tissue, Walls, heart_tissue
from cardiokin.model import DEFAULT_DENSITY, Model

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

__all__ = ["DEFAULT_SCALE", "RESOLUTIONS", "TEMPLATE", "Walls",
           "anatomical_heart", "anatomical_models"]

#: The data file (:mod:`cardiokin.data`) the heart is built from.
TEMPLATE = "wh_template.vtp"
#: mm per normalised template unit (docs/anatomy.md: checked against wall thickness,
#: long axis and chamber volumes).
DEFAULT_SCALE = 250.0
#: Element sizes at each resolution: (largest edge mm, elements per full turn of the
#: surface's tightest bend, smallest edge mm); docs/anatomy.md gives the vertex counts.
RESOLUTIONS = {"A": (14.0, 5.0, 2.5), "B": (9.0, 7.0, 2.0), "C": (4.5, 10.0, 1.5)}
#: The bend of the surface is measured over this distance (mm).
CURVATURE_SCALE_MM = 4.0
#: Voxel spacing (mm) of the tissue volume: three voxels across the thinnest wall.
VOXEL_SPACING = 1.0
#: Gaussian blur (mm) of the tissue mask and Taubin passes of its surface.
SMOOTHING_MM, TAUBIN_PASSES = 0.7, 10
#: Local refinements where gmsh's remeshed surface would still cross itself.
REFINEMENTS = 4
#: Where gmsh fails all the same, every size is multiplied by this and the mesh tried again.
RETRY_FACTOR, RETRIES = 0.85, 3


def anatomical_heart(resolution: str = "B", **options: Any) -> Model:
    """The anatomical four-chamber heart at resolution A, B or C (mm, g/mm³); keyword
    arguments as :func:`anatomical_models`."""
    return anatomical_models((resolution,), **options)[resolution]


def anatomical_models(resolutions: Sequence[str] = ("A", "B", "C"), *,
                      template: str | Path | None = None, scale: float = DEFAULT_SCALE,
                      walls: Walls | None = None, density: float = DEFAULT_DENSITY,
                      notes: list[str] | None = None) -> dict[str, Model]:
    """The heart at several resolutions from one tissue volume, keyed by resolution.

    template: the whole-heart template file (default: :func:`cardiokin.data.data_path`
    finds or fetches it); scale: mm per template unit; walls: grown wall thicknesses (mm).
    Fibres are not set. What the build did is appended to `notes`.
    """
    for res in resolutions:
        if res not in RESOLUTIONS:
            raise InputError(f"resolution must be one of {sorted(RESOLUTIONS)}, "
                             f"got {res!r}")
    if template is None:
        from cardiokin.data import data_path

        template = data_path(TEMPLATE)
    log = notes if notes is not None else []
    started = time.perf_counter()
    tissue = heart_tissue(read_template(Path(template), scale), VOXEL_SPACING,
                          walls or Walls())
    points, tris = tissue_surface(tissue.is_tissue(), tissue.grid, SMOOTHING_MM,
                                  TAUBIN_PASSES)
    log += tissue.notes + [f"tissue volume and surface: {time.perf_counter() - started:.1f} s"]
    return {res: _mesh(points, tris, tissue, res, density, log) for res in resolutions}


def _mesh(points: FloatArray, tris: IntArray, tissue: Tissue, resolution: str,
          density: float, notes: list[str]) -> Model:
    """Model `resolution` of the tissue whose boundary is (points, tris): gmsh with the
    resolution's sizes, or, where gmsh fails, sizes `RETRY_FACTOR` times smaller (at most
    `RETRIES` times)."""
    from cardiokin.geometry.tetrahedralize import tetrahedralize

    started = time.perf_counter()
    largest, per_turn, smallest = RESOLUTIONS[resolution]
    for attempt in range(RETRIES + 1):
        factor = RETRY_FACTOR ** attempt
        size_at = _size_function(points, tris, per_turn / factor, smallest * factor,
                                 largest * factor)
        found: list[str] = []
        try:
            vertices, tets, _ = tetrahedralize(points, tris, largest * factor,
                                               "anatomical heart", feature_angle_deg=180.0,
                                               refinements=REFINEMENTS, notes=found,
                                               size_at=size_at)
            break
        except MeshError as exc:
            if attempt == RETRIES:
                raise
            notes.append(f"model {resolution}: {exc}; sizes × {RETRY_FACTOR * factor:.3g}")
    model = heart_model(vertices, tets, tissue, density, f"anatomical_heart_{resolution}")
    notes += [f"model {resolution}: {n}" for n in found]
    notes.append(f"model {resolution}: {model.n_vertices} vertices, {model.n_tets} tets, "
                 f"meshed in {time.perf_counter() - started:.1f} s")
    return model


def _size_function(points: FloatArray, tris: IntArray, per_turn: float, smallest: float,
                   largest: float) -> Callable[[float, float, float], float]:
    """Element size (mm) at a point: that of the nearest surface vertex."""
    from scipy.spatial import cKDTree

    sizes = curvature_sizes(points, tris, per_turn, smallest, largest, CURVATURE_SCALE_MM)
    nearest = cKDTree(points)
    return lambda x, y, z: float(sizes[nearest.query((x, y, z))[1]])
