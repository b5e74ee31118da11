"""Issue 23, points 2-10: the new surfaces under attack, each through the CLI with real files.

Bad input is one ``error: ...`` line, exit 2, nothing written; traces that cannot be what they claim
(teeth renumbered, part of each tooth) are refused as hypothesis properties; a trace's angular datum
no longer matters for a single disk with the ideal output.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from engine.geometry import Design, Modification
from engine.measured_profile import foot_parameters, synthetic_trace
from pipelines.cli import app
from pipelines.jobs.ingest.traces import write_trace_csv

runner = CliRunner()
REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "data" / "examples"
CASE = EXAMPLES / "cases" / "appendix1_set1.json"
TWO_DISK = EXAMPLES / "cases" / "two_disk_output_pins.json"
DESIGN, MOD = Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03)
TOML_DESIGN = "[design]\nnc = 10\nRp = 30.0\nRrp = 3.0\ne = 1.1\n[modification]\ndRp = 0.02\ndRrp = 0.03\n"
SETTINGS = dict(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def refused(args, *words, lake: Path | None = None):
    """Run ``cyclo args``: exit 2, stderr's first line ``error: ...`` holding ``words``, no traceback."""
    r = runner.invoke(app, [str(a) for a in args], env={"CYCLO_LAKE": str(lake)} if lake else None)
    err = r.stderr
    assert r.exit_code == 2, (r.exit_code, r.stdout, err, r.exception)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines and lines[0].startswith("error: "), err
    assert "Traceback" not in err, err
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exception
    for w in words:
        assert w in err, (w, err)
    return err


def ok(args):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == 0, (r.stdout, r.stderr, r.exception)
    return r


def no_runs(lake: Path) -> bool:
    d = lake / "runs"
    return not d.exists() or not any(d.iterdir())


def _cfg(tmp_path: Path, text: str, name: str = "c.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _trace_case(tmp_path: Path, teeth, name: str = "traced.json", step_deg: float = 4.0) -> Path:
    case = {"design": {"nc": 10, "Rp": 30.0, "Rrp": 3.0, "e": 1.1}, "modification": {"dRp": 0.02, "dRrp": 0.03},
            "profile": {"teeth": [np.asarray(t).tolist() for t in teeth]}, "input": {"step_deg": step_deg}}
    p = tmp_path / name
    p.write_text(json.dumps(case))
    return p


TEETH = synthetic_trace(DESIGN, MOD, points_per_tooth=60)
DENSE = synthetic_trace(DESIGN, MOD, points_per_tooth=320)


# ---------------------------------------------------------------- 2: teeth renumbered or swapped
@settings(**SETTINGS)
@given(offset=st.integers(1, 9))
def test_trace_with_tooth_numbering_offset_is_refused_naming_the_tooth(tmp_path, offset):
    rolled = TEETH[offset:] + TEETH[:offset]  # tooth k given the points of tooth k + offset
    path = write_trace_csv(tmp_path / f"offset{offset}.csv", {"D-1": rolled})
    cfg = _cfg(tmp_path, TOML_DESIGN)
    err = refused(["register", path, "-c", cfg], "tooth 1", "offset")
    assert f"lie on tooth {offset + 1}" in err


@settings(**SETTINGS)
@given(pair=st.tuples(st.integers(0, 9), st.integers(0, 9)).filter(lambda p: p[0] != p[1]))
def test_trace_with_two_teeth_swapped_is_refused(tmp_path, pair):
    i, j = pair
    swapped = list(TEETH)
    swapped[i], swapped[j] = TEETH[j], TEETH[i]
    refused(["analyze", "--case", _trace_case(tmp_path, swapped)], f"teeth[{min(i, j) + 1}]")


# ---------------------------------------------------------------- 3: part of each tooth
@settings(**SETTINGS)
@given(start=st.floats(0.0, 0.45), stop=st.floats(0.55, 1.0))
def test_trace_covering_part_of_each_tooth_is_refused_unless_only_the_tip_is_missing(tmp_path, start, stop):
    kept = []
    for k, t in enumerate(DENSE):
        u, _ = foot_parameters(t, k, DESIGN, MOD)
        kept.append(t[(u >= start * 2 * np.pi) & (u <= stop * 2 * np.pi)])
    uncovered = max(start, 1.0 - stop)  # of the tooth, at the valleys; the middle is covered
    path = _trace_case(tmp_path, kept, step_deg=12.0)
    r = runner.invoke(app, ["analyze", "--case", str(path), "--json", "--maxima", "grid"])
    if uncovered > 0.1 + 1e-3:
        assert r.exit_code == 2 and r.stderr.startswith("error: ") and "uncovered" in r.stderr, r.output
    elif uncovered < 0.1 - 1e-3:
        assert r.exit_code == 0, r.output


def test_trace_missing_only_the_tip_is_accepted(tmp_path):
    dense = synthetic_trace(DESIGN, MOD, points_per_tooth=200)
    kept = []
    for k, t in enumerate(dense):
        u, _ = foot_parameters(t, k, DESIGN, MOD)
        kept.append(t[np.abs(u - np.pi) > 0.6])  # a 0.38·π gap at the tip, where no pin touches
    ok(["analyze", "--case", _trace_case(tmp_path, kept), "--json"])


def test_header_only_trace_file_is_refused(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("disk_serial,tooth,x_mm,y_mm\n")
    refused(["register", p, "-c", _cfg(tmp_path, TOML_DESIGN)], "no points")


# ---------------------------------------------------------------- 7: the angular datum
@settings(**SETTINGS)
@given(angle=st.floats(-0.003, 0.003).filter(lambda a: abs(a) > 1e-5))
def test_turning_a_whole_single_disk_trace_does_not_change_its_maxima(tmp_path, angle):
    base = json.loads(ok(["analyze", "--case", _trace_case(tmp_path, TEETH, "a.json"), "--json"]).stdout)
    c, s = math.cos(angle), math.sin(angle)
    turned = [t @ np.array([[c, s], [-s, c]]) for t in TEETH]
    got = json.loads(ok(["analyze", "--case", _trace_case(tmp_path, turned, "b.json"), "--json"]).stdout)
    assert got["interference"] == base["interference"]
    for k in ("max_ke_arcsec", "max_backlash_arcsec"):
        assert abs(got[k] - base[k]) < 0.5, (k, got[k], base[k])


# ---------------------------------------------------------------- 4: impossible output-pin mechanisms
@pytest.mark.parametrize("patch, words", [
    ({"Rw": 40.0}, "tooth root"), ({"Rw": 24.0}, "tooth root"), ({"Rw": 1e6}, "tooth root"),
    ({"Rw": 5.0}, "overlap"), ({"nw": 30, "errors": {}}, "overlap"), ({"nw": 2, "Rw": 5.2, "errors": {}}, "bore"),
])
def test_impossible_output_pin_mechanisms_are_refused(tmp_path, patch, words):
    case = json.loads(TWO_DISK.read_text())
    case["output"].update(patch)
    p = tmp_path / "c.json"
    p.write_text(json.dumps(case))
    refused(["analyze", "--case", p], "output.", words)


def test_assembly_config_with_holes_outside_the_disk_samples_nothing(tmp_path):
    text = (EXAMPLES / "two_disk_output_pins.toml").read_text().replace("Rw    = 18.0", "Rw    = 40.0")
    refused(["sample", "-c", _cfg(tmp_path, text)], "[assembly] Rw", "tooth root", lake=tmp_path / "lake")
    assert no_runs(tmp_path / "lake")
    text = (EXAMPLES / "two_disk_output_pins.toml").read_text().replace("nw    = 8", "nw    = 1000000")
    refused(["sample", "-c", _cfg(tmp_path, text)], "[assembly] nw", "overlap", lake=tmp_path / "lake")


# ---------------------------------------------------------------- 5, 9: [optimize] / [verify] values
TINY = TOML_DESIGN + "[optimize]\nevaluations = 3\nmax_failure_rate = 0.1\n"


@pytest.mark.parametrize("extra, words", [
    ("[optimize]\nzone_step_mm = 1.0\n", "zone_step_mm"),
    ("[optimize]\nconfidence = 0.5\n", "confidence"),
    ("[optimize]\nevaluations = 1000000000000\n", "evaluations"),
    ("[optimize]\nsamples = 1000000000000\n", "[optimize] samples"),
    ("[verify]\nsamples = 1000000000000\n", "[verify] samples"),
    ("[verify]\nstep_deg = 1e-9\n", "[verify] step_deg"),
    ("[optimize]\nthreads = 0\n", "threads"),
])
def test_optimize_settings_out_of_bounds_are_refused_before_any_work(tmp_path, extra, words):
    text = TINY
    section = extra.split("\n")[0]
    if section in text:  # merge into the existing table (TOML refuses a table twice)
        text = text.replace(section + "\n", extra)
    else:
        text += extra
    if "evaluations = 1000000000000" in extra:
        text = text.replace("evaluations = 3\n", "")
    refused(["optimize", "-c", _cfg(tmp_path, text)], words, lake=tmp_path / "lake")
    assert no_runs(tmp_path / "lake") and not (tmp_path / "lake" / "_journal").exists()


def test_optimize_journal_that_cannot_be_written_is_one_line(tmp_path):
    lake = tmp_path / "lake"
    lake.mkdir()
    (lake / "_journal").write_text("a file where the journal folder goes")
    refused(["optimize", "-c", _cfg(tmp_path, TINY + "verify = false\n"), "--json"], "journal", lake=lake)
    assert no_runs(lake)


# ---------------------------------------------------------------- 6: end-of-line results
EOL = EXAMPLES / "inspection" / "traced" / "eol.csv"


def _eol(tmp_path, edit=lambda lines: lines, name="eol.csv") -> Path:
    lines = EOL.read_text().splitlines()
    p = tmp_path / name
    p.write_text("\n".join(edit(lines)) + "\n")
    return p


@pytest.mark.parametrize("edit, words", [
    (lambda ls: ls[:2] + [ls[2].replace(",37.56,", ",-37.56,")] + ls[3:], "negative"),
    (lambda ls: ls[:2] + [ls[2].replace(",37.56,", ",1e300,")] + ls[3:], "at most one turn"),
    (lambda ls: ls[:2], "no test results"),
])
def test_impossible_end_of_line_files_are_refused(tmp_path, edit, words):
    refused(["eol", _eol(tmp_path, edit), "--json"], words, lake=tmp_path / "lake")
    assert no_runs(tmp_path / "lake")


def test_the_same_end_of_line_results_twice_make_one_run(tmp_path):
    lake = tmp_path / "lake"
    first = json.loads(ok(["eol", _eol(tmp_path), "--json", "--lake", lake]).stdout)
    again = json.loads(ok(["eol", _eol(tmp_path, name="copy.csv"), "--json", "--lake", lake]).stdout)
    assert again["run_id"] == first["run_id"] and (first["status"], again["status"]) == ("stored", "already_stored")
    assert len(list((lake / "runs").iterdir())) == 1


# ---------------------------------------------------------------- 8: resource bounds
def test_case_file_over_the_size_cap_is_refused_before_reading(tmp_path):
    p = tmp_path / "huge.json"
    with open(p, "wb") as fh:  # sparse: 40 MB that cost nothing to make
        fh.truncate(40 * 2 ** 20)
    refused(["analyze", "--case", p], "at most")


@pytest.mark.parametrize("param, words", [("bins=1000000000", "bins"), ("z=-1", "z"), ("z=inf", "finite"),
                                          ("z=1e309", "finite"), ("z=nan", "finite")])
def test_query_parameters_out_of_range_are_refused(results_lake, param, words):
    name = "distribution" if param.startswith("bins") else "reliability"
    refused(["query", name, "-p", "run_id=r1", "-p", param], words, lake=results_lake)


# ---------------------------------------------------------------- 9: files that are no files
def _case_text() -> str:
    return CASE.read_text()


@pytest.mark.parametrize("make, words", [
    (lambda p: p.write_text(_case_text().replace('"nc": 10', '"nc": ' + "9" * 5000)), "digits"),
    (lambda p: p.write_text(_case_text().replace('"nc": 10', '"nc": 1' + "0" * 300)), "digits"),
    (lambda p: p.write_bytes(json.dumps({**json.loads(_case_text()), "name": "Prüf"}, ensure_ascii=False)
                             .encode("latin-1")), "UTF-8"),
    (lambda p: p.write_bytes(_case_text().encode("utf-16")), "UTF-16"),
    (lambda p: p.write_text('{"name": ' + "[" * 50000 + "]" * 50000 + "}"), "deep"),
    (lambda p: p.mkdir(), "directory"),
    (lambda p: os.symlink(p.name, p), "loop"),
    (lambda p: p.write_text(_case_text()[:-2] + ', "design": {"nc": 10, "Rp": 40, "Rrp": 3, "e": 1.1}}'), "twice"),
    (lambda p: p.write_text(""), "invalid JSON"),
])
def test_case_files_that_cannot_be_read_are_one_line(tmp_path, make, words):
    p = tmp_path / "bad.json"
    make(p)
    err = refused(["analyze", "--case", p], words)
    assert "0" * 100 not in err  # no 300-digit numbers in messages


def test_per_disk_error_is_named_with_its_disk(tmp_path):
    case = json.loads(TWO_DISK.read_text())
    case["errors"]["disk"][0]["A_A"] = -1.1
    p = tmp_path / "c.json"
    p.write_text(json.dumps(case))
    refused(["analyze", "--case", p], "errors.disk[1].A_A", "-1.1")


@pytest.mark.parametrize("args", [
    ["analyze", "--case", "/dev/zero"], ["eol", "/dev/zero"], ["sample", "-c", "/dev/zero"],
])
def test_devices_are_refused_without_reading_them(tmp_path, args):
    refused(args, "not a regular file", lake=tmp_path / "lake")


def test_eol_files_that_are_no_files(tmp_path):
    lake = tmp_path / "lake"
    refused(["eol", tmp_path / "missing.csv"], "not found", lake=lake)
    refused(["eol", tmp_path], "directory", lake=lake)
    os.symlink("loop.csv", tmp_path / "loop.csv")
    refused(["eol", tmp_path / "loop.csv"], "loop", lake=lake)
    assert no_runs(lake)


def test_a_fifo_is_refused_at_once_not_read_forever(tmp_path):
    """Real processes: `cyclo register FIFO` and `cyclo analyze --case FIFO` must not wait for a writer."""
    fifo = tmp_path / "trace.csv"
    os.mkfifo(fifo)
    cfg = _cfg(tmp_path, TOML_DESIGN)
    for args in (["register", str(fifo), "-c", str(cfg)], ["analyze", "--case", str(fifo)]):
        p = subprocess.run([sys.executable, "-c", "from pipelines.cli import app; app()", *args], capture_output=True,
                           text=True, timeout=120, cwd=tmp_path)
        assert p.returncode == 2 and p.stderr.startswith("error: ") and "FIFO" in p.stderr, p.stderr
        assert len(p.stderr.strip().splitlines()) <= 2 and "Traceback" not in p.stderr


def test_serials_and_lots_with_control_characters_are_refused(tmp_path):
    import shutil

    lot = tmp_path / "lot"
    shutil.copytree(EXAMPLES / "inspection" / "csv", lot)
    refused(["ingest", lot, "-c", lot / "cyclo.toml", "--check", "--lot", "\x1b[2Jlot"], "--lot", "\\x1b")
    pins = (lot / "pins.csv").read_text().splitlines()
    i = next(j for j, ln in enumerate(pins) if ln and not ln.startswith("#") and not ln.startswith("pin_serial"))
    for ch in ("\x7f", "\x85", "\u202e"):
        bad = list(pins)
        bad[i] = bad[i].replace("-", "-" + ch, 1)  # inside the serial (cells are stripped of whitespace)
        (lot / "pins.csv").write_text("\n".join(bad) + "\n")
        refused(["ingest", lot, "-c", lot / "cyclo.toml", "--check"], f"U+{ord(ch):04X}")


# ---------------------------------------------------------------- 9, 10: where output goes
@pytest.fixture(scope="module")
def results_lake(tmp_path_factory):
    lake = tmp_path_factory.mktemp("lake")
    cfg = tmp_path_factory.mktemp("cfg") / "c.toml"
    cfg.write_text(TOML_DESIGN + "[sampling]\nsamples = 4\nseed = 1\nstep_deg = 30.0\nmaxima = \"grid\"\n")
    for args in (["sample", "-c", cfg, "--run-id", "s1"], ["evaluate", "s1", "--run-id", "r1", "--step-deg", "30"]):
        r = runner.invoke(app, [str(a) for a in args] + ["--lake", str(lake)])
        assert r.exit_code == 0, r.output
    return lake


def test_output_paths_that_cannot_be_written_are_refused_before_any_work(tmp_path, results_lake):
    a_file = tmp_path / "a_file"
    a_file.write_text("keep me")
    cfg = _cfg(tmp_path, TOML_DESIGN)
    trace = write_trace_csv(tmp_path / "t.csv", {"D-1": TEETH})
    for args, words in [
        (["report", "r1", "-o", a_file], "not a folder"),
        (["report", "r1", "-o", a_file / "sub"], "not a folder"),
        (["report", "r1", "-o", "/dev/full"], "not a folder"),
        (["report", "r1", "-o", ""], "empty path"),
        (["eol", "--report", tmp_path / "missing" / "p.html"], "does not exist"),
        (["eol", "--report", tmp_path], "is a folder"),
        (["eol", "--report", "/dev/full"], "device"),
        (["export-case", "r1:0", "-o", tmp_path], "is a folder"),
        (["export-case", "r1:0", "-o", a_file / "c.json"], "not a folder"),
        (["export-case", "r1:0", "-o", "/dev/full"], "device"),
        (["register", trace, "-c", cfg, "--plot", a_file], "not a folder"),
        (["register", trace, "-c", cfg, "--plot", "/dev/full"], "not a folder"),
    ]:
        refused(args, words, lake=results_lake)
    assert a_file.read_text() == "keep me" and not (tmp_path / "missing").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "c.toml", "t.csv"]  # no partial files


def test_a_full_disk_leaves_no_partial_output(tmp_path, results_lake, monkeypatch):
    import errno

    from pipelines.support import outputs

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(outputs.os, "fsync", full)
    out = tmp_path / "case.json"
    refused(["export-case", "r1:0", "-o", out], "No space left", lake=results_lake)
    assert list(tmp_path.iterdir()) == []
