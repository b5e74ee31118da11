"""The sweeps of thesis §3.3, as sweep definitions (same schema as the TOML files).

Base cases follow the thesis text: design of Table 2-1 (nc = 10, Rp = 30, Rrp = 3, e = 1.1 mm),
input 0–360° in 1° steps (the analysis grid of Ch. 2–3), exact solver.

=====================  ===========  ==================  ==========================================
sweep                  thesis       (dRp, dRrp) mm       axis
=====================  ===========  ==================  ==========================================
pin_radius             Table 3-5    (0, 0)               all pin radii 3.00 → 2.95, step −0.001
                       Fig. 3-22/23
pin_circle_radius      Table 3-6    (0, 0)               radial position of every pin centre
                       Fig. 3-24/25                      30.00 → 30.05, step 0.001 (A_Rp, uniform)
position_degree_1..4   Table 3-7    (0.01, 0.03)         pins 1 and 2: Re 0 → 0.005 step 0.001 ×
                       Fig. 3-26…34                      Re_theta in 10° steps, the four classes
profile_eccentricity   Table 3-8    (0.01, 0.03)         e + D_A 1.09 → 1.11, step 0.001
                       Fig. 3-35…38
pitch_error            Table 3-9    (0.01, 0.03)         Fp −0.02 → 0.02, step 0.001
                       Fig. 3-39…42
crank_eccentricity     Table 3-10   (0.01, 0.03)         e + A_A 1.09 → 1.11, step 0.001
                       Fig. 3-43…46
=====================  ===========  ==================  ==========================================

§3.3.1–3.3.2 change only the pins (the "actual" pin radius and position, §3.2.1–3.2.2): the disk
profile stays the nominal unmodified one. §3.3.3 moves the first two pins relative to each other,
class by class (Table 3-7: start angle, step and end angle of each pin; the angle is measured
counter-clockwise from the tangential direction, §3.2.3, Fig. 3-5).
"""
from __future__ import annotations

from .spec import SweepSpec, parse_sweep

UNMODIFIED = {"dRp": 0.0, "dRrp": 0.0}
MODIFIED = {"dRp": 0.01, "dRrp": 0.03}

#: Table 3-7: (pin 1 start, pin 1 step, pin 2 start, pin 2 step), degrees, 19 points (0..18 steps)
POSITION_DEGREE_CLASSES = {
    1: (0.0, 10.0, 180.0, -10.0),
    2: (360.0, -10.0, 180.0, 10.0),
    3: (0.0, 10.0, 180.0, 10.0),
    4: (360.0, -10.0, 180.0, -10.0),
}
POSITION_DEGREE_PINS = (1, 2)


def _one_axis(name, title, source, modification, parameter, start, stop, step) -> dict:
    return {
        "name": name, "title": title, "source": source,
        "base": {"modification": modification},
        "axis": [{"parameter": parameter, "start": start, "stop": stop, "step": step}],
    }


def _position_degree(k: int) -> dict:
    s1, d1, s2, d2 = POSITION_DEGREE_CLASSES[k]
    p1, p2 = POSITION_DEGREE_PINS
    return {
        "name": f"position_degree_{k}",
        "title": f"Position degree of pins {p1} and {p2}, class {k} "
                 f"(pin {p1}: {s1:g}° → {s1 + 18 * d1:g}°, pin {p2}: {s2:g}° → {s2 + 18 * d2:g}°)",
        "source": f"thesis §3.3.3, Table 3-7 class {k}, Fig. 3-26 and {27 + 2 * (k - 1)}–{28 + 2 * (k - 1)}",
        "base": {"modification": MODIFIED},
        "axis": [
            {"name": "angle step", "count": 19, "set": [
                {"parameter": "Re_theta_deg", "pins": [p1], "start": s1, "step": d1},
                {"parameter": "Re_theta_deg", "pins": [p2], "start": s2, "step": d2},
            ]},
            {"name": "position-degree radius", "parameter": "Re", "pins": [p1, p2],
             "start": 0.0, "stop": 0.005, "step": 0.001},
        ],
    }


THESIS_DEFINITIONS: dict[str, dict] = {
    d["name"]: d
    for d in (
        _one_axis("pin_radius", "Actual pin radius, all pins (no modification)",
                  "thesis §3.3.1, Table 3-5, Fig. 3-22 and 3-23", UNMODIFIED, "pin_radius", 3.0, 2.95, -0.001),
        _one_axis("pin_circle_radius", "Actual radial position of every pin centre (no modification)",
                  "thesis §3.3.2, Table 3-6, Fig. 3-24 and 3-25", UNMODIFIED, "pin_circle_radius",
                  30.0, 30.05, 0.001),
        *(_position_degree(k) for k in POSITION_DEGREE_CLASSES),
        _one_axis("profile_eccentricity", "Profile-form error as generating eccentricity e + D_A",
                  "thesis §3.3.4, Table 3-8, Fig. 3-35 to 3-38", MODIFIED, "profile_eccentricity",
                  1.09, 1.11, 0.001),
        _one_axis("pitch_error", "Max cumulative pitch error Fp",
                  "thesis §3.3.5, Table 3-9, Fig. 3-39 to 3-42", MODIFIED, "Fp", -0.02, 0.02, 0.001),
        _one_axis("crank_eccentricity", "Actual crank eccentricity e + A_A",
                  "thesis §3.3.6, Table 3-10, Fig. 3-43 to 3-46", MODIFIED, "crank_eccentricity",
                  1.09, 1.11, 0.001),
    )
}


#: what the thesis says about each sweep (§3.3, paraphrased), shown next to the figures
THESIS_STATEMENTS = {
    "pin_radius": "Smaller pins give larger KE and backlash; equal radius steps have nearly equal effects.",
    "pin_circle_radius": "Pins farther out give larger KE and backlash; equal steps have nearly equal effects.",
    **{f"position_degree_{k}": "The two variables of the position degree cannot be separated, so no "
                               "sensitivity is given; the objective is shown over both." for k in range(1, 5)},
    "profile_eccentricity": "The smaller the eccentricity, the larger each small error's effect; making it "
                            "larger lowers max KE. Backlash is symmetric about the nominal and drops either way.",
    "pitch_error": "The larger |Fp|, the larger KE and backlash, with nearly equal effects per step.",
    "crank_eccentricity": "The larger the actual eccentricity, the larger KE and its sensitivity; backlash "
                          "drops whether it increases or decreases (roughly symmetric about the nominal).",
}


def thesis_sweep(name: str) -> SweepSpec:
    """The built-in sweep ``name`` (see :data:`THESIS_DEFINITIONS`)."""
    if name not in THESIS_DEFINITIONS:
        raise KeyError(f"unknown thesis sweep {name!r} (known: {', '.join(THESIS_DEFINITIONS)})")
    return parse_sweep(THESIS_DEFINITIONS[name], f"<thesis sweep {name}>")


def thesis_sweeps() -> list[SweepSpec]:
    """Every sweep of thesis §3.3, in the order of the thesis."""
    return [thesis_sweep(n) for n in THESIS_DEFINITIONS]
