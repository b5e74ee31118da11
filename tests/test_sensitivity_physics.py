"""Thesis §3.3 sweeps through the lake: trends the exact solver supports, computed from closed forms.

All the thesis sweeps run once into a real lake in tmp (one ``sensitivity`` run, ~2 s).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl
import pytest

from engine.analysis import RAD_TO_ARCSEC, analyze, input_grid_deg
from engine.batch import evaluate
from engine.geometry import Design, Modification, geometry_from_errors
from pipelines.lake import Lake
from pipelines.jobs.sensitivity.queries import run_query
from pipelines.jobs.sensitivity.run import run_sweeps
from pipelines.jobs.sensitivity.spec import load_sweep_file
from pipelines.jobs.sensitivity.thesis import MODIFIED, thesis_sweep, thesis_sweeps

REPO_EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples" / "sweeps"
DESIGN = Design(10, 30.0, 3.0, 1.1)
ANGLES = input_grid_deg(0.0, 360.0, 1.0)


@pytest.fixture(scope="module")
def lake_run(tmp_path_factory):
    lake = Lake(tmp_path_factory.mktemp("lake"))
    run_id = run_sweeps(lake, thesis_sweeps(), progress=False)
    points = run_query(lake, "sensitivity_points", run_id=run_id)
    fits = run_query(lake, "sensitivity", run_id=run_id)
    return lake, run_id, points, fits


def _sweep(points: pl.DataFrame, name: str) -> pl.DataFrame:
    return points.filter(pl.col("sweep_name") == name).sort("value")


def test_every_thesis_sweep_is_in_one_committed_run(lake_run):
    lake, run_id, points, _ = lake_run
    expected = sum(s.n_points for s in thesis_sweeps())
    assert lake.count("samples", run_id) == lake.count("results", run_id) == expected
    assert set(points["sweep_name"]) == {s.name for s in thesis_sweeps()}
    # Table 3-5 has (2.95 − 3.00)/−0.001 + 1 points, Table 3-9 (0.02 − (−0.02))/0.001 + 1
    assert _sweep(points, "pin_radius").height == round((2.95 - 3.0) / -0.001) + 1
    assert _sweep(points, "pitch_error").height == round(0.04 / 0.001) + 1


def test_smaller_pins_give_larger_ke_and_backlash(lake_run):
    """Thesis §3.3.1: 'smaller pins cause larger KE and backlash' (Fig. 3-22, 3-23)."""
    rows = _sweep(lake_run[2], "pin_radius")  # radius ascending
    assert not rows["is_interfering"].any()
    assert np.all(np.diff(rows["max_ke_arcsec"].to_numpy()) < 0)
    assert np.all(np.diff(rows["max_backlash_arcsec"].to_numpy()) < 0)


def test_backlash_grows_linearly_at_the_closed_form_rate(lake_run):
    """Pins smaller by δ: the smallest backlash over the cycle is 2δ/(e·nc) rad (DESIGN.md §7), and
    max backlash is linear in δ: the sweep's regression (R² ≈ 1) has the slope of the largest
    backlash of the 1 µm curve, which is above the closed form (the contact normal is not always
    perpendicular to the line of centres)."""
    closed_form_arcsec_per_um = 2.0 / (DESIGN.e * DESIGN.nc) * RAD_TO_ARCSEC / 1000.0
    for delta_um in (1.0, 3.0, 5.0):
        g = geometry_from_errors(DESIGN, Modification(), A_Rrp=np.full(DESIGN.np, -delta_um / 1000.0))
        a = analyze(g, input_grid_deg(0.0, 360.0, 0.25))
        assert np.nanmin(a.backlash_arcsec) / delta_um == pytest.approx(closed_form_arcsec_per_um, rel=2e-3)
    one_um = geometry_from_errors(DESIGN, Modification(), A_Rrp=np.full(DESIGN.np, -0.001))
    max_bl_per_um = np.nanmax(analyze(one_um, ANGLES).backlash_arcsec) / 1.0
    fit = lake_run[3].filter((pl.col("sweep_name") == "pin_radius") & (pl.col("side") == "all")).row(0, named=True)
    assert fit["r2_backlash"] > 0.99999
    slope = -fit["slope_backlash_arcsec_per_um"]  # per µm of radius *decrease*
    assert slope == pytest.approx(max_bl_per_um, rel=5e-3)
    assert slope > closed_form_arcsec_per_um


def test_backlash_curve_scales_with_the_pin_radius_change(lake_run):
    """Small δ: the whole backlash curve BL(φ1; δ) is δ times one shape (linear in δ at every angle)."""
    curves = []
    for delta in (0.001, 0.004):
        g = geometry_from_errors(DESIGN, Modification(), A_Rrp=np.full(DESIGN.np, -delta))
        curves.append(analyze(g, ANGLES).backlash_arcsec / delta)
    np.testing.assert_allclose(curves[1], curves[0], rtol=5e-3)


def test_uniform_pin_radius_error_equals_an_equidistant_modification(lake_run):
    """All pins smaller by δ with no modification ≡ nominal pins with dRrp = δ (same clearances)."""
    rows = _sweep(lake_run[2], "pin_radius")
    delta = DESIGN.Rrp - rows["value"].to_numpy()
    out = evaluate(geometry_from_errors(DESIGN, Modification(), dRrp=delta), ANGLES)
    np.testing.assert_allclose(out["max_ke_arcsec"], rows["max_ke_arcsec"].to_numpy(), rtol=0, atol=1e-7)
    np.testing.assert_allclose(out["max_backlash_arcsec"], rows["max_backlash_arcsec"].to_numpy(), rtol=0, atol=1e-7)


def test_pins_farther_out_give_larger_ke_and_backlash(lake_run):
    """Thesis §3.3.2: the farther the pin position, the larger KE and backlash (Fig. 3-24, 3-25)."""
    rows = _sweep(lake_run[2], "pin_circle_radius")
    assert np.all(np.diff(rows["max_ke_arcsec"].to_numpy()) > 0)
    assert np.all(np.diff(rows["max_backlash_arcsec"].to_numpy()) > 0)
    # the disk is untouched: the base point is the nominal unmodified reducer (no clearance at all)
    assert rows["max_backlash_arcsec"][0] < 1e-6


def test_pitch_error_is_v_shaped_with_the_tooth_rotation_rate(lake_run):
    """Thesis §3.3.5: |Fp| larger → larger KE and backlash. Eq. 3.2 turns the teeth by at most
    (nc/2)·θp = Fp/(Rp − Rrp) peak to peak; over 0–360° every tooth is met, so max KE stays within
    max KE(0) of that rotation and backlash grows by at most it."""
    rows = _sweep(lake_run[2], "pitch_error")
    fp = rows["value"].to_numpy()
    ke, bl = rows["max_ke_arcsec"].to_numpy(), rows["max_backlash_arcsec"].to_numpy()
    i0 = int(np.flatnonzero(fp == 0.0)[0])
    assert np.all(np.diff(ke[i0:]) > 0) and np.all(np.diff(ke[: i0 + 1]) < 0)
    assert np.all(np.diff(bl[i0:]) > 0) and np.all(np.diff(bl[: i0 + 1]) < 0)
    rotation = np.abs(fp) / (DESIGN.Rp - DESIGN.Rrp) * RAD_TO_ARCSEC
    assert np.all(np.abs(ke - rotation) <= ke[i0] + 1e-9)
    assert np.all(bl - bl[i0] <= rotation + 1e-9)
    fits = lake_run[3].filter(pl.col("sweep_name") == "pitch_error")
    below = fits.filter(pl.col("side") == "below_base").row(0, named=True)
    above = fits.filter(pl.col("side") == "above_base").row(0, named=True)
    assert below["slope_ke_arcsec_per_um"] < 0 < above["slope_ke_arcsec_per_um"]
    assert min(below["r2_ke"], above["r2_ke"]) > 0.999


def test_larger_profile_eccentricity_lowers_ke_and_backlash_peaks_at_nominal(lake_run):
    """Thesis §3.3.4: smaller generating eccentricity → larger KE; backlash drops on both sides."""
    rows = _sweep(lake_run[2], "profile_eccentricity")
    eg, ke, bl = (rows[c].to_numpy() for c in ("value", "max_ke_arcsec", "max_backlash_arcsec"))
    below = eg <= DESIGN.e + 1e-12
    assert np.all(np.diff(ke[below]) < 0)
    assert ke[0] > ke[below][-1] > ke[-1]
    assert int(np.argmax(bl)) == int(np.flatnonzero(np.isclose(eg, DESIGN.e))[0])


def test_larger_crank_eccentricity_raises_ke_and_backlash_peaks_at_nominal(lake_run):
    """Thesis §3.3.6: larger actual eccentricity → larger KE; backlash drops on both sides."""
    rows = _sweep(lake_run[2], "crank_eccentricity")
    ea, ke, bl = (rows[c].to_numpy() for c in ("value", "max_ke_arcsec", "max_backlash_arcsec"))
    above = ea >= DESIGN.e - 1e-12
    assert np.all(np.diff(ke[above]) > 0)
    assert int(np.argmax(bl)) == int(np.flatnonzero(np.isclose(ea, DESIGN.e))[0])


def test_position_degree_classes_start_from_the_nominal_modified_reducer(lake_run):
    """Re = 0: every angle step of every class is the nominal reducer with (dRp, dRrp) = (0.01, 0.03)."""
    nominal = evaluate(geometry_from_errors(DESIGN, Modification(**MODIFIED)), ANGLES)
    points = lake_run[2]
    for k in range(1, 5):
        rows = points.filter((pl.col("sweep_name") == f"position_degree_{k}") & (pl.col("parameter") == "Re"))
        zero = rows.filter(pl.col("value") == 0.0)
        assert zero.height == 19
        np.testing.assert_allclose(zero["max_ke_arcsec"].to_numpy(), nominal["max_ke_arcsec"][0], atol=1e-9)
        largest = rows.filter(pl.col("value") == rows["value"].max())
        assert (largest["max_ke_arcsec"].to_numpy() > nominal["max_ke_arcsec"][0]).all()


def test_equal_shift_of_every_pin_is_a_rigid_turn(tmp_path, lake_run):
    """Thesis §3.3.3: equal position degrees on every pin only turn the pin ring, so max KE barely
    moves — far less than the same shift of two pins does (position-degree class 1)."""
    lake = Lake(tmp_path / "lake")
    run_id = run_sweeps(lake, [load_sweep_file(REPO_EXAMPLES / "uniform_pin_shift.toml")], progress=False)
    rows = run_query(lake, "sensitivity_points", run_id=run_id).sort("value")
    ke = rows["max_ke_arcsec"].to_numpy()
    re_mm = rows["value"].to_numpy()
    two_pins = lake_run[2].filter((pl.col("sweep_name") == "position_degree_1") & (pl.col("parameter") == "Re"))
    class1_change = two_pins["max_ke_arcsec"].max() - two_pins["max_ke_arcsec"].min()
    class1_range = two_pins["value"].max()
    # same scale: the two-pin change per mm of Re, times the uniform sweep's largest Re
    assert np.abs(ke - ke[0]).max() < 1e-3 * class1_change / class1_range * re_mm.max()


def test_the_built_in_and_the_example_file_are_the_same_sweep():
    from pipelines.jobs.sensitivity.points import expand

    for file, name in (("thesis_table3-9_pitch_error.toml", "pitch_error"),
                       ("thesis_table3-7_position_degree_class1.toml", "position_degree_1")):
        a, b = expand(load_sweep_file(REPO_EXAMPLES / file)), expand(thesis_sweep(name))
        assert a.table.equals(b.table)
        for f in ("pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_rg_mm", "profile_eg_mm", "tooth_angle_rad"):
            np.testing.assert_array_equal(getattr(a.geometry, f), getattr(b.geometry, f))
