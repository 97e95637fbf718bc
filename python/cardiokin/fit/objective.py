"""The fit's objective: residuals of a simulated beat against the observation (mm).

Three blocks, each scaled so that its sum of squares is a mean in mm²:

- surfaces: where the vertices correspond, every observed vertex at every frame, simulated
  minus observed (x, y, z), over √(frames × vertices); where they do not (a model of
  another topology), the symmetric nearest-point distance: per frame and surface, each
  observed vertex's distance to the nearest simulated vertex of the model's surface of the
  same name and each simulated vertex's to the nearest observed one (cKDTree both ways),
  each direction weighted ½ over its count, so the block's sum of squares is the mean of
  the two directions' mean squared distances;
- volumes: per chamber and frame, `volume_weight` × ΔV / V_ED^(2/3), a length (the mean
  normal displacement of a sphere's wall that changes its volume by ΔV, about), over
  √frames; the simulated curve is scaled to the observed end-diastolic volume (the model
  of a volume-only fit has its own; a model of the observed surfaces has the same);
- smoothness: `smoothness_weight` × (a_i − a_j) (mm per unit A^mc) for every pair of
  neighbouring regions of one ventricle (AHA segments, RV regions) that share a tet, over
  √pairs.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from cardiokin.fit.problem import BeatProblem, SimulatedBeat
from cardiokin.regional import parameter_key
from cardiokin.units import MM3_PER_ML

__all__ = ["SMOOTHNESS_WEIGHT_MM", "VOLUME_WEIGHT", "Objective", "SurfaceResiduals"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: The volume block's weight: 1 puts a cavity's volume error on the scale of a mean wall
#: displacement, the same as the surface block's per-vertex error.
VOLUME_WEIGHT = 1.0
#: 1 mm per unit of A^mc: neighbouring segments 0.1 apart cost (0.1 mm)², a tenth of the
#: 1 mm noise of a typical fitted mesh, so the data decide and the penalty only breaks ties.
SMOOTHNESS_WEIGHT_MM = 1.0


@dataclass(frozen=True)
class SurfaceResiduals:
    """Per-surface distance (mm) of every vertex at every frame (frames, m)."""

    distance: dict[str, FloatArray]

    def stats(self, frame: int) -> dict[str, dict[str, float]]:
        """mean, p95, max at `frame` and the mean over all frames, per surface."""
        return {name: {"mean": float(d[frame].mean()),
                       "p95": float(np.percentile(d[frame], 95)),
                       "max": float(d[frame].max()), "mean_over_frames": float(d.mean())}
                for name, d in self.distance.items()}


@dataclass(frozen=True)
class Objective:
    """The residual vector of a beat against `observed` surfaces and volumes."""

    observed: Mapping[str, FloatArray]  # surface → (frames, m, 3)
    observed_volumes_ml: Mapping[str, FloatArray]
    segment_pairs: IntArray  # (k, 2) parameter columns of neighbouring segments
    volume_weight: float = VOLUME_WEIGHT
    smoothness_weight: float = SMOOTHNESS_WEIGHT_MM
    #: The simulated vertices are the observed ones (else nearest points, module doc).
    corresponding: bool = True

    def residuals(self, beat: SimulatedBeat, x: npt.ArrayLike) -> FloatArray:
        blocks = [self._surface_block(beat), self._volume_block(beat)]
        if len(self.segment_pairs) and self.smoothness_weight > 0:
            a = np.asarray(x, dtype=np.float64)
            i, j = self.segment_pairs.T
            blocks.append(self.smoothness_weight * (a[i] - a[j]) / np.sqrt(len(i)))
        return np.concatenate(blocks)

    def _surface_block(self, beat: SimulatedBeat) -> FloatArray:
        if not self.observed:
            return np.zeros(0)
        if not self.corresponding:
            return self._nearest_block(beat)
        diffs = [(beat.surfaces[k] - v).ravel() for k, v in self.observed.items()]
        vertices = sum(v.shape[0] * v.shape[1] for v in self.observed.values())
        return np.concatenate(diffs) / np.sqrt(vertices)

    def _nearest_block(self, beat: SimulatedBeat) -> FloatArray:
        seen, simulated = [], []
        for name, frames in self.observed.items():
            for observed, model in zip(frames, beat.surfaces[name], strict=True):
                seen.append(cKDTree(model).query(observed)[0])
                simulated.append(cKDTree(observed).query(model)[0])
        to_model, to_observed = np.concatenate(seen), np.concatenate(simulated)
        return np.concatenate([to_model / np.sqrt(2 * len(to_model)),
                               to_observed / np.sqrt(2 * len(to_observed))])

    def _volume_block(self, beat: SimulatedBeat) -> FloatArray:
        out = []
        simulated = self.scaled_volumes(beat)
        for chamber, seen in self.observed_volumes_ml.items():
            scale = (MM3_PER_ML * seen[0]) ** (2.0 / 3.0)
            delta = MM3_PER_ML * (simulated[chamber] - seen)
            out.append(self.volume_weight * delta / scale / np.sqrt(len(seen)))
        return np.concatenate(out) if out else np.zeros(0)

    def scaled_volumes(self, beat: SimulatedBeat) -> dict[str, FloatArray]:
        """The beat's volume curves (mL) scaled to the observed end-diastolic volumes."""
        return {c: beat.volumes_ml[c] * (seen[0] / beat.volumes_ml[c][0])
                for c, seen in self.observed_volumes_ml.items()}

    def distances(self, beat: SimulatedBeat) -> SurfaceResiduals:
        """Per observed vertex and frame: its distance to its simulated vertex, or to the
        nearest simulated vertex of its surface where the vertices do not correspond."""
        if self.corresponding:
            return SurfaceResiduals({k: np.linalg.norm(beat.surfaces[k] - v, axis=2)
                                     for k, v in self.observed.items()})
        return SurfaceResiduals({k: np.stack([cKDTree(m).query(o)[0] for o, m
                                              in zip(v, beat.surfaces[k], strict=True)])
                                 for k, v in self.observed.items()})


def segment_pairs(problem: BeatProblem) -> IntArray:
    """Parameter columns (i, j) of neighbouring regions of one ventricle (AHA segments, or
    RV regions) whose tissue shares a tet."""
    pairs = set()
    for table in ("segments", "rv_regions"):
        column = np.full(problem.model.n_vertices, -1, dtype=np.int64)
        for i, name in enumerate(problem.names):
            kind, key = parameter_key(name)
            if kind == table:
                column[problem.regions.rows(kind, key)] = i
        col = column[problem.model.tets]
        for a in range(4):
            for b in range(a + 1, 4):
                both = (col[:, a] >= 0) & (col[:, b] >= 0) & (col[:, a] != col[:, b])
                for p, q in np.unique(np.sort(col[both][:, [a, b]], axis=1), axis=0):
                    pairs.add((int(p), int(q)))
    return np.array(sorted(pairs), dtype=np.int64).reshape(-1, 2)
