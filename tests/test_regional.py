"""Regional contraction (cardiokin.regional): a scenario's [contraction] and timing.start
as Simulation keywords, checked where they enter; the fit's candidates use the same code
(tests/test_fit.py replays a fit through `cardiokin run`)."""

from __future__ import annotations

import numpy as np
import pytest

from cardiokin.assembly import build_model, build_timing
from cardiokin.errors import InputError
from cardiokin.regional import shift_peak
from cardiokin.scenario import parse_scenario
from cardiokin.timing import ventricular_curve


def _timing(**sections: dict[str, object]) -> dict[str, object]:
    scenario = parse_scenario({"model": {"builtin": "biv-ellipsoid"}, **sections})
    model, _ = build_model(scenario)
    return build_timing(model, scenario)[1]


def test_no_contraction_section_leaves_the_timing_alone() -> None:
    plain = _timing()
    assert "vertex_max_contraction" not in plain and "activation_delay" not in plain
    shifted = _timing(timing={"start": "end-diastole", "cycle": 1.1})
    # The ventricles' onset t1 = 0.16 s at the reference cycle (cardiokin.timing).
    np.testing.assert_allclose(shifted["activation_delay"], -0.16)


def test_contraction_section_reaches_the_vertices() -> None:
    kwargs = _timing(contraction={"amc": {"LV": 0.3}, "rv_regions": {"apex": 0.6},
                                  "onset": {"RV": 0.02}}, solver={"max_contraction": 0.5})
    amc, delay = kwargs["vertex_max_contraction"], kwargs["activation_delay"]
    # Exact values: every vertex gets one of the given numbers.
    assert set(np.unique(amc)) <= {0.3, 0.5, 0.6} and {0.3, 0.6} <= set(np.unique(amc))
    assert set(np.unique(delay)) == {0.0, 0.02}
    assert np.count_nonzero(amc == 0.6) < np.count_nonzero(delay == 0.02)  # a part of the RV


def test_contraction_needs_the_chamber() -> None:
    scenario = parse_scenario({"model": {"builtin": "lv-cylinder"},
                               "contraction": {"amc": {"RV": 0.4}}})
    model, _ = build_model(scenario)
    with pytest.raises(InputError, match="contraction.amc.RV: the model has no tissue of the RV"):
        build_timing(model, scenario)


def test_peak_shift_moves_only_the_peak() -> None:
    curve = ventricular_curve()
    moved = shift_peak(curve, 0.05)
    top = int(np.argmax(curve.values))
    # Exact knot arithmetic: the onset knot (last zero before the peak) and the end stay,
    # the peak moves by the shift (round-off of one subtraction).
    assert moved.phases[top] == pytest.approx(curve.phases[top] + 0.05, abs=1e-12)
    np.testing.assert_array_equal(moved.phases[:2], curve.phases[:2])
    assert moved.phases[-1] == curve.phases[-1]
    np.testing.assert_array_equal(moved.values, curve.values)
    with pytest.raises(InputError, match="outside its onset"):
        shift_peak(curve, -0.5)


def test_contraction_section_is_checked() -> None:
    model = {"builtin": "biv-ellipsoid"}
    for contraction, message in (({"amc": {"LA": 0.3}}, "contraction.amc: unknown key 'LA'"),
                                 ({"amc": {"LV": 1.0}}, r"contraction.amc.LV must be in \[0, 1\)"),
                                 ({"segments": {"18": 0.3}}, "unknown key '18'"),
                                 ({"rv_regions": {"apex": "x"}}, "rv_regions.apex must be"),
                                 ({"onset": {"RV": 2.0}}, "within a cycle"),
                                 ({"peak": 0.1}, "contraction.peak must be a table")):
        with pytest.raises(InputError, match=message):
            parse_scenario({"model": model, "contraction": contraction})
    with pytest.raises(InputError, match="timing.start must be one of"):
        parse_scenario({"model": model, "timing": {"start": "systole"}})


