"""Writing an :class:`Inspection` into the lake as one ``ingest`` run, once per input set.

The run holds ``designs`` (one row, no tolerance zones: the parts are measured), ``inspections``
(every measured value, long), ``assemblies`` (which part is where), ``lots`` (the lot's name, one
row; a table of its own, so that lakes of older ingest runs read unchanged) and ``samples`` (one row per
reducer, ``serial`` = reducer serial), so ``cyclo evaluate RUN`` treats it like a Monte Carlo run.
Its parameters carry ``content_sha256`` (the normalised content) and ``input_sha256`` (that, the
design and the modification): ingesting the same lot again, in whatever form, finds that run and
writes nothing; a lot whose reducer serials are in an ingest run of other content is refused. Both checks run under the lake's lock together with
the commit (:func:`ingest_guard`), so two concurrent ingests of one lot commit it once.
"""
from __future__ import annotations

import json
from pathlib import Path

import polars as pl

from ..guards import Need, check_fits, sample_row_bytes
from ...lake import Lake, LakeError
from ...lake.find import runs_with
from ...lake.store import RunConflict
from ...lake.convert import design_to_table, geometry_to_table
from .inspection import Inspection


def default_lot(paths) -> str:
    """The lot name of an ingest without ``--lot``: the input folder's name (a file's parent folder)."""
    first = Path(paths[0]).resolve()
    return (first if first.is_dir() else first.parent).name or str(first)


def find_ingest(lake: Lake, input_sha256: str) -> str | None:
    """Run id of the committed ingest run of these inputs, or None."""
    found = runs_with(lake, "ingest", input_sha256=input_sha256)
    return found[0] if found else None


class AlreadyIngested(RunConflict):
    """This lot is in the lake already (``existing``: its ingest run)."""


class LotNameTaken(LakeError):
    """An explicitly given lot name is already the name of another ingest run (``existing``)."""

    def __init__(self, message: str, existing: str):
        super().__init__(message)
        self.existing = existing


def lot_names(lake: Lake, skip_input_sha256: str | None = None) -> dict[str, str]:
    """Lot name -> the committed ingest run that carries it (the oldest, if an older lake has two).

    Runs whose ``input_sha256`` is ``skip_input_sha256`` (this very lot, which is then a no-op) do not count.
    """
    runs = lake.runs(kind="ingest").sort("created_at_utc", descending=True)
    out: dict[str, str] = {}
    for run_id, parameters in zip(runs["run_id"], runs["parameters_json"]):
        p = json.loads(parameters)
        if p.get("lot") is not None and not (skip_input_sha256 and p.get("input_sha256") == skip_input_sha256):
            out[p["lot"]] = run_id
    return out


def available_lot(lake: Lake, lot: str, given: bool, input_sha256: str | None = None) -> str:
    """The name this lot will carry: lot names are unique in a lake (issue 22.5: two lots called ``csv``
    were merged by queries and listed twice on index.html).

    A name the user gave (``--lot``, ``[ingest] lot``) that another ingest run carries raises
    :class:`LotNameTaken`; a default name (the folder's) that is taken becomes ``<name>-2``, ``-3``, ...
    ``input_sha256``: this lot's identity (its own earlier ingest does not take the name).
    """
    taken = lot_names(lake, input_sha256)
    if lot not in taken:
        return lot
    if given:
        raise LotNameTaken(f"lot name {lot!r} is already the name of ingest run {taken[lot]} (other input): lot names "
                           "are unique in a lake; choose another --lot", taken[lot])
    k = 2
    while f"{lot}-{k}" in taken:
        k += 1
    return f"{lot}-{k}"


def serials_in_lake(lake: Lake, serials: list[str], content_sha256: str | None = None) -> dict[str, str]:
    """Of ``serials``, those that are reducers of a committed ingest run of other content: serial -> run id.

    Runs of the same ``content_sha256`` (the same lot ingested with another design or
    modification) do not count.
    """
    wanted, found = set(serials), {}
    runs = lake.runs(kind="ingest")
    for run_id, parameters in zip(runs["run_id"], runs["parameters_json"]):
        if content_sha256 and json.loads(parameters).get("content_sha256") == content_sha256:
            continue
        for serial in lake.read("samples", run_id, columns=["serial"])["serial"]:
            if serial in wanted:
                found.setdefault(serial, run_id)
    return found


def ingest_guard(inspection: Inspection, force: bool = False, lot: str | None = None):
    """The check run under the lake's lock before the ingest run is staged and again at its commit.

    Raises :class:`AlreadyIngested` (``existing`` = the earlier run) if this lot was ingested already,
    and :class:`LakeError` if some of its reducer serials are in another ingest run; ``force``
    skips both. :class:`LotNameTaken` if ``lot`` is the name of another ingest run (also with ``force``).
    """
    def guard(lake: Lake) -> None:
        if lot is not None:  # unique names, --force or not (a concurrent ingest may have taken it since)
            taken = lot_names(lake, None if force else inspection.input_sha256)
            if lot in taken:
                raise LotNameTaken(f"lot name {lot!r} was taken meanwhile by ingest run {taken[lot]}: lot names are "
                                   "unique in a lake; run the ingest again (or choose another --lot)", taken[lot])
        if force:
            return
        earlier = find_ingest(lake, inspection.input_sha256)
        if earlier is not None:
            raise AlreadyIngested(f"already ingested as run {earlier}", earlier)
        clash = serials_in_lake(lake, inspection.serials, inspection.content_sha256)
        if clash:
            names = sorted(clash)
            shown = ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
            runs = ", ".join(sorted(set(clash.values())))
            raise LakeError(f"reducer serial(s) {shown} are already in the lake, ingested by run(s) {runs} from other "
                            "input: the same lot in another form, or reused serials? Use --force to ingest anyway")
    return guard


def run_parameters(inspection: Inspection, config: dict, max_deviation_mm: float, lot: str | None = None,
                   zones_source: str | None = None) -> dict:
    return {
        "lot": lot,
        **({"zones_source": zones_source} if zones_source else {}),
        "input_sha256": inspection.input_sha256,
        "content_sha256": inspection.content_sha256,
        "config": config,
        "max_deviation_mm": max_deviation_mm,
        "files": [{"path": f.path, "sha256": f.sha256, "format": f.format, "table": f.table}
                  for f in sorted(inspection.files, key=lambda f: f.sha256)],
        "reducers": len(inspection.serials),
    }


def ingest_need(inspection: Inspection) -> Need:
    """Disk of an ingest run: the inspections rows hold each value with its file and line (about twice
    the input's bytes) and one samples row per reducer."""
    size = sum(Path(f.path).stat().st_size for f in inspection.files if Path(f.path).is_file())
    g = inspection.geometry
    disks = getattr(g, "disks", 1)
    return Need(f"ingest of {len(inspection.serials):,} reducers", 2 * size + g.n * disks * sample_row_bytes(g.nc))


def write_inspection(lake: Lake, inspection: Inspection, config: dict, max_deviation_mm: float,
                     run_id: str | None = None, limits: tuple[float | None, float | None] = (None, None),
                     force: bool = False, lot: str | None = None, zones_source: str | None = None,
                     lot_given: bool = False) -> str:
    """Commit ``inspection`` as a new ``ingest`` run; returns its run id (nothing visible on error).

    ``lot`` names the lot (the run's ``lot`` parameter and its one row of the ``lots`` table), made
    unique by :func:`available_lot` (``lot_given``: the user chose it, so a taken name is refused).
    Unless ``force``, refuses (see :func:`ingest_guard`) a lot already in the lake, whatever its name.
    """
    if lot is not None:
        earlier = None if force else find_ingest(lake, inspection.input_sha256)
        if earlier is not None:
            raise AlreadyIngested(f"already ingested as run {earlier}", earlier)
        lot = available_lot(lake, lot, lot_given, None if force else inspection.input_sha256)
    parameters = run_parameters(inspection, config, max_deviation_mm, lot, zones_source)
    check_fits(ingest_need(inspection), lake.root)  # before any writing
    with lake.run("ingest", parameters, seed=None, run_id=run_id, guard=ingest_guard(inspection, force, lot)) as run:
        run.write("designs", design_to_table(inspection.design, inspection.modification, None, *limits))
        run.write("inspections", inspection.inspections_frame())
        run.write("assemblies", inspection.assemblies_frame())
        if lot is not None:
            run.write("lots", pl.DataFrame({"lot": [lot]}, schema={"lot": pl.String}))
        if inspection.layout.is_assembly:  # N disks, output pins: the assembly list columns (docs/assemblies.md)
            from ...lake.assembly_convert import assembly_to_table

            run.write("samples", assembly_to_table(inspection.geometry, serials=inspection.serials))
        else:
            run.write("samples", geometry_to_table(inspection.geometry, serials=inspection.serials))
        if inspection.traces is not None:
            run.write("disk_traces", inspection.traces.frame)
    return run.run_id
