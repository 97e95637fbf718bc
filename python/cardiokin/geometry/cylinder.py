"""The paper's simplified left ventricle: a thick-walled cylinder (Fig. 4A)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from cardiokin.checks import real, whole
from cardiokin.errors import InputError
from cardiokin.fibers import helix_fibers
from cardiokin.geometry.structured import hex_grid_tets
from cardiokin.limits import check_vertex_count
from cardiokin.mesh import boundary_triangles
from cardiokin.model import Model


def lv_cylinder(inner_diameter: float = 45.0, wall_thickness: float = 10.0,
                length: float = 50.0, radial: int = 4, circumferential: int = 30,
                axial: int = 10, helix_endo: float = 60.0, helix_epi: float = -60.0,
                transverse: float = 0.0, density: float = 1.06e-3) -> Model:
    """Thick-walled cylinder LV model on the +z axis, bottom at z = 0, top at z = length.

    Lengths in mm, angles in degrees (see `cardiokin.fibers` for the fibre convention),
    density in g/mm^3. radial, circumferential (even) and axial are vertex counts; the
    mesh has radial * circumferential * axial vertices. The model carries surfaces
    endocardium / epicardium / top / bottom (triangles oriented outward from the tissue),
    vertex groups inner_grid / outer_grid ((circumferential, axial) vertex indices of the
    inner and outer walls, axial index increasing with z) and top / bottom, and a
    "wall_fraction" point field (0 endocardium .. 1 epicardium; not the heart's "depth",
    which runs the other way) and the radial "wall_normal" (the orthotropic split's).
    """
    _check_sizes(inner_diameter, wall_thickness, length, radial, circumferential, axial)
    index = np.arange(radial * circumferential * axial).reshape(radial, circumferential, axial)
    ir, ic, ia = np.meshgrid(np.arange(radial), np.arange(circumferential), np.arange(axial),
                             indexing="ij")
    depth = (ir / (radial - 1)).ravel()
    r = inner_diameter / 2.0 + wall_thickness * depth
    theta = 2.0 * np.pi * ic.ravel() / circumferential
    z = length * ia.ravel() / (axial - 1)
    points = np.stack([r * np.cos(theta), r * np.sin(theta), z], axis=1)
    tets = hex_grid_tets(index, points, periodic_axis=1)
    surfaces = _classify_surfaces(boundary_triangles(tets), ir.ravel(), ia.ravel(),
                                  radial, axial)
    fibers = helix_fibers(points, depth, helix_endo, helix_epi, transverse)
    groups = {"inner_grid": index[0].copy(), "outer_grid": index[-1].copy(),
              "top": index[:, :, -1].ravel(), "bottom": index[:, :, 0].ravel()}
    outward = np.stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)], axis=1)
    return Model(points, tets, fibers=fibers, density=density, surfaces=surfaces,
                 vertex_groups=groups,
                 point_data={"wall_fraction": depth, "wall_normal": outward},
                 axis=np.array([0.0, 0.0, 1.0]), name="lv_cylinder")


def _check_sizes(inner_diameter: float, wall_thickness: float, length: float, radial: int,
                 circumferential: int, axial: int) -> None:
    for name, value in (("inner_diameter", inner_diameter),
                        ("wall_thickness", wall_thickness), ("length", length)):
        if not real(name, value) > 0:
            raise InputError(f"{name} must be a positive length in mm, got {value}")
    radial, circumferential, axial = (whole(name, count, 0) for name, count in (
        ("radial", radial), ("circumferential", circumferential), ("axial", axial)))
    if radial < 2 or axial < 2:
        raise InputError(f"radial and axial need >= 2 vertices, got {radial} and {axial}")
    if circumferential < 4 or circumferential % 2:
        raise InputError("circumferential needs an even vertex count >= 4 (the tet split "
                         f"alternates around the ring), got {circumferential}")
    check_vertex_count(radial * circumferential * axial, "the LV cylinder")


def _classify_surfaces(tris: NDArray[np.int64], ir: NDArray[np.int64],
                       ia: NDArray[np.int64], radial: int,
                       axial: int) -> dict[str, NDArray[np.int64]]:
    """Sort boundary triangles by the grid face they lie on (all 3 vertices on it)."""
    masks = {"endocardium": (ir[tris] == 0).all(axis=1),
             "epicardium": (ir[tris] == radial - 1).all(axis=1),
             "top": (ia[tris] == axial - 1).all(axis=1),
             "bottom": (ia[tris] == 0).all(axis=1)}
    return {name: tris[mask] for name, mask in masks.items()}


def cylinder_for_vertices(n_target: int, inner_diameter: float = 45.0,
                          wall_thickness: float = 10.0,
                          length: float = 50.0) -> tuple[int, int, int]:
    """(radial, circumferential, axial) vertex counts giving about n_target vertices.

    Lengths in mm. The edge length h (mm) of near-cubic cells solves n(h) = n_target
    (wall, mid-wall circumference, length); radial and axial counts near those of h
    are tried, the even circumferential count takes up the rest, and the candidate
    closest to n_target whose cell edges differ by at most 1.5x wins (e.g. 1200 gives
    the default 3 x 40 x 10).
    """
    if whole("n_target", n_target, 0) < 16:
        raise InputError(f"n_target must be >= 16 vertices (2 x 4 x 2), got {n_target}")
    check_vertex_count(n_target, "the LV cylinder")
    ring = math.pi * (inner_diameter + wall_thickness)
    h = _edge_for_count(n_target, wall_thickness, ring, length)
    best: tuple[float, float, tuple[int, int, int]] | None = None
    for radial in _near(wall_thickness / h + 1):
        for axial in _near(length / h + 1):
            circ = max(4, 2 * round(n_target / (radial * axial) / 2))
            edges = (wall_thickness / (radial - 1), ring / circ, length / (axial - 1))
            aspect = max(edges) / min(edges)
            miss = abs(radial * circ * axial - n_target)
            key = (miss if aspect <= 1.5 else math.inf, aspect, (radial, circ, axial))
            best = key if best is None or key[:2] < best[:2] else best
    assert best is not None
    return best[2]


def _edge_for_count(n_target: int, wall: float, ring: float, length: float) -> float:
    """Edge h (mm) at which a wall x ring x length tube of h-cubes has n_target vertices."""
    def count(h: float) -> float:
        return (wall / h + 1) * (ring / h) * (length / h + 1)

    lo, hi = 1e-6 * ring, ring  # count() falls monotonically in h
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if count(mid) > n_target else (lo, mid)
    return math.sqrt(lo * hi)


def _near(count: float) -> list[int]:
    """Integer vertex counts >= 2 around a real-valued one."""
    base = round(count)
    return sorted({max(2, base + k) for k in (-1, 0, 1)})
