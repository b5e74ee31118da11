"""Which reducers fail and why: failing reducers of a results run and, for measured reducers, the
parts whose deviation lies outside its tolerance zone.

A measured reducer's parts are those of its ingest run's ``assemblies``; each part's deviations are
recomputed from the reducer's stored geometry (``samples``, the same numbers the engine analysed),
so CSV and AQDEF lots read alike:

=======  ============================================  =====================
part     deviation (µm)                                zone (±TZ/2 of)
=======  ============================================  =====================
pin      radius − Rrp                                  A_Rrp
ring     hole i: centre radius − Rp                    A_Rp
ring     hole i: tangential shift of the centre        Re (position degree)
disk     generating eccentricity − e (D_A)             D_A
disk     largest |cumulative pitch| at Rp − Rrp (Fp)   Fp
crank    eccentricity − e (A_A)                        A_A
=======  ============================================  =====================

A value outside ±TZ/2 (3σ of the thesis's draws, σ = TZ/6) is *outside its zone*; the causes of a
failing reducer are its parts outside their zones, largest |deviation| / (TZ/2) first.

An assembly (docs/assemblies.md) lists the shared pin ring as above and, per disk (``disk``
column), its D_A, Fp, A_A and eccentric phase error (as the arc e·ε at the eccentric, µm), then each
output pin's radial and tangential position and radius (− Rw, − rw) and each disk's holes (− Rw, − rh),
against the zones of ``[tolerances]`` and ``[assembly]``. Its explanation names which disk, ring pin
and output pin (hole) set the max KE and the max backlash (:mod:`pipelines.model.assembly_limits`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import polars as pl

from engine.geometry import nominal_pin_angles

from ..lake import Lake, LakeError
from ..lake.assembly_convert import is_assembly_table, table_to_assembly
from ..lake.layout import with_one_disk_columns
from ..lake.schema import GEOMETRY_COLUMNS
from ..lake.queries import run_query

#: a passing reducer above this fraction of a limit is "near the limit"
NEAR_FRACTION = 0.9

#: failing reducers of an assembly run whose limiting parts ``explain`` recomputes (the worst first)
LIMIT_DETAILS = 20

DEVIATION_SCHEMA = {"sample_index": pl.Int64, "serial": pl.String, "part_kind": pl.String,
                    "part_serial": pl.String, "position": pl.Int32, "disk": pl.Int32, "quantity": pl.String,
                    "error": pl.String,
                    "deviation_um": pl.Float64, "zone_half_um": pl.Float64, "zone_ratio": pl.Float64,
                    "is_outside_zone": pl.Boolean}


@dataclass(frozen=True)
class Nominal:
    """Nominal design and tolerance zones (mm) that deviations are measured against."""

    nc: int
    Rp: float
    Rrp: float
    e: float
    zones_mm: dict  # the zone of each error in its unit (rad for the eccentric phase error)
    output: object = None  # engine.assembly.OutputDesign of a recorded [assembly], else None
    form_zone_mm: float = 0.005  # [form] profile_pv_mm: the zone of a traced tooth's residual form p-p
    zones_source: str = "defaults"  # where the zones come from (the lot's config file, or the defaults)

    @classmethod
    def of_run(cls, lake: Lake, sample_run: str, results_run: str | None = None) -> "Nominal":
        """The design row of ``sample_run`` and the zones of its recorded ``[tolerances]`` and
        ``[assembly]`` (else defaults); or, when the evaluation ``results_run`` was asked to judge the lot
        against a recommendation (``cyclo evaluate --zones RUN``: its ``zones_run`` parameter), that
        optimize run's recommended zones."""
        from ..settings.config import load_config

        d = lake.read("designs", sample_run).row(0, named=True)
        recorded = lake.run_info(sample_run)["parameters"].get("config", {})
        base = {"tolerances": recorded.get("tolerances", {}), "form": recorded.get("form", {})}
        if recorded.get("assembly"):
            base["assembly"] = recorded["assembly"]
        config = load_config(None, {}, [], base=base)
        tol = config.tolerances
        zones = {k: getattr(tol, k) for k in tol.__dataclass_fields__}
        for k in zones:  # a Monte Carlo run's own zones win over the config's
            if d.get(f"tz_{k}_mm") is not None:
                zones[k] = d[f"tz_{k}_mm"]
        zones.update(config.assembly.zones())
        params = lake.run_info(sample_run)["parameters"]
        if d.get(f"tz_{next(iter(zones))}_mm") is not None:
            source = f"the zones of samples run {sample_run} ([tolerances] of its config)"
        else:
            source = params.get("zones_source") or "the config recorded with the ingest run (its source was not recorded)"
        zones_run = lake.run_info(results_run)["parameters"].get("zones_run") \
            if results_run and lake.has_run(results_run) else None
        if zones_run:
            zones.update(recommended_zones(lake, zones_run, d))
            source = f"the recommendation of optimize run {zones_run} (cyclo evaluate --zones)"
        return cls(d["nc"], d["Rp_mm"], d["Rrp_mm"], d["e_mm"], zones,
                   config.assembly.output() if recorded.get("assembly") else None, config.form.profile_pv_mm, source)


class ZonesError(LakeError):
    """``--zones RUN`` names no recommendation that can judge this lot."""


def recommended_zones(lake: Lake, optimize_run: str, design_row: dict | None = None) -> dict[str, float]:
    """The zones (full widths, mm; rad for the eccentric phase) an optimize run recommends, for
    ``cyclo evaluate --zones RUN``. :class:`ZonesError` for a run that is no optimize run, found
    nothing feasible, or was made for another design than ``design_row``'s (nc, Rp, Rrp, e)."""
    if not lake.has_run(optimize_run):
        raise ZonesError(f"--zones {optimize_run!r}: no committed run of that id in the lake at {lake.root}")
    kind = lake.run_info(optimize_run)["kind"]
    if kind != "optimize":
        raise ZonesError(f"--zones {optimize_run!r}: is a {kind!r} run, not an optimize run (whose recommendation "
                         "judges the parts)")
    from ..jobs.optimize.runner import load_run

    config, _, result = load_run(lake, optimize_run)
    if result.get("objective_mm") is None:
        raise ZonesError(f"--zones {optimize_run!r}: that optimisation found no feasible point: it recommends no zones")
    if design_row is not None:
        mine = (design_row["nc"], design_row["Rp_mm"], design_row["Rrp_mm"], design_row["e_mm"])
        theirs = (config.design.nc, config.design.Rp, config.design.Rrp, config.design.e)
        if any(abs(a - b) > 1e-12 for a, b in zip(mine, theirs)):
            raise ZonesError(f"--zones {optimize_run!r}: recommends zones for the design nc={theirs[0]} Rp={theirs[1]:g} "
                             f"Rrp={theirs[2]:g} e={theirs[3]:g} mm; this lot is nc={mine[0]} Rp={mine[1]:g} "
                             f"Rrp={mine[2]:g} e={mine[3]:g} mm")
    return {k: float(v) for k, v in config.reducer.zones_of(result).items() if v is not None}


def _assembly_rows(row: pl.DataFrame, parts: dict, nom: Nominal) -> list[tuple]:
    """(part_kind, part_serial, position, disk, quantity, error, deviation_um) of one assembly's own parts."""
    from engine.geometry import Design

    from ..model.assembly_errors import errors_from_assembly

    g = table_to_assembly(row.to_arrow())
    e = errors_from_assembly(g, Design(nom.nc, nom.Rp, nom.Rrp, nom.e), nom.output)
    teeth = g.tooth_angle_rad[0] * (nom.Rp - nom.Rrp) * 1e3  # (N, nc) cumulative pitch, µm
    rows = []
    for d in range(g.disks):
        disk, crank = parts.get(("disk", d + 1)), parts.get(("crank", d + 1))
        if d == 0:
            disk, crank = disk or parts.get(("disk", None)), crank or parts.get(("crank", None))
        k = int(np.argmax(np.abs(teeth[d])))
        rows += [("disk", disk, None, d + 1, f"disk {d + 1}: profile eccentricity − e (D_A)", "D_A", e["D_A"][0, d] * 1e3),
                 ("disk", disk, None, d + 1, f"disk {d + 1}: cumulative pitch (tooth {k + 1})", "Fp", float(teeth[d, k])),
                 ("crank", crank, None, d + 1, f"disk {d + 1}: eccentricity − e (A_A)", "A_A", e["A_A"][0, d] * 1e3),
                 ("crank", crank, None, d + 1, f"disk {d + 1}: eccentric phase error × e",
                  "crank_phase_error_rad", e["crank_phase_error_rad"][0, d] * nom.e * 1e3)]
    if g.has_output:
        flange = parts.get(("flange", None))
        for m in range(g.nw):
            pin = parts.get(("output_pin", m + 1)) or flange
            rows += [("output_pin", pin, m + 1, None, f"output pin {m + 1} radial position − Rw", "A_Rw", e["A_Rw"][0, m] * 1e3),
                     ("output_pin", pin, m + 1, None, f"output pin {m + 1} tangential shift", "A_Tw", e["A_Tw"][0, m] * 1e3),
                     ("output_pin", pin, m + 1, None, f"output pin {m + 1} radius − rw", "A_rw", e["A_rw"][0, m] * 1e3)]
        for d in range(g.disks):
            disk = parts.get(("disk", d + 1)) or (parts.get(("disk", None)) if d == 0 else None)
            for m in range(g.nw):
                rows += [("hole", disk, m + 1, d + 1, f"disk {d + 1} hole {m + 1} radial position − Rw", "A_Rh",
                          e["A_Rh"][0, d, m] * 1e3),
                         ("hole", disk, m + 1, d + 1, f"disk {d + 1} hole {m + 1} tangential shift", "A_Th",
                          e["A_Th"][0, d, m] * 1e3),
                         ("hole", disk, m + 1, d + 1, f"disk {d + 1} hole {m + 1} radius − rh", "A_rh",
                          e["A_rh"][0, d, m] * 1e3)]
    return rows


def _zone_half_um(nom: Nominal, error: str) -> float:
    """Half the zone of ``error`` in µm (the eccentric phase error's as the arc e·TZ/2 at the eccentric)."""
    zone = nom.zones_mm.get(error, math.nan)
    return zone * (nom.e if error == "crank_phase_error_rad" else 1.0) * 1e3 / 2


def _rows_of(sample: dict, parts: dict, nom: Nominal) -> list[tuple]:
    """(part_kind, part_serial, position, quantity, error, deviation_um) of one reducer."""
    psi = nominal_pin_angles(nom.nc + 1)
    x, y = np.asarray(sample["pin_x_mm"]), np.asarray(sample["pin_y_mm"])
    radial = (np.hypot(x, y) - nom.Rp) * 1e3
    tangential = (-x * np.sin(psi) + y * np.cos(psi)) * 1e3
    radius = (np.asarray(sample["pin_radius_mm"]) - nom.Rrp) * 1e3
    ring, disk, crank = parts.get(("ring", None)), parts.get(("disk", None)), parts.get(("crank", None))
    rows = []
    for i in range(nom.nc + 1):
        rows.append(("pin", parts.get(("pin", i + 1)), i + 1, "radius − Rrp", "A_Rrp", radius[i]))
        rows.append(("ring", ring, i + 1, f"hole {i + 1} radius − Rp", "A_Rp", radial[i]))
        rows.append(("ring", ring, i + 1, f"hole {i + 1} tangential shift", "Re", tangential[i]))
    teeth = np.asarray(sample["tooth_angle_rad"]) * (nom.Rp - nom.Rrp) * 1e3
    k = int(np.argmax(np.abs(teeth))) if teeth.size else 0
    rows.append(("disk", disk, None, "profile eccentricity − e (D_A)", "D_A", (sample[GEOMETRY_COLUMNS["profile_eg_mm"]] - nom.e) * 1e3))
    rows.append(("disk", disk, None, f"cumulative pitch (tooth {k + 1})", "Fp", float(teeth[k]) if teeth.size else 0.0))
    rows.append(("crank", crank, None, "eccentricity − e (A_A)", "A_A", (sample["crank_eccentricity_mm"] - nom.e) * 1e3))
    return rows


def form_rows(lake: Lake, results_run: str, sample_run: str, sample_indices, nom: Nominal) -> list[tuple]:
    """Rows of :data:`DEVIATION_SCHEMA` for each traced disk's residual form, evaluated by ``results_run``.

    One row per traced disk: the largest per-tooth peak-to-valley residual after registration
    (``disk_form_deviations``) against the whole form zone ``[form] profile_pv_mm`` (a p-p fills the
    zone's full width, so ``zone_half_um`` holds the full width here and ``zone_ratio`` = p-p / zone).
    """
    if results_run is None or not lake.has_run(results_run) or not lake.count("disk_form_deviations", results_run):
        return []
    form = lake.read("disk_form_deviations", results_run, columns=["disk_serial", "tooth", "form_pv_mm"])
    worst = (form.sort(["form_pv_mm", "tooth"], descending=[True, False])
             .group_by("disk_serial", maintain_order=True).first())
    by_disk = {r["disk_serial"]: r for r in worst.iter_rows(named=True)}
    disks = lake.read("assemblies", sample_run, columns=["sample_index", "serial", "part_kind", "part_serial", "position"]) \
        .filter((pl.col("part_kind") == "disk") & pl.col("part_serial").is_in(list(by_disk)))
    if sample_indices is not None:
        disks = disks.filter(pl.col("sample_index").is_in(list(sample_indices)))
    zone_um = nom.form_zone_mm * 1e3
    rows = []
    for d in disks.iter_rows(named=True):
        w = by_disk[d["part_serial"]]
        pv_um = float(w["form_pv_mm"]) * 1e3
        which = f"disk {d['position']}: " if d["position"] is not None else ""
        ratio = pv_um / zone_um
        rows.append((d["sample_index"], d["serial"], "disk", d["part_serial"], None, d["position"],
                     f"{which}profile form p-p (tooth {w['tooth']}, after registration)", "form", pv_um, zone_um,
                     ratio, ratio > 1.0))
    return rows


def part_deviations(lake: Lake, sample_run: str, sample_indices: list[int] | None = None,
                    results_run: str | None = None) -> pl.DataFrame:
    """Every part deviation of the reducers ``sample_indices`` (None: all) of ``sample_run``.

    Columns: :data:`DEVIATION_SCHEMA`. ``part_serial`` is null for Monte Carlo samples (no parts).
    With ``results_run``, each traced disk's residual form as that evaluation registered it
    (:func:`form_rows`) is one more deviation, so waviness can be the cause of a failure.
    """
    nom = Nominal.of_run(lake, sample_run, results_run)
    samples = lake.read("samples", sample_run)
    if sample_indices is not None:
        samples = samples.filter(pl.col("sample_index").is_in(list(sample_indices)))
    assembly = is_assembly_table(samples.to_arrow())
    samples = with_one_disk_columns(samples)  # disk 1's scalar columns
    every = None
    if assembly:  # the assembly's list columns too
        every = lake.read("samples", sample_run).filter(pl.col("sample_index").is_in(samples["sample_index"].to_list()))
        every = samples.select("sample_index").join(every, on="sample_index", how="left")
    parts_of = lake.read("assemblies", sample_run, columns=["sample_index", "part_kind", "part_serial", "position"]) \
        .iter_rows(named=True) if lake.count("assemblies", sample_run) else ()  # the lot's part serials, if any
    by_reducer: dict = {}
    for a in parts_of:
        by_reducer.setdefault(a["sample_index"], {})[(a["part_kind"], a["position"])] = a["part_serial"]
    out = []
    for i, s in enumerate(samples.iter_rows(named=True)):
        parts = by_reducer.get(s["sample_index"], {})
        rows = [(kind, serial, position, None, quantity, error, dev)
                for kind, serial, position, quantity, error, dev in _rows_of(s, parts, nom)]
        if assembly:  # the shared pin ring, then each disk's and the output's own parts
            rows = [r for r in rows if r[0] in ("pin", "ring")] + _assembly_rows(every.slice(i, 1), parts, nom)
        for kind, serial, position, disk, quantity, error, dev in rows:
            half = _zone_half_um(nom, error)
            ratio = abs(dev) / half if half > 0 else math.inf
            out.append((s["sample_index"], s["serial"], kind, serial, position, disk, quantity, error, float(dev), half,
                        ratio, ratio > 1.0))
    out += form_rows(lake, results_run, sample_run, sample_indices, nom)
    return pl.DataFrame(out, schema=DEVIATION_SCHEMA, orient="row")


def failing_reducers(lake: Lake, results_run: str, near: float = NEAR_FRACTION) -> pl.DataFrame:
    """Failing and near-limit reducers of ``results_run``, worst first (``queries/failing.sql``)."""
    return run_query(lake, "failing", {"run_id": results_run, "near": near})


def explain(lake: Lake, results_run: str, near: float = NEAR_FRACTION, causes: int = 3) -> list[dict]:
    """Each failing or near-limit reducer with its parts outside their zones (the causes).

    Returns dicts: the ``failing`` query's columns plus ``causes`` (up to ``causes`` parts outside
    their zones, largest zone ratio first, each a dict of :data:`DEVIATION_SCHEMA`), ``n_outside``
    (all such parts) and ``largest`` (the part nearest its zone's edge, when none is outside).
    """
    failing = failing_reducers(lake, results_run, near)
    if failing.height == 0:
        return []
    sample_run = failing["sample_run_id"][0]
    devs = part_deviations(lake, sample_run, failing["sample_index"].to_list(), results_run=results_run)
    limits = assembly_limits(lake, results_run, sample_run, failing["sample_index"].head(LIMIT_DETAILS).to_list())
    out = []
    for row in failing.iter_rows(named=True):
        mine = devs.filter(pl.col("sample_index") == row["sample_index"]).sort("zone_ratio", descending=True)
        outside = mine.filter(pl.col("is_outside_zone"))
        out.append({**row, "causes": outside.head(causes).to_dicts(), "n_outside": outside.height,
                    "largest": mine.head(1).to_dicts()[0] if mine.height and outside.height == 0 else None,
                    **({"limits": limits[row["sample_index"]]} if row["sample_index"] in limits else {})})
    return out


def assembly_limits(lake: Lake, results_run: str, sample_run: str, indices: list[int]) -> dict[int, dict | None]:
    """Which disk, ring pin and output pin set max KE / max backlash of the assemblies ``indices``, on
    the grid and solver of their results (:func:`pipelines.model.assembly_limits.limits`); {} for one disk."""
    if not indices:
        return {}
    samples = lake.read("samples", sample_run).filter(pl.col("sample_index").is_in(indices)).sort("sample_index")
    table = samples.to_arrow()
    if not is_assembly_table(table):
        return {}
    from engine.analysis import input_grid_deg
    from engine.assembly import analyze_assembly

    from ..model.assembly_limits import limits
    from ..jobs.sensitivity.assembly import take

    results = lake.read("results", results_run).filter(pl.col("sample_index").is_in(indices))
    grids = {r["sample_index"]: r for r in results.iter_rows(named=True)}
    g = table_to_assembly(table)
    out = {}
    for i, index in enumerate(samples["sample_index"].to_list()):
        r = grids[index]
        one = take(g, slice(i, i + 1))
        grid = input_grid_deg(r["start_deg"], r["stop_deg"], r["step_deg"])
        out[index] = limits(one, analyze_assembly(one, grid, r["solver"]))
    return out


def decimals_apart(value: float, zone: float, at_least: int = 1, at_most: int = 6) -> int:
    """Decimals that show |value| and zone apart (+0.7504 outside ±0.75 is not printed '+0.75 ±0.75')."""
    d = at_least
    # a deviation equal to the zone but for float noise (µm from mm, −4.000000000001 against ±4) is a tie
    # printed as one, not with 6 decimals
    tie = abs(abs(value) - zone) <= 1e-9 * max(1.0, abs(zone))
    while d < at_most and not tie and round(abs(value), d) == round(zone, d):
        d += 1
    return d


def cause_text(part: dict) -> str:
    """'pin P-C0007 (hole 7) radius − Rrp +15.0 µm, zone ±1.25 µm' — a part deviation in words."""
    where = f" (hole {part['position']})" if part["part_kind"] == "pin" else ""
    # a Monte Carlo sample has no parts: its sampled value, named by the feature alone ("pin (hole 7) radius")
    serial = f" {part['part_serial']}" if part["part_serial"] else ""
    if part["error"] == "form":  # a p-p against the whole zone (ISO 1101 profile of a line)
        return (f"{part['part_kind']}{serial} {part['quantity']} {part['deviation_um']:.1f} µm, "
                f"form zone {part['zone_half_um']:.1f} µm")
    d = decimals_apart(part["deviation_um"], part["zone_half_um"])
    z = max(2, d)
    return (f"{part['part_kind']}{serial}{where} {part['quantity']} {part['deviation_um']:+.{d}f} µm, "
            f"zone ±{part['zone_half_um']:.{z}f} µm")


def causes_text(item: dict) -> str:
    """The causes of one explained reducer in words ('' for a Monte Carlo sample without parts)."""
    if item["causes"]:
        more = item["n_outside"] - len(item["causes"])
        return "; ".join(cause_text(c) for c in item["causes"]) + (f"; and {more} more outside" if more > 0 else "")
    if item["largest"] is not None:
        return "no part outside its zone; nearest: " + cause_text(item["largest"])
    return ""


def _num(v, fmt: str = ".1f") -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def with_article(word: str) -> str:
    """'an evaluate', 'a sample', "an 'ingest'" (by the first letter of the word, quotes skipped)."""
    return ("an " if str(word).lstrip("'\"").lower()[:1] in tuple("aeiou") else "a ") + str(word)


def plural(n: int, word: str, many: str | None = None) -> str:
    """'1 reducer', '2 reducers' (``many``: an irregular plural)."""
    return f"{n} {word if n == 1 else (many or word + 's')}"


def interference_text(row: dict) -> str:
    """'interfering at 60 of 73 angles of the 5° grid', or where the count came from for refined maxima."""
    if not row.get("is_interfering"):
        return "no interference"
    n = int(row["n_interfering_angles"] or 0)
    method = row.get("maxima_method") or "grid"
    step = row.get("step_deg")
    if method == "refined" or step is None:
        return f"interfering (at {plural(n, 'angle')} of the refinement's screening grid)"
    from engine.analysis import input_angle_count

    total = input_angle_count(row["start_deg"], row["stop_deg"], step)
    return f"interfering at {n} of {plural(total, 'angle')} of the {step:g}° grid"


def summary_lines(items: list[dict], n_reducers: int, run_id: str = "RUN", shown: int = 10,
                  near_shown: int = 3) -> list[str]:
    """evaluate's closing lines: the verdict, each failing reducer with its causes, the nearest to a limit."""
    failing = [i for i in items if i["verdict"] == "FAIL"]
    near = [i for i in items if i["verdict"] != "FAIL"]
    lines = [f"verdict: {'FAIL' if failing else 'PASS'}: {len(failing)} of {plural(n_reducers, 'reducer')} fail"
             + (f", {len(near)} within {100 * NEAR_FRACTION:.0f} % of a limit" if near else "")]
    for item in failing[:shown] + near[:near_shown]:
        name = item["serial"] or f"sample {item['sample_index']}"
        modes = item["failure_modes"] or "near a limit"
        interference = interference_text(item)
        lines.append(f"  {item['verdict']:4} {name}: {modes}; max KE {_num(item['max_ke_arcsec'])}″, "
                     f"max backlash {_num(item['max_backlash_arcsec'])}″, {interference}, "
                     f"min clearance {_num(1e3 * item['min_clearance_mm'])} µm")
        if item["verdict"] == "FAIL" and causes_text(item):
            lines.append(f"       cause: {causes_text(item)}" if item["causes"] else f"       {causes_text(item)}")
        if "limits" in item:
            from ..model.assembly_limits import limits_text

            lines.append(f"       set by: {limits_text(item['limits'])}")
    hidden = max(0, len(failing) - shown) + max(0, len(near) - near_shown)
    if hidden:
        lines.append(f"  and {hidden} more: cyclo query failing -p run_id={run_id}")
    return lines
