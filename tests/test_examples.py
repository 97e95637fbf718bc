"""The examples run as they are written (the README quickstart is examples/lv_beat.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_lv_beat_example() -> None:
    spec = importlib.util.spec_from_file_location("lv_beat", EXAMPLES / "lv_beat.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    # The default cylinder ejects 78.5 % at A^mc = 0.5 (test_paper_claims); any working
    # beat lands well inside (0.5, 0.95).
    assert 0.5 < module.main() < 0.95
