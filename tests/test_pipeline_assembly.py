"""Assemblies in the pipelines: [assembly] config, samples list columns, evaluation, binding as a failure."""
from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from engine.assembly_batch import evaluate_assemblies
from engine.errors import is_failure
from pipelines.model.assembly_sampling import sample_assemblies
from pipelines.settings.config import ConfigError, load_config
from pipelines.jobs.evaluate import EvaluationSettings, assembly_grid_deg, evaluate_run
from pipelines.jobs.optimize.config import load_optimize_config
from pipelines.lake import Lake
from pipelines.lake.assembly_convert import table_to_assembly
from pipelines.lake.schema import ASSEMBLY_COLUMNS, SAMPLES_DISK_COLUMNS, SAMPLES_OUTPUT_COLUMNS
from pipelines.lake.queries import run_query
from pipelines.jobs.sample import write_samples
from pipelines.model.sampling import sample_geometry

from legacy_lake import old_writer

OUTPUT = ["assembly.nw=8", "assembly.Rw=18.0", "assembly.rw=3.0", "assembly.rh=4.11"]


def _config(*assignments, samples=24):
    return load_config(assignments=[f"sampling.samples={samples}", "sampling.step_deg=10.0", *assignments])


def test_default_assembly_section_is_the_single_disk_and_left_out_of_run_parameters():
    c = load_config()
    assert c.assembly.disks == 1 and c.assembly.output() is None and not c.assembly.is_assembly
    assert "assembly" not in c.as_dict()
    two = load_config(assignments=["assembly.disks=2"])
    assert two.as_dict()["assembly"]["disks"] == 2
    assert set(two.assembly.zones()) == {"crank_phase_error_rad", "A_Rw", "A_Tw", "A_rw", "A_Rh", "A_Th", "A_rh"}


@pytest.mark.parametrize("assignments, where", [
    (["assembly.disks=0"], "[assembly] disks"),
    (["assembly.nw=8", "assembly.Rw=18.0", "assembly.rw=3.0"], "[assembly] rh"),
    ([*OUTPUT[:3], "assembly.rh=4.0"], "[assembly] rh"),  # rh − rw < e
    (["assembly.A_Rh=-0.001"], "[assembly] A_Rh"),
])
def test_bad_assembly_keys_name_the_key(assignments, where):
    with pytest.raises(ConfigError, match=rf"\{where}"):
        load_config(assignments=assignments)


def test_assembly_samples_round_trip_and_disk_one_is_the_single_disk_draw(tmp_path):
    lake = Lake(tmp_path / "lake")
    c = _config("assembly.disks=2", *OUTPUT)
    run = write_samples(lake, c)["run_id"]
    table = lake.read("samples", run).to_arrow()
    back = table_to_assembly(table)
    a = c.assembly
    direct = sample_assemblies(c.design.engine(), c.modification.engine(), 2, a.output(),
                               {**c.tolerances.engine().as_dict(), **a.zones()}, c.sampling.seed, 0, 24)
    for field in ("pin_x_mm", "pin_radius_mm", *ASSEMBLY_COLUMNS):
        np.testing.assert_array_equal(getattr(back, field), getattr(direct, field), err_msg=field)
    single = sample_geometry(c.design.engine(), c.modification.engine(), c.tolerances.engine(), c.sampling.seed, 0, 24)
    np.testing.assert_array_equal(back.profile_eg_mm[:, 0], single.profile_eg_mm)
    np.testing.assert_array_equal(back.tooth_angle_rad[:, 0], single.tooth_angle_rad)
    assert not np.array_equal(back.profile_eg_mm[:, 1], single.profile_eg_mm)
    assert table.column("hole_x_mm").type.value_type.value_type.id == table.column("pin_x_mm").type.value_type.id


def test_single_disk_samples_are_the_one_disk_layout_with_the_ideal_output(tmp_path):
    """One layout for every reducer (issue 19.5): a single disk is N = 1 per-disk lists, its output null."""
    lake = Lake(tmp_path / "lake")
    c = _config()
    run = write_samples(lake, c)["run_id"]
    table = lake.read("samples", run)
    assert table["disks"].to_list() == [1] * table.height
    for col in SAMPLES_DISK_COLUMNS[1:]:
        assert table[col].null_count() == 0 and table[col].list.len().to_list() == [1] * table.height, col
    for col in SAMPLES_OUTPUT_COLUMNS:
        assert table[col].null_count() == table.height, col
    single = sample_geometry(c.design.engine(), c.modification.engine(), c.tolerances.engine(), c.sampling.seed, 0, 24)
    np.testing.assert_array_equal(np.array([v[0] for v in table["disk_profile_generating_eccentricity_mm"].to_list()]),
                                  single.profile_eg_mm)


def test_evaluate_assembly_run_equals_the_engine_and_counts_binding(tmp_path):
    lake = Lake(tmp_path / "lake")
    c = _config("assembly.disks=2", "assembly.crank_phase_error_rad=0.05", "modification.dRp=0.0",
                "modification.dRrp=0.005", samples=40)
    run = write_samples(lake, c)["run_id"]
    settings = EvaluationSettings.from_config(c)
    summary = evaluate_run(lake, run, settings, threads=1)
    results = lake.read("results", summary["run_id"]).sort("sample_index")
    a = c.assembly
    g = sample_assemblies(c.design.engine(), c.modification.engine(), 2, None,
                          {**c.tolerances.engine().as_dict(), **a.zones()}, c.sampling.seed, 0, 40)
    assert settings.maxima == "refined"  # the default: refined maxima of the output, on a grid of at most 1°
    out = evaluate_assemblies(g, assembly_grid_deg(settings), "exact", refine=True)
    np.testing.assert_array_equal(results["max_ke_arcsec"].fill_null(np.nan).to_numpy(), out["max_ke_arcsec"])
    np.testing.assert_array_equal(results["is_binding"].to_numpy(), out["is_binding"])
    assert 0 < out["is_binding"].sum() < 40, "the case must have binding and free assemblies"
    expected_ke = is_failure(out["is_interfering"], out["max_ke_arcsec"], settings.ke_limit_arcsec,
                             is_binding=out["is_binding"])
    np.testing.assert_array_equal(results["is_ke_failure"].to_numpy(), expected_ke)
    bound = results.filter(results["is_binding"])
    assert bound["is_ke_failure"].all() and bound["is_backlash_failure"].all()
    assert (bound["max_binding_overlap_arcsec"] > 0).all()
    assert lake.run_info(summary["run_id"])["parameters"]["maxima_method"] == "refined"
    assert set(results["maxima_method"]) == {"refined"}
    row = run_query(lake, "reliability", {"run_id": summary["run_id"], "ke_limit_arcsec": 1e6,
                                           "backlash_limit_arcsec": 1e6}).to_dicts()[0]
    assert row["n_binding"] == int(out["is_binding"].sum())
    assert row["n_ke_failures"] == row["n_backlash_failures"] == int((out["is_binding"] | out["is_interfering"]).sum())


def test_is_failure_binding_defaults_to_the_single_disk_rule():
    ke = np.array([10.0, 10.0, 200.0])
    assert is_failure(np.zeros(3, bool), ke, 150.0).tolist() == [False, False, True]
    assert is_failure(np.zeros(3, bool), ke, 150.0, is_binding=np.array([False, True, False])).tolist() \
        == [False, True, True]


def test_lakes_written_before_the_assembly_columns_stay_readable(tmp_path):
    """A lake from before assemblies: scalar single-disk columns only (the old writer without ``disks``,
    the per-disk lists, the output and the binding columns) reads in the one layout and evaluates alike."""
    lake = Lake(tmp_path / "lake")
    run = write_samples(lake, _config())["run_id"]
    first = evaluate_run(lake, run, EvaluationSettings(step_deg=10.0), threads=1)["run_id"]
    new = ("disks", *ASSEMBLY_COLUMNS.values())
    for f in lake.files("samples", run):
        pq.write_table(old_writer(pq.read_table(f)).drop_columns(list(new)), f)
    for f in lake.files("results", first):
        pq.write_table(pq.read_table(f).drop_columns(["is_binding", "max_binding_overlap_arcsec"]), f)
    # a lake written before these columns was also written before the run index: it is built from the files
    (lake.root / "_index.parquet").unlink()
    lake = Lake(lake.root)
    assert lake.read("samples", run)["disks"].to_list() == [1] * 24
    assert lake.read("results", first)["is_binding"].null_count() == 24
    again = evaluate_run(lake, run, EvaluationSettings(step_deg=10.0), threads=1)["run_id"]
    a = lake.read("results", first).drop("run_id", "is_binding", "max_binding_overlap_arcsec")
    b = lake.read("results", again).drop("run_id", "is_binding", "max_binding_overlap_arcsec")
    assert a.equals(b)
    row = run_query(lake, "reliability", {"run_id": first}).to_dicts()[0]
    assert row["n_binding"] == 0 and row["n_samples"] == 24


def test_optimising_an_assembly__is_an_assembly_problem_not_silently_single_disk(tmp_path):
    cfg = tmp_path / "two.toml"
    cfg.write_text("[assembly]\ndisks = 2\n")
    _, problem = load_optimize_config(cfg)
    assert problem.assembly.disks == 2 and "crank_phase_error_rad" in problem.variable_names
