"""Synthetic recovery of regional contraction: A^mc per LV AHA segment (17) and per RV region
(3) and the two onsets, from 1 mm noisy surface frames of a known beat.

The end-diastolic surfaces come from a biv-me style OBJ folder (frame 000 of each surface;
default: the built-in biventricular ellipsoid). The truth's beat is written as 20 frames
over a 1 s cycle with Gaussian noise on every vertex of every frame but the first (the
model), then fitted from the neutral start on a local Dask cluster of two workers, and the
fitted motion is compared with the noise-free truth's.

Run it with `python examples/fit_regional_synthetic.py OUT_DIR [ED_OBJ_FOLDER]`; the numbers
it printed for the ellipsoid and the bivme patient are in docs/fit.md.
"""

import shutil
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from cardiokin.fit import FitSettings, ParameterChoice, build_problem, fit_motion, simulate
from cardiokin.io.observed import read_obj_frames, write_obj_frames
from cardiokin.sweep import ClusterSettings

CHOICE = ParameterChoice(segments=True, rv_regions=True, onsets=True)
FRAMES, CYCLE_S, NOISE_MM = 20, 1.0, 1.0


def truth(seed: int = 7) -> dict[str, float]:
    """Segment A^mc drawn in [0.3, 0.6] (rounded to 1e-3), RV regions and onsets fixed."""
    rng = np.random.default_rng(seed)
    out = {f"amc.LV.{k}": float(np.round(rng.uniform(0.3, 0.6), 3)) for k in range(1, 18)}
    out.update({"amc.RV.inflow": 0.40, "amc.RV.apex": 0.50, "amc.RV.outflow": 0.35,
                "onset.LV": 0.03, "onset.RV": 0.01})
    return out


def end_diastole(folder: Path, source: Path | None) -> str:
    """Frame 000 of the observation in `folder`: `source`'s, or the built-in ellipsoid's.
    Returns the series' name."""
    if source is None:
        from fit_synthetic import ed_surfaces  # the sibling example

        vertices, triangles = ed_surfaces()
        write_obj_frames(folder, "synthetic", vertices, triangles)
        return "synthetic"
    folder.mkdir(parents=True, exist_ok=True)
    files = sorted(source.glob("*_000.obj"))
    for f in files:
        shutil.copy(f, folder / f.name)
    return files[0].name.split("_")[0]


def main(out_dir: str | Path, source: str | Path | None = None) -> None:
    out = Path(out_dir)
    observed_dir = out / "observed"
    name = end_diastole(observed_dir, None if source is None else Path(source))
    ed = read_obj_frames(observed_dir, CYCLE_S)
    problem = replace(build_problem(ed, choice=CHOICE),
                      times=np.arange(FRAMES) * (CYCLE_S / FRAMES))
    true = truth()
    clean = simulate(problem, [true[n] for n in problem.names])
    noise = np.random.default_rng(0).normal(0.0, NOISE_MM, (FRAMES, problem.model.n_vertices, 3))
    noise[0] = 0.0  # the model's frame stays clean
    write_obj_frames(observed_dir, name,
                     {k: v + noise[:, problem.vertex_index[k]] for k, v in clean.surfaces.items()},
                     ed.triangles)
    settings = FitSettings(max_beats=400, cluster=ClusterSettings(workers=2), parameters=CHOICE)
    result = fit_motion(read_obj_frames(observed_dir, CYCLE_S), settings=settings,
                        log=out / "fit" / "fit_log.jsonl")
    fitted = simulate(problem, [result.parameters[n] for n in problem.names])
    gap = np.concatenate([np.linalg.norm(fitted.surfaces[k] - clean.surfaces[k], axis=-1).ravel()
                          for k in clean.surfaces])
    for n, value in result.parameters.items():
        print(f"{n:16s} true {true[n]:.3f}  fitted {value:.3f}  error {value - true[n]:+.3f}")
    print(f"{problem.model.n_vertices} vertices, {result.beats_evaluated} beats "
          f"({result.stopped}); fitted motion {gap.mean():.3f} mm from the truth's (mean)")


if __name__ == "__main__":  # worker processes import this file: run only when asked
    main(*sys.argv[1:3])
