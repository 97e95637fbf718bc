"""Bounds on every resource a user can ask for, each with its reason (docs/decisions.md).

A value past a bound is an :class:`~cardiokin.errors.InputError` that names the argument
and the bound, raised before anything is allocated or started.
"""

from __future__ import annotations

import os
from typing import Any

from cardiokin import _core
from cardiokin.checks import real, whole
from cardiokin.errors import InputError

__all__ = ["MAX_FRAMES", "MAX_FRAME_WORK", "MAX_KEPT_POSITION_BYTES", "MAX_LAND_REFINEMENT",
           "MAX_LOAD_STEPS", "MAX_PHYSICS_FRAMES", "MAX_PORT", "MAX_REGION_RINGS",
           "MAX_STIFFNESS_ITERATIONS", "MAX_THREADS", "MAX_VERTICES", "check_frame_work",
           "check_kept_positions", "check_vertex_count", "frame_count", "frames_per_cycle",
           "port", "region_rings", "stiffness_iterations", "thread_count"]

#: Solver threads: at most the machine's cores (0 asks for all of them). More threads
#: than cores only add switching, and an unbounded count starts threads without end.
MAX_THREADS: int = os.cpu_count() or 1

#: Stiffness iterations M per frame: 100 times the paper's M = 10.
MAX_STIFFNESS_ITERATIONS = 1000

#: Rings of neighbours in a region (the core's bound): on a tetrahedral mesh two rings hold
#: about 5 times the (region, member) pairs of one and three rings 12 times (a cylinder:
#: 11, 55, 138 per vertex; 0.8, 1.9, 3.9 KB of solver per vertex).
MAX_REGION_RINGS: int = _core.MAX_REGION_RINGS

#: Vertices × stiffness iterations of one frame. A frame runs in the core and cannot be
#: interrupted; measured at this bound (5,000 vertices at M = 500, 250,000 at M = 10),
#: a frame takes about 1 s on the project's 2-core machine under load, so Ctrl-C is
#: answered within about a second.
MAX_FRAME_WORK = 2_500_000

#: Vertices of a generated mesh: the solver alone holds about 900 bytes per vertex, so
#: this is about 1 GB (and frames of M <= 2).
MAX_VERTICES = 1_000_000

#: Frames of one run (10,000 beats at the default 100 frames per beat): the recording
#: keeps a few numbers per frame, and a count past this is a typo, not a plan.
MAX_FRAMES = 1_000_000

#: Positions kept in memory over a run (`keep_positions`): 2 GiB.
MAX_KEPT_POSITION_BYTES = 2 * 1024**3

#: Refinement of the Land et al. benchmark meshes: N = 3 already has 89k unknowns and
#: the unknowns grow as N³, so N = 5 (about 400k) is as far as a direct factorization
#: goes in workstation memory.
MAX_LAND_REFINEMENT = 5

#: Load steps of a physics solve (the benchmark needs 5 to 40).
MAX_LOAD_STEPS = 10_000

#: Frames of a physics beat (`cardiokin compare`): each distinct activation is a
#: quasi-static solve of 5.5 s on the coarse mesh (docs/compare.md), so 1,000 frames are
#: already most of an hour.
MAX_PHYSICS_FRAMES = 1000

#: The largest TCP port.
MAX_PORT = 65535


def thread_count(value: Any, name: str = "threads") -> int:
    """A thread count in [0, MAX_THREADS] (0: all cores)."""
    return whole(name, value, 0, MAX_THREADS,
                 f"a whole number in [0, {MAX_THREADS}] (0: all cores; this machine has "
                 f"{MAX_THREADS})")


def stiffness_iterations(value: Any, name: str = "stiffness_iterations (M)") -> int:
    """M in [1, MAX_STIFFNESS_ITERATIONS]."""
    return whole(name, value, 1, MAX_STIFFNESS_ITERATIONS,
                 f"a whole number in [1, {MAX_STIFFNESS_ITERATIONS}]")


def region_rings(value: Any, name: str = "region_rings") -> int:
    """Rings of neighbours in a region, in [1, MAX_REGION_RINGS]."""
    return whole(name, value, 1, MAX_REGION_RINGS,
                 f"a whole number in [1, {MAX_REGION_RINGS}] (1: the paper's 1-rings)")


def check_vertex_count(count: float, what: str) -> None:
    """Refuses a mesh of more than MAX_VERTICES vertices (`count`, estimated where not
    exact) before it is built."""
    if not count <= MAX_VERTICES:
        shown = f"{count:,}" if isinstance(count, int) else f"{count:,.0f}"
        raise InputError(f"{what} would have {shown} vertices; at most "
                         f"{MAX_VERTICES:,} are allowed (the solver needs about 900 bytes "
                         "per vertex)")


def check_frame_work(vertices: int, iterations: int) -> None:
    """Refuses a frame whose work (vertices × M) exceeds MAX_FRAME_WORK."""
    if vertices * iterations <= MAX_FRAME_WORK:
        return
    fix = (f"lower M to at most {MAX_FRAME_WORK // vertices}" if vertices <= MAX_FRAME_WORK
           else "use a coarser mesh")
    raise InputError(f"{vertices:,} vertices × M = {iterations} stiffness iterations is "
                     f"{vertices * iterations:,} per frame; at most {MAX_FRAME_WORK:,} are "
                     f"allowed (a frame cannot be interrupted; {fix})")


def frame_count(cycles: Any, frames_per_cycle: int, name: str = "cycles") -> int:
    """The frames of `cycles` beats: at least 1, at most MAX_FRAMES."""
    beats = real(name, cycles)
    if not beats > 0:
        raise InputError(f"{name} must be a positive number of beats, got {beats}")
    exact = beats * frames_per_cycle
    if exact > MAX_FRAMES:
        raise InputError(f"{name} = {beats:g} is {exact:,.0f} frames; at most {MAX_FRAMES:,} "
                         "frames are allowed in one run")
    frames = round(exact)
    if frames < 1:
        raise InputError(f"{name} = {beats:g} is less than one frame "
                         f"({frames_per_cycle} frames per beat)")
    return frames


def frames_per_cycle(cycle: float, dt: float) -> int:
    """round(cycle / dt), refused past MAX_FRAMES (cycle and dt already checked positive)."""
    exact = cycle / dt
    if not exact <= MAX_FRAMES:
        raise InputError(f"cycle / dt = {cycle:g} s / {dt:g} s is {exact:,.0f} frames per beat; "
                         f"at most {MAX_FRAMES:,} are allowed")
    return max(1, round(exact))


def port(value: Any, name: str = "port") -> int:
    """A TCP port in [0, MAX_PORT] (0: any free port)."""
    return whole(name, value, 0, MAX_PORT, f"in [0, {MAX_PORT}] (0: any free port)")


def check_kept_positions(frames: int, vertices: int) -> None:
    """Refuses a run whose kept positions (frames × vertices × 3 floats) exceed the bound."""
    size = (frames + 1) * vertices * 3 * 8
    if size > MAX_KEPT_POSITION_BYTES:
        raise InputError(f"keeping the positions of {frames + 1:,} frames of {vertices:,} "
                         f"vertices needs {size / 1024**3:.1f} GiB; at most "
                         f"{MAX_KEPT_POSITION_BYTES / 1024**3:.0f} GiB are allowed (run fewer "
                         "cycles or keep no positions)")

