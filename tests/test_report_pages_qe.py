"""Report pages a quality engineer signs (issue 22.8): a Monte Carlo page lists its failing samples, not
50 "(no serial)" near-limit rows; a two-disk lot's Design table shows the assembly."""
from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.views.diagnose import cause_text

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples"


def cli(*args, code=0):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == code, r.output
    return r


def _page(lake, run, out) -> str:
    return Path(json.loads(cli("report", run, "--lake", lake, "-o", out, "--json").stdout)["html"]).read_text()


def test_a_monte_carlo_page_lists_failing_samples_and_counts_the_near_ones(tmp_path):
    lake = tmp_path / "lake"
    cli("sample", "-c", EXAMPLES / "thesis-class1-set1.toml", "--samples", "60", "--lake", lake, "--run-id", "mc")
    cli("evaluate", "mc", "--lake", lake, "--step-deg", "30", "--maxima", "grid", "--run-id", "ev",
        "--ke-limit-arcsec", "60", "--backlash-limit-arcsec", "450")
    page = _page(lake, "ev", tmp_path / "r")
    assert "(no serial)" not in page and "Failing samples" in page
    assert "near-limit reducers" not in page.lower() or "Monte Carlo samples have no parts" in page
    assert "sample " in page and "errors outside their zones" in page
    # figures are captioned in words, not by their column names
    assert "<figcaption>max_ke_arcsec" not in page and "Histogram of max kinematic error (arcsec)" in page
    # the Design table in words and units, the sampled zones as the lot page states zones (before: tz_A_Rrp_mm, dRp_mm)
    design = page[page.index("<h2>Design</h2>"):]
    design = design[:design.index("</table>")]
    assert "tz_" not in design and "_mm<" not in design and "dRp_mm" not in design
    assert "<th>pin-circle profile modification dRp (mm)</th><td>0.02</td>" in design
    assert "<th>pin radius error A_Rrp: zone ±TZ/2</th><td>±1.25 µm</td>" in design
    assert "<th>KE limit (arcsec)</th>" in design


def test_cause_text_of_a_sampled_error_names_the_feature_not_a_missing_serial():
    part = {"part_kind": "pin", "part_serial": None, "position": 7, "quantity": "radius − Rrp", "error": "A_Rrp",
            "deviation_um": 1.5, "zone_half_um": 1.25}
    assert cause_text(part) == "pin (hole 7) radius − Rrp +1.5 µm, zone ±1.25 µm"
    assert cause_text({**part, "part_serial": "P-1"}).startswith("pin P-1 (hole 7) radius")


def test_a_two_disk_lot_page_shows_the_assembly_in_its_design_table(tmp_path):
    lake, lot = tmp_path / "lake", EXAMPLES / "inspection" / "two_disk"
    cli("ingest", lot, "-c", lot / "cyclo.toml", "--lake", lake, "--run-id", "lot")
    cli("evaluate", "lot", "--lake", lake, "--step-deg", "30", "--maxima", "grid", "--run-id", "ev")
    page = _page(lake, "ev", tmp_path / "r")
    assert "<th>assembly: disks</th><td>2</td>" in page
    assert "output pins nw" in page and "<th>disk hole radius rh (mm)</th>" in page
    # no empty tz_* rows: a lot's parts are judged against the zones its Run table names
    assert "<th>tz_A_Rrp_mm</th>" not in page and "parts judged against the zones of" in page
