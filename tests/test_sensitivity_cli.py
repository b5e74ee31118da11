"""``cyclo sensitivity`` end to end: --all into the lake and the report, JSON, contributions, figures."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.lake import Lake
from pipelines.views.sensitivity_plots import sensitivity_report_section
from pipelines.jobs.sensitivity.run import InputOverride, run_sweeps
from pipelines.jobs.sensitivity.thesis import thesis_sweep, thesis_sweeps

EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples" / "sweeps"


@pytest.fixture(scope="module")
def all_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    lake, report = root / "lake", root / "report"
    result = CliRunner().invoke(app, ["sensitivity", "--all", "--step-deg", "2", "--report", str(report),
                                      "--lake", str(lake), "--json"])
    assert result.exit_code == 0, result.output
    return Lake(lake), report, json.loads(result.stdout)


def test_all_reproduces_every_thesis_sweep_in_one_run(all_run):
    lake, _, summary = all_run
    assert len(summary["runs"]) == 1
    run = summary["runs"][0]
    assert run["kind"] == "sensitivity" and lake.has_run(run["run_id"])
    assert {r["sweep_name"] for r in run["slopes"]} == {s.name for s in thesis_sweeps()}
    assert lake.count("results", run["run_id"]) == sum(s.n_points for s in thesis_sweeps())
    pin = next(r for r in run["slopes"] if r["sweep_name"] == "pin_radius")
    assert pin["slope_backlash_arcsec_per_um"] < 0 and pin["r2_backlash"] > 0.9999


def test_report_has_every_figure_and_the_slopes_table(all_run):
    _, report, summary = all_run
    page = (report / "sensitivity.html").read_text()
    assert summary["report"] == str(report / "sensitivity.html")
    pngs = sorted(report.glob("*.png"))
    assert {p.stem for p in pngs} == {f"sweep_{s.name}" for s in thesis_sweeps()}
    for p in pngs:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert page.count('src="data:image/png;base64,') == len(pngs)  # one self-contained file to mail
    assert "index.html" in {p.name for p in report.iterdir()}
    assert "Table 3-5" in page and "″/µm" in page
    assert not list(report.glob(".sensitivity-*"))  # no staging left behind


def test_report_section_is_self_contained_for_cyclo_report(tmp_path):
    lake = Lake(tmp_path / "lake")
    specs = [thesis_sweep("pitch_error"), thesis_sweep("position_degree_2")]
    run_id = run_sweeps(lake, specs, override=InputOverride(step_deg=10.0), progress=False)
    html, pngs = sensitivity_report_section(lake, run_id, tmp_path / "png")
    assert html.count("data:image/png;base64,") == len(pngs) == 2
    assert all(p.parent == tmp_path / "png" and p.is_file() for p in pngs)
    assert "Table 3-9" in html and "Thesis: The larger |Fp|" in html
    assert sensitivity_report_section(lake, run_id, tmp_path / "png2", embed=False)[0].count(
        'src="sweep_') == 2


def test_user_sweep_and_contribution_from_the_command_line(tmp_path):
    lake_dir = tmp_path / "lake"
    runner = CliRunner()
    r = runner.invoke(app, ["sensitivity", "--sweep", str(EXAMPLES / "fp_vs_crank_eccentricity.toml"),
                            "--step-deg", "10", "--lake", str(lake_dir), "--run-id", "my-sweep"])
    assert r.exit_code == 0, r.output
    assert "my-sweep" in r.output and "A_A" in r.output
    assert Lake(lake_dir).run_info("my-sweep")["parameters"]["override"] == {"step_deg": 10.0}
    assert runner.invoke(app, ["sample", "--samples", "80", "--seed", "2", "--lake", str(lake_dir),
                               "--run-id", "mc", "--json"]).exit_code == 0
    assert runner.invoke(app, ["evaluate", "mc", "--lake", str(lake_dir), "--json"]).exit_code == 0
    r = runner.invoke(app, ["sensitivity", "--contribution", "mc", "--lake", str(lake_dir),
                            "--report", str(tmp_path / "rep"), "--json"])
    assert r.exit_code == 0, r.output
    entry = json.loads(r.stdout)["runs"][0]
    assert entry["kind"] == "contribution"
    assert {c["error"] for c in entry["contributions"]} >= {"Fp", "D_A", "interactions"}
    assert (tmp_path / "rep" / "contribution_mc.png").is_file()
    # an existing run is shown again with --run, a sample run is pointed at --contribution
    assert runner.invoke(app, ["sensitivity", "--run", "my-sweep", "--lake", str(lake_dir)]).exit_code == 0
    r = runner.invoke(app, ["sensitivity", "--run", "mc", "--lake", str(lake_dir)])
    assert r.exit_code == 2 and "--contribution mc" in r.output


def test_cyclo_report_of_a_sensitivity_run_shows_sweeps_not_lot_reliability(all_run, tmp_path):
    """Sweep points are no production lot: no failure rates or histograms, the grid actually used."""
    lake, _, summary = all_run
    run_id = summary["runs"][0]["run_id"]
    out = json.loads(CliRunner().invoke(app, ["report", run_id, "--lake", str(lake.root), "--out", str(tmp_path),
                                              "--json"]).stdout)
    page = Path(out["html"]).read_text()
    assert set(out["figures"]) == {f"sweep_{s.name}" for s in thesis_sweeps()}
    assert page.count("data:image/png;base64,") == len(thesis_sweeps()) and 'src="sweep_' not in page
    assert "Wilson" not in page and "max_ke_hist" not in page and not (tmp_path / run_id / "max_ke_hist.png").exists()
    assert "0 .. 360 step 2" in page and "None" not in page  # --step-deg 2 of the fixture
    assert f"<td>{lake.count('results', run_id)}</td>" in page


def test_cyclo_report_of_the_evaluate_run_shows_its_contribution_pareto(tmp_path):
    lake_dir = str(tmp_path / "lake")
    runner = CliRunner()
    assert runner.invoke(app, ["sample", "--samples", "80", "--seed", "3", "--lake", lake_dir, "--run-id", "mc",
                               "--json"]).exit_code == 0
    assert runner.invoke(app, ["evaluate", "mc", "--lake", lake_dir, "--step-deg", "20", "--run-id", "ev",
                               "--json"]).exit_code == 0
    assert runner.invoke(app, ["sensitivity", "--contribution", "mc", "--lake", lake_dir, "--json"]).exit_code == 0
    for target in ("ev", "mc"):  # the results run (README: cyclo report EVALUATE_RUN) and its samples run
        r = runner.invoke(app, ["report", target, "--lake", lake_dir, "--out", str(tmp_path / target), "--json"])
        out = json.loads(r.stdout)
        page = Path(out["html"]).read_text()
        assert out["run_id"] == "ev" and "contribution_mc" in out["figures"], out
        assert "Which error to machine more precisely" in page and page.count("data:image/png;base64,") == 3
        assert "0 .. 360 step 20" in page
