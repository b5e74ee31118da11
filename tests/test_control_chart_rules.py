"""Control charts as SPC users read them (issue 22.7): ISO 7870-2 tests, clipped lower limit, one-sided reading."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipelines.views.control_chart import TESTS, IMRLimits, imr_limits, signals_html, special_causes
from pipelines.views.report_verdict import capability_warning

# zones with centre 0 and sigma 1 (the limits are given, so each pattern is judged against known zones)
UNIT = IMRLimits(centre=0.0, lower=-3.0, upper=3.0, mr_centre=1.128, mr_upper=3.685, sigma=1.0)


def _fired(x, limits=UNIT):
    return {(s.test, s.side) for s in special_causes(np.asarray(x, float), limits)}


@pytest.mark.parametrize("pattern, expected", [
    ([0.1, -0.2, 3.5, 0.0], (1, "above")),
    ([0.0, -3.2], (1, "below")),
    ([0.5] * 9, (2, "above")),
    ([-0.4] * 9, (2, "below")),
    ([-0.9, -0.6, -0.3, 0.0, 0.3, 0.6], (3, "both")),
    ([0.5, -0.5] * 7, (4, "both")),
    ([2.5, 0.0, 2.4], (5, "above")),
    ([-2.5, -2.2, 0.0], (5, "below")),
    ([1.5, 1.2, 0.2, 1.8, 1.1], (6, "above")),
    ([0.3, -0.3, 0.2, -0.1, 0.4, -0.5, 0.1, 0.0, -0.2, 0.3, -0.4, 0.2, 0.1, -0.1, 0.5], (7, "both")),
    ([1.5, -1.5, 1.6, -1.4, 1.2, -1.3, 1.7, -1.9], (8, "both")),
])
def test_each_iso_7870_2_test_fires_on_its_pattern(pattern, expected):
    assert expected in _fired(pattern)


@pytest.mark.parametrize("pattern, test", [
    ([0.5] * 8, 2),                             # one point short of nine on one side
    ([-0.9, -0.6, -0.3, 0.0, 0.3], 3),          # five increasing, not six
    ([0.5, -0.5] * 6 + [0.5], 4),               # thirteen alternating
    ([2.5, 0.0, 0.0, 2.4], 5),                  # 2 beyond 2 sigma but not within three
    ([1.5, 1.2, 0.2, 0.3, 1.1], 6),             # 3 of 5 beyond 1 sigma
    ([0.3] * 7 + [-0.3] * 7, 7),                # fourteen within zone C
    ([1.5, 1.6, 1.2, 1.3, 1.7, 1.9, 1.1, 1.4], 8),  # eight beyond 1 sigma but all on one side
])
def test_a_test_does_not_fire_one_point_short_of_its_pattern(pattern, test):
    assert test not in {t for t, _ in _fired(pattern)}


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-5, 5, allow_nan=False), min_size=0, max_size=40))
def test_signals_end_inside_the_series_and_name_a_declared_test(x):
    for s in special_causes(np.asarray(x, float), UNIT):
        assert 0 <= s.index < len(x) and s.test in TESTS and s.side in ("above", "below", "both")
        first_possible_end = {1: 0, 2: 8, 3: 5, 4: 13, 5: 1, 6: 3, 7: 14, 8: 7}[s.test]
        assert s.index >= first_possible_end


def test_lower_limit_is_clipped_at_zero_and_the_page_says_so():
    x = np.array([1.0, 9.0, 1.5, 8.0, 2.0, 7.5])  # a large moving range: centre − 3σ̂ < 0
    lim = imr_limits(x)
    assert lim.is_lower_clipped and lim.lower == 0.0 and lim.centre - 3 * lim.sigma < 0
    assert not imr_limits(x, physical_lower=None).is_lower_clipped
    assert "clipped at 0" in signals_html([str(i) for i in range(6)], {"max backlash": x})


def test_a_low_run_is_a_favourable_signal_not_an_alarm():
    x = np.r_[np.full(10, 100.0) + np.linspace(-1, 1, 10)[::-1] * 0.1, np.full(9, 90.0) + np.arange(9) * 0.01]
    signals = special_causes(x)
    assert any(s.test == 2 and s.side == "below" and s.is_favourable for s in signals)
    assert "favourable" in signals_html([f"R{i}" for i in range(x.size)], {"max backlash": x})


def test_capability_warning_next_to_pass_below_1_33():
    assert capability_warning({"ppk_ke": 1.5, "cpk_ke": None, "ppk_backlash": 2.0, "cpk_backlash": 1.9}) == ""
    text = capability_warning({"ppk_ke": 0.97, "cpk_ke": None, "ppk_backlash": 2.0, "cpk_backlash": 1.2})
    assert "Ppk of max KE 0.97" in text and "Cpk of max backlash 1.20" in text and "not capable" in text
