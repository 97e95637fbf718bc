"""The paper's experiments as functions: each builds its model, runs it and writes one
output folder (run.json first, then frames, tables, figures and summary.json)."""

from cardiokin.experiments.lv_cylinder import LVCylinderConfig, run_lv_cylinder
from cardiokin.experiments.sheet import SheetConfig, run_sheet

__all__ = ["LVCylinderConfig", "SheetConfig", "run_lv_cylinder", "run_sheet"]
