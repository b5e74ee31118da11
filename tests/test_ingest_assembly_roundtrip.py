"""Assemblies written from known errors, ingested: the samples hold the planted geometry (docs/inspection-format.md).

The example generator (data/examples/inspection/make_assembly_example.py) writes every measured value
from the errors by its own formulas; the ingest's geometry must equal
``engine.assembly_batch.build_assemblies`` of the same errors within the files' precision (0.1 µm,
0.001″ or 1e-6° for phases), and survive the lake's samples columns.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine.assembly import OutputDesign
from engine.assembly_batch import build_assemblies
from engine.geometry import Design, Modification
from pipelines.jobs.ingest import Layout, load_inspection
from pipelines.lake.assembly_convert import assembly_to_table, table_to_assembly

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"))
import make_assembly_example as ex  # noqa: E402

DESIGN = Design(ex.NC, ex.RP, ex.RRP, ex.E)
MODIFICATION = Modification(ex.DRP, ex.DRRP)
#: the files' rounding: lengths to 0.1 µm (a centre from two rounded values), angles as below
ATOL_MM = 1.5e-4
ATOL_PHASE_RAD = 2e-8


def planted(err: dict, disks: int, nw: int):
    output = OutputDesign(nw, ex.RW, ex.RW_PIN, ex.RH)
    return output, build_assemblies(DESIGN, MODIFICATION, disks, output, err, n=err["D_A"].shape[0])


def assert_geometry_close(got, want):
    assert (got.n, got.disks, got.nc, got.nw) == (want.n, want.disks, want.nc, want.nw)
    for field in ("pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_eg_mm", "crank_eccentricity_mm",
                  "output_pin_x_mm", "output_pin_y_mm", "output_pin_radius_mm", "hole_x_mm", "hole_y_mm",
                  "hole_radius_mm"):
        np.testing.assert_allclose(getattr(got, field), getattr(want, field), rtol=0, atol=ATOL_MM, err_msg=field)
    np.testing.assert_array_equal(got.profile_Rg_mm, want.profile_Rg_mm)
    np.testing.assert_array_equal(got.profile_rg_mm, want.profile_rg_mm)
    # tooth rotations: Fp to 0.1 µm of arc at Rp - Rrp
    np.testing.assert_allclose(got.tooth_angle_rad, want.tooth_angle_rad, rtol=0, atol=ATOL_MM / (ex.RP - ex.RRP))
    np.testing.assert_allclose(got.crank_offset_rad, want.crank_offset_rad, rtol=0, atol=ATOL_PHASE_RAD)
    np.testing.assert_allclose(got.output_shift_rad, want.output_shift_rad, rtol=0, atol=ATOL_PHASE_RAD / ex.NC)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 4), disks=st.integers(1, 3), nw=st.integers(3, 10),
       aqdef=st.booleans())
def test_planted_errors_come_back(tmp_path_factory, seed, n, disks, nw, aqdef):
    err = ex.draw_errors(seed, n, disks, nw)
    out = tmp_path_factory.mktemp("lot")
    (ex.aqdef_lot if aqdef else ex.csv_lot)(err, "H", out, quiet=True)
    output, want = planted(err, disks, nw)
    inspection = load_inspection([out], DESIGN, MODIFICATION, layout=Layout(disks, output))
    got = inspection.geometry
    assert_geometry_close(got, want)
    # the planted errors themselves, read back from the geometry (docs/assemblies.md error models)
    chi = output.angles_rad
    radial = got.output_pin_x_mm * np.cos(chi) + got.output_pin_y_mm * np.sin(chi) - ex.RW
    tangential = -got.output_pin_x_mm * np.sin(chi) + got.output_pin_y_mm * np.cos(chi)
    np.testing.assert_allclose(radial, err["A_Rw"], atol=ATOL_MM)
    np.testing.assert_allclose(tangential, err["A_Tw"], atol=ATOL_MM)
    np.testing.assert_allclose(got.hole_radius_mm - ex.RH, err["A_rh"], atol=ATOL_MM)
    eps = got.crank_offset_rad - 2 * math.pi * np.arange(disks) / disks
    np.testing.assert_allclose(eps, err["crank_phase_error_rad"], atol=ATOL_PHASE_RAD)
    np.testing.assert_allclose(got.crank_eccentricity_mm - ex.E, err["A_A"], atol=ATOL_MM)
    # and through the lake's samples columns, bit for bit
    back = table_to_assembly(assembly_to_table(got, serials=inspection.serials))
    for field in ("pin_x_mm", "tooth_angle_rad", "crank_offset_rad", "output_shift_rad", "hole_x_mm",
                  "output_pin_radius_mm"):
        np.testing.assert_array_equal(getattr(back, field), getattr(got, field))


def test_eccentric_phases_and_phase_deviations_agree(tmp_path):
    """The same lot with measured eccentric angles (deg) and with ε_d (arcsec) gives the same phases."""
    err = ex.draw_errors(3, 3)
    ex.csv_lot(err, "P", tmp_path / "dev", quiet=True)
    ex.aqdef_lot(err, "P", tmp_path / "ang", quiet=True)
    layout = Layout(ex.DISKS, OutputDesign(ex.NW, ex.RW, ex.RW_PIN, ex.RH))
    a = load_inspection([tmp_path / "dev"], DESIGN, MODIFICATION, layout=layout).geometry
    b = load_inspection([tmp_path / "ang"], DESIGN, MODIFICATION, layout=layout).geometry
    np.testing.assert_allclose(a.crank_offset_rad, b.crank_offset_rad, rtol=0, atol=2 * ATOL_PHASE_RAD)
    assert_geometry_close(a, b)


@pytest.mark.parametrize("disks", [1, 2])
def test_one_disk_or_ideal_output_layouts(tmp_path, disks):
    """Two disks with the ideal output (no flange, no holes), and one disk with output pins."""
    err = ex.draw_errors(11, 2, disks)
    ex.csv_lot(err, "Q", tmp_path, quiet=True)
    if disks == 2:  # ideal output: the lot without its flange and holes
        (tmp_path / "flanges.csv").unlink()
        (tmp_path / "disk_holes.csv").unlink()
        text = (tmp_path / "assemblies.csv").read_text().splitlines()
        rows = [line if line.startswith("#") else ",".join(c for j, c in enumerate(line.split(",")) if j != 4)
                for line in text]
        (tmp_path / "assemblies.csv").write_text("\n".join(rows) + "\n")
        layout, output = Layout(2, None), None
    else:
        output = OutputDesign(ex.NW, ex.RW, ex.RW_PIN, ex.RH)
        layout = Layout(1, output)
    got = load_inspection([tmp_path], DESIGN, MODIFICATION, layout=layout).geometry
    want = build_assemblies(DESIGN, MODIFICATION, disks, output, err, n=2)
    assert got.disks == disks and got.has_output == (output is not None)
    np.testing.assert_allclose(got.profile_eg_mm, want.profile_eg_mm, atol=ATOL_MM)
    np.testing.assert_allclose(got.crank_offset_rad, want.crank_offset_rad, atol=ATOL_PHASE_RAD)
