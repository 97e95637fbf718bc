"""`cardiokin compare`: the kinematic solver against the physics-based one on the LV
cylinder (paper Figs. 5–6, Table 1)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from cardiokin.cli._common import (
    ProgressBars,
    cache_folder,
    max_contraction,
    out_folder,
    positive_float,
    print_json,
    thread_count,
)
from cardiokin.cli.sweep import add_cluster_arguments, cluster_settings
from cardiokin.experiments.compare import FIBER_CASES, RESOLUTIONS, CompareConfig, run_compare
from cardiokin.experiments.compare_kinematic import KinematicConfig
from cardiokin.experiments.compare_physics import (
    DEFAULT_T_MAX_KPA,
    PAPER_T_MAX_KPA,
    PAPER_YOUNG_KPA,
    PhysicsConfig,
)

HELP = ("compare the kinematic solver with the physics-based one on the simplified LV "
        "(Figs. 5-6, Table 1)")


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(name, help=HELP, description=HELP + ". Writes timeseries.csv, "
                       "summary.json, timing.md, fig6_shapes.png and per fibre case the "
                       "Fig. 5 charts, shapes.png, fitted_curve.csv, case.json and the A^mc "
                       "search (a sweep: search/results.csv, search/runs/<hash>/; a rerun "
                       "skips its finished runs) into --out.")
    p.add_argument("--fibers", nargs="+", choices=list(FIBER_CASES), default=list(FIBER_CASES),
                   metavar="CASE", help="fibre cases: paper (+60° to -60° helix), helix0, "
                   "helix90, helix-60 (constant angles); default all four")
    p.add_argument("--max-contraction", type=max_contraction, nargs="+",
                   default=[0.1, 0.3, 0.5, 0.7], metavar="A",
                   help="A^mc of the kinematic beats of Fig. 5 (default 0.1 0.3 0.5 0.7)")
    p.add_argument("--resolution", choices=list(RESOLUTIONS), default="paper",
                   help="paper: 4x30x10 = 1200 vertices; coarse: 3x16x5 = 240")
    p.add_argument("--dt", type=positive_float, default=0.01, metavar="H",
                   help="frame interval in seconds, both solvers (default 0.01)")
    p.add_argument("--t-max", type=positive_float, default=DEFAULT_T_MAX_KPA, metavar="KPA",
                   help=f"maximum active fibre stress T_max, kPa (default "
                   f"{DEFAULT_T_MAX_KPA:g}; the paper's {PAPER_T_MAX_KPA:g} is out of reach, "
                   "see docs/compare.md)")
    p.add_argument("--young", type=positive_float, default=PAPER_YOUNG_KPA, metavar="KPA",
                   help=f"Young's modulus of the Mooney-Rivlin myocardium, kPa (default the "
                   f"paper's {PAPER_YOUNG_KPA:g})")
    p.add_argument("--no-length-dependence", action="store_true",
                   help="active stress independent of the fibre stretch")
    p.add_argument("--no-timing", action="store_true",
                   help="skip the coarser-mesh timing run (Table 1)")
    p.add_argument("--threads", type=thread_count, default=0,
                   help="kinematic solver threads of the Fig. 5 beats (0: all cores); the "
                   "A^mc search runs on Dask: --workers, --scheduler, --threads-per-run")
    add_cluster_arguments(p)
    p.add_argument("--cache", metavar="DIR", help="model cache folder (the search's runs)")
    p.add_argument("--out", default="out/compare", metavar="DIR",
                   help="output folder (default out/compare)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    config = CompareConfig(
        cases=tuple(dict.fromkeys(args.fibers)), max_contractions=tuple(args.max_contraction),
        resolution=args.resolution, timing=not args.no_timing,
        kinematic=KinematicConfig(dt=args.dt, threads=args.threads),
        physics=PhysicsConfig(young_kpa=args.young, t_max_kpa=args.t_max,
                              length_dependent=not args.no_length_dependence),
        cluster=cluster_settings(args))
    summary = run_compare(config, out_folder(args), progress=ProgressBars(args.quiet),
                          cache_dir=cache_folder(args))
    print_json(summary)
    for case, message in summary["failures"].items():
        print(f"cardiokin compare: case {case} failed: {message}", file=sys.stderr)
    return 1 if summary["failures"] else 0
