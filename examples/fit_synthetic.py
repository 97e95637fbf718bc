"""Fitting the beat to an observed heart from Python (cardiokin.fit), on a synthetic truth.

The built-in biventricular ellipsoid beats with known A^mc and onsets per chamber; its
surfaces are written frame by frame in biv-me's OBJ layout with Gaussian noise on every
vertex, then fitted from the neutral start on a local Dask cluster of two workers. The same
fit from the shell: `cardiokin fit OBSERVED_DIR --out OUT_DIR`.

Run it with `python examples/fit_synthetic.py [OUT_DIR]`; the tests import it.
"""

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from cardiokin.fit import (
    FitResult,
    FitSettings,
    ParameterChoice,
    build_problem,
    fit_motion,
    simulate,
)
from cardiokin.fit.outputs import write_fit_outputs
from cardiokin.fit.problem import SimulatedBeat
from cardiokin.geometry.ellipsoids import biv_ellipsoid
from cardiokin.io.observed import read_obj_frames, write_obj_frames
from cardiokin.sweep import ClusterSettings

TRUTH = {"amc.LV": 0.35, "amc.RV": 0.45, "onset.LV": 0.03, "onset.RV": 0.01}
CYCLE_S = 1.0


def ed_surfaces() -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The ellipsoid's surfaces at rest, one frame (1, m, 3) each, and their triangles; the
    flat base joins the epicardium so that the three surfaces close the wall."""
    model = biv_ellipsoid()
    parts = {"epicardium": np.vstack([model.surfaces["epicardium"], model.surfaces["base"]]),
             "lv_endocardium": model.surfaces["lv_endocardium"],
             "rv_endocardium": model.surfaces["rv_endocardium"]}
    vertices, triangles = {}, {}
    for name, tris in parts.items():
        used = np.unique(tris)
        vertices[name] = model.points[used][None]
        triangles[name] = np.searchsorted(used, tris)
    return vertices, triangles


def synthetic_observation(folder: Path, truth: dict[str, float], noise_mm: float = 1.0,
                          frames: int = 20, seed: int = 0, noisy_ed: bool = True,
                          choice: ParameterChoice | None = None) -> SimulatedBeat:
    """Writes the noisy frames of the truth's beat (parameters of `choice`) into `folder`;
    returns the clean beat. The noise is drawn per model vertex, so a vertex two surfaces
    share stays one point; without `noisy_ed` the end-diastolic frame (the fit's model)
    stays clean."""
    vertices, triangles = ed_surfaces()
    write_obj_frames(folder, "synthetic", vertices, triangles)  # frame 000: the model
    problem = build_problem(read_obj_frames(folder, CYCLE_S), choice=choice or ParameterChoice())
    problem = replace(problem, times=np.arange(frames) * (CYCLE_S / frames))
    clean = simulate(problem, [truth[n] for n in problem.names])
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, noise_mm, (frames, problem.model.n_vertices, 3))
    noise[0] *= noisy_ed
    noisy = {k: v + noise[:, problem.vertex_index[k]] for k, v in clean.surfaces.items()}
    write_obj_frames(folder, "synthetic", noisy, triangles)
    return clean


def main(out_dir: str | Path = "out/fit-example", frames: int = 20, noisy_ed: bool = True
         ) -> tuple[FitResult, SimulatedBeat]:
    out = Path(out_dir)
    clean = synthetic_observation(out / "observed", TRUTH, frames=frames, noisy_ed=noisy_ed)
    observed = read_obj_frames(out / "observed", CYCLE_S)
    settings = FitSettings(max_beats=100, cluster=ClusterSettings(workers=2))
    result = fit_motion(observed, settings=settings, log=out / "fit" / "fit_log.jsonl")
    write_fit_outputs(out / "fit", result, observed)
    for name, value in result.parameters.items():
        print(f"{name:10s} true {TRUTH[name]:.3f}  fitted {value:.3f}")
    print(f"{result.beats_evaluated} beats; {result.stopped}")
    return result, clean


if __name__ == "__main__":  # worker processes import this file: run only when asked
    main(*sys.argv[1:2])
