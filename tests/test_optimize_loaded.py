"""cyclo optimize with a [loaded] section (issue 20): the optimiser does not take loaded limits as constraints
yet, so a limit is refused (exit 2, one line naming the file and the key, nothing written) for either driver
instead of a recommendation that silently ignores it; a [loaded] section without limits changes nothing."""
from __future__ import annotations

import pytest
from typer.testing import CliRunner

from pipelines.cli import app
from pipelines.jobs.optimize.config import LOADED_LIMIT_KEYS, check_no_loaded_limits, load_optimize_config
from pipelines.settings.config import ConfigError, load_config

runner = CliRunner()
LOADED = "[loaded]\nrated_torque_Nm = 50\nface_width_mm = 10\n"


@pytest.mark.parametrize("driver", ["scipy-direct", "margin"])
@pytest.mark.parametrize("key, value", [("lost_motion_arcmin", 1.0), ("min_rigidity_Nm_per_arcmin", 10.0),
                                        ("allowable_hertz_MPa", 1500.0)])
def test_optimize_with_a_loaded_limit__exit_2_naming_the_key_nothing_written(tmp_path, driver, key, value):
    path = tmp_path / "opt.toml"
    path.write_text(f'[optimize]\ndriver = "{driver}"\nmax_failure_rate = 0.1\n{LOADED}{key} = {value}\n')
    lake = tmp_path / "lake"
    result = runner.invoke(app, ["optimize", "--config", str(path), "--lake", str(lake)])
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert str(path) in lines[0] and f"[loaded] {key}" in lines[0] and driver in lines[0]
    assert "Traceback" not in result.stderr + result.stdout
    assert not lake.exists()  # refused before any work


def test_loaded_section_without_limits__is_accepted_by_the_optimiser(tmp_path):
    path = tmp_path / "opt.toml"
    path.write_text(f"[optimize]\nmax_failure_rate = 0.1\n{LOADED}")
    _, problem = load_optimize_config(path)
    assert problem.ke_limit_arcsec > 0  # resolved as before


def test_check_no_loaded_limits__every_limit_key_of_the_section():
    check_no_loaded_limits(load_config(assignments=[]))  # no [loaded]: nothing to refuse
    for key in LOADED_LIMIT_KEYS:
        cfg = load_config(assignments=["loaded.rated_torque_Nm=50", "loaded.face_width_mm=10", f"loaded.{key}=2"])
        with pytest.raises(ConfigError, match=rf"\[loaded\] {key}: the optimiser does not take loaded limits"):
            check_no_loaded_limits(cfg)
