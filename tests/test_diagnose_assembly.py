"""Quality-engineer views of assemblies: which disk, ring pin and output pin (hole) set max KE and
max backlash; per-disk, output-pin and hole parts in `cyclo show`; export-case of an assembly; the
size guards count disks, output pins and holes."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from engine.assembly import analyze_assembly
from engine.casefile import load_case, parse_case
from pipelines.jobs import guards
from pipelines.model.assembly_limits import limiting_output_pin, limits
from pipelines.cli import app
from pipelines.settings.config import load_config
from pipelines.views.diagnose import explain, part_deviations, summary_lines
from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
from pipelines.lake import Lake
from pipelines.views.reducer_story import case_of, story
from pipelines.jobs.sample import write_samples

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "data" / "examples" / "cases" / "two_disk_output_pins.json"
OUTPUT = ["assembly.disks=2", "assembly.nw=8", "assembly.Rw=18.0", "assembly.rw=3.0", "assembly.rh=4.11"]
GRID = np.arange(0.0, 361.0, 2.0)
runner = CliRunner()


def _with(raw: dict, key: str, disk: int, hole: int, delta: float) -> dict:
    c = copy.deepcopy(raw)
    c["output"]["errors"][key][disk - 1][hole - 1] += delta
    return c


def _output_at(raw: dict, i: int, end: str) -> float:
    a = analyze_assembly(parse_case(raw).assembly, GRID)
    return float((a.lag_arcsec if end == "lag" else a.lead_arcsec)[i])


@pytest.mark.parametrize("end", ["lag", "lead"])
def test_the_named_hole_is_the_one_that_moves_the_output_at_max_backlash(end):
    raw = json.loads(CASE.read_text())
    g = parse_case(raw).assembly
    a = analyze_assembly(g, GRID)
    lim = limits(g, a)
    e = lim["backlash"][end]
    i = int(np.flatnonzero(GRID == e["angle_deg"])[0])
    assert a.backlash_arcsec[i] == pytest.approx(a.max_backlash_arcsec)
    assert e["disk"] == int((a.contact_disk_lag if end == "lag" else a.contact_disk_lead)[i])
    before = _output_at(raw, i, end)
    # widening the named hole of the named disk frees the output at that end; another hole does not
    moved = _output_at(_with(raw, "A_rh", e["disk"], e["output_pin"], 0.0005), i, end)
    assert (moved < before) if end == "lag" else (moved > before)
    other = next(m for m in range(1, 9) if m not in (lim["backlash"]["lag"]["output_pin"],
                                                      lim["backlash"]["lead"]["output_pin"]))
    assert _output_at(_with(raw, "A_rh", e["disk"], other, 0.0005), i, end) == before
    # the other disk's holes do not set this end either
    assert _output_at(_with(raw, "A_rh", 3 - e["disk"], e["output_pin"], 0.0005), i, end) == before


def test_disk_2_sets_both_ends_of_the_example_max_backlash_and_shares_add_to_one():
    g = load_case(CASE).assembly
    lim = limits(g, analyze_assembly(g, np.arange(0.0, 361.0)))
    assert lim["backlash"]["lag"]["disk"] == lim["backlash"]["lead"]["disk"] == 2
    assert sum(lim["lag_share"]) == pytest.approx(1.0) and sum(lim["lead_share"]) == pytest.approx(1.0)
    assert lim["lag_share"][0] > 0.5  # disk 1 carries the lag at most angles (its D_A, Fp, A_A)
    ideal = parse_case({k: v for k, v in json.loads(CASE.read_text()).items() if k != "output"}).assembly
    lim_ideal = limits(ideal, analyze_assembly(ideal, np.arange(0.0, 361.0)))
    assert lim_ideal["backlash"]["lag"]["output_pin"] is None and lim_ideal["backlash"]["lag"]["ring_pin"]
    assert limiting_output_pin(ideal, 0, 0.0, 0.0, "lag") == 0


@pytest.fixture(scope="module")
def assembly_run(tmp_path_factory):
    lake = Lake(tmp_path_factory.mktemp("asm") / "lake")
    c = load_config(assignments=["sampling.samples=40", "sampling.step_deg=10.0", *OUTPUT,
                                 "modification.dRp=0.01", "modification.dRrp=0.03"])
    sample = write_samples(lake, c)["run_id"]
    ev = evaluate_run(lake, sample, EvaluationSettings(step_deg=10.0, ke_limit_arcsec=60.0,
                                                      backlash_limit_arcsec=1000.0, maxima="refined"))["run_id"]
    return lake, sample, ev


def test_part_deviations_list_every_disk_output_pin_and_hole(assembly_run):
    lake, sample, _ = assembly_run
    devs = part_deviations(lake, sample, [3])
    counts = devs.group_by("error").len().sort("error")
    n = dict(zip(counts["error"], counts["len"]))
    assert n["A_Rrp"] == n["A_Rp"] == n["Re"] == 11  # the shared pin ring, once
    assert n["D_A"] == n["Fp"] == n["A_A"] == n["crank_phase_error_rad"] == 2  # per disk
    assert n["A_Rw"] == n["A_Tw"] == n["A_rw"] == 8 and n["A_Rh"] == n["A_Th"] == n["A_rh"] == 16
    assert set(devs.filter(devs["error"] == "A_rh")["disk"]) == {1, 2}
    # the deviations are the sample's own draws: disk 2's A_A read back from its crank eccentricity
    row = lake.read("samples", sample).filter(sample_index=3).row(0, named=True)
    a_a2 = devs.filter((devs["error"] == "A_A") & (devs["disk"] == 2))["deviation_um"][0]
    assert a_a2 == pytest.approx((row["disk_crank_eccentricity_mm"][1] - 1.1) * 1e3, abs=1e-9)
    zone = devs.filter(devs["error"] == "crank_phase_error_rad")["zone_half_um"][0]
    assert zone == pytest.approx(0.0017 * 1.1 * 1e3 / 2)  # the phase zone as an arc at the eccentric


def test_explain_names_the_disk_and_output_pin_of_each_failing_assembly(assembly_run):
    lake, sample, ev = assembly_run
    items = explain(lake, ev)
    failing = [i for i in items if i["verdict"] == "FAIL"]
    assert failing, "the limits should fail some of the 40 assemblies"
    first = failing[0]
    lim = first["limits"]
    assert lim["backlash"]["lag"]["disk"] in (1, 2) and 1 <= lim["backlash"]["lag"]["output_pin"] <= 8
    lines = summary_lines(items, 40, ev)
    assert any("set by: backlash at" in ln and "output pin" in ln for ln in lines)


def test_show_and_export_case_of_an_assembly(assembly_run, tmp_path):
    lake, sample, ev = assembly_run
    s = story(lake, f"{sample}:5")
    assert s["assembly"]["disks"] == 2 and s["assembly"]["nw"] == 8
    result = lake.read("results", ev).filter(sample_index=5).row(0, named=True)
    assert result["maxima_method"] == s["maxima_method"] == "refined"  # the evaluation's default
    for key in ("max_ke_arcsec", "max_backlash_arcsec"):  # recomputed as the evaluation obtained them
        assert float(s["refined"][key][0]) == pytest.approx(result[key], abs=1e-9)
    grid = s["analysis"]  # the curves' grid maxima lie below the suprema
    assert grid.max_ke_arcsec <= result["max_ke_arcsec"] + 1e-9
    assert grid.max_backlash_arcsec <= result["max_backlash_arcsec"] + 1e-9
    out = runner.invoke(app, ["show", f"{sample}:5", "--lake", str(lake.root), "--all"])
    assert out.exit_code == 0, out.output
    assert "assembly of 2 disks, 8 output pins; set by: backlash at" in out.output
    assert "disk 2 hole 8 radius − rh" in out.output
    case, diff = case_of(lake, f"{sample}:5")
    assert diff < 1e-9 and case["design"]["disks"] == 2 and len(case["errors"]["disk"]) == 2
    path = tmp_path / "c.json"
    path.write_text(json.dumps(case))
    a = analyze_assembly(load_case(path).assembly, np.arange(0.0, 361.0, 10.0))
    assert a.max_ke_arcsec == pytest.approx(grid.max_ke_arcsec, abs=1e-9)


def test_guards_count_disks_output_pins_and_holes(tmp_path):
    one, two, pins = (guards.sample_row_bytes(10), guards.sample_row_bytes(10, 2),
                      guards.sample_row_bytes(10, 2, 8))
    assert one < two < pins < guards.sample_row_bytes(10, 3, 8) < guards.sample_row_bytes(10, 3, 12)
    assert guards.evaluate_need(100, 10, 361, 100, 1, disks=2, nw=8).memory_bytes > \
        guards.evaluate_need(100, 10, 361, 100, 1).memory_bytes
    assert guards.run_shape({"config": {"assembly": {"disks": 2, "nw": 8}}}) == {"disks": 2, "nw": 8}
    assert guards.run_shape({"config": {}}) == {"disks": 1, "nw": 0}
    for assignments, shape in (([], (1, 0)), (["assembly.disks=2"], (2, 0)), (OUTPUT, (2, 8)),
                               (["assembly.disks=3", *OUTPUT[1:]], (3, 8))):
        lake = Lake(tmp_path / f"lake{len(assignments)}{shape}")
        run = write_samples(lake, load_config(assignments=["sampling.samples=3000", *assignments]))["run_id"]
        written = sum(f.stat().st_size for f in (lake.root / "runs" / f"run_id={run}" / "samples").glob("*.parquet"))
        estimated = guards.sample_need(3000, 10, 65536, *shape).disk_bytes
        assert written <= estimated <= 1.6 * written, (shape, written, estimated)


def test_an_assembly_run_that_does_not_fit_is_refused_where_one_disk_fits(tmp_path, monkeypatch):
    n = 20000
    free = (guards.sample_need(n, 10, 65536).disk_bytes + guards.sample_need(n, 10, 65536, 2, 8).disk_bytes) // 2
    monkeypatch.setattr(guards, "free_disk_bytes", lambda path: free + guards.DISK_MARGIN_BYTES)
    lake = tmp_path / "lake"
    ok = runner.invoke(app, ["sample", "--samples", str(n), "--lake", str(lake), "--json"])
    assert ok.exit_code == 0, ok.output
    refused = runner.invoke(app, ["sample", "--samples", str(n), "--lake", str(lake), "--json",
                                  *sum((["--set", a] for a in OUTPUT), [])])
    assert refused.exit_code == 2
    assert "20,000 samples of 2 disks and 8 output pins need about" in refused.stderr


def test_evaluate_sizes_an_assembly_run_by_its_disks_and_output_pins(tmp_path, monkeypatch):
    """The memory an evaluation needs is that of its assemblies, named in the refusal (exit 2)."""
    lake = Lake(tmp_path / "lake")
    run = write_samples(lake, load_config(assignments=["sampling.samples=200", *OUTPUT]))["run_id"]
    need = guards.evaluate_need(200, 10, 361, 65536, 1, **guards.run_shape(lake.run_info(run)["parameters"]))
    assert need.memory_bytes > guards.evaluate_need(200, 10, 361, 65536, 1).memory_bytes
    monkeypatch.setattr(guards, "available_bytes", lambda: 1)
    out = runner.invoke(app, ["evaluate", run, "--lake", str(lake.root), "--threads", "1"])
    assert out.exit_code == 2 and "of 2 disks and 8 output pins" in out.output, out.output
