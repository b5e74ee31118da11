"""What ``cyclo analyze`` says of a case's loaded analysis (engine/loaded.py, docs/loaded.md): the
``--json`` ``"loaded"`` object, the summary lines, and the hysteresis / pin-force / LM and K panels."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..support.jsonable import json_ready, list_with_nulls


def loaded_record(a, hysteresis: dict) -> dict:
    """The ``"loaded"`` object: settings, ``per_angle`` lists over the grid, ``summary``, ``hysteresis``."""
    s = a.spec
    forces = a.curves.force[:, 3]  # +T_r: (m, N, np)
    return json_ready({
        "settings": {"rated_torque_Nm": s.rated_torque_Nm, "test_torque_fraction": s.test_torque_fraction,
                     "face_width_mm": s.face_width_mm, "contact_law": s.contact_law,
                     "pin": {"E_MPa": s.pin.E_MPa, "nu": s.pin.nu}, "disk": {"E_MPa": s.disk.E_MPa, "nu": s.disk.nu}},
        "per_angle": {
            "input_deg": a.input_deg.tolist(),
            "lost_motion_arcmin": list_with_nulls(a.lost_motion_arcmin),
            "rigidity_Nm_per_arcmin": list_with_nulls(a.rigidity_Nm_per_arcmin),
            "rigidity_plus_Nm_per_arcmin": list_with_nulls(a.rigidity_plus_Nm_per_arcmin),
            "rigidity_minus_Nm_per_arcmin": list_with_nulls(a.rigidity_minus_Nm_per_arcmin),
            "windup_arcmin": list_with_nulls(a.windup_arcmin),
            "loaded_te_arcsec": list_with_nulls(a.loaded_te_arcsec),
            "max_contact_force_N": list_with_nulls(a.max_contact_force_N),
            "max_hertz_pressure_MPa": list_with_nulls(a.max_hertz_pressure_MPa),
            "n_loaded_pins": a.n_loaded_pins().tolist(),
            "preload_N": a.preload_N.tolist(),
            "pin_forces_N": [[list_with_nulls(forces[i, d]) for d in range(forces.shape[1])]
                             for i in range(forces.shape[0])],
        },
        "summary": a.summary(),
        "hysteresis": hysteresis,
    })


def summary_lines(a) -> list[str]:
    s = a.summary()
    spec = a.spec

    def f(v, fmt):
        return "n/a" if v is None or v != v else format(v, fmt)

    at = s["max_contact_force_at"] or {}
    pat = s["max_hertz_pressure_at"] or {}
    lines = [
        f"  loaded ({spec.contact_law}, T_r {spec.rated_torque_Nm:g} N·m, L {spec.face_width_mm:g} mm, frictionless):",
        f"    lost motion ±{spec.test_torque_fraction * 100:g} % : max {f(s['max_lost_motion_arcmin'], '.4f')} arcmin "
        f"({s['max_lost_motion_method']}), min {f(s['min_lost_motion_arcmin'], '.4f')}",
        f"    rigidity        : min {f(s['min_rigidity_Nm_per_arcmin'], '.3f')}, mean "
        f"{f(s['mean_rigidity_Nm_per_arcmin'], '.3f')} N·m/arcmin (50–100 % of T_r)",
        f"    max pin force   : {f(s['max_contact_force_N'], '.1f')} N (disk {at.get('disk')}, pin {at.get('pin')}, "
        f"{at.get('input_deg')} deg)",
        f"    max Hertz p0    : {f(s['max_hertz_pressure_MPa'], '.0f')} MPa (disk {pat.get('disk')}, pin {pat.get('pin')}, "
        f"{pat.get('input_deg')} deg)",
        f"    loaded pins     : min {s['min_loaded_pins']} at ±T_r; loaded TE p-p {f(s['loaded_te_p2p_arcsec'], '.3f')} arcsec",
        f"    preload         : {'YES, up to ' + format(s['preload_N'], '.1f') + ' N at ' + str(s['n_preloaded_angles']) + ' angles' if s['is_preloaded'] else 'no'}",
    ]
    if s["n_unsolved_angles"]:
        lines.append(f"    unsolved        : {s['n_unsolved_angles']} angles (output pins that cannot enter their holes)")
    return lines


def loaded_plot_path(plot: Path) -> Path:
    """Where ``--plot X.png`` puts the loaded panels: ``X-loaded.png`` beside it."""
    return plot.with_name(f"{plot.stem}-loaded{plot.suffix}")


def plot_loaded(results: dict, path) -> Path:
    """Per case: the hysteresis curve, the pin forces at +T_r over the crank angle, LM and K."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(results)
    fig, axes = plt.subplots(n, 3, figsize=(15, 4.2 * n), squeeze=False, constrained_layout=True)
    for row, (name, (a, hyst)) in enumerate(results.items()):
        ax_h, ax_f, ax_k = axes[row]
        ax_h.plot(np.asarray(hyst["rotation_arcsec"]) / 60.0, hyst["torque_Nm"], "-o", ms=2.5)
        ax_h.set_xlabel("output rotation, arcmin")
        ax_h.set_ylabel("output torque, N·m")
        ax_h.set_title(f"{name}: hysteresis at {hyst['input_deg']:g}° (frictionless)")
        ax_h.axhline(0, color="0.7", lw=0.6)
        f = a.curves.force[:, 3]
        for d in range(f.shape[1]):
            for j in range(f.shape[2]):
                ax_f.plot(a.input_deg, f[:, d, j], lw=0.9, ls="-" if d == 0 else "--",
                          label=f"d{d + 1} p{j + 1}" if f.shape[1] > 1 else f"pin {j + 1}")
        ax_f.set_xlabel("input crank angle, deg")
        ax_f.set_ylabel(f"pin force at +{a.spec.rated_torque_Nm:g} N·m, N")
        ax_f.legend(fontsize=6, ncol=4)
        s = a.summary()
        ax_k.plot(a.input_deg, a.lost_motion_arcmin, color="C0",
                  label=f"LM ±{a.spec.test_torque_fraction * 100:g} %, max {s['max_lost_motion_arcmin']:.3f}′")
        ax_k.set_xlabel("input crank angle, deg")
        ax_k.set_ylabel("lost motion, arcmin")
        ax2 = ax_k.twinx()
        ax2.plot(a.input_deg, a.rigidity_Nm_per_arcmin, color="C3",
                 label=f"K, min {s['min_rigidity_Nm_per_arcmin']:.2f} N·m/′")
        ax2.set_ylabel("torsional rigidity, N·m/arcmin")
        h1, l1 = ax_k.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax_k.legend(h1 + h2, l1 + l2, fontsize=7)
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


#: the loaded modes: name in words, results column, [loaded] limit key, the failing side
LOADED_MODES = (("lost motion", "max_lost_motion_arcmin", "lost_motion_arcmin", ">"),
                ("rigidity", "min_rigidity_Nm_per_arcmin", "min_rigidity_Nm_per_arcmin", "<"),
                ("Hertz pressure", "max_hertz_pressure_MPa", "allowable_hertz_MPa", ">"))


def loaded_limits(lake, results_run_id: str) -> dict:
    """The loaded limits recorded with an evaluate run (its ``[loaded]`` keys; {} without)."""
    loaded = lake.run_info(results_run_id)["parameters"].get("loaded") or {}
    return {key: loaded.get(key) for _, _, key, _ in LOADED_MODES}


def loaded_failure_modes(row: dict, limits: dict) -> list[str]:
    """The loaded modes a results row fails (the rule of queries/loaded_reliability.sql): an unsolved
    loaded angle fails every mode with a limit; else a value beyond its limit."""
    unsolved = (row.get("n_loaded_unsolved_angles") or 0) > 0 or row.get("max_lost_motion_arcmin") is None
    out = []
    for name, col, key, side in LOADED_MODES:
        limit, v = limits.get(key), row.get(col)
        if limit is None:
            continue
        if unsolved or (v > limit if side == ">" else v < limit):
            out.append(name)
    return out


def lake_summary_lines(row: dict, limits: dict) -> list[str]:
    """``cyclo show``'s lines of a results row's loaded summary (``cyclo evaluate`` with ``[loaded]``)."""
    def f(v, fmt=".2f"):
        return "—" if v is None or v != v else format(v, fmt)

    def lim(key, unit):
        return f" (limit {limits[key]:g}{unit})" if limits.get(key) is not None else ""

    fails = loaded_failure_modes(row, limits)
    verdict = ("FAIL: " + ", ".join(fails)) if fails else (
        "PASS" if any(v is not None for v in limits.values()) else "no loaded limits")
    preload = f"preloaded, {f(row['preload_N'], '.1f')} N at T = 0" if row.get("is_preloaded") else "no preload"
    unsolved = row.get("n_loaded_unsolved_angles") or 0
    return [f"  loaded ({row['loaded_maxima_method']}): {verdict}; max lost motion "
            f"{f(row['max_lost_motion_arcmin'])}′{lim('lost_motion_arcmin', '′')}, min rigidity "
            f"{f(row['min_rigidity_Nm_per_arcmin'], '.1f')} N·m/arcmin{lim('min_rigidity_Nm_per_arcmin', '')}, "
            f"max Hertz pressure {f(row['max_hertz_pressure_MPa'], '.0f')} MPa{lim('allowable_hertz_MPa', ' MPa')}, "
            f"max pin force {f(row['max_contact_force_N'], '.0f')} N, at least {row['min_loaded_pins']} pins loaded, "
            f"{preload}" + (f", {unsolved} unsolved angles" if unsolved else "")]


def loaded_report_section(lake, results_run: str, con=None) -> str:
    """The report page's "Under load" section of a results run with a loaded analysis (a Monte Carlo or a
    lot): per loaded mode the limit, failures / n, the rate with its 95 % Clopper–Pearson interval
    (queries/loaded_reliability.sql), and the extrema; "" for a run without one."""
    import html

    from ..lake.queries import run_query

    rows = run_query(lake, "loaded_reliability", {"run_id": results_run}, con=con)
    if rows.height == 0:
        return ""
    r = rows.row(0, named=True)
    n = r["n_samples"]

    def num(v, fmt=".4g"):
        return "—" if v is None or v != v else format(v, fmt)

    body = []
    for name, prefix, limit_key, unit in (("lost motion > limit", "lost_motion", "lost_motion_limit_arcmin", "arcmin"),
                                          ("rigidity < limit", "rigidity", "rigidity_limit_Nm_per_arcmin",
                                           "N·m/arcmin"),
                                          ("Hertz pressure > allowable", "hertz", "allowable_hertz_MPa", "MPa")):
        k = r[f"n_{prefix}_failures"]
        if k is None:
            cells = (f"{name}", "no limit", "—", "—")
        else:
            cells = (name, f"{num(r[limit_key], 'g')} {unit}", f"{k} / {n}",
                     f"{100 * r[f'{prefix}_failure_rate']:.4g} % [{100 * r[f'{prefix}_failure_rate_lower']:.3g} %, "
                     f"{100 * r[f'{prefix}_failure_rate_upper']:.3g} %]")
        body.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
    modes = ("<table><tr><th>mode</th><th>limit</th><th>failures / n</th><th>rate [95 % Clopper–Pearson]</th></tr>"
             + "".join(body) + "</table>")
    extrema = [("largest max lost motion (arcmin)", num(r["max_lost_motion_arcmin"])),
               ("mean max lost motion (arcmin)", num(r["mean_max_lost_motion_arcmin"])),
               ("smallest min rigidity (N·m/arcmin)", num(r["min_rigidity_Nm_per_arcmin"])),
               ("largest Hertz pressure p0 (MPa)", num(r["max_hertz_pressure_MPa"])),
               ("largest pin force (N)", num(r["max_contact_force_N"])),
               ("preloaded reducers", f"{r['n_preloaded']} / {n}"),
               ("reducers with an unsolved loaded angle (fail every mode)", f"{r['n_unsolved']} / {n}"),
               ("extrema over", r["loaded_maxima_method"])]
    table = "<table>" + "".join(f"<tr><th>{html.escape(a)}</th><td>{html.escape(str(b))}</td></tr>"
                                for a, b in extrema) + "</table>"
    given = lake.run_info(results_run)["parameters"].get("loaded") or {}
    setting = ", ".join(f"{label} {given[key]:g} {unit}" for key, label, unit in (
        ("rated_torque_Nm", "rated torque T_r", "N·m"), ("face_width_mm", "face width L", "mm")) if key in given)
    return ("<h2>Under load (docs/loaded.md)</h2><p>Quasi-static, frictionless analysis of the evaluation's "
            f"[loaded] section ({html.escape(setting)}): lost motion at ±{100 * given.get('test_torque_fraction', 0.03):g} % "
            "of T_r, rigidity between 50 % and 100 % of T_r, pin forces and Hertz pressure at ±T_r; the extrema "
            "are the loaded grid's. The failing reducers: "
            f"<code>cyclo query loaded_failing -p run_id={html.escape(results_run)}</code>.</p>"
            f'<div class="grid"><div>{modes}</div><div>{table}</div></div>')


def loaded_rates_record(lake, results_run: str) -> dict | None:
    """``cyclo evaluate --json``'s ``"loaded"``: the run's row of queries/loaded_reliability.sql (None without
    a loaded analysis)."""
    from ..lake.queries import run_query

    rows = run_query(lake, "loaded_reliability", {"run_id": results_run})
    return json_ready(rows.row(0, named=True)) if rows.height else None


def evaluate_lines(lake, results_run: str) -> list[str]:
    """``cyclo evaluate``'s lines of a run with ``[loaded]``: per loaded mode with a limit its failures of
    n and the 95 % Clopper–Pearson interval (queries/loaded_reliability.sql); [] without a loaded analysis."""
    from ..lake.queries import run_query

    rows = run_query(lake, "loaded_reliability", {"run_id": results_run})
    if rows.height == 0:
        return []
    r = rows.row(0, named=True)
    n = r["n_samples"]
    parts = []
    for name, prefix, limit_key, unit in (("lost motion", "lost_motion", "lost_motion_limit_arcmin", "′"),
                                          ("rigidity", "rigidity", "rigidity_limit_Nm_per_arcmin", " N·m/arcmin"),
                                          ("Hertz pressure", "hertz", "allowable_hertz_MPa", " MPa")):
        if r[f"n_{prefix}_failures"] is None:
            continue
        side = "<" if prefix == "rigidity" else ">"
        parts.append(f"{name} {side} {r[limit_key]:g}{unit}: {r[f'n_{prefix}_failures']} of {n} "
                     f"[{100 * r[f'{prefix}_failure_rate_lower']:.3g} %, {100 * r[f'{prefix}_failure_rate_upper']:.3g} %]")
    head = (f"  under load ({r['loaded_maxima_method']}): max lost motion up to {r['max_lost_motion_arcmin']:.3f}′, "
            f"min rigidity down to {r['min_rigidity_Nm_per_arcmin']:.2f} N·m/arcmin, max Hertz pressure up to "
            f"{r['max_hertz_pressure_MPa']:.0f} MPa, {r['n_preloaded']} preloaded, {r['n_unsolved']} unsolved")
    return [head] + ([f"  loaded failures (95 % Clopper–Pearson): {'; '.join(parts)}"] if parts else
                     ["  no loaded limits ([loaded] lost_motion_arcmin, min_rigidity_Nm_per_arcmin, allowable_hertz_MPa)"])
