"""The native core's ms/frame (one thread, M = 10) on a browser model folder, held by its
supports where the page's heart is, for the ratio to the wasm frame in the browser
benchmark; timed as `cardiokin bench` times its rows. Prints one JSON object, with the
precision and the wasm build's SIMD level that the browser rows carry (`cardiokin.bench`).

    python web/bench/native_frame.py MODEL_DIR [FRAMES]
"""

import json
import sys

from cardiokin.bench import WASM_ISA, time_core
from cardiokin.io.web_model import read_web_model
from cardiokin.model import Model
from cardiokin.supports import Supports


def main() -> None:
    folder, frames = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 20
    web = read_web_model(folder)
    a, b = web.arrays, web.meta.get("boundary", {"pericardium": False})
    model = Model(a["positions"], a["tets"], fibers=a["fibers"], masses=a["masses"])
    supports = Supports(a[b["surface"]], a[b["sliding"]], a[b["anchored"]],
                        a[b["stiffness"]], b["anchor_stiffness"]) if b["pericardium"] else None
    row = time_core(model, threads=1, iterations=10, frames=frames, supports=supports)
    print(json.dumps({"vertices": row.vertices, "native_ms_per_frame": row.ms_per_frame,
                      "held": supports is not None, "precision": row.precision,
                      "wasm_isa": WASM_ISA}))


if __name__ == "__main__":
    main()
