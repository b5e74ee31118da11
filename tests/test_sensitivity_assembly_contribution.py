"""The contribution table of a Monte Carlo run of assemblies: the new errors, per disk, rank as they should."""
from __future__ import annotations

import numpy as np
import pytest

from engine.geometry import Design
from pipelines.settings.config import load_config
from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
from pipelines.lake import Lake
from pipelines.lake.assembly_convert import table_to_assembly
from pipelines.jobs.sample import write_samples
from pipelines.jobs.sensitivity.contribution import contribution_run, contribution_table
from pipelines.model.assembly_errors import errors_from_assembly
from pipelines.jobs.sensitivity.contribution_assembly import assembly_errors_from_draws
from pipelines.jobs.sensitivity.queries import run_query

OUTPUT = ["assembly.disks=2", "assembly.nw=8", "assembly.Rw=18.0", "assembly.rw=3.0", "assembly.rh=4.11"]
TINY = [f"tolerances.{k}=0.0005" for k in ("A_Rrp", "A_Rp", "Re", "D_A", "Fp", "A_A")] + [
    f"assembly.{k}=0.0005" for k in ("A_Rw", "A_Tw", "A_rw", "A_Rh", "A_Th", "A_rh")] + [
    "assembly.crank_phase_error_rad=0.00005"]


def _run(tmp_path, planted: list[str], samples: int = 160):
    lake = Lake(tmp_path / "lake")
    c = load_config(assignments=[f"sampling.samples={samples}", "sampling.step_deg=10.0", "modification.dRp=0.01",
                                 "modification.dRrp=0.03", *OUTPUT, *TINY, *planted])
    sample = write_samples(lake, c)["run_id"]
    evaluate_run(lake, sample, EvaluationSettings(step_deg=10.0, ke_limit_arcsec=None, backlash_limit_arcsec=None))
    return lake, sample


@pytest.mark.parametrize("planted, response, first, share", [
    (["assembly.A_rw=0.02"], "max_backlash_arcsec", {"A_rw"}, 0.3),  # every output pin's radius: the play
    (["assembly.A_Th=0.02"], "max_ke_arcsec", {"A_Th[disk 1]", "A_Th[disk 2]"}, 0.15),  # turns a disk on the output
    (["tolerances.A_A=0.02"], "max_backlash_arcsec", {"A_A[disk 1]", "A_A[disk 2]"}, 0.3),
    # the phase errors act on max KE through their difference (almost all interactions): on backlash alone
    (["assembly.crank_phase_error_rad=0.005"], "max_backlash_arcsec",
     {"crank_phase_error_rad[disk 1]", "crank_phase_error_rad[disk 2]"}, 0.1),
])
def test_a_planted_dominant_assembly_error_ranks_first(tmp_path, planted, response, first, share):
    lake, sample = _run(tmp_path, planted)
    rid = contribution_run(lake, sample)
    rows = run_query(lake, "contribution", run_id=rid).filter(response=response).sort("pareto_rank")
    errors = set(rows["error"])
    for name in ("A_Rrp", "Re", "D_A[disk 1]", "D_A[disk 2]", "crank_phase_error_rad[disk 2]", "A_Tw",
                 "A_rw", "A_Rh[disk 1]", "A_Th[disk 2]", "A_rh[disk 2]"):
        assert name in errors, name
    assert rows["error"][0] in first, rows.select("error", "share_pct").head(4)
    assert rows["share_of_variance"][0] > share
    assert "errors from draws" in rows["method"][0]


def test_the_regenerated_draws_and_the_geometry_give_the_same_errors(tmp_path):
    lake, sample = _run(tmp_path, ["assembly.A_Th=0.01", "assembly.crank_phase_error_rad=0.002"], samples=20)
    info = lake.run_info(sample)
    table = lake.read("samples", sample).sort("sample_index").to_arrow()
    g = table_to_assembly(table)
    index = np.arange(20)
    design = Design(10, 30.0, 3.0, 1.1)
    c = load_config(base=info["parameters"]["config"])
    draws = assembly_errors_from_draws(info, index, g, design, c.modification.engine())
    assert draws is not None
    back = errors_from_assembly(g, design, c.assembly.output())
    for k in ("D_A", "A_A", "crank_phase_error_rad", "A_Rw", "A_Tw", "A_rw", "A_Rh", "A_Th", "A_rh"):
        np.testing.assert_allclose(back[k], draws[k], atol=1e-9, err_msg=k)
    # a run whose geometry the draws do not rebuild falls back to the geometry
    wrong = dict(info, seed=info["seed"] + 1)
    assert assembly_errors_from_draws(wrong, index, g, design, c.modification.engine()) is None


def test_binding_and_interfering_samples_are_left_out(tmp_path):
    lake, sample = _run(tmp_path, ["assembly.A_rh=0.02", "assembly.A_Rh=0.02"], samples=120)
    results = lake.read("results")
    excluded = int((results["is_interfering"] | results["is_binding"].fill_null(False)).sum())
    table = contribution_table(lake, sample)
    assert set(table.column("n_interfering_excluded").to_pylist()) == {excluded}
    assert set(table.column("n_samples").to_pylist()) == {120 - excluded}
