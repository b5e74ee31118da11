"""``cyclo ingest PATH...``: measured parts (CMM inspection) into the lake as reducer samples."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..settings.config import ConfigError, load_config
from ..jobs.ingest import DEFAULT_MAX_DEVIATION_MM, IngestError, Layout, load_inspection
from ..lake import Lake, LakeError
from .common import checked_run_id, LakeOption, ReplaceOption, fail


def ingest_command(
    paths: Annotated[list[Path], typer.Argument(help="Inspection files or directories: CSV files of the layout in docs/inspection-format.md, Q-DAS AQDEF .dfq, or .dfd (read with its .dfx). A directory contributes its .csv/.dfq/.dfd files; other files there are skipped.", show_default=False)],
    config: Annotated[Optional[Path], typer.Option("--config", "-c", help="TOML file whose \\[design] (nc, Rp, Rrp, e) and \\[modification] (dRp, dRrp) describe the reducers; \\[sampling] and \\[limits] become the defaults of `cyclo evaluate`.")] = None,
    nc: Annotated[Optional[int], typer.Option("--nc", help="Disk teeth (overrides \\[design] nc; np = nc + 1 pins and holes).")] = None,
    Rp: Annotated[Optional[float], typer.Option("--Rp", help="Nominal pin-circle radius, mm (overrides \\[design] Rp).")] = None,
    Rrp: Annotated[Optional[float], typer.Option("--Rrp", help="Nominal pin radius, mm (overrides \\[design] Rrp).")] = None,
    e: Annotated[Optional[float], typer.Option("--e", help="Nominal crank eccentricity, mm (overrides \\[design] e).")] = None,
    dRp: Annotated[Optional[float], typer.Option("--dRp", help="Disk profile pin-circle modification, mm (overrides \\[modification] dRp).")] = None,
    dRrp: Annotated[Optional[float], typer.Option("--dRrp", help="Disk profile equidistant modification, mm (overrides \\[modification] dRrp).")] = None,
    set_: Annotated[Optional[list[str]], typer.Option("--set", help="Override any config key, e.g. --set limits.ke_arcsec=120 (repeatable).")] = None,
    max_deviation_mm: Annotated[float, typer.Option(min=0.0, help="Plausibility window: a measured value further than this from its nominal (hole centres, radii, eccentricity; angles as arc at Rp) is an error — it catches wrong units, hole numbering and frames.")] = DEFAULT_MAX_DEVIATION_MM,
    check: Annotated[bool, typer.Option("--check", help="Only read and check the files (part files alone are fine: no assembly table needed); write nothing to the lake.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Ingest again even if these files (same normalised contents, design and modification) were already ingested, or their reducer serials are in the lake from other input.")] = False,
    plot: Annotated[Optional[Path], typer.Option(help="Write a PNG of the measured deviations against the \\[tolerances] zones.")] = None,
    lot: Annotated[Optional[str], typer.Option("--lot", help="Lot name stored with the run (shown by `cyclo query runs`, `cyclo query lots`, reports). Default: \\[ingest] lot, else the name of the input folder. Lot names are unique in a lake: a name given here or in \\[ingest] that another lot carries is refused, a folder's name that is taken becomes NAME-2 (said so); a lot already ingested keeps its name (another --lot is refused).")] = None,
    run_id: Annotated[Optional[str], typer.Option(callback=checked_run_id, help="Run id to write (default ingest-<UTC time>-<hash>); an existing ingest run of that id that no run was derived from is replaced.")] = None,
    replace: ReplaceOption = False,
    lake: LakeOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print only a JSON summary on stdout.")] = False,
) -> None:
    """Ingest measured parts and the assembly table: each reducer becomes one sample.

    Every bad value of every file is reported (file, line, field) in one message, and then nothing is written (exit 2). The same files ingested again (same contents, design and modification) are a no-op that names the earlier run. Evaluate the run like a Monte Carlo one: `cyclo evaluate RUN`. Layout and examples: docs/inspection-format.md, data/examples/inspection/.

    Exit codes: 0 ingested, checked or already ingested, 2 bad file, value or config (every problem listed), 130 interrupted (nothing written).
    """
    if not math.isfinite(max_deviation_mm):
        fail(f"--max-deviation-mm: must be a finite number of mm, got {max_deviation_mm}")
    if lot is not None:  # refused as --lot, not as the config file's [ingest] lot; shown escaped
        from ..settings.sections import IngestSection, SettingError

        try:
            IngestSection(lot=lot)
        except SettingError as exc:
            fail(f"--lot {ascii(lot)[:80]}: {exc.message}")
    if plot is not None:  # before any work; a name without .png would get one appended by matplotlib
        from ..support.outputs import OutputError, check_output_file

        try:
            check_output_file(plot, "--plot", suffix=".png", make_folders=True)
        except OutputError as exc:
            fail(str(exc))
    overrides = {"ingest.lot": lot, "design.nc": nc, "design.Rp": Rp, "design.Rrp": Rrp, "design.e": e,
                 "modification.dRp": dRp, "modification.dRrp": dRrp}
    try:
        cfg = load_config(config, overrides, set_ or [])
        design, modification = cfg.design.engine(), cfg.modification.engine()
        layout = Layout(cfg.assembly.disks, cfg.assembly.output())
        inspection = _load(paths, design, modification, max_deviation_mm, progress=not as_json,
                           require_assemblies=not check, layout=layout)
    except ConfigError as exc:
        fail(str(exc))
    except IngestError as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        fail("interrupted: nothing was written to the lake", code=130)
    summary = {
        "status": "checked", "run_id": None, "reducers": len(inspection.serials),
        "parts": inspection.part_counts(), "unassembled_parts": inspection.unassembled(),
        "files": [f.path for f in inspection.files], "input_sha256": inspection.input_sha256,
        "ignored_characteristics": list(inspection.ignored),
        "warnings": list(inspection.warnings),
        "design": {"nc": design.nc, "Rp": design.Rp, "Rrp": design.Rrp, "e": design.e},
        "modification": {"dRp": modification.dRp, "dRrp": modification.dRrp},
    }
    if layout.is_assembly:  # docs/assemblies.md: N disks, output-pin mechanism
        o = layout.output
        summary["assembly"] = {"disks": layout.disks, "nw": layout.nw, **({} if o is None else
                                                                           {"Rw": o.Rw, "rw": o.rw, "rh": o.rh})}
    from ..jobs.ingest.lake_io import default_lot

    summary["lot"] = cfg["ingest"].lot or default_lot(paths)
    lot_given = bool(cfg["ingest"].lot)  # --lot or [ingest] lot: a taken name is refused, not renamed
    summary["zones_source"] = cfg.zones_source()
    if plot is not None:
        from ..views.inspection_plot import plot_inspection

        from ..support.outputs import OutputError, write_output

        try:
            Path(plot).parent.mkdir(parents=True, exist_ok=True)
            summary["plot"] = str(write_output(plot, lambda tmp: plot_inspection(inspection, cfg.tolerances, tmp,
                                                                                   zones_source=cfg.zones_source()),
                                               "--plot"))
        except OutputError as exc:
            fail(str(exc))
    if not check:
        from ..jobs.ingest.lake_io import AlreadyIngested, write_inspection

        try:
            the_lake = Lake(lake, allow_replace=replace)
            summary["lake"] = str(the_lake.root)
            limits = (cfg.limits.ke_arcsec, cfg.limits.backlash_arcsec)
            summary["run_id"] = write_inspection(the_lake, inspection, cfg.as_dict(), max_deviation_mm,
                                                 run_id=run_id, limits=limits, force=force,
                                                 lot=summary["lot"], zones_source=cfg.zones_source(),
                                                 lot_given=lot_given)
            summary["status"] = "ingested"
            named = the_lake.run_info(summary["run_id"])["parameters"].get("lot")
            if named != summary["lot"]:  # the folder's name was taken by another lot: qualified
                summary["lot_renamed_from"], summary["lot"] = summary["lot"], named
        except AlreadyIngested as exc:
            summary.update(status="already_ingested", run_id=exc.existing,
                           existing_lot=the_lake.run_info(exc.existing)["parameters"].get("lot"))
            if lot_given and summary["existing_lot"] != summary["lot"]:
                fail(f"these files are already ingested as run {exc.existing}, lot {summary['existing_lot']!r} (same "
                     f"contents, design and modification): the lot name {summary['lot']!r} is not applied and nothing "
                     "was written (a lot keeps its name; leave out --lot, or add --force to ingest a second copy "
                     "under the new name)")
        except LakeError as exc:
            fail(str(exc))
        except KeyboardInterrupt:
            fail("interrupted: nothing was written to the lake", code=130)
    _report(summary, as_json, lake)


def _load(paths, design, modification, max_deviation_mm, progress: bool, require_assemblies: bool, layout):
    args = (paths, design, modification, max_deviation_mm, require_assemblies, layout)
    if not progress:
        return load_inspection(*args)
    from rich.console import Console

    with Console(stderr=True).status("reading and checking inspection files"):
        return load_inspection(*args)


def _report(summary: dict, as_json: bool, lake) -> None:
    if as_json:
        typer.echo(json.dumps(summary))
        return
    parts = ", ".join(f"{v} {k}" for k, v in summary["parts"].items())
    spare = sum(len(v) for v in summary["unassembled_parts"].values())
    d, m = summary["design"], summary["modification"]
    lines = []
    if summary["status"] == "already_ingested":
        lines.append(f"already ingested as run {summary['run_id']} (lot {summary.get('existing_lot')!r}; same file "
                     "contents, design and modification); nothing written (use --force to ingest again)")
    else:
        head = ("checked, nothing written" if summary["status"] == "checked"
                else f"{summary['run_id']}: ingested lot {summary['lot']}")
        n_files = len(summary["files"])
        lines.append(f"{head}: {summary['reducers']} reducers from {n_files} file{'s' if n_files != 1 else ''} ({parts}"
                     + (f"; {spare} measured parts in no reducer" if spare else "") + ")")
        if summary.get("lot_renamed_from"):
            lines.append(f"  lot named {summary['lot']!r}: {summary['lot_renamed_from']!r} is the name of another lot in "
                         "this lake (lot names are unique; --lot NAME to choose one)")
    lines.append(f"  design nc={d['nc']} Rp={d['Rp']:g} Rrp={d['Rrp']:g} e={d['e']:g} mm, "
                 f"modification dRp={m['dRp']:g} dRrp={m['dRrp']:g} mm")
    if "assembly" in summary:
        a = summary["assembly"]
        lines.append(f"  assembly disks={a['disks']} " + (f"output pins nw={a['nw']} Rw={a['Rw']:g} rw={a['rw']:g} "
                                                          f"rh={a['rh']:g} mm" if a["nw"] else "ideal output"))
    lines.append(f"  parts judged against the tolerance zones of: {summary['zones_source']}")
    if summary["ignored_characteristics"]:
        lines.append(f"  ignored AQDEF characteristics (no naming convention): {', '.join(summary['ignored_characteristics'])}")
    lines += [f"  warning: {w}" for w in summary.get("warnings", [])]
    if "plot" in summary:
        lines.append(f"  plot written to {summary['plot']}")
    if summary["run_id"]:
        lines.append(f"next: cyclo evaluate {summary['run_id']}" + (f" --lake {lake}" if lake else ""))
    typer.echo("\n".join(lines))
