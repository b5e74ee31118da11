"""Zones as a drawing states them: ± µm around nominal, IT grades only for sizes, ISO 1101 positions."""
from __future__ import annotations

import pytest
from hypothesis import given, strategies as st

from engine.errors import ASSEMBLY_ERRORS, ERRORS
from engine.geometry import Design
from pipelines.jobs.reliability.drawing import (CALLOUTS, IT_TABLE_UM, callout, drawing_callouts, it_grade_of,
                                           it_tolerance_mm)

DESIGN = Design(10, 30.0, 3.0, 1.1)
README_ZONES = dict(A_Rrp=0.001, A_Rp=0.001, Re=0.002, D_A=0.013, Fp=0.011, A_A=0.003)


def test_callouts__the_readme_recommendation_as_a_drawing_states_it():
    c = {x.zone: x for x in drawing_callouts(README_ZONES, DESIGN, ERRORS)}
    pin = c["A_Rrp"]  # a size: Ø6 mm pin, radius ±0.5 µm → diameter ±1 µm, tolerance 2 µm = IT2 at 3–6 mm
    assert pin.kind == "size" and pin.plus_minus_um == pytest.approx(0.5) and pin.nominal_mm == 6.0
    assert pin.it_grade == 2 and "Ø6 ±1 µm" in pin.callout and "IT2" in pin.callout
    assert pin.warning is not None and "below IT3" in pin.warning and "gauge-block" in pin.warning
    re_ = c["Re"]  # the position degree: Ø position zone of diameter TZ (ISO 1101), no IT grade
    assert re_.it_grade is None and re_.standard == "ISO 1101 position" and "Ø0.002 mm" in re_.callout
    for name in ("A_Rp", "Re", "D_A", "Fp", "A_A"):
        assert c[name].kind != "size" and c[name].it_grade is None and "IT" not in c[name].callout
        assert c[name].plus_minus_um == pytest.approx(README_ZONES[name] * 500)
    assert c["D_A"].standard == "ISO 1101 line profile" and "⌓" in c["D_A"].callout
    assert "±6.5 µm" in c["D_A"].callout


def test_callout__a_coarse_pin_zone_is_an_it_grade_without_warning():
    pin = callout("A_Rrp", 0.005, "mm", 6.0)  # diameter tolerance 10 µm at Ø6 (3–6 mm): IT6 8 µm ≤ 10 < IT7 12 µm
    assert pin.it_grade == 6 and pin.warning is None and "IT6" in pin.callout


def test_callouts__assembly_sizes_positions_and_angles():
    class A:
        Rw, rw, rh = 20.0, 2.5, 3.8

    zones = {"A_rw": 0.004, "A_rh": 0.008, "A_Tw": 0.005, "crank_phase_error_rad": 0.0017}
    c = {x.zone: x for x in drawing_callouts(zones, DESIGN, ASSEMBLY_ERRORS, A)}
    assert c["A_rw"].kind == "size" and c["A_rw"].nominal_mm == 5.0 and c["A_rw"].it_grade == it_grade_of(0.008, 5.0)
    assert c["A_rh"].nominal_mm == pytest.approx(7.6)
    assert c["A_Tw"].it_grade is None and "position" in c["A_Tw"].callout
    ang = c["crank_phase_error_rad"]
    assert ang.plus_minus_um is None and ang.plus_minus_arcsec == pytest.approx(0.00085 * 206264.806, rel=1e-6)


def test_callouts__every_registry_zone_has_a_declared_form():
    assert set(ASSEMBLY_ERRORS.zone_names) <= set(CALLOUTS)


@given(tz=st.floats(0.0005, 0.5), radius=st.floats(0.6, 100.0))
def test_callout__a_size_grade_is_the_coarsest_whose_tolerance_fits_the_diameter_tolerance(tz, radius):
    c = callout("A_Rrp", tz, "mm", 2 * radius)
    assert c.plus_minus_um == pytest.approx(tz * 500)
    g = c.it_grade
    if g is None:
        assert it_tolerance_mm(1, 2 * radius) > 2 * tz
    else:
        assert it_tolerance_mm(g, 2 * radius) <= 2 * tz * (1 + 1e-9)
        assert g == max(IT_TABLE_UM) or it_tolerance_mm(g + 1, 2 * radius) > 2 * tz
    assert (c.warning is not None) == (g is None or g < 3)


@pytest.mark.parametrize("bad", [-0.001, float("nan"), float("inf")])
def test_callout__bad_zone_is_named(bad):
    with pytest.raises(ValueError, match="A_Rp"):
        callout("A_Rp", bad)
