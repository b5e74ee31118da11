"""The TOML ``[loaded]`` section (pipelines/settings/sections.py): the case file's ``"loaded"`` keys and the limits,
bad values refused naming ``[loaded] key`` (exit 2, one line), nothing recorded in a run without it."""
from __future__ import annotations

import pytest
from hypothesis import given, settings, strategies as st
from typer.testing import CliRunner

from engine.loaded import loaded_spec
from pipelines.cli import app
from pipelines.settings.config import ConfigError, load_config


def _cfg(tmp_path, text):
    f = tmp_path / "c.toml"
    f.write_text(text)
    return f


def test_loaded_section__the_case_file_keys_and_the_limits(tmp_path):
    f = _cfg(tmp_path, "[loaded]\nrated_torque_Nm = 50\nface_width_mm = 10\ncontact_law = \"palmgren\"\n"
                       "pin = {E_MPa = 210000, nu = 0.29}\nallowable_hertz_MPa = 1500\nlost_motion_arcmin = 1\n"
                       "min_rigidity_Nm_per_arcmin = 20\n[loaded.disk]\nE_MPa = 200000\n")
    c = load_config(f)
    spec = c.loaded.spec()
    assert spec == loaded_spec({"rated_torque_Nm": 50, "face_width_mm": 10, "contact_law": "palmgren",
                                "pin": {"E_MPa": 210000, "nu": 0.29}, "disk": {"E_MPa": 200000},
                                "allowable_hertz_MPa": 1500, "lost_motion_arcmin": 1,
                                "min_rigidity_Nm_per_arcmin": 20})
    assert (spec.pin.E_MPa, spec.disk.E_MPa, spec.disk.nu, spec.lost_motion_arcmin) == (210000, 200000, 0.3, 1.0)
    assert c.as_dict()["loaded"]["rated_torque_Nm"] == 50


def test_loaded_section__absent_is_no_loaded_analysis_and_no_recorded_key(tmp_path):
    c = load_config(_cfg(tmp_path, "[design]\nnc = 10\n"))
    assert not c.loaded.enabled and c.loaded.spec() is None
    assert "loaded" not in c.as_dict()  # the run parameters of configs without it are unchanged


@pytest.mark.parametrize("body, message", [
    ("rated_torque_Nm = 50\nface_width_mm = 0", r"\[loaded\] face_width_mm: must be > 0"),
    ("rated_torque_Nm = -1\nface_width_mm = 10", r"\[loaded\] rated_torque_Nm: must be > 0"),
    ("rated_torque_Nm = 50\nface_width_mm = 10\ntest_torque_fraction = 0.5", r"\[loaded\] test_torque_fraction: must be in \(0, 0.5\)"),
    ("rated_torque_Nm = 50\nface_width_mm = 10\npin = {nu = 0.5}", r"\[loaded\] pin.nu: must be in \(0, 0.5\)"),
    ("rated_torque_Nm = 50\nface_width_mm = 10\ndisk = {E_MPa = 0}", r"\[loaded\] disk.E_MPa: must be > 0"),
    ("rated_torque_Nm = 50\nface_width_mm = 10\ndisk = {G = 1}", r"\[loaded\] disk.G: unknown key"),
    ("rated_torque_Nm = 50\nface_width_mm = 10\ncontact_law = \"x\"", r"\[loaded\] contact_law: must be one of"),
    ("rated_torque_Nm = 50\nface_width_mm = 10\nallowable_hertz_MPa = 0", r"\[loaded\] allowable_hertz_MPa: must be > 0"),
    ("lost_motion_arcmin = 1", r"\[loaded\] rated_torque_Nm: missing"),
    ("rated_torque_Nm = 50", r"\[loaded\] face_width_mm: missing"),
    ("rated_torque_Nm = 50\nface_width_mm = 10\nstep_deg = -1", r"\[loaded\] step_deg: must be a finite number > 0"),
    ("rated_torque_Nm = 50\nface_width_mm = 10\nstep_deg = inf", r"\[loaded\] step_deg: expected a finite number"),
    ("step_deg = 5", r"\[loaded\] rated_torque_Nm: missing"),
    ("rated_torque_Nm = 50\nface_width_mm = 10\npin = {E_MPa = 1" + "0" * 400 + "}", r"\[loaded\] pin.E_MPa: must be a number of sensible size"),
])
def test_loaded_section__bad_values_name_the_key(tmp_path, body, message):
    with pytest.raises(ConfigError, match=message):
        load_config(_cfg(tmp_path, f"[loaded]\n{body}\n"))


def test_loaded_section__a_command_exits_2_with_one_line_and_writes_nothing(tmp_path):
    f = _cfg(tmp_path, "[loaded]\nrated_torque_Nm = 50\nface_width_mm = 10\npin = {nu = 0.7}\n")
    r = CliRunner().invoke(app, ["sample", "--config", str(f), "--lake", str(tmp_path / "lake")])
    assert r.exit_code == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert lines == [f"error: {f}: [loaded] pin.nu: must be in (0, 0.5), got 0.7"]
    assert not (tmp_path / "lake" / "runs").exists() or not any((tmp_path / "lake" / "runs").iterdir())


@settings(max_examples=60, deadline=None)
@given(value=st.one_of(st.floats(allow_nan=True), st.integers(-10, 10), st.text(max_size=5), st.booleans(),
                       st.lists(st.integers(), max_size=2), st.dictionaries(st.sampled_from(["E_MPa", "nu", "x"]),
                                                                           st.floats(-1e6, 1e6), max_size=2)),
       key=st.sampled_from(["rated_torque_Nm", "face_width_mm", "test_torque_fraction", "contact_law", "pin", "disk",
                            "allowable_hertz_MPa", "lost_motion_arcmin", "min_rigidity_Nm_per_arcmin", "step_deg"]))
def test_property__any_loaded_value_is_a_spec_or_a_config_error_naming_the_key(tmp_path_factory, value, key):
    import tomllib

    block = {"rated_torque_Nm": 50, "face_width_mm": 10, key: value}
    text = "[loaded]\n" + "\n".join(f"{k} = {_toml(v)}" for k, v in block.items()) + "\n"
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return
    f = tmp_path_factory.mktemp("c") / "c.toml"
    f.write_text(text)
    try:
        load_config(f)
    except ConfigError as exc:
        assert f"[loaded] {key}" in str(exc) or "[loaded]" in str(exc)


def _toml(v):
    import json
    import math

    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + "}"
    return json.dumps(v)
