"""Registration of a measured disk trace on its nominal profile: measured D_A and per-tooth pitch.

Model (DESIGN.md §2–3): point i of tooth k is q = Rot(ρ + θ_k)·p + c with p on the parametric
profile of the design and modification with generating eccentricity eg = e + D_A (§3.2.4). Least
squares over all teeth of the normal deviations of the points from that profile fits the centre
offset c (mm), the disk rotation ρ (rad), eg, and the tooth rotations θ_k, k = 2..nc (θ_1 = 0, the
convention of Eq. 3.2: tooth 1 defines the disk's angle). θ_k is the tooth's measured pitch
deviation; (Rp − Rrp)·θ_k is it as a length at the pitch radius, as in Eq. 3.2. What the model does
not explain is the tooth's form deviation: its peak-to-valley and RMS are reported per tooth.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .accelerate import njit
from .geometry import Design, Modification
from .profile_foot import foot_parameters
from .profile_numba import trochoid_foot


@dataclass(frozen=True)
class Registration:
    """Fitted parameters and per-tooth form deviation of one measured disk (mm, rad, µm)."""

    centre_mm: tuple
    rotation_rad: float
    D_A_mm: float
    tooth_angle_rad: np.ndarray
    pitch_deviation_mm: np.ndarray
    form_pv_um: np.ndarray
    form_rms_um: np.ndarray
    residual_mm: list

    @property
    def Fp_mm(self) -> float:
        """Cumulative pitch error as a length, max − min of the per-tooth pitch deviations."""
        return float(self.pitch_deviation_mm.max() - self.pitch_deviation_mm.min())


@njit
def _residuals(q, tooth, phi, Rg, rg, eg, nc, centre, angles, res, jac):
    """Normal deviation of every point from the profile (mm, + outside the disk) and its Jacobian
    with respect to (cx, cy, ρ + θ_k, eg): columns 0, 1, 2 (the angle of the point's tooth), 3.
    ``q`` (m, 2) the points, ``centre`` (cx, cy) the disk centre in the measuring frame; ``phi`` holds
    each point's foot parameter (updated: the start of the next evaluation)."""
    cx, cy = centre
    for i in range(q.shape[0]):
        a = angles[tooth[i]]
        ca, sa = np.cos(a), np.sin(a)
        ux, uy = q[i, 0] - cx, q[i, 1] - cy
        px, py = ca * ux + sa * uy, -sa * ux + ca * uy
        f, d, nx, ny, _ = trochoid_foot(px, py, phi[i], Rg, eg, nc)
        phi[i] = f
        res[i] = d + rg
        # normal in the measuring frame
        Nx, Ny = ca * nx - sa * ny, sa * nx + ca * ny
        jac[i, 0] = -Nx
        jac[i, 1] = -Ny
        jac[i, 2] = nx * py - ny * px
        b = f * (nc + 1.0) / nc
        jac[i, 3] = nx * np.cos(b) - ny * np.sin(b)


def register(teeth, design: Design, modification: Modification | None = None) -> Registration:
    """Least-squares fit of centre, rotation, eg and per-tooth rotations to a measured trace.

    Parameters
    ----------
    teeth : sequence of nc arrays (m_k, 2)
        The trace, mm, in the measuring frame (close to the disk frame of DESIGN.md §8).
    design, modification : the nominal profile.

    Returns
    -------
    Registration
        Gauss–Newton on the analytic Jacobian (envelope theorem) until the step is below 1e-12.
    """
    modification = modification or Modification()
    nc = design.nc
    Rg, rg = design.Rp + modification.dRp, design.Rrp + modification.dRrp
    pts = [np.asarray(t, dtype=float) for t in teeth]
    q = np.vstack(pts)
    tooth = np.concatenate([np.full(len(t), k, np.int64) for k, t in enumerate(pts)])
    phi = np.concatenate([foot_parameters(t, k, design, modification)[0] + 2.0 * np.pi * k for k, t in enumerate(pts)])
    # x = (cx, cy, ρ, eg, θ_2..θ_nc)
    x = np.zeros(4 + nc - 1)
    x[3] = design.e
    res = np.empty(len(q))
    jac4 = np.empty((len(q), 4))
    for _ in range(50):
        angles = x[2] + np.concatenate([[0.0], x[4:]])
        _residuals(q, tooth, phi, Rg, rg, x[3], nc, (x[0], x[1]), angles, res, jac4)
        J = np.zeros((len(q), len(x)))
        J[:, :4] = jac4
        rows = np.flatnonzero(tooth > 0)
        J[rows, 4 + tooth[rows] - 1] = jac4[rows, 2]
        step, *_ = np.linalg.lstsq(J, -res, rcond=None)
        x += step
        if np.abs(step).max() < 1e-12:
            break
    angles = x[2] + np.concatenate([[0.0], x[4:]])
    _residuals(q, tooth, phi, Rg, rg, x[3], nc, (x[0], x[1]), angles, res, jac4)
    theta = np.concatenate([[0.0], x[4:]])
    per_tooth = [res[tooth == k] for k in range(nc)]
    return Registration(
        centre_mm=(float(x[0]), float(x[1])),
        rotation_rad=float(x[2]),
        D_A_mm=float(x[3] - design.e),
        tooth_angle_rad=theta,
        pitch_deviation_mm=theta * (design.Rp - design.Rrp),
        form_pv_um=np.array([(r.max() - r.min()) * 1e3 for r in per_tooth]),
        form_rms_um=np.array([np.sqrt(np.mean(r * r)) * 1e3 for r in per_tooth]),
        residual_mm=per_tooth,
    )


def gaussian_filter(values: np.ndarray, spacing_mm: np.ndarray, cutoff_mm: float) -> np.ndarray:
    """Gaussian profile filter (ISO 16610-21 weighting, 50 % transmission at ``cutoff_mm``) of
    deviations sampled along a trace with the given arc-length spacing (len(values) − 1).

    The weight is s(x) = exp(−π·(x/(α·λc))²)/(α·λc), α = √(ln 2/π), normalised over the points
    present (so the ends are not pulled towards zero).
    """
    s = np.concatenate([[0.0], np.cumsum(spacing_mm)])
    alpha = np.sqrt(np.log(2.0) / np.pi)
    w = np.exp(-np.pi * ((s[:, None] - s[None, :]) / (alpha * cutoff_mm)) ** 2)
    return (w @ values) / w.sum(axis=1)


def filter_trace(teeth, design: Design, modification: Modification | None, cutoff_mm: float) -> list[np.ndarray]:
    """The trace with each tooth's normal deviation low-passed (:func:`gaussian_filter`), the points
    moved along the nominal profile's normal: form waviness shorter than the cutoff removed."""
    modification = modification or Modification()
    Rg, rg = design.Rp + modification.dRp, design.Rrp + modification.dRrp
    out = []
    for k, t in enumerate(teeth):
        t = np.asarray(t, dtype=float)
        u, dev = foot_parameters(t, k, design, modification)
        spacing = np.hypot(*np.diff(t, axis=0).T)
        smooth = gaussian_filter(dev, spacing, cutoff_mm)
        moved = t.copy()
        for i in range(len(t)):
            _, _, nx, ny, _ = trochoid_foot(float(t[i, 0]), float(t[i, 1]), float(u[i] + 2.0 * np.pi * k), Rg, design.e,
                                            design.nc)
            moved[i] += (smooth[i] - dev[i]) * np.array([nx, ny])
        out.append(moved)
    return out
