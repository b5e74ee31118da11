"""The loaded Monte Carlo over a config's zones (pipelines/loaded_mc.py)."""
import numpy as np

from engine.loaded import loaded_spec
from pipelines.config import load_config
from pipelines.loaded_mc import loaded_monte_carlo, loaded_rates

SPEC = loaded_spec({"rated_torque_Nm": 50, "face_width_mm": 10})


def test_loaded_monte_carlo__same_seed_same_table_and_rates_with_their_interval():
    cfg = load_config("data/examples/thesis-class1-set1.toml")
    deg = np.arange(0.0, 361.0, 60.0)
    a = loaded_monte_carlo(cfg, SPEC, 4, 7, deg)
    b = loaded_monte_carlo(cfg, SPEC, 4, 7, deg)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True)
    c = loaded_monte_carlo(cfg, SPEC, 4, 8, deg)
    assert not np.array_equal(a["max_lost_motion_arcmin"], c["max_lost_motion_arcmin"])
    median = float(np.median(a["max_lost_motion_arcmin"]))
    rates = loaded_rates(a, lost_motion_arcmin=median, allowable_hertz_MPa=1e6)
    lm = rates["lost_motion"]
    assert lm["failures"] == int((a["max_lost_motion_arcmin"] > median).sum()) and lm["n"] == 4
    assert lm["ci_low"] <= lm["rate"] <= lm["ci_high"]
    assert rates["hertz"]["failures"] == 0 and rates["hertz"]["ci_low"] == 0.0 and "rigidity" not in rates
