"""One clear line for each bad input that used to mislead: the key of an impossible design, plain numbers,
UTF-16 files, renumbered holes, header-only files and AQDEF files without K0100 (real files, real CLI)."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.settings.config import ConfigError, load_config

runner = CliRunner()
EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"


def _lot(tmp_path: Path, form: str = "csv") -> Path:
    d = tmp_path / "lot"
    shutil.copytree(EXAMPLES / form, d)
    return d


def _problems(lot: Path, tmp_path: Path) -> list[str]:
    """The problem lines of a refused `cyclo ingest` of ``lot`` (after the 'error: N problems' line)."""
    r = runner.invoke(app, ["ingest", str(lot), "-c", str(lot / "cyclo.toml"), "--lake", str(tmp_path / "lake")])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert lines[0].startswith("error: ") and "nothing was ingested" in lines[0] and "Traceback" not in r.stderr
    assert not (tmp_path / "lake" / "runs").exists()
    return [ln.strip() for ln in lines[1:]]


def test_the_example_lots_ingest(tmp_path):
    for form in ("csv", "aqdef"):
        lot = _lot(tmp_path / form, form)
        r = runner.invoke(app, ["ingest", str(lot), "-c", str(lot / "cyclo.toml"), "--lake", str(tmp_path / "lake")])
        assert r.exit_code == 0, r.output


@pytest.mark.parametrize("key, value", [("Rrp", "0"), ("Rrp", "-1.5"), ("e", "0.0")])
def test_non_positive_design_values__a_plain_number(tmp_path, key, value):
    f = tmp_path / "c.toml"
    f.write_text(f"[design]\n{key} = {value}\n")
    with pytest.raises(ConfigError) as exc:
        load_config(f)
    assert str(exc.value) == f"{f}: [design] {key}: must be positive, got {float(value)!r}"


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-le", "utf-16-be"])
def test_utf16_csv__says_utf16_not_semicolons(tmp_path, encoding):
    lot = _lot(tmp_path)
    pins = lot / "pins.csv"
    pins.write_bytes(pins.read_text(encoding="utf-8").encode(encoding))
    assert _problems(lot, tmp_path) == [f"{pins}: the file is UTF-16 text, not UTF-8: save it as UTF-8 "
                                        "(CSV UTF-8 in a spreadsheet program)"]


def test_utf16_aqdef__says_utf16(tmp_path):
    lot = _lot(tmp_path, "aqdef")
    rings = lot / "rings.dfq"
    rings.write_bytes(rings.read_bytes().decode("latin-1").encode("utf-16"))
    msgs = _problems(lot, tmp_path)
    assert msgs == [f"{rings}: the file is UTF-16 text, not UTF-8: save it as UTF-8 (CSV UTF-8 in a spreadsheet program)"]


def test_renumbered_hole__twice_and_missing_not_a_deviation(tmp_path):
    lot = _lot(tmp_path)
    rings = lot / "rings.csv"
    lines = rings.read_text().splitlines(keepends=True)
    i = next(k for k, ln in enumerate(lines) if ln.startswith("R-A01,3,"))
    lines[i] = lines[i].replace("R-A01,3,", "R-A01,2,", 1)
    rings.write_text("".join(lines))
    assert _problems(lot, tmp_path) == [
        f"{rings}, line {i + 1}, field hole: ring R-A01: hole 2 twice, hole 3 missing (hole 2 at line {i} and "
        f"line {i + 1}): check the hole numbering"]


def test_pins_file_with_a_header_and_no_rows__one_line(tmp_path):
    lot = _lot(tmp_path)
    pins = lot / "pins.csv"
    kept = [ln for ln in pins.read_text().splitlines(keepends=True) if ln.startswith("#") or ln.startswith("pin_serial")]
    pins.write_text("".join(kept))
    assert _problems(lot, tmp_path) == [f"{pins}, line {len(kept)}: has a header (pins table) and no rows: add one "
                                        "row per measured part, or leave the file out"]


def test_aqdef_without_k0100__refused_naming_k0100(tmp_path):
    lot = _lot(tmp_path, "aqdef")
    rings = lot / "rings.dfq"
    text = rings.read_bytes().decode("latin-1")
    assert "K0100" in text
    rings.write_bytes("".join(ln for ln in text.splitlines(keepends=True) if not ln.startswith("K0100"))
                      .encode("latin-1"))
    msgs = _problems(lot, tmp_path)
    assert len(msgs) == 1 and msgs[0].startswith(f"{rings}, field K0100: no K0100 (number of characteristics")
