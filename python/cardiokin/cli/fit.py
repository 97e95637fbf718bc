"""`cardiokin fit OBSERVED`: the contraction parameters that reproduce an observed beat."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from cardiokin.cli._common import positive_int, print_json
from cardiokin.cli.sweep import add_cluster_arguments, cluster_settings
from cardiokin.errors import InputError
from cardiokin.fit import FitSettings, fit_motion
from cardiokin.fit.engine import DEFAULT_MAX_BEATS
from cardiokin.fit.outputs import FITTED_SCENARIO, write_fit_outputs
from cardiokin.fit.problem import ParameterChoice
from cardiokin.io.observed import read_observed
from cardiokin.scenario import read_scenario_table
from cardiokin.scenario_overrides import apply_overrides, parse_assignments

HELP = ("fit the contraction (A^mc per ventricle, AHA segment or RV region; onsets, peaks) "
        "to an observed beat")
LOG = "fit_log.jsonl"
#: Where the end-diastolic surfaces of frames that are no OBJ files go (the model's files).
ED_FOLDER = "end_diastole"
#: --params words: the parameters besides A^mc per ventricle and the onsets.
PARAMS = {"chambers": {}, "segments": {"segments": True}, "rv-regions": {"rv_regions": True},
          "peaks": {"peaks": True}}


def parameter_choice(text: str, onsets: bool = True) -> ParameterChoice:
    """--params: a comma-separated list of PARAMS words, e.g. segments,rv-regions,peaks."""
    chosen: dict[str, bool] = {}
    for word in (w.strip() for w in text.split(",")):
        if word not in PARAMS:
            raise InputError(f"--params: unknown {word!r}; choose from {', '.join(PARAMS)} "
                             "(comma-separated)")
        chosen.update(PARAMS[word])
    return ParameterChoice(onsets=onsets, **chosen)


def add_parser(sub: Any, name: str) -> None:
    p = sub.add_parser(name, help=HELP, description=HELP + ". OBSERVED is a folder of "
                       "surface frames NAME_{EPICARDIAL,LV_ENDOCARDIAL,RV_ENDOCARDIAL}_NNN.obj "
                       "(biv-me's layout; .vtp/.vtu too), a folder of one-file frames "
                       "NAMENNN.vtp/.vtu (cell data 'surface': 0 epicardium, 1 lv_endocardium, "
                       "2 rv_endocardium), a .pvd of those (with times), or a CSV of volume "
                       "curves (columns time, LV, RV in mL); the first frame is end-diastole. "
                       "Writes summary.json, parameters.csv, residuals.csv, volumes.csv/.png, "
                       "surface_error_es.vtu, "
                       f"{FITTED_SCENARIO} (cardiokin run replays the fit) and {LOG} (every "
                       "beat; a rerun into the same folder resumes) into --out. Exit status "
                       "2 on bad input.")
    p.add_argument("observed", metavar="OBSERVED", help="folder of surface frames, a .pvd, or a "
                   "volume-curve CSV (the model then comes from --scenario, else the built-in "
                   "four-chamber heart)")
    p.add_argument("--scenario", metavar="FILE", help="scenario .toml for the solver, fibres, "
                   "timing, activation and supports (its [model] is replaced by the observed "
                   "frame unless --scenario-model; its [contraction] by the fit's)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   dest="overrides", help="change one scenario key (repeatable)")
    p.add_argument("--params", default="chambers", metavar="LIST",
                   help="comma-separated: chambers (A^mc per ventricle, the default), segments "
                   "(per LV AHA segment), rv-regions (per RV region: inflow, apex, outflow), "
                   "peaks (each ventricle's curve peak time)")
    p.add_argument("--scenario-model", action="store_true", help="beat the scenario's [model] "
                   "instead of the observed end-diastolic surfaces (observed vertices that "
                   "are not the model's are compared by symmetric nearest-point distance)")
    p.add_argument("--no-onsets", action="store_true", help="keep the chambers' onsets at "
                   "end-diastole instead of fitting them")
    p.add_argument("--cycle", type=float, metavar="S",
                   help="cycle length (s); OBJ frames spread evenly over it (default 1); for "
                   "volume curves the default is the last time plus the mean step")
    p.add_argument("--ed-frame", type=int, metavar="N", help="the end-diastolic frame "
                   "number (a PVD: the dataset's position from 0; default: the first)")
    p.add_argument("--max-beats", type=positive_int, default=DEFAULT_MAX_BEATS, metavar="N",
                   help=f"budget of simulated beats (default {DEFAULT_MAX_BEATS})")
    p.add_argument("--out", default="out/fit", metavar="DIR", help="output folder")
    add_cluster_arguments(p)
    p.add_argument("--cache", metavar="DIR", help="model cache folder")
    p.add_argument("--no-figures", action="store_true", help="no volumes.png")


def run(args: argparse.Namespace) -> int:
    choice = parameter_choice(args.params, onsets=not args.no_onsets)
    observed = read_observed(args.observed, args.cycle, args.ed_frame)
    folder = Path(args.scenario).parent if args.scenario else Path(".")
    table = read_scenario_table(Path(args.scenario)) if args.scenario else {}
    table = apply_overrides(table, parse_assignments(args.overrides))
    settings = FitSettings(parameters=choice, scenario_model=args.scenario_model,
                           max_beats=args.max_beats, cluster=cluster_settings(args))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = fit_motion(observed, table, settings, out / LOG, folder,
                        Path(args.cache) if args.cache else None, out / ED_FOLDER)
    print_json(write_fit_outputs(out, result, observed, not args.no_figures))
    return 0
