"""The loaded Monte Carlo over a config's zones (pipelines/jobs/loaded_mc.py)."""
import numpy as np

from engine.loaded import loaded_spec
from pipelines.settings.config import load_config
from pipelines.jobs.loaded_mc import loaded_monte_carlo, loaded_rates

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


def test_loaded_summaries__one_compiled_loop_gives_each_reducers_own_summary():
    """engine.loaded.loaded_summaries (the batch loop) against analyze_loaded(...).summary() per reducer,
    single disks with errors and a two-disk reducer with output pins: the same numbers."""
    from engine.casefile import load_case
    from engine.loaded import analyze_loaded, loaded_summaries
    from engine.records import one, single_disk_batch
    from pipelines.model.sampling import sample_geometry

    cfg = load_config("data/examples/thesis-class1-set1.toml")
    design = cfg.design.engine()
    g = sample_geometry(design, cfg.modification.engine(), cfg.tolerances.engine(), 11, 0, 3)
    deg = np.arange(0.0, 361.0, 30.0)
    batch = single_disk_batch(g)
    rows = loaded_summaries(batch, deg, SPEC, design.Rp)
    for i in range(3):
        s = analyze_loaded(one(batch, i), deg, SPEC, design.Rp, refine=False).summary()
        for k in rows:
            assert rows[k][i] == s[k], (k, i)
    two = load_case("data/examples/loaded/two_disk_output_pins_loaded.json")
    red = two.reducer()
    batch2 = type(red)(type(red.ring)(red.ring.x[None], red.ring.y[None], red.ring.r[None], red.ring.nc),
                       type(red.disks)(*(a[None] for a in red.disks)), red.traces,
                       type(red.output)(red.output.has_output, *(a[None] for a in red.output[1:])))
    rows = loaded_summaries(batch2, deg, two.loaded, two.design.Rp)
    s = analyze_loaded(red, deg, two.loaded, two.design.Rp, refine=False).summary()
    for k in rows:
        assert rows[k][0] == s[k], k
