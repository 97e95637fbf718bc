"""Settings shared by the tests of `cardiokin compare` and of its A^mc search."""

from __future__ import annotations

from cardiokin.experiments.compare_kinematic import KinematicConfig
from cardiokin.sweep import ClusterSettings

#: The coarse LV cylinder (layers, sectors, slices): a fraction of a second per beat.
COARSE = (3, 16, 5)
#: 20 frames a beat: 15 up to the end of full activation.
QUICK = KinematicConfig(dt=0.05)
#: The A^mc search's candidates run on a local Dask cluster of two workers, one core each.
CLUSTER = ClusterSettings(workers=2, threads_per_run=1)
