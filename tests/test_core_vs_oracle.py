"""The Rust core (through its Python binding) against the NumPy oracle, in float64.

Tolerance: positions agree to 1e-9 mm every frame. Velocities are position differences
divided by h, so they are held to 1e-9 mm / h. Both implementations sum in different
orders; that is the only difference allowed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

import cardiokin.oracle as o
from meshes import block_mesh, smooth_fibers

core: Any = pytest.importorskip("cardiokin._core")

POSITION_TOL = 1e-9  # mm
FRAMES = 24
DENSITY = 1.06e-3


@dataclass
class Scene:
    points: np.ndarray
    tets: np.ndarray
    fibers: np.ndarray
    masses: np.ndarray

    @property
    def n(self) -> int:
        return len(self.points)


def scene(shape: tuple[int, int, int], seed: int) -> Scene:
    points, tets = block_mesh(*shape, spacing=3.0, jitter=0.12, seed=seed)
    return Scene(points, tets, smooth_fibers(points, seed),
                 o.lumped_masses(points, tets, DENSITY))


MESHES = {"block222": ((2, 2, 2), 1), "block321": ((3, 2, 1), 2)}


@pytest.fixture(params=sorted(MESHES))
def mesh(request: pytest.FixtureRequest) -> Scene:
    return scene(*MESHES[request.param])


def pair(s: Scene, weights: str, region_rings: int = 1) -> tuple[Any, o.OracleSolver]:
    rust = core.Solver(s.points, s.tets, s.fibers, s.masses, weights=weights,
                       region_rings=region_rings)
    return rust, o.OracleSolver(s.points, s.tets, s.fibers, s.masses, weights=weights,
                                region_rings=region_rings)


def contraction_schedule(n: int, frames: int, seed: int) -> np.ndarray:
    """c_r(t) in [0, 1], a different phase per region (an activation delay) and per frame."""
    phase = np.random.default_rng(seed).uniform(0, 2 * np.pi, n)
    t = np.arange(frames)[:, None]
    return np.clip(0.5 + 0.6 * np.sin(2 * np.pi * t / 16 + phase[None, :]), 0.0, 1.0)


def assert_same_state(rust: Any, ref: o.OracleSolver, dt: float, frame: int) -> None:
    x = np.asarray(rust.positions)
    v = np.asarray(rust.velocities)
    assert x.shape == ref.positions.shape and x.dtype == np.float64
    err_x = np.abs(x - ref.positions).max()
    err_v = np.abs(v - ref.velocities).max()
    assert err_x <= POSITION_TOL, f"frame {frame}: positions differ by {err_x:.3g} mm"
    assert err_v <= POSITION_TOL / dt, f"frame {frame}: velocities differ by {err_v:.3g} mm/s"


def run_both(rust: Any, ref: o.OracleSolver, contraction: np.ndarray, forces: np.ndarray,
             **params: Any) -> None:
    """Step both solvers through the schedule, with per-frame forces, checking each frame."""
    for frame, c in enumerate(contraction):
        rust.set_forces(forces[frame])
        ref.forces = forces[frame].copy()
        rust.step(c, **params)
        ref.step(c, **params)
        assert_same_state(rust, ref, params["dt"], frame)


def anchored(s: Scene) -> np.ndarray:
    """Fix the bottom layer fully and one top vertex along x only."""
    fixed = np.zeros(s.points.shape, dtype=bool)
    bottom = s.points[:, 2] < s.points[:, 2].min() + 1.0
    fixed[bottom] = True
    fixed[int(np.argmax(s.points[:, 2])), 0] = True
    return fixed


def drag_forces(s: Scene, frames: int, seed: int) -> np.ndarray:
    """Changing external forces (µN) on three vertices, ~2000 mm/s² of acceleration."""
    rng = np.random.default_rng(seed)
    forces = np.zeros((frames, s.n, 3))
    picked = rng.choice(s.n, size=3, replace=False)
    forces[:, picked] = rng.normal(size=(frames, 3, 3)) * 2000.0 * s.masses[picked, None]
    return forces


# ------------------------------------------------------------------ precomputation
@pytest.mark.parametrize("region_rings", [1, 2])
@pytest.mark.parametrize("weights", ["anisotropic", "isotropic"])
def test_regions_and_weights_csr(mesh: Scene, weights: str, region_rings: int) -> None:
    rust, ref = pair(mesh, weights, region_rings)
    assert rust.region_rings == region_rings
    offsets = np.asarray(rust.region_offsets)
    members = np.asarray(rust.region_members)
    values = np.asarray(rust.region_weights)
    assert offsets.shape == (mesh.n + 1,) and offsets[0] == 0
    assert members.shape == values.shape == (offsets[-1],)
    for r in range(mesh.n):
        lo, hi = offsets[r], offsets[r + 1]
        np.testing.assert_array_equal(members[lo:hi], ref.regions[r], err_msg=f"region {r}")
        # The same formulas summed in another order: a few ulps of each weight (1e-13 relative).
        np.testing.assert_allclose(values[lo:hi], ref.weights[r], rtol=1e-13, atol=0,
                                   err_msg=f"weights of region {r}")


def test_tissue_volume(mesh: Scene) -> None:
    rust, ref = pair(mesh, "anisotropic")
    # The same tet volumes summed in another order: round-off only (1e-13 relative).
    assert rust.tissue_volume() == pytest.approx(o.tissue_volume(mesh.points, mesh.tets),
                                                 rel=1e-13)
    moved = mesh.points * [1.1, 0.9, 1.05] + 0.3
    rust.set_state(moved, np.zeros_like(moved))
    # The same tet volumes summed in another order: round-off only (1e-13 relative).
    assert rust.tissue_volume() == pytest.approx(o.tissue_volume(moved, mesh.tets), rel=1e-13)


def test_contraction_tensor() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        s = rng.uniform(0.1, 1.0)
        # Entries ≤ 1/√0.1 ≈ 3.2 from a few products each: round-off ~1e-15.
        np.testing.assert_allclose(np.asarray(core.contraction_tensor(d, s)),
                                   o.contraction_tensor(d, s), rtol=0, atol=1e-14)


def nearest_rotation_cases() -> list[np.ndarray]:
    rng = np.random.default_rng(4)
    cases = [np.eye(3), np.diag([3.0, 2.0, 1.0]), np.diag([3.0, 2.0, -1.0])]
    for _ in range(100):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        b = rng.normal(size=(3, 3))
        spd = b @ b.T + 0.05 * np.eye(3)
        cases += [rng.normal(size=(3, 3)), q @ spd, q @ spd @ np.diag([1.0, 1.0, -1.0]),
                  q @ (np.eye(3) + 1e-3 * b)]
    return cases


def test_nearest_rotation() -> None:
    for k, a in enumerate(nearest_rotation_cases()):
        got = np.asarray(core.nearest_rotation(a))
        # Two algorithms (Horn's quaternion here, the oracle's SVD): 1e-10 at the conditioning of
        # these cases (spd eigenvalues ≥ 0.05, near-identity perturbations of 1e-3).
        np.testing.assert_allclose(got, o.nearest_rotation(a), rtol=0, atol=1e-10,
                                   err_msg=f"case {k}: A = {a.tolist()}")
        # A proper rotation, det +1 up to round-off.
        assert np.linalg.det(got) == pytest.approx(1.0, abs=1e-12)


# ------------------------------------------------------------------- trajectories
@pytest.mark.parametrize("volume_preservation", [False, True], ids=["free-volume", "vp"])
@pytest.mark.parametrize("weights", ["anisotropic", "isotropic"])
def test_beat_with_anchors_forces_gravity(mesh: Scene, weights: str,
                                          volume_preservation: bool) -> None:
    rust, ref = pair(mesh, weights)
    fixed = anchored(mesh)
    rust.set_fixed(fixed)
    ref.fixed = fixed.copy()
    run_both(rust, ref, contraction_schedule(mesh.n, FRAMES, 5),
             drag_forces(mesh, FRAMES, 6), max_contraction=0.4, stiffness_iterations=4,
             dt=0.005, damping=0.05, gravity=(0.0, 0.0, -9810.0),
             volume_preservation=volume_preservation)
    assert not np.allclose(ref.positions, mesh.points, atol=1e-2)  # it really moved


@pytest.mark.parametrize("region_rings", [1, 2])
@pytest.mark.parametrize("stiffness_iterations", [1, 10])
@pytest.mark.parametrize("weights", ["anisotropic", "isotropic"])
def test_free_beat(mesh: Scene, weights: str, stiffness_iterations: int,
                   region_rings: int) -> None:
    """Nothing fixed, no gravity: the volume correction moves the whole boundary; with the
    paper's 1-ring regions and with 2-ring ones."""
    rust, ref = pair(mesh, weights, region_rings)
    run_both(rust, ref, contraction_schedule(mesh.n, FRAMES, 7),
             np.zeros((FRAMES, mesh.n, 3)), max_contraction=0.6,
             stiffness_iterations=stiffness_iterations, dt=0.01, damping=0.3,
             gravity=(0.0, 0.0, 0.0), volume_preservation=True)


@pytest.mark.parametrize("share", [0.0, 0.8, 1.0])
def test_free_beat_with_the_split_expansion(mesh: Scene, share: float) -> None:
    """The orthotropic contraction (transmural share β ≠ 1/2) about wall normals that are
    neither unit nor ⊥ the fibres (both solvers make them so)."""
    rust, ref = pair(mesh, "anisotropic")
    normals = np.cross(mesh.fibers, [0.3, 1.0, 0.2]) + 0.4 * mesh.fibers
    rust.set_transmural_share(share, normals)
    ref.set_transmural_share(share, normals)
    assert rust.transmural_share == share
    run_both(rust, ref, contraction_schedule(mesh.n, FRAMES, 8),
             np.zeros((FRAMES, mesh.n, 3)), max_contraction=0.5, stiffness_iterations=4,
             dt=0.01, damping=0.3, gravity=(0.0, 0.0, 0.0), volume_preservation=True)


def test_orthotropic_tensor_splits_the_expansion() -> None:
    rng = np.random.default_rng(9)
    for _ in range(50):
        d, n = np.linalg.qr(rng.normal(size=(3, 2)))[0].T  # orthonormal
        s, share = rng.uniform(0.1, 1.0), rng.uniform(0.0, 1.0)
        t = o.orthotropic_tensor(d, n, s, share)
        c = np.cross(n, d)
        # Products of a few entries ≤ 10: round-off ~1e-14.
        assert np.linalg.det(t) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose([t @ d, t @ c, t @ n],
                                   [s * d, s ** (share - 1) * c, s ** -share * n], atol=1e-13)
    d, n = np.array([0.6, 0.0, 0.8]), np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(o.orthotropic_tensor(d, n, 0.7, 0.5),
                               o.contraction_tensor(d, 0.7), rtol=0, atol=1e-15)


def supports(s: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A pericardium on every boundary face off the bottom (its vertices slide) and anchors
    on three bottom vertices."""
    faces = o.boundary_faces(s.tets)
    z = s.points[:, 2]
    bottom = z < z.min() + 1.0
    surface = faces[~bottom[faces].all(axis=1)]
    sliding = np.setdiff1d(np.unique(surface), np.flatnonzero(bottom))
    return surface, sliding, np.flatnonzero(bottom)[:3]


@pytest.mark.parametrize("volume_preservation", [False, True], ids=["free-volume", "vp"])
@pytest.mark.parametrize("placed", [False, True], ids=["unplaced", "placed"])
def test_beat_with_supports(mesh: Scene, volume_preservation: bool, placed: bool) -> None:
    """The pericardium and anchors (docs/algorithm.md, "Supports") with forces and gravity
    pulling the goals off the surface, and the volume correction around the held vertices;
    placed, the bottom anchors also place the heart and top ones turn it."""
    rust, ref = pair(mesh, "anisotropic")
    surface, sliding, anchored = supports(mesh)
    placing = anchored[:0]
    if placed:  # the bottom anchors place it; three top ones, out of plane, orient it
        top = sliding[np.argsort(mesh.points[sliding, 2])[-3:]]
        sliding, anchored, placing = np.setdiff1d(sliding, top), np.union1d(anchored, top), anchored
    stiffness = np.linspace(0.3, 1.0, len(sliding))  # a profile, one value per vertex
    for solver in (rust, ref):
        solver.set_supports(surface, sliding, stiffness, anchored, 0.5, placing)
    run_both(rust, ref, contraction_schedule(mesh.n, FRAMES, 12), drag_forces(mesh, FRAMES, 13),
             max_contraction=0.5, stiffness_iterations=4, dt=0.01, damping=0.05,
             gravity=(0.0, 0.0, -9810.0), volume_preservation=volume_preservation)
    report = rust.support_report()
    assert report["sliding"] == len(sliding) and report["max_sliding_correction_mm"] > 1e-3
    assert (report["placement_mm"] > 0.0 and report["placement_deg"] > 0.0) == placed


def test_from_given_state(mesh: Scene) -> None:
    rust, ref = pair(mesh, "anisotropic")
    rng = np.random.default_rng(8)
    x = mesh.points + rng.normal(scale=0.2, size=mesh.points.shape)
    v = rng.normal(scale=20.0, size=mesh.points.shape)
    rust.set_state(x, v)
    ref.positions, ref.velocities = x.copy(), v.copy()
    assert_same_state(rust, ref, 0.01, -1)
    run_both(rust, ref, contraction_schedule(mesh.n, FRAMES, 9),
             drag_forces(mesh, FRAMES, 10), max_contraction=0.3, stiffness_iterations=3,
             dt=0.01, damping=0.0, gravity=(100.0, -50.0, 0.0), volume_preservation=True)


def test_thread_count_does_not_change_result(mesh: Scene) -> None:
    """Gather formulation: bit-identical output whatever the thread count."""
    solvers = [core.Solver(mesh.points, mesh.tets, mesh.fibers, mesh.masses,
                           weights="anisotropic", threads=t) for t in (1, 2, 3)]
    schedule = contraction_schedule(mesh.n, 10, 11)
    for c in schedule:
        for s in solvers:
            s.step(c, max_contraction=0.5, stiffness_iterations=5, dt=0.01, damping=0.1,
                   gravity=(0.0, 0.0, -9810.0), volume_preservation=True)
    for s in solvers[1:]:
        np.testing.assert_array_equal(np.asarray(s.positions), np.asarray(solvers[0].positions))
        np.testing.assert_array_equal(np.asarray(s.velocities),
                                      np.asarray(solvers[0].velocities))
