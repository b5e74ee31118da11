"""`cyclo show` of a reducer evaluated on its disk's measured trace recomputes it on the trace."""
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"


def _json(*args):
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_show_recomputes_the_recorded_maxima_on_the_trace(tmp_path):
    lake = tmp_path / "lake"
    run = _json("ingest", EXAMPLE / "csv", EXAMPLE / "traced" / "traces.csv", "-c", EXAMPLE / "csv" / "cyclo.toml",
                "--lake", lake, "--json")["run_id"]
    _json("evaluate", run, "--lake", lake, "--step-deg", "10", "--json")
    for serial, model in (("G-A004", "measured"), ("G-A011", "parametric")):
        shown = _json("show", serial, "--lake", lake, "--json")
        assert shown["profile_model"] == model
        recorded, again = shown["results"], shown["recomputed"]
        assert recorded["maxima_method"] == again["maxima_method"] == "refined"
        # the traced reducer bit for bit (the one refinement, both ways); the parametric one within the
        # refinement tolerance (KE 2e-4″): `cyclo evaluate` refines parametric single disks by the
        # branch-and-bound of engine.maxima, `cyclo show` by the one refinement of engine.suprema
        tol = 1e-9 if model == "measured" else 2e-4
        for key in ("max_ke_arcsec", "max_backlash_arcsec"):
            assert again[key] == pytest.approx(recorded[key], abs=tol), (serial, key)


def test_export_case_of_a_traced_reducer_carries_its_trace(tmp_path):
    lake = tmp_path / "lake"
    run = _json("ingest", EXAMPLE / "csv", EXAMPLE / "traced" / "traces.csv", "-c", EXAMPLE / "csv" / "cyclo.toml",
                "--lake", lake, "--json")["run_id"]
    _json("evaluate", run, "--lake", lake, "--step-deg", "10", "--maxima", "grid", "--json")
    case = tmp_path / "G-A008.json"
    result = CliRunner().invoke(app, ["export-case", "G-A008", "--lake", str(lake), "-o", str(case)])
    assert result.exit_code == 0, result.output
    written = json.loads(case.read_text())
    assert len(written["profile"]["teeth"]) == 10 and written["errors"]["D_A"] == written["errors"]["Fp"] == 0.0
    analysed = _json("analyze", "--case", case, "--json")
    recorded = _json("show", "G-A008", "--lake", lake, "--json")["results"]
    assert analysed["profile_model"] == "measured"
    assert analysed["max_ke_arcsec"] == pytest.approx(recorded["max_ke_arcsec"], abs=1e-9)
    assert analysed["max_backlash_arcsec"] == pytest.approx(recorded["max_backlash_arcsec"], abs=1e-9)
