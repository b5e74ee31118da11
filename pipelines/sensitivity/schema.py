"""Lake tables of the sensitivity work, registered with :func:`pipelines.lake.register_table`.

``sweep_points``  long table, one row per (sample, swept target): which sweep a sample of a
                  ``sensitivity`` run belongs to and the value of each swept parameter. The unit
                  of ``value`` is in ``unit`` (mm or deg), because one sweep may mix units.
``contributions`` one row per (source run, response, error): the share of the variance of max KE
                  or max backlash explained by each error alone (first-order group index), plus
                  one ``interactions`` row with the rest (see contribution.py).

Importing this module registers both tables (idempotent).
"""
from __future__ import annotations

import pyarrow as pa

from pipelines.lake import register_table


def _field(name: str, type_: pa.DataType, nullable: bool, doc: str) -> pa.Field:
    return pa.field(name, type_, nullable=nullable, metadata={"doc": doc})


SWEEP_POINTS = pa.schema([
    _field("run_id", pa.string(), False, "sensitivity run"),
    _field("sample_index", pa.int64(), False, "samples.sample_index / results.sample_index of the point"),
    _field("sweep_name", pa.string(), False, "sweep identifier, e.g. pin_radius, position_degree_1"),
    _field("sweep_title", pa.string(), False, "what the sweep varies, with its thesis table"),
    _field("axis", pa.int32(), False, "1 or 2: the sweep axis the target belongs to"),
    _field("axis_name", pa.string(), False, "axis label, e.g. 'angle step'"),
    _field("step_index", pa.int32(), False, "0-based position of the point along the axis"),
    _field("parameter", pa.string(), False, "swept parameter (pipelines/sensitivity/parameters.py)"),
    _field("target", pa.string(), False, "parameter with its pins, e.g. 'Re_theta_deg[pin 1]'"),
    _field("pins", pa.list_(pa.int32()), True, "1-based pins the parameter was set on; null if per reducer"),
    _field("value", pa.float64(), False, "value of the parameter at this point, in `unit`"),
    _field("unit", pa.string(), False, "unit of value and base_value: mm or deg"),
    _field("base_value", pa.float64(), True, "value of the parameter in the base case (null if it differs by pin)"),
])

CONTRIBUTIONS = pa.schema([
    _field("run_id", pa.string(), False, "contribution run"),
    _field("source_run_id", pa.string(), False, "Monte Carlo (or ingest) run whose samples were analysed"),
    _field("results_run_id", pa.string(), False, "run holding the results of those samples"),
    _field("response", pa.string(), False, "max_ke_arcsec or max_backlash_arcsec"),
    _field("error", pa.string(), False, "A_Rrp, A_Rp, Re, D_A, Fp, A_A, or 'interactions' (the rest)"),
    _field("description", pa.string(), False, "what the error is and how it was recovered"),
    _field("share_of_variance", pa.float64(), False, "fraction of Var(response) explained by the error alone"),
    _field("n_samples", pa.int64(), False, "non-interfering samples used"),
    _field("n_interfering_excluded", pa.int64(), False, "interfering samples left out (no max KE/BL)"),
    _field("response_std_arcsec", pa.float64(), False, "standard deviation of the response over the samples"),
    _field("method", pa.string(), False, "estimator (see pipelines/sensitivity/contribution.py)"),
])

register_table("sweep_points", SWEEP_POINTS)
register_table("contributions", CONTRIBUTIONS)
