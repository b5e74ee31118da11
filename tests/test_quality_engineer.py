"""The quality engineer's path: a lot with three planted faults, ingested with a lot name; cyclo's own
output (evaluate's summary, the lots and runs queries, the report, `cyclo show`) names each failing
reducer and the part that causes it."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fault_lot import BIG_PIN_REDUCER, PITCH_DISK, PITCH_REDUCER, SMALL_PINS_REDUCER, make_fault_lot
from pipelines.cli import app
from pipelines.lake import Lake

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"
LOT = "C-2024-12"


def cli(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    """(lake path, ingest run, results run, evaluate's text output, planted causes)."""
    root = tmp_path_factory.mktemp("qe")
    causes = make_fault_lot(root / "lot-c")
    lake = root / "lake"
    r = cli("ingest", root / "lot-c", "-c", root / "lot-c" / "cyclo.toml", "--lake", lake, "--lot", LOT, "--json")
    assert r.exit_code == 0, r.output
    ingest = json.loads(r.stdout)["run_id"]
    r = cli("evaluate", ingest, "--lake", lake, "--run-id", "eval-c")
    assert r.exit_code == 0, r.output
    return lake, ingest, "eval-c", r.stdout, causes


def test_fault_lot_plants_the_three_faults(tmp_path):
    causes = make_fault_lot(tmp_path / "lot")
    pins = (tmp_path / "lot" / "pins.csv").read_text()
    original = (EXAMPLES / "csv" / "pins.csv").read_text()
    assert pins != original and causes[PITCH_REDUCER] == PITCH_DISK
    assert f"{PITCH_DISK}," in (tmp_path / "lot" / "disks.csv").read_text()


def test_lot_name_is_stored_on_the_ingest_run_and_its_lots_table(faulty):
    lake_path, ingest, _, _, _ = faulty
    lake = Lake(lake_path)
    assert lake.run_info(ingest)["parameters"]["lot"] == LOT
    assert lake.read("lots", ingest)["lot"].to_list() == [LOT]


def test_lot_defaults_to_the_folder_name(tmp_path):
    r = cli("ingest", EXAMPLES / "aqdef", "-c", EXAMPLES / "aqdef" / "cyclo.toml", "--lake", tmp_path / "lake",
            "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["lot"] == "aqdef"


def test_lot_from_the_ingest_section_of_the_config(tmp_path):
    cfg = tmp_path / "cyclo.toml"
    cfg.write_text((EXAMPLES / "aqdef" / "cyclo.toml").read_text() + '\n[ingest]\nlot = "B-from-config"\n')
    r = cli("ingest", EXAMPLES / "aqdef", "-c", cfg, "--check", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["lot"] == "B-from-config"


def test_evaluate_names_each_failing_reducer_and_its_cause(faulty):
    _, _, _, out, causes = faulty
    assert "verdict: FAIL: 3 of 20 reducers fail" in out
    lines = out.splitlines()
    for reducer in (BIG_PIN_REDUCER, PITCH_REDUCER, SMALL_PINS_REDUCER):
        i = next(k for k, line in enumerate(lines) if line.strip().startswith(f"FAIL {reducer}:"))
        cause = lines[i + 1]
        assert cause.strip().startswith("cause:"), cause
        first = cause.split(":", 1)[1].split(";")[0]
        if reducer == BIG_PIN_REDUCER:
            assert f"pin {causes[reducer]} (hole 7)" in first and "+29.5 µm" in first
            assert "interference" in lines[i]
        elif reducer == PITCH_REDUCER:
            assert f"disk {PITCH_DISK} cumulative pitch" in first and "+80.0 µm" in first
        else:
            assert first.strip().startswith("pin P-") and "-10." in first and "and 8 more outside" in cause
            assert "backlash" in lines[i]


def test_evaluate_json_lists_the_failing_reducers_with_causes(faulty):
    lake, ingest, _, _, causes = faulty
    r = cli("evaluate", ingest, "--lake", lake, "--run-id", "eval-c-json", "--json")
    assert r.exit_code == 0, r.output
    failing = [f for f in json.loads(r.stdout)["failing"] if f["verdict"] == "FAIL"]
    assert {f["serial"] for f in failing} == {BIG_PIN_REDUCER, PITCH_REDUCER, SMALL_PINS_REDUCER}
    big = next(f for f in failing if f["serial"] == BIG_PIN_REDUCER)
    assert big["causes"][0]["part_serial"] == causes[BIG_PIN_REDUCER] and big["is_interfering"]
    assert big["max_ke_arcsec"] is None and big["min_clearance_mm"] < 0


def test_query_lots_counts_failures_per_mode_with_intervals(faulty):
    lake, ingest, _, _, _ = faulty
    r = cli("query", "lots", "--lake", lake, "-f", "json")
    assert r.exit_code == 0, r.output
    (row,) = [x for x in json.loads(r.stdout) if x["ingest_run_id"] == ingest]
    assert row["lot"] == LOT and row["n_reducers"] == 20 and row["n_interfering"] == 2
    assert row["n_failures"] == 3 and row["n_backlash_failures"] == 3
    worst = row["worst_reducers"].split()  # interfering first (every angle, then some), then by limit ratio
    assert worst == [BIG_PIN_REDUCER, PITCH_REDUCER, SMALL_PINS_REDUCER]
    assert row["backlash_failure_rate_lower"] < 3 / 20 < row["backlash_failure_rate_upper"]
    from pipelines.model.bounds import clopper_pearson_interval

    assert (row["ke_failure_rate_lower"], row["ke_failure_rate_upper"]) == pytest.approx(
        clopper_pearson_interval(row["n_ke_failures"], 20))


def test_query_runs_shows_the_lot_and_fits_100_columns(faulty):
    lake, ingest, results, _, _ = faulty
    r = cli("query", "runs", "--lake", lake)
    assert r.exit_code == 0, r.output
    assert max(len(line) for line in r.stdout.splitlines()) <= 100, r.stdout
    rows = [line for line in r.stdout.splitlines() if results in line or ingest in line]
    assert rows and all(LOT in line for line in rows)
    assert "parameters_json" not in r.stdout
    full = cli("query", "runs", "--lake", lake, "--full")
    assert "parameters_json" in full.stdout


def test_show_names_the_causing_part_and_recomputes_the_recorded_maxima(faulty, tmp_path):
    lake, _, _, _, causes = faulty
    r = cli("show", BIG_PIN_REDUCER, "--lake", lake, "--plot", tmp_path / "g.png")
    assert r.exit_code == 0, r.output
    assert f"lot {LOT}" in r.stdout and "FAIL in eval-c" in r.stdout
    first = next(line for line in r.stdout.splitlines() if "OUTSIDE" in line)
    assert f"pin   {causes[BIG_PIN_REDUCER]}" in first and "hole 7" in first
    assert (tmp_path / "g.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = cli("show", PITCH_REDUCER, "--lake", lake, "--json")
    s = json.loads(r.stdout)
    # a parametric single disk: evaluate refines it by engine.maxima's branch-and-bound, show by the one
    # refinement of engine.suprema; both within 1e-4″ of the supremum
    assert s["recomputed"]["max_backlash_arcsec"] == pytest.approx(s["results"]["max_backlash_arcsec"], abs=2e-4)
    assert s["deviations"][0]["part_serial"] == PITCH_DISK and s["deviations"][0]["error"] == "Fp"
    assert len(s["recomputed"]["ke_arcsec"]) == 361


def test_show_by_run_and_index_and_unknown_reducer(faulty):
    lake, _, results, _, _ = faulty
    r = cli("show", f"{results}:11", "--lake", lake)
    assert r.exit_code == 0 and f"reducer {SMALL_PINS_REDUCER}" in r.stdout
    r = cli("show", "G-NOPE", "--lake", lake)
    assert r.exit_code == 2 and "G-NOPE" in r.output


def test_export_case_is_read_by_analyze_with_the_same_maxima(faulty, tmp_path):
    lake, _, _, _, _ = faulty
    case = tmp_path / "case.json"
    r = cli("export-case", SMALL_PINS_REDUCER, "--lake", lake, "-o", case)
    assert r.exit_code == 0, r.output
    r = cli("analyze", "--case", case, "--json")
    assert r.exit_code == 0, r.output
    got = json.loads(r.stdout)
    shown = json.loads(cli("show", SMALL_PINS_REDUCER, "--lake", lake, "--json").stdout)["recomputed"]
    assert got["max_backlash_arcsec"] == pytest.approx(shown["grid_max_backlash_arcsec"], abs=1e-8)
    assert got["max_ke_arcsec"] == pytest.approx(shown["grid_max_ke_arcsec"], abs=1e-8)


def test_export_case_writes_a_per_tooth_pitch_the_fp_model_cannot_hold(faulty, tmp_path):
    # it was refused (exit 2); a measured per-tooth pitch is a normal CMM output (issue 22): it is exported
    # as errors.tooth_pitch_deviation_mm (tests/test_export_case_pitch.py checks the case reproduces the lot)
    lake, _, _, _, _ = faulty
    r = cli("export-case", "G-A016", "--lake", lake, "-o", tmp_path / "c.json")  # D-A16 has per-tooth pitch
    assert r.exit_code == 0, r.output
    case = json.loads((tmp_path / "c.json").read_text())
    assert len(case["errors"]["tooth_pitch_deviation_mm"]) == case["design"]["nc"]


def test_report_opens_with_the_verdict_and_names_failing_reducers_and_causes(faulty, tmp_path):
    lake, _, results, _, causes = faulty
    r = cli("report", results, "--lake", lake, "-o", tmp_path / "rep", "--json")
    assert r.exit_code == 0, r.output
    page = Path(json.loads(r.stdout)["html"]).read_text()
    assert f"Reliability of lot {LOT}" in page
    body = page[page.index("<body>"):]
    assert body.index('id="verdict"') < body.index("<h2>Reliability</h2>")
    assert "<strong>FAIL</strong>: 3 of 20 reducers fail" in body
    for reducer, part in causes.items():
        row = next(x for x in body.split("<tr>") if f"<td>{reducer}</td>" in x)
        assert part in row or reducer == SMALL_PINS_REDUCER and "pin P-" in row
    assert "2 interfering reducers count as failures" in body and f"{BIG_PIN_REDUCER} (every angle)" in body


def test_nightly_names_each_lot_on_its_ingest_run_and_report(tmp_path, monkeypatch):
    cfg = tmp_path / "nightly.toml"
    cfg.write_text(f"""
[design]
nc = 10
Rp = 30.0
Rrp = 3.0
e = 1.1
[modification]
dRp = 0.02
dRrp = 0.03
[nightly]
inspection = ["{EXAMPLES / 'aqdef'}"]
report_dir = "{tmp_path / 'reports'}"
optimize = false
lot_step_deg = 10.0
""")
    r = cli("nightly", "-c", cfg, "--lake", tmp_path / "lake")
    assert r.exit_code == 0, r.output
    assert "lot aqdef: 5 reducers" in r.stdout
    lake = Lake(tmp_path / "lake")
    (ingest,) = lake.runs(kind="ingest")["run_id"].to_list()
    assert lake.run_info(ingest)["parameters"]["lot"] == "aqdef"
    index = (tmp_path / "reports" / "index.html").read_text()
    assert "lot aqdef" in index and "PASS" in index


def test_failing_query_has_a_cause_column_naming_the_planted_part(faulty):
    """Issue 22.6: `query failing -f csv` says which part, feature, deviation and zone."""
    lake, _, results, _, causes = faulty
    r = cli("query", "failing", "--lake", lake, "-p", f"run_id={results}", "-f", "csv")
    assert r.exit_code == 0, r.output
    rows = list(__import__("csv").DictReader(r.stdout.splitlines()))
    header = list(rows[0])
    assert {"cause_part", "cause_feature", "cause_deviation_um", "cause_zone_um", "causes"} <= set(header)
    assert max(len(h) for h in header) <= 31
    by_serial = {row["serial"]: row for row in rows}
    assert causes[PITCH_REDUCER] in by_serial[PITCH_REDUCER]["cause_part"]
    assert float(by_serial[PITCH_REDUCER]["cause_zone_um"]) > 0 and by_serial[PITCH_REDUCER]["n_parts_outside"] != "0"


def test_failing_parts_lists_only_the_features_outside_their_zones(faulty):
    lake, _, _, _, causes = faulty
    outside = json.loads(cli("query", "failing_parts", "--lake", lake, "-f", "json").stdout)
    every = json.loads(cli("query", "failing_parts", "--lake", lake, "-p", "all_parts=true", "-f", "json").stdout)
    assert outside and len(outside) < len(every)
    assert all(abs(p["deviation_um"]) > p["zone_um"] for p in outside)
    assert causes[PITCH_REDUCER] in {p["part_serial"] for p in outside if p["serial"] == PITCH_REDUCER}


def test_i_chart_draws_the_specification_limit_apart_from_the_control_limits(tmp_path, monkeypatch):
    """Issue 22.7: the spec line is told from the control limits (colour, style, label), upper only."""
    import matplotlib.figure
    import numpy as np

    from pipelines.views.control_chart import plot_imr

    seen = {}

    def keep(fig, *args, **kwargs):
        seen["fig"] = fig

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    x = np.random.default_rng(3).normal(60.0, 5.0, 25)
    plot_imr([f"G{i}" for i in range(25)], {"max KE": x}, tmp_path / "c.png", timed=True,
             limits_arcsec={"max KE": 150.0})
    lines = {ln.get_label(): ln for ln in seen["fig"].axes[0].get_lines()}
    spec = next(ln for label, ln in lines.items() if label.startswith("specification limit 150"))
    control = lines["control limits x̄ ± 3σ̂"]
    assert "upper only" in spec.get_label()
    assert spec.get_color() != control.get_color() and spec.get_linestyle() != control.get_linestyle()
    assert spec.get_ydata()[0] == 150.0


def test_counts_and_articles_read_as_english():
    """Issue 22.8: "1 part deviations", "1 interfering reducer count as failures", "is a 'evaluate' run"."""
    from pipelines.views.diagnose import plural, with_article

    assert plural(1, "part deviation") == "1 part deviation" and plural(2, "part deviation") == "2 part deviations"
    assert plural(0, "reducer") == "0 reducers" and plural(1, "analysis", "analyses") == "1 analysis"
    assert with_article("'evaluate'") == "an 'evaluate'" and with_article("sample") == "a sample"
