"""Geometry validation and the error models (DESIGN.md §3)."""
import numpy as np
import pytest

from engine.geometry import (
    Design,
    GeometryError,
    Modification,
    geometry_from_errors,
    geometry_from_measurements,
    min_convex_curvature_radius,
    tooth_angles,
)

D = Design(10, 30.0, 3.0, 1.1)


def test_pin_layout_follows_design_conventions():
    g = geometry_from_errors(D, Modification(0.01, 0.03))
    psi = np.arctan2(g.pin_y_mm[0], g.pin_x_mm[0]) % (2 * np.pi)
    np.testing.assert_allclose(psi[:-1], 2 * np.pi * np.arange(1, 11) / 11)  # pin i at 2πi/np
    assert abs(psi[-1]) < 1e-12 or abs(psi[-1] - 2 * np.pi) < 1e-12  # pin np at angle 0
    np.testing.assert_allclose(np.hypot(g.pin_x_mm, g.pin_y_mm), 30.0)
    assert g.profile_Rg_mm[0] == 30.01 and g.profile_rg_mm[0] == 3.03


def test_position_degree_shift_is_tangential_at_zero_angle():
    Re = np.zeros(11)
    Re[10] = 0.002  # pin 11 sits on +x; θ = 0 shifts it along +y (ψ + π/2)
    g = geometry_from_errors(D, Re=Re, Re_theta=np.zeros(11))
    assert abs(g.pin_x_mm[0, 10] - 30.0) < 1e-12 and abs(g.pin_y_mm[0, 10] - 0.002) < 1e-12


def test_tooth_angles_rise_to_half_the_teeth_then_fall():
    t = tooth_angles(10, 0.01, 30.0, 3.0)[0]
    theta_p = 0.01 / 5 / 27
    np.testing.assert_allclose(t, theta_p * np.array([0, 1, 2, 3, 4, 5, 4, 3, 2, 1]))


def test_batch_errors_broadcast():
    g = geometry_from_errors(D, Modification(0.01, 0.03), D_A=np.array([0.0, 0.001, 0.002]))
    assert g.n == 3 and g.pin_x_mm.shape == (3, 11)
    np.testing.assert_allclose(g.profile_eg_mm, [1.1, 1.101, 1.102])
    assert g[1].n == 1 and g[1].profile_eg_mm[0] == pytest.approx(1.101)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(A_Rrp=np.zeros(10)), "errors.A_Rrp"),
        (dict(A_Rp=np.full(11, np.nan)), "errors.A_Rp"),
        (dict(Re=-np.ones(11) * 0.001), "errors.Re"),
        (dict(D_A=np.inf), "errors.D_A"),
    ],
)
def test_bad_errors_name_the_field(kwargs, field):
    with pytest.raises(GeometryError) as exc:
        geometry_from_errors(D, **kwargs)
    assert exc.value.field == field


def test_design_validation():
    with pytest.raises(GeometryError, match="design.Rrp"):
        Design(10, 30.0, -3.0, 1.1)
    with pytest.raises(GeometryError, match="design.nc"):
        Design(1, 30.0, 3.0, 1.1)


def test_measured_geometry_validation():
    g = geometry_from_errors(D)
    with pytest.raises(GeometryError, match="pin_radius_mm"):
        geometry_from_measurements(10, g.pin_x_mm, g.pin_y_mm, -g.pin_radius_mm, 30, 3, 1.1, 1.1)
    with pytest.raises(GeometryError, match="pin_x_mm"):
        geometry_from_measurements(10, g.pin_x_mm[:, :10], g.pin_y_mm, g.pin_radius_mm, 30, 3, 1.1, 1.1)


def test_undercut_profile_is_rejected():
    """rg larger than the tip curvature radius of the pin-centre trochoid undercuts the profile."""
    rho = min_convex_curvature_radius(30.0, 1.1, 10)[0]
    assert rho > 3.03  # the thesis design is fine
    with pytest.raises(GeometryError, match="undercut") as exc:
        geometry_from_errors(D, Modification(0.0, rho - 3.0 + 0.01)).validate()
    assert exc.value.field == "profile_rg_mm"
    geometry_from_errors(D, Modification(0.0, rho - 3.0 - 0.01)).validate()
