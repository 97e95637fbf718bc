"""The native core's ms/frame (one thread, M = 10) on a browser model folder, for the
ratio to the wasm frame in the browser benchmark. Prints one JSON object.

    python web/bench/native_frame.py MODEL_DIR [FRAMES]
"""

import json
import sys
import time

import numpy as np

from cardiokin._core import Solver
from cardiokin.io.web_model import read_web_model


def main() -> None:
    folder, frames = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 20
    model = read_web_model(folder)
    a = model.arrays
    solver = Solver(a["positions"], a["tets"].astype(np.int64), a["fibers"], a["masses"],
                    weights=model.meta["solver"]["weights"], threads=1)
    # Half the maximum everywhere: the cost of a frame does not depend on the values.
    contraction = np.full(len(a["positions"]), 0.5)
    params = {"max_contraction": model.meta["solver"]["max_contraction"],
              "stiffness_iterations": 10, "dt": model.meta["solver"]["dt_s"]}
    for _ in range(3):
        solver.step(contraction, **params)
    start = time.perf_counter()
    for _ in range(frames):
        solver.step(contraction, **params)
    ms = (time.perf_counter() - start) * 1000 / frames
    print(json.dumps({"vertices": len(a["positions"]), "native_ms_per_frame": ms}))


if __name__ == "__main__":
    main()
