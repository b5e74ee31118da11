"""Same inputs, same seed -> the same files; results independent of threads and batch size."""
from __future__ import annotations

import pyarrow.parquet as pq
import pytest

from pipelines.jobs.sample import write_samples
from pipelines.settings.config import load_config
from pipelines.jobs.evaluate import EvaluationSettings, evaluate_run
from pipelines.lake import Lake

CFG = ["sampling.samples=130", "sampling.seed=8", "modification.dRp=0.005", "modification.dRrp=0.01"]
SETTINGS = EvaluationSettings("exact", 0.0, 360.0, 30.0, 60.0, 260.0)


def _data_files(lake: Lake, run_id: str) -> dict[str, bytes]:
    d = lake.run_dir(run_id)
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*.parquet")) if p.name != "manifest.parquet"}


def test_identical_rerun__gives_byte_identical_sample_and_result_files(tmp_path):
    lake = Lake(tmp_path)
    cfg = load_config(assignments=CFG)
    write_samples(lake, cfg, run_id="s")
    evaluate_run(lake, "s", SETTINGS, run_id="e")
    first = {"s": _data_files(lake, "s"), "e": _data_files(lake, "e")}
    manifest = lake.read("runs").sort("run_id")
    write_samples(lake, cfg, run_id="s")
    evaluate_run(lake, "s", SETTINGS, run_id="e")
    assert _data_files(lake, "s") == first["s"] and set(first["s"]) == {"designs/part-00000.parquet",
                                                                          "samples/part-00000.parquet"}
    assert _data_files(lake, "e") == first["e"] and "results/part-00000.parquet" in first["e"]
    again = lake.read("runs").sort("run_id")
    same = ["run_id", "kind", "status", "seed", "parameters_json", "code_version", "tables_json"]
    assert again.select(same).equals(manifest.select(same))
    assert (again["created_at_utc"] > manifest["created_at_utc"]).all()


def test_results__do_not_depend_on_threads_or_batch_rows(tmp_path):
    lake = Lake(tmp_path)
    write_samples(lake, load_config(assignments=CFG), run_id="s", chunk_rows=40)
    evaluate_run(lake, "s", SETTINGS, run_id="one", threads=1, batch_rows=33)
    evaluate_run(lake, "s", SETTINGS, run_id="two", threads=2, batch_rows=500)
    a, b = (lake.read("results", r).drop("run_id") for r in ("one", "two"))
    assert a.equals(b)
    meta = pq.ParquetFile(lake.files("results", "one")[0]).metadata  # streamed: batches of <= 33 rows
    assert max(meta.row_group(i).num_rows for i in range(meta.num_row_groups)) <= 33 < meta.num_rows


def test_samples__do_not_depend_on_the_write_chunk(tmp_path):
    lake = Lake(tmp_path)
    cfg = load_config(assignments=CFG)
    write_samples(lake, cfg, run_id="a", chunk_rows=17)
    write_samples(lake, cfg, run_id="b")
    assert lake.read("samples", "a").drop("run_id").equals(lake.read("samples", "b").drop("run_id"))


def test_different_seed__gives_different_samples_and_run_ids(tmp_path):
    lake = Lake(tmp_path)
    a = write_samples(lake, load_config(assignments=CFG))
    b = write_samples(lake, load_config(assignments=[*CFG, "sampling.seed=9"]))
    assert a["run_id"].rsplit("-", 1)[1] != b["run_id"].rsplit("-", 1)[1]
    assert not lake.read("samples", a["run_id"]).drop("run_id").equals(lake.read("samples", b["run_id"]).drop("run_id"))
    with pytest.raises(ValueError, match="step_deg"):
        EvaluationSettings("exact", 0, 360, 0, None, None)
