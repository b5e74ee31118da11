"""Fuzz of every reader of user files (issue 23): random bytes, random JSON / TOML / CSV, and valid files
with one value replaced by a random one. Whatever the input: exit 0, or exit 2 with stderr's first line
``error: ...`` (an ingest lists its problems under it, indented) — never a traceback, never exit 1, and
nothing partial written (no new file beside the input, no run in the lake unless the command succeeded).

In-process (CliRunner) so that the whole file stays well under a minute.
"""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from engine.geometry import Design, Modification
from engine.measured_profile import synthetic_trace
from pipelines.cli import app
from pipelines.jobs.ingest.traces import write_trace_csv
from pipelines.settings.sections import SECTIONS

runner = CliRunner()
REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "data" / "examples"
CASE = json.loads((EXAMPLES / "cases" / "appendix1_set1.json").read_text())
TWO_DISK = json.loads((EXAMPLES / "cases" / "two_disk_output_pins.json").read_text())
DESIGN_TOML = "[design]\nnc = 10\nRp = 30.0\nRrp = 3.0\ne = 1.1\n[modification]\ndRp = 0.02\ndRrp = 0.03\n"
FUZZ = dict(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])

# ------------------------------------------------------------------ strategies
odd_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12) | st.sampled_from(
    ["", " ", "\x00", "\x1b[2J", "\u202e", "9" * 400, "1e400", "-0", "NaN", "inf", "1,5", "´", "é"])
numbers = (st.integers(-10, 10) | st.integers() | st.sampled_from([10 ** 30, -(10 ** 300), 2 ** 63])
           | st.floats(allow_nan=False) | st.floats(-1e3, 1e3) | st.sampled_from([0.0, -1.1, 1e-12, 1e300]))
scalars = st.none() | st.booleans() | numbers | odd_text
json_values = st.recursive(scalars, lambda c: st.lists(c, max_size=4) | st.dictionaries(odd_text, c, max_size=4),
                           max_leaves=12)


def _paths(obj, prefix=()):
    """Every key path of a nested dict/list."""
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated_case(draw):
    """A bundled case with one value (anywhere in it) replaced by a random one, or one key added."""
    case = json.loads(json.dumps(draw(st.sampled_from([CASE, TWO_DISK]))))
    paths = [p for p in _paths(case) if p]
    path = draw(st.sampled_from(paths))
    node = case
    for k in path[:-1]:
        node = node[k]
    if draw(st.booleans()):
        node[path[-1]] = draw(json_values)
    elif isinstance(node, dict):
        node[draw(odd_text)] = draw(json_values)
    return case


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v) if abs(v) < 10 ** 4000 else "1" + "0" * 4400
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string is a JSON string (but for \u escapes of surrogates)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return '"?"'


toml_scalars = st.booleans() | numbers | odd_text
toml_values = toml_scalars | st.lists(toml_scalars, max_size=3)


@st.composite
def random_toml(draw):
    """A TOML text of known and unknown sections and keys with random values."""
    sections = draw(st.lists(st.sampled_from(sorted(SECTIONS)) | odd_text.filter(lambda s: s.isidentifier()),
                             max_size=3, unique=True))
    out = []
    for name in sections:
        out.append(f"[{name}]")
        cls = SECTIONS.get(name)
        known = sorted(getattr(cls, "__dataclass_fields__", {})) or ["x"]
        for key in draw(st.lists(st.sampled_from(known), max_size=3, unique=True)):
            out.append(f"{key} = {_toml_value(draw(toml_values))}")
    return "\n".join(out) + "\n"


cells = numbers.map(str) | odd_text.filter(lambda s: "\n" not in s and "\r" not in s)


@st.composite
def random_csv(draw, header):
    """``header`` (sometimes with a column dropped or renamed) and up to 5 rows of random cells."""
    cols = list(header)
    if draw(st.booleans()):
        cols[draw(st.integers(0, len(cols) - 1))] = draw(cells)
    rows = draw(st.lists(st.lists(cells, min_size=len(cols) - 1, max_size=len(cols) + 1), max_size=5))
    return "\n".join([",".join(cols)] + [",".join(r) for r in rows]) + "\n"


# ------------------------------------------------------------------ the check
def clean_outcome(args, folder: Path, inputs: set[str], lake: Path | None = None):
    r = runner.invoke(app, [str(a) for a in args], env={"CYCLO_LAKE": str(lake)} if lake else None)
    err = r.stderr
    assert r.exception is None or isinstance(r.exception, SystemExit), (args, repr(r.exception), err)
    assert "Traceback" not in err, err
    assert r.exit_code in (0, 2), (r.exit_code, err)
    if r.exit_code == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert lines and lines[0].startswith("error: "), err
        assert all(ln.startswith("  ") for ln in lines[1:]), err  # only an ingest's indented problem list
        assert lake is None or not (lake / "runs").exists() or not any((lake / "runs").iterdir()), "a run was written"
    assert {p.name for p in folder.iterdir()} <= inputs | {"lake"}, "a partial file was left"
    return r


@settings(**FUZZ)
@given(data=st.binary(max_size=600) | json_values.map(lambda v: json.dumps(v).encode()) | mutated_case().map(
    lambda c: json.dumps(c).encode()))
def test_fuzz_case_files(tmp_path_factory, data):
    d = tmp_path_factory.mktemp("case")
    p = d / "c.json"
    p.write_bytes(data)
    clean_outcome(["analyze", "--case", p, "--step-deg", "30", "--maxima", "grid"], d, {"c.json"})


TRACE = synthetic_trace(Design(10, 30.0, 3.0, 1.1), Modification(0.02, 0.03), points_per_tooth=30)


@settings(**FUZZ)
@given(text=random_toml(), raw=st.none() | st.binary(max_size=300))
def test_fuzz_config_files(tmp_path_factory, text, raw):
    d = tmp_path_factory.mktemp("cfg")
    write_trace_csv(d / "t.csv", {"D-1": TRACE})
    cfg = d / "c.toml"
    cfg.write_bytes(raw if raw is not None else text.encode("utf-8", errors="surrogatepass"))
    clean_outcome(["register", d / "t.csv", "-c", cfg], d, {"t.csv", "c.toml"})


@settings(**FUZZ)
@given(data=st.binary(max_size=600) | random_csv(["disk_serial", "tooth", "x_mm", "y_mm"]).map(str.encode))
def test_fuzz_trace_files(tmp_path_factory, data):
    d = tmp_path_factory.mktemp("trace")
    (d / "c.toml").write_text(DESIGN_TOML)
    (d / "t.csv").write_bytes(data)
    clean_outcome(["register", d / "t.csv", "-c", d / "c.toml"], d, {"t.csv", "c.toml"})


@settings(**FUZZ)
@given(data=st.binary(max_size=600) | random_csv(["reducer_serial", "max_ke_arcsec", "max_backlash_arcsec",
                                                  "test_rig", "tested_at"]).map(str.encode))
def test_fuzz_end_of_line_files(tmp_path_factory, data):
    d = tmp_path_factory.mktemp("eol")
    (d / "e.csv").write_bytes(data)
    clean_outcome(["eol", d / "e.csv", "--json"], d, {"e.csv"}, lake=d / "lake")


@settings(**FUZZ)
@given(name=st.sampled_from(["pins.csv", "rings.csv", "disks.csv", "assemblies.csv"]),
       data=st.binary(max_size=400) | st.sampled_from(["pin_serial,diameter_mm", "ring_serial,hole,x_mm,y_mm",
                                                         "disk_serial,profile_form_deviation_mm",
                                                         "reducer_serial,ring_serial,pin_serials,disk_serial,crank_serial"]
                                                        ).flatmap(lambda h: random_csv(h.split(","))).map(str.encode))
def test_fuzz_inspection_files(tmp_path_factory, name, data):
    d = tmp_path_factory.mktemp("lot")
    lot = d / "lot"
    shutil.copytree(EXAMPLES / "inspection" / "csv", lot)
    (lot / name).write_bytes(data)
    clean_outcome(["ingest", lot, "-c", lot / "cyclo.toml", "--check"], d, {"lot"})


# ------------------------------------------------------------------ the nesting scan of user JSON
def _depth_by_scan(text: str) -> int:
    """The plain character scan the vectorised ``engine.userfiles._depth`` replaced (strings removed)."""
    import re

    depth = deepest = 0
    for ch in re.sub(r'"(?:[^"\\]|\\.)*"', "", text):
        if ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def _json_depth(value) -> int:
    if isinstance(value, dict):
        return 1 + max((_json_depth(v) for v in value.values()), default=0)
    if isinstance(value, list):
        return 1 + max((_json_depth(v) for v in value), default=0)
    return 0


@settings(max_examples=200, deadline=None)
@given(json_values)
def test_depth_of_user_json__is_its_nesting(value):
    from engine.userfiles import _depth

    text = json.dumps(value)
    assert _depth(text) == _json_depth(value) == _depth_by_scan(text)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=60))
def test_depth_of_any_text__equals_the_character_scan(text):
    from engine.userfiles import _depth

    assert _depth(text) == _depth_by_scan(text)
