"""Registration of synthetic traces recovers the errors they were made with."""
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine import Design, Modification
from engine.measured_profile import synthetic_trace
from engine.registration import filter_trace, gaussian_filter, register
from pipelines.views.measured_plots import plot_form_deviation

DESIGNS = {10: Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1), 14: Design(nc=14, Rp=40.0, Rrp=3.0, e=1.0)}


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nc=st.sampled_from([10, 14]), D_A=st.floats(-0.02, 0.02), dRrp=st.floats(0.0, 0.05),
       seed=st.integers(0, 2**32 - 1), cx=st.floats(-0.05, 0.05), cy=st.floats(-0.05, 0.05),
       rotation=st.floats(-0.01, 0.01))
def test_registration_recovers_D_A_and_pitch_within_0_1_um(nc, D_A, dRrp, seed, cx, cy, rotation):
    design, mod = DESIGNS[nc], Modification(0.0, dRrp)
    theta = np.random.default_rng(seed).normal(0.0, 3e-4, nc)
    theta[0] = 0.0
    trace = synthetic_trace(design, mod, D_A=D_A, tooth_angle_rad=theta, points_per_tooth=120,
                            centre_mm=(cx, cy), rotation_rad=rotation)
    r = register(trace, design, mod)
    assert abs(r.D_A_mm - D_A) < 1e-4
    assert np.abs(r.pitch_deviation_mm - theta * (design.Rp - design.Rrp)).max() < 1e-4
    assert abs(r.centre_mm[0] - cx) < 1e-6 and abs(r.rotation_rad - rotation) < 1e-8
    assert r.form_pv_um.max() < 1e-3


def test_form_deviation_is_what_the_model_leaves_and_the_filter_smooths_it(tmp_path):
    design, mod = DESIGNS[10], Modification(0.01, 0.03)
    rng = np.random.default_rng(3)
    trace = [t + rng.normal(0.0, 0.5e-3, t.shape) for t in synthetic_trace(design, mod, D_A=0.01, points_per_tooth=400)]
    raw = register(trace, design, mod)
    assert abs(raw.D_A_mm - 0.01) < 1e-4
    assert 0.3 < raw.form_rms_um.mean() < 0.8  # the noise normal to the profile, ~0.5 µm
    smooth = register(filter_trace(trace, design, mod, cutoff_mm=0.8), design, mod)
    assert smooth.form_rms_um.mean() < 0.5 * raw.form_rms_um.mean()
    png = plot_form_deviation(raw, tmp_path / "form.png")
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_gaussian_filter_passes_a_constant_and_halves_a_wave_at_the_cutoff():
    x = np.arange(2000) * 0.01
    assert np.allclose(gaussian_filter(np.full(2000, 3.0), np.full(1999, 0.01), 0.8), 3.0)
    wave = np.sin(2 * np.pi * x / 0.8)
    out = gaussian_filter(wave, np.full(1999, 0.01), 0.8)
    amplitude = np.abs(out[500:1500]).max()
    assert abs(amplitude - 0.5) < 0.02
