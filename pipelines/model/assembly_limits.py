"""Which disk, ring pin and output pin (hole) set an assembly's max KE and max backlash (docs/assemblies.md).

The output of an assembly is stopped at each input angle by one disk at each end of its free
interval (``contact_disk_lag`` / ``contact_disk_lead`` of :class:`engine.assembly.AssemblyAnalysis`),
that disk by one pin of the ring, and — with the output-pin mechanism — the output by one output pin
in its hole of that disk: the pin whose arc of free relative rotation has the highest lower end (the
lag end) or the lowest upper end (the lead end), with the disk where it is at that end (the exact
circles of ``engine.assembly_numba``, recomputed here in numpy).

Max backlash is the widest interval: both ends at that angle. Max KE is the largest lag minus the
smallest lag: the lag ends at those two angles.
"""
from __future__ import annotations

import math

import numpy as np

from engine.analysis import RAD_TO_ARCSEC
from engine.assembly import AssemblyAnalysis, AssemblyGeometry


def limiting_output_pin(g: AssemblyGeometry, disk: int, input_deg: float, disk_offset_rad: float, end: str) -> int:
    """1-based output pin whose hole of ``disk`` (0-based) bounds the output's rotation relative to
    the disk at the ``end`` ("lag" or "lead") of the disk's interval, the disk at output coordinate
    ``disk_offset_rad`` (its lag or lead end, output coordinates); 0 without output pins."""
    if not g.has_output:
        return 0
    phi1 = math.radians(input_deg)
    phi_d = phi1 + g.crank_offset_rad[0, disk]
    turn = phi1 / g.nc + disk_offset_rad
    ea = g.crank_eccentricity_mm[0, disk]
    vx, vy = ea * math.cos(phi_d + turn), ea * math.sin(phi_d + turn)
    ax, ay = g.output_pin_x_mm[0], g.output_pin_y_mm[0]
    bx, by = g.hole_x_mm[0, disk] + vx, g.hole_y_mm[0, disk] + vy
    a, b = np.hypot(ax, ay), np.hypot(bx, by)
    c = g.hole_radius_mm[0, disk] - g.output_pin_radius_mm[0]
    diff = np.abs(a - b)
    s2 = np.clip((c - diff) * (c + diff) / (4.0 * a * b), 0.0, 1.0)
    half = 2.0 * np.arcsin(np.sqrt(s2))
    alpha = np.angle(np.exp(1j * (np.arctan2(ay, ax) - np.arctan2(by, bx))))
    return int(np.argmax(alpha - half) if end == "lag" else np.argmin(alpha + half)) + 1


def _end(g: AssemblyGeometry, a: AssemblyAnalysis, i: int, end: str) -> dict:
    """Disk, ring pin and output pin that set the output's ``end`` at angle index ``i``."""
    disk = int((a.contact_disk_lag if end == "lag" else a.contact_disk_lead)[i])
    out = {"angle_deg": float(a.input_deg[i]), "disk": disk or None, "ring_pin": None, "output_pin": None}
    if not disk:
        return out
    d = disk - 1
    pins = a.disk_contact_pin_lag if end == "lag" else a.disk_contact_pin_lead
    out["ring_pin"] = int(pins[d, i]) or None
    own = (a.disk_lag_arcsec if end == "lag" else a.disk_lead_arcsec)[d, i] / RAD_TO_ARCSEC
    offset = own + g.output_shift_rad[0, d]
    out["output_pin"] = limiting_output_pin(g, d, float(a.input_deg[i]), offset, end) or None
    return out


def limits(g: AssemblyGeometry, a: AssemblyAnalysis) -> dict | None:
    """What sets max backlash and max KE of one assembly (None when no angle is free).

    Returns ``{"backlash": {"lag": END, "lead": END}, "ke": {"max_lag": END, "min_lag": END},
    "lag_share": [...], "lead_share": [...]}``, END a dict of ``angle_deg``, ``disk``, ``ring_pin``,
    ``output_pin`` (1-based; None where there is none); the shares are the fraction of free angles at
    which each disk sets the lag / the lead.
    """
    free = np.flatnonzero(~np.isnan(a.lag_arcsec) & ~np.isnan(a.lead_arcsec))
    if free.size == 0:
        return None
    bl = a.lead_arcsec[free] - a.lag_arcsec[free]
    i_bl = int(free[np.argmax(bl)])
    i_hi, i_lo = int(free[np.argmax(a.lag_arcsec[free])]), int(free[np.argmin(a.lag_arcsec[free])])
    n = a.disks
    return {
        "backlash": {"lag": _end(g, a, i_bl, "lag"), "lead": _end(g, a, i_bl, "lead")},
        "ke": {"max_lag": _end(g, a, i_hi, "lag"), "min_lag": _end(g, a, i_lo, "lag")},
        "lag_share": [float(np.mean(a.contact_disk_lag[free] == d + 1)) for d in range(n)],
        "lead_share": [float(np.mean(a.contact_disk_lead[free] == d + 1)) for d in range(n)],
    }


def _end_text(e: dict) -> str:
    if not e["disk"]:
        return "no disk"
    parts = [f"ring pin {e['ring_pin']}" if e["ring_pin"] else "", f"output pin {e['output_pin']}" if e["output_pin"] else ""]
    parts = [p for p in parts if p]
    return f"disk {e['disk']}" + (f" ({', '.join(parts)})" if parts else "")


def limits_text(lim: dict | None) -> str:
    """'backlash at 90°: lag disk 2 (ring pin 11, output pin 8), lead disk 1 (…); KE: highest lag disk 2 (…)
    at 200°, lowest lag disk 2 (…) at 110°' — what sets the maxima, in words."""
    if lim is None:
        return "no free input angle"
    b, k = lim["backlash"], lim["ke"]
    return (f"backlash at {b['lag']['angle_deg']:g}°: lag {_end_text(b['lag'])}, lead {_end_text(b['lead'])}; "
            f"KE: highest lag {_end_text(k['max_lag'])} at {k['max_lag']['angle_deg']:g}°, "
            f"lowest lag {_end_text(k['min_lag'])} at {k['min_lag']['angle_deg']:g}°")
