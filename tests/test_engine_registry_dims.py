"""One error registry whose records carry their dimensions; one builder maps each error by them and its
inverse reads them back (engine/errors.py, engine/assembly_batch.py)."""
import numpy as np
import pytest

from engine.assembly import OutputDesign, assembly_from_errors
from engine.assembly_batch import build_assemblies, errors_from_assemblies
from engine.errors import ASSEMBLY_ERRORS, ERRORS, REGISTRY, ErrorSpec
from engine.geometry import Design, Modification

DESIGN = Design(10, 30.0, 3.0, 1.1)
MOD = Modification(0.01, 0.03)
OUTPUT = OutputDesign(8, 18.0, 3.0, 4.11)


def test_one_registry__views_share_its_records_and_dimensions_give_shapes():
    assert ASSEMBLY_ERRORS is REGISTRY
    assert all(ERRORS[k] is REGISTRY[k] for k in ERRORS)
    dims = {k: s.dims for k, s in REGISTRY.items()}
    assert dims["A_Rp"] == ("pin",) and dims["D_A"] == ("disk",) and dims["A_Rw"] == ("output_pin",)
    assert dims["A_rh"] == ("disk", "hole")
    sizes = {"pin": 11, "disk": 3, "hole": 8, "output_pin": 8}
    assert REGISTRY["A_Th"].shape(sizes) == (3, 8) and REGISTRY["Re"].shape(sizes) == (11,)
    # a scope name is accepted for the dimensions and read back from them
    spec = ErrorSpec("Z", "hole", "mm", "z", "none", 99, "normal", "no geometry", 0.004, (0.001, 0.008), 1.0)
    assert spec.dims == ("disk", "hole") and spec.scope == "hole"
    with pytest.raises(ValueError, match="dims must be one of"):
        ErrorSpec("Z", ("hole",), "mm", "z", "none", 99, "normal", "no geometry", 0.004, (0.001, 0.008), 1.0)


def _random_errors(rng, n, disks, nw):
    sizes = {"pin": DESIGN.np, "disk": disks, "hole": nw, "output_pin": nw}
    out = {}
    for k, s in REGISTRY.items():
        shape = (n,) + s.shape(sizes)
        out[k] = rng.uniform(0.0, 2 * np.pi, shape) if not s.has_zone else rng.uniform(-1, 1, shape) * s.default_zone_mm
        if s.nonnegative:
            out[k] = np.abs(out[k])
    return out


@pytest.mark.parametrize("disks", [1, 2, 3])
def test_build_and_its_inverse_round_trip_every_error_by_its_dimensions(disks):
    rng = np.random.default_rng(disks)
    errors = _random_errors(rng, 5, disks, OUTPUT.nw)
    g = build_assemblies(DESIGN, MOD, disks, OUTPUT, errors, n=5)
    back = errors_from_assemblies(g, DESIGN, OUTPUT)
    for k in ("A_Rrp", "D_A", "Fp", "A_A", "crank_phase_error_rad", "A_Rw", "A_Tw", "A_rw", "A_Rh", "A_Th", "A_rh"):
        assert back[k].shape == errors[k].shape, k
        np.testing.assert_allclose(back[k], errors[k], rtol=0, atol=1e-12, err_msg=k)
    # the position errors come back as radial and tangential pin-centre deviations (errors_from_geometry)
    psi = 2 * np.pi * np.arange(1, DESIGN.np + 1) / DESIGN.np
    shift = psi + np.pi / 2 + errors["Re_theta"]
    np.testing.assert_allclose(back["A_Rp"], errors["A_Rp"] + errors["Re"] * np.cos(shift - psi), atol=1e-12)


def test_one_assembly_builder_is_the_batch_builder_bit_for_bit():
    rng = np.random.default_rng(5)
    e = _random_errors(rng, 1, 2, OUTPUT.nw)
    disk_errors = [{k: float(e[k][0, d]) for k in ("D_A", "Fp", "A_A", "crank_phase_error_rad")} for d in range(2)]
    output_errors = {k: e[k][0].tolist() for k in ("A_Rw", "A_Tw", "A_rw", "A_Rh", "A_Th", "A_rh")}
    one = assembly_from_errors(DESIGN, MOD, disks=2, disk_errors=disk_errors, output=OUTPUT, output_errors=output_errors,
                               **{k: e[k][0] for k in ("A_Rrp", "A_Rp", "Re", "Re_theta")})
    batch = build_assemblies(DESIGN, MOD, 2, OUTPUT, e, n=1)
    for f in ("pin_x_mm", "pin_radius_mm", "profile_eg_mm", "tooth_angle_rad", "crank_offset_rad", "output_shift_rad",
              "output_pin_x_mm", "output_pin_y_mm", "hole_x_mm", "hole_y_mm", "hole_radius_mm"):
        assert np.array_equal(getattr(one, f), getattr(batch, f)), f
