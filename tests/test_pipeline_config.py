"""TOML configuration: thesis names, precedence, errors naming the key; property tests of the parser."""
from __future__ import annotations

import dataclasses
import string
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipelines.settings.config import SECTIONS, ConfigError, load_config, parse_assignment

EXAMPLES = Path(__file__).resolve().parents[1] / "data" / "examples"


def test_thesis_class1_set1_example__holds_table_4_3_and_the_verification_settings():
    c = load_config(EXAMPLES / "thesis-class1-set1.toml")
    assert (c.design.nc, c.design.Rp, c.design.Rrp, c.design.e) == (10, 30.0, 3.0, 1.1)
    assert (c.modification.dRp, c.modification.dRrp) == (0.02, 0.03)
    assert dataclasses.astuple(c.tolerances) == (0.0025, 0.0015, 0.0015, 0.0122, 0.0167, 0.0043)
    assert (c.limits.ke_arcsec, c.limits.backlash_arcsec) == (150.0, 500.0)
    assert (c.sampling.samples, c.sampling.step_deg) == (2000, 1.0)


EXAMPLE_CONFIGS = sorted(EXAMPLES.glob("*.toml")) + sorted(EXAMPLES.glob("inspection/*/cyclo.toml"))


def _as_toml(value):
    return list(value) if isinstance(value, tuple) else value


@pytest.mark.parametrize("path", EXAMPLE_CONFIGS, ids=lambda p: str(p.relative_to(EXAMPLES)))
def test_every_example_config_loads_with_every_value_it_states(path):
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    c = load_config(path)
    assert raw, f"{path}: empty example"
    for section, values in raw.items():
        for key, value in values.items():
            assert _as_toml(getattr(c[section], key)) == value, f"{path}: [{section}] {key}"
    assert c.design.engine().nc == raw.get("design", {}).get("nc", 10)
    assert c.tolerances.engine().as_dict() == dataclasses.asdict(c.tolerances)


@pytest.mark.parametrize("path", [EXAMPLES / "nightly.toml", EXAMPLES / "optimize_class2.toml"], ids=lambda p: p.name)
def test_load_config_in_a_fresh_interpreter__knows_every_section(path):
    code = ("import sys; from pipelines.settings.config import load_config; "
            "c = load_config(sys.argv[1]); print(' '.join(c))")
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.returncode == 0, out.stderr
    assert set(out.stdout.split()) == set(SECTIONS) >= {"optimize", "verify", "nightly", "executor"}


def test_precedence__defaults_base_file_set_options(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[sampling]\nsamples = 10\nseed = 1\nstep_deg = 5\n")
    c = load_config(f, {"sampling.seed": 3, "sampling.solver": None}, ["sampling.samples=20", "sampling.seed=2"],
                    base={"sampling": {"samples": 99, "stop_deg": 720.0}})
    assert (c.sampling.samples, c.sampling.seed, c.sampling.step_deg, c.sampling.stop_deg) == (20, 3, 5.0, 720.0)
    assert c.sampling.solver == "exact"


@pytest.mark.parametrize("text, needle", [
    ("[design]\nnc = 10.5\n", "[design] nc: expected an integer"),
    ("[design]\nnc = true\n", "[design] nc: expected an integer"),
    ("[tolerances]\nRe = \"0.001\"\n", "[tolerances] Re: expected a number"),
    ("[tolerances]\nRe = -0.001\n", "[tolerances] Re: a tolerance zone must be >= 0"),
    ("[limits]\nke = 150\n", "[limits] ke: unknown key; known keys: backlash_arcsec, ke_arcsec"),
    ("[limit]\nke_arcsec = 150\n", "[limit]: unknown section"),
    ("[sampling]\nsolver = \"fsolve\"\n", "[sampling] solver: must be exact or tpdpm"),
    ("[design]\nRrp = 31.0\n", "[design]: Rrp and e must be smaller than Rp"),
    ("[design]\nnc = 1\n", "[design] nc: must be an integer >= 2"),
    ("design = 3\n", "[design]: expected a table"),
    ("[design\nnc = 3\n", "not valid TOML"),
])
def test_bad_file__error_names_the_file_section_and_key(tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_config(f)
    assert needle in str(exc.value) and str(f) in str(exc.value)


def test_command_line_errors_name_the_command_line():
    with pytest.raises(ConfigError, match=r"command line: \[sampling\] samples: expected an integer"):
        load_config(assignments=["sampling.samples=ten"])
    with pytest.raises(ConfigError, match="expected section.key=value"):
        parse_assignment("samples=3")
    with pytest.raises(ConfigError, match="config file not found"):
        load_config("/nonexistent/x.toml")


def test_list_values__are_typed_item_by_item(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[optimize_bounds]\nRe = [0.001, 0.002]\n")
    assert load_config(f).optimize_bounds.Re == [0.001, 0.002]
    f.write_text("[optimize_bounds]\nRe = [0.001, \"x\"]\n")
    with pytest.raises(ConfigError, match=r"\[optimize_bounds\] Re\[1\]: expected a number"):
        load_config(f)


_KEYS = {name: [f.name for f in dataclasses.fields(cls)] for name, cls in SECTIONS.items()}


@settings(max_examples=150, deadline=None)
@given(section=st.sampled_from(sorted(_KEYS)), key=st.text(string.ascii_letters + "_", min_size=1, max_size=12))
def test_property__an_unknown_key_is_named_in_the_error(tmp_path_factory, section, key):
    if key in _KEYS[section]:
        return
    f = tmp_path_factory.mktemp("c") / "c.toml"
    f.write_text(f"[{section}]\n{key} = 1\n")
    with pytest.raises(ConfigError, match=rf"\[{section}\] {key}: unknown key"):
        load_config(f)


@settings(max_examples=150, deadline=None)
@given(tz=st.lists(st.floats(0.0, 0.1, allow_nan=False), min_size=6, max_size=6),
       seed=st.integers(0, 2**63 - 1), samples=st.integers(1, 10**7))
def test_property__valid_values_round_trip_exactly(tmp_path_factory, tz, seed, samples):
    names = _KEYS["tolerances"]
    body = "\n".join(f"{n} = {v!r}" for n, v in zip(names, tz))
    f = tmp_path_factory.mktemp("c") / "c.toml"
    f.write_text(f"[tolerances]\n{body}\n[sampling]\nseed = {seed}\nsamples = {samples}\n")
    c = load_config(f)
    assert dataclasses.astuple(c.tolerances) == tuple(tz)
    assert (c.sampling.seed, c.sampling.samples) == (seed, samples)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=80))
def test_property__any_text_is_a_config_or_a_config_error(tmp_path_factory, text):
    f = tmp_path_factory.mktemp("c") / "c.toml"
    f.write_text(text, encoding="utf-8")
    try:
        load_config(f)
    except ConfigError as exc:
        assert str(f) in str(exc)
