"""The solver parameters of a beat, with their defaults, in one frozen `SolverParams`.

`Simulation` takes them (its keyword arguments build one), a scenario's `[solver]` section
is parsed into them, the web model writes them for the page, and the Rust core's
`StepParams::default()` holds the same step defaults (a test keeps the two equal). Units: s,
mm/s². Every error message starts with the field's name, so a caller can say where the
value came from (a scenario prefixes `solver.`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from cardiokin import limits
from cardiokin.checks import choice, flag, float_array, real
from cardiokin.errors import InputError

__all__ = ["DEFAULT_DAMPING", "PAPER_TRANSMURAL_SHARE", "PRECISIONS", "WEIGHTS", "Precision",
           "SolverParams", "Weights"]

Weights = Literal["anisotropic", "isotropic"]
#: The region weight models: the paper's fibre-dependent ones, or all equal.
WEIGHTS: tuple[Weights, ...] = ("anisotropic", "isotropic")
Precision = Literal["f32", "f64"]
#: The float types of the shape-matching iterations: f64 is the reference the oracle checks
#: (the default for runs and sweeps), f32 the faster one (the viewer's; docs/decisions.md).
PRECISIONS: tuple[Precision, ...] = ("f32", "f64")
#: β = 1/2: eq. 2 widens the cross-fibre plane evenly (the core's PAPER_TRANSMURAL_SHARE).
PAPER_TRANSMURAL_SHARE = 0.5
#: ζ = 1: each frame lands on the goal (plus h² f/m), see docs/decisions.md.
DEFAULT_DAMPING = 1.0


# -- supports (cardiokin.supports): the defaults of the scenario's [boundary] section ------
#: k of the pericardium per frame at the apex: 1 puts the goal on the rest surface there (the
#: sac does not stretch; its fluid film lets the epicardium slide, not leave it).
PERICARDIUM_STIFFNESS = 1.0
#: k of the anchors per frame: 1 holds them at rest (a softer anchor lets the apex cap cave
#: in by 8.5 mm on model B at 0.2; see docs/decisions.md).
ANCHOR_STIFFNESS = 1.0
#: Top fraction of each atrium's epicardial height taken as its venous inlets.
ROOF_FRACTION = 0.3
#: Radius of the anchored apical cap, as a fraction of the LV apex–mitral distance.
APEX_FRACTION = 0.1
#: How the pericardium's stiffness varies over the sliding vertices.
STIFFNESS_PROFILES = ("apex-to-base", "uniform")
DEFAULT_PROFILE = "apex-to-base"
#: The anchor rules `Supports.pericardium` knows, in the order they are applied.
ANCHOR_RULES = ("venous-inlets", "great-vessels", "apex")
DEFAULT_ANCHORS: tuple[str, ...] = ANCHOR_RULES
#: The anchor rules whose vertices place the heart (the apex rests on the diaphragm; the
#: atria hang from the veins and stretch as the base descends), docs/algorithm.md.
PLACING_ANCHORS: tuple[str, ...] = ("apex",)


@dataclass(frozen=True)
class SolverParams:
    """What the solver needs besides the model and the timing (checked on construction)."""

    #: A^mc ∈ [0, 1), the maximum contraction rate of eq. 1.
    max_contraction: float = 0.5
    #: M ≥ 1, the repeated shape matchings per frame (paper: 10).
    stiffness_iterations: int = 10
    #: h (s), the time step.
    dt: float = 0.01
    #: ζ ∈ [0, 1]: v' = (1 − ζ) v + …; 0 is eq. 8 literally.
    damping: float = DEFAULT_DAMPING
    #: "anisotropic" (the paper's fibre-dependent region weights) or "isotropic".
    weights: Weights = "anisotropic"
    #: The global volume correction of the goal shape.
    volume_preservation: bool = True
    #: Gravitational acceleration (mm/s²), added to f/m.
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: Worker threads of the core (0: every core; the result is the same for any count).
    threads: int = 0
    #: "f64" (the reference numbers) or "f32" (faster; over a beat within 0.01 mm of f64
    #: except where a support's projection jumps, every EF within 1e-5; docs/decisions.md).
    precision: Precision = "f64"
    #: Rings of neighbours in every region: 1 is the paper's (a vertex and its 1-ring);
    #: 2 or 3 couple more of a wall per region, at about 5× or 12× the pairs (docs/anatomy.md).
    region_rings: int = 1
    #: β ∈ [0, 1], the share of the fibre's volume-preserving expansion that thickens the
    #: wall: s^-β along the wall normal, s^-(1-β) across the fibre in the wall. 0.5 is the
    #: paper's eq. 2 (even); a real wall thickens more than it widens (docs/algorithm.md).
    #: Other values need the model's wall normals (`point_data["wall_normal"]`).
    transmural_share: float = PAPER_TRANSMURAL_SHARE

    def __post_init__(self) -> None:
        for name, value in _checked(self).items():
            object.__setattr__(self, name, value)  # canonical types (e.g. NumPy scalars)


def _checked(p: SolverParams) -> dict[str, Any]:
    """Every field checked (the first bad one raises, named first) in its canonical type."""
    amc = real("max_contraction (A^mc)", p.max_contraction, 0.0, 1.0, "in [0, 1)")
    if amc == 1.0:
        raise InputError(f"max_contraction (A^mc) must be in [0, 1), got {amc}")
    iterations = limits.stiffness_iterations(p.stiffness_iterations)
    dt = real("dt", p.dt, allowed="a positive number of seconds")
    if not dt > 0:
        raise InputError(f"dt must be a positive number of seconds, got {dt}")
    return {"max_contraction": amc, "stiffness_iterations": iterations, "dt": dt,
            "damping": real("damping", p.damping, 0.0, 1.0),
            "weights": choice("weights", p.weights, WEIGHTS),
            "volume_preservation": flag("volume_preservation", p.volume_preservation),
            "gravity": _gravity(p.gravity), "threads": limits.thread_count(p.threads),
            "precision": choice("precision", p.precision, PRECISIONS),
            "region_rings": limits.region_rings(p.region_rings),
            "transmural_share": real("transmural_share", p.transmural_share, 0.0, 1.0)}


def _gravity(gravity: Any) -> tuple[float, float, float]:
    g = float_array("gravity", gravity, (3,), "3 numbers in mm/s²")
    if not np.isfinite(g).all():
        raise InputError(f"gravity must be 3 finite numbers in mm/s², got {g.tolist()}")
    return float(g[0]), float(g[1]), float(g[2])
