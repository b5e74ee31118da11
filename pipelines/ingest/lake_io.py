"""Writing an :class:`Inspection` into the lake as one ``ingest`` run, once per input set.

The run holds ``designs`` (one row, no tolerance zones: the parts are measured), ``inspections``
(every measured value, long), ``assemblies`` (which part is where) and ``samples`` (one row per
reducer, ``serial`` = reducer serial), so ``cyclo evaluate RUN`` treats it like a Monte Carlo run.
Its parameters carry ``input_sha256`` (file contents + design + modification): ingesting the same
inputs again finds that run and writes nothing.
"""
from __future__ import annotations

from ..lake import Lake
from ..lake.find import runs_with
from ..lake.convert import design_to_table, geometry_to_table
from .inspection import Inspection


def find_ingest(lake: Lake, input_sha256: str) -> str | None:
    """Run id of the committed ingest run of these inputs, or None."""
    found = runs_with(lake, "ingest", input_sha256=input_sha256)
    return found[0] if found else None


def run_parameters(inspection: Inspection, config: dict, max_deviation_mm: float) -> dict:
    return {
        "input_sha256": inspection.input_sha256,
        "config": config,
        "max_deviation_mm": max_deviation_mm,
        "files": [{"path": f.path, "sha256": f.sha256, "format": f.format, "table": f.table}
                  for f in sorted(inspection.files, key=lambda f: f.sha256)],
        "reducers": len(inspection.serials),
    }


def write_inspection(lake: Lake, inspection: Inspection, config: dict, max_deviation_mm: float,
                     run_id: str | None = None, limits: tuple[float | None, float | None] = (None, None)) -> str:
    """Commit ``inspection`` as a new ``ingest`` run; returns its run id (nothing visible on error)."""
    parameters = run_parameters(inspection, config, max_deviation_mm)
    with lake.run("ingest", parameters, seed=None, run_id=run_id) as run:
        run.write("designs", design_to_table(inspection.design, inspection.modification, None, *limits))
        run.write("inspections", inspection.inspections_frame())
        run.write("assemblies", inspection.assemblies_frame())
        run.write("samples", geometry_to_table(inspection.geometry, serials=inspection.serials))
    return run.run_id
