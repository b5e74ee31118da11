"""Rounding zones down to a manufacturable step; ISO 286-1:2010 Table 1 standard tolerances."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipelines.jobs.reliability.rounding import (
    GRADE_MULTIPLIERS, GRADES, IT_TABLE_UM, SIZE_RANGE_ENDS_MM, it_grade_of, it_tolerance_mm, round_down_mm,
    round_tolerances_down, standard_tolerance_factor_um,
)
from pipelines.model.sampling import Tolerances


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 1.0), st.sampled_from([0.001, 0.0005, 0.002, 0.0001, 0.005]))
def test_round_down_never_up_and_by_less_than_a_step(zone, step):
    r = round_down_mm(zone, step)
    assert r <= zone
    assert zone - r < step * (1 + 1e-9)
    k = r / step
    assert abs(k - round(k)) < 1e-6


@pytest.mark.parametrize("zone,step,expected", [
    (0.0, 0.001, 0.0), (0.003, 0.001, 0.003), (0.0039999, 0.001, 0.003), (0.1134, 0.001, 0.113),
    (0.0107, 0.0005, 0.0105), (0.0009, 0.001, 0.0), (0.029, 0.001, 0.029), (0.057, 0.001, 0.057),
])
def test_round_down_values(zone, step, expected):
    assert round_down_mm(zone, step) == expected


def test_round_tolerances_down():
    tol = Tolerances(0.00745, 0.0092, 0.0, 0.0351, 0.049999, 0.0021)
    r = round_tolerances_down(tol)
    assert r == Tolerances(0.007, 0.009, 0.0, 0.035, 0.049, 0.002)


@pytest.mark.parametrize("bad", [(-0.001, 0.001), (0.01, 0.0), (math.nan, 0.001), (0.01, -1.0)])
def test_round_down_refuses_bad_input(bad):
    with pytest.raises(ValueError):
        round_down_mm(*bad)


@pytest.mark.parametrize("grade,nominal,um", [
    (7, 25.0, 21), (6, 4.0, 8), (7, 30.0, 21), (7, 30.01, 25), (6, 3.0, 6), (11, 60.0, 190),
    (1, 2.0, 0.8), (5, 500.0, 27), (18, 400.0, 8900), (8, 6.0, 18), (9, 100.0, 87),
])
def test_published_table_values(grade, nominal, um):
    assert it_tolerance_mm(grade, nominal) == pytest.approx(um / 1000)


def test_table_follows_the_standard_tolerance_formula():
    """IT5–IT18 are multiplier·i rounded (ISO 286-1 Annex A): a check on transcription."""
    for col, end in enumerate(SIZE_RANGE_ENDS_MM):
        i = standard_tolerance_factor_um(end)
        for grade, mult in GRADE_MULTIPLIERS.items():
            rel = 0.16 if col == 0 else 0.10  # the first range's values are rounded up most
            assert IT_TABLE_UM[grade][col] == pytest.approx(mult * i, rel=rel), (grade, end)
    for grade in GRADES:  # coarser grades and larger sizes never have smaller tolerances
        row = IT_TABLE_UM[grade]
        assert all(a <= b for a, b in zip(row, row[1:]))
    for col in range(len(SIZE_RANGE_ENDS_MM)):
        column = [IT_TABLE_UM[g][col] for g in GRADES]
        assert all(a < b for a, b in zip(column, column[1:]))
        for g in range(12, 19):  # IT(n+5) = 10·IT(n) from IT7 on (IT11 of 3–6 mm is 75, not 80)
            assert IT_TABLE_UM[g][col] == pytest.approx(10 * IT_TABLE_UM[g - 5][col])


def test_grade_of_zone():
    assert it_grade_of(0.021, 25.0) == 7
    assert it_grade_of(0.032, 25.0) == 7
    assert it_grade_of(0.033, 25.0) == 8
    assert it_grade_of(0.008, 4.0) == 6
    assert it_grade_of(0.0, 25.0) is None
    assert it_grade_of(0.0012, 25.0) is None  # tighter than IT1 (1.5 µm)
    assert it_grade_of(100.0, 25.0) == 18


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 5.0), st.floats(1.01, 500.0))
def test_grade_of_is_the_coarsest_that_fits(zone, nominal):
    g = it_grade_of(zone, nominal)
    if g is None:
        assert it_tolerance_mm(1, nominal) > zone
    else:
        assert it_tolerance_mm(g, nominal) <= zone * (1 + 1e-9)
        assert g == 18 or it_tolerance_mm(g + 1, nominal) > zone


@pytest.mark.parametrize("args", [(7, 0.0), (7, 501.0), (0, 10.0), (19, 10.0), (14, 1.0)])
def test_tolerance_refuses_outside_the_table(args):
    with pytest.raises(ValueError):
        it_tolerance_mm(*args)
