"""Ingested inspection files give the geometry of the errors they were written from (DESIGN.md §3)."""
from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from engine.geometry import ARRAY_FIELDS, geometry_from_errors
from pipelines.jobs.ingest import load_inspection
from test_ingest_sets import DESIGN, MODIFICATION, hole_centres, known_errors, write_set


def assert_same_geometry(actual, expected, atol=1e-12):
    assert actual.nc == expected.nc and actual.n == expected.n
    for name in ARRAY_FIELDS:
        np.testing.assert_allclose(getattr(actual, name), getattr(expected, name), rtol=0, atol=atol, err_msg=name)


@pytest.mark.parametrize("ring_form, pitch, crank, length_unit, angle_unit", [
    ("xy", "scalar", "absolute", "mm", "deg"),
    ("polar", "teeth", "deviation", "um", "arcsec"),
    ("polar", "scalar", "absolute", "in", "rad"),
    ("xy", "teeth", "deviation", "mm", "deg"),
])
def test_ingest_agrees_with_geometry_from_errors(tmp_path, ring_form, pitch, crank, length_unit, angle_unit):
    err = known_errors(4)
    write_set(tmp_path, err, ring_form=ring_form, pitch=pitch, crank=crank, length_unit=length_unit,
              angle_unit=angle_unit)
    inspection = load_inspection([tmp_path], DESIGN, MODIFICATION)
    expected = geometry_from_errors(DESIGN, MODIFICATION, **err)
    assert inspection.serials == [f"G-{i:03d}" for i in range(4)]
    assert_same_geometry(inspection.geometry, expected, atol=1e-11)


def test_per_tooth_pitch_equals_the_thesis_fp_model(tmp_path):
    err = known_errors(3, seed=11)
    write_set(tmp_path / "scalar", err, pitch="scalar")
    write_set(tmp_path / "teeth", err, pitch="teeth")
    a = load_inspection([tmp_path / "scalar"], DESIGN, MODIFICATION).geometry
    b = load_inspection([tmp_path / "teeth"], DESIGN, MODIFICATION).geometry
    np.testing.assert_allclose(a.tooth_angle_rad, b.tooth_angle_rad, rtol=0, atol=1e-15)
    assert np.all(np.abs(a.tooth_angle_rad).max(axis=1) > 0)


def test_pins_are_placed_in_hole_order_and_assembly_order_does_not_matter(tmp_path):
    """Swap two pins in one reducer's list and shuffle the assembly rows: the radii follow the list."""
    err = known_errors(3, seed=5)
    files = write_set(tmp_path, err)
    lines = files["assemblies"].read_text().splitlines()
    body = lines[2:]
    cells = body[1].split(",")
    pins = cells[4].split(";")
    pins[0], pins[6] = pins[6], pins[0]
    body[1] = ",".join(cells[:4] + [";".join(pins)])
    files["assemblies"].write_text("\n".join(lines[:2] + body[::-1]) + "\n")
    g = load_inspection([tmp_path], DESIGN, MODIFICATION).geometry
    radius = 3.0 + err["A_Rrp"]
    expected = radius.copy()
    expected[1, [0, 6]] = radius[1, [6, 0]]
    np.testing.assert_allclose(g.pin_radius_mm, expected, rtol=0, atol=1e-15)
    x, y, _ = hole_centres(DESIGN, err, 2)
    np.testing.assert_allclose(g.pin_x_mm[2], x, rtol=0, atol=1e-13)
    np.testing.assert_allclose(g.pin_y_mm[2], y, rtol=0, atol=1e-13)


def test_file_order_and_names_do_not_change_samples_or_identity(tmp_path):
    err = known_errors(2, seed=3)
    files = write_set(tmp_path / "a", err, config=False)
    renamed = tmp_path / "b"
    renamed.mkdir()
    for k, (table, path) in enumerate(files.items()):
        shutil.copy(path, renamed / f"{k}-{table}-export.csv")
    one = load_inspection([tmp_path / "a"], DESIGN, MODIFICATION)
    two = load_inspection(sorted(renamed.iterdir(), reverse=True), DESIGN, MODIFICATION)
    assert one.input_sha256 == two.input_sha256
    assert_same_geometry(one.geometry, two.geometry, atol=0)
    assert one.inspections_frame().drop("source_file", "source_line").equals(
        two.inspections_frame().drop("source_file", "source_line"))


def test_profile_and_crank_come_from_the_modification_d_a_and_a_a(tmp_path):
    err = known_errors(2, seed=9)
    write_set(tmp_path, err, crank="deviation")
    g = load_inspection([tmp_path], DESIGN, MODIFICATION).geometry
    np.testing.assert_allclose(g.profile_Rg_mm, 30.0 + 0.02, rtol=0, atol=0)
    np.testing.assert_allclose(g.profile_rg_mm, 3.0 + 0.03, rtol=0, atol=0)
    np.testing.assert_allclose(g.profile_eg_mm, 1.1 + err["D_A"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(g.crank_eccentricity_mm, 1.1 + err["A_A"], rtol=0, atol=1e-15)
    assert math.isclose(g.tooth_angle_rad[0, 5], err["Fp"][0] / 27.0, rel_tol=1e-12)
