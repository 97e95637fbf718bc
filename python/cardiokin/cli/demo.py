"""`cardiokin demo`: the main job, a four-chamber heart beating for one cycle."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from cardiokin.assembly import demo_scenario
from cardiokin.cli._common import ProgressBars, cache_folder, out_folder, positive_int, print_json
from cardiokin.errors import DataUnavailable
from cardiokin.experiments.heart_beat import run_heart

#: An interrupted run continues with --resume.
RESUMABLE = True
HELP = ("beat a built-in four-chamber heart (the anatomical one when its data can be had, "
        "else the idealized one; model B, rule-based fibres, default timing; h = 0.01 s, "
        "A^mc = 0.5, M = 10), held by its pericardium, until its beat repeats, and write the "
        "last beat's outputs")
#: --model choice → the scenario's built-in model.
MODELS = {"anatomical": "anatomical", "idealized": "four-chamber"}


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(name, help=HELP, description=HELP + ": VTU/PVD frames, volumes.csv, "
                       "lv_measures.csv, summary.json, run.json and PNG figures. The model is "
                       "built once and cached ($CARDIOKIN_CACHE or ~/.cache/cardiokin).")
    p.add_argument("--out", default="out/demo", metavar="DIR",
                   help="output folder (default out/demo)")
    p.add_argument("--beats", type=positive_int, metavar="N",
                   help="run N whole beats and report the last (default: until every "
                        "chamber's EDV repeats within 1 %%, at most 8)")
    p.add_argument("--model", choices=sorted(MODELS),
                   help="anatomical (from a real heart's surfaces, fetched or found through "
                        "$CARDIOKIN_HEART_DATA) or idealized (ellipsoids, always available); "
                        "default: anatomical when its data can be had")
    p.add_argument("--resolution", choices=("A", "B", "C"), default="B",
                   help="the paper's model A, B or C (about 2.5k, 7k, 29k vertices; default B)")
    p.add_argument("--cache", metavar="DIR", help="model cache folder")
    p.add_argument("--no-pericardium", action="store_true",
                   help="let the heart float (no pericardium, no anchors), as in the paper")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run in the output folder from its last "
                   "written frame (same scenario; the result equals an uninterrupted run)")


def run(args: argparse.Namespace) -> int:
    out, cache = out_folder(args), cache_folder(args)
    model = args.model or _default_model()
    scenario = demo_scenario(out, pericardium=not args.no_pericardium, beats=args.beats or 0,
                             builtin=MODELS[model], resolution=args.resolution)
    summary = run_heart(scenario, ProgressBars(args.quiet), cache, resume=args.resume)
    print_json(summary)
    return 0


def _default_model() -> str:
    """anatomical when its template is here or downloadable, else idealized (with a note)."""
    from cardiokin.data import data_path
    from cardiokin.geometry.anatomy import TEMPLATE

    try:
        data_path(TEMPLATE)
    except DataUnavailable as exc:
        print(f"cardiokin demo: note: beating the idealized heart; the anatomical one needs "
              f"data: {exc}", file=sys.stderr)
        return "idealized"
    return "anatomical"
