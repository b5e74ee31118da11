"""Issue 21.2 for every table kind of the lake: a run whose file of any table (samples and results were
tested with the CLI in test_lake_index.py; here also assemblies, inspections, traces, lots, optimize and
nightly tables, ...) is deleted or holds fewer rows than its manifest is left out with a warning naming the
run and the file; reading that run is an error saying "damaged"; another run of the same table still
answers in full."""
from __future__ import annotations

import datetime as dt

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pipelines.lake import Lake, LakeError
from pipelines.lake.schema import TABLES, file_schema

#: every table a run writes (``runs`` is the lake's own catalog, not a run's table)
RUN_TABLES = sorted(t for t in TABLES if t != "runs")

_DEFAULTS = {pa.types.is_integer: 1, pa.types.is_floating: 0.5, pa.types.is_boolean: False,
             pa.types.is_string: "x", pa.types.is_large_string: "x"}


def _value(field: pa.Field):
    t = field.type
    if pa.types.is_list(t) or pa.types.is_large_list(t):
        return [_value(pa.field("item", t.value_type))]
    if pa.types.is_timestamp(t):
        return dt.datetime(2026, 1, 1)
    if pa.types.is_date(t):
        return dt.date(2026, 1, 1)
    for test, v in _DEFAULTS.items():
        if test(t):
            return v
    raise AssertionError(f"no test value for {field}")


def _rows(table: str, n: int = 3) -> pa.Table:
    schema = file_schema(table)
    return pa.Table.from_pylist([{f.name: _value(f) for f in schema} for _ in range(n)], schema=schema)


def _commit(lake: Lake, run_id: str, table: str) -> None:
    with lake.run("sample", {"table": table, "run": run_id}, run_id=run_id) as run:
        run.write(table, _rows(table))


@pytest.mark.parametrize("how", ["deleted", "fewer rows"])
@pytest.mark.parametrize("table", RUN_TABLES)
def test_a_damaged_file_of_any_table_leaves_its_run_out_with_a_warning(tmp_path, table, how):
    root = tmp_path / "lake"
    lake = Lake(root)
    _commit(lake, "bad", table)
    _commit(lake, "good", table)
    part = next((root / "runs" / "run_id=bad" / table).glob("*.parquet"))
    if how == "deleted":
        part.unlink()
    else:
        pq.write_table(pq.read_table(part).slice(0, 2), part)
    warnings: list[str] = []
    fresh = Lake(root, on_damaged=warnings.append)
    assert sorted(fresh.runs()["run_id"].to_list()) == ["good"]
    assert any("bad" in w and str(part) in w for w in warnings), warnings
    with pytest.raises(LakeError, match="damaged"):
        fresh.read(table, "bad")
    assert fresh.read(table).height == 3  # the good run, in full
