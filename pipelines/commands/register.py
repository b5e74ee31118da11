"""``cyclo register TRACE...``: fit measured disk traces to the nominal profile (docs/measured-profiles.md)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..settings.config import ConfigError, load_config
from ..jobs.ingest import IngestError
from ..jobs.ingest.traces import load_traces
from .common import fail


def register_command(
    paths: Annotated[list[Path], typer.Argument(help="Trace CSV files (disk_serial, tooth, x_<len>, y_<len>; docs/inspection-format.md).", show_default=False)],
    config: Annotated[Optional[Path], typer.Option("--config", "-c", help="TOML file whose \\[design] and \\[modification] give the nominal profile.")] = None,
    filter_cutoff_mm: Annotated[Optional[float], typer.Option(help="Low-pass each tooth's deviation with the Gaussian profile filter of this cutoff (mm of arc length; ISO 16610-21 weighting, cutoff per VDI/VDE 2612-1 / ISO 1328 as the drawing specifies). Off by default.")] = None,
    plot: Annotated[Optional[str], typer.Option(help="Directory for one PNG per disk: form deviation along every tooth, pitch deviation per tooth.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object per disk per line on stdout, nothing else.")] = False,
) -> None:
    """Registration of measured disks: centre offset, rotation, D_A (eg − e) and per-tooth pitch by least
    squares over all teeth, and each tooth's residual form deviation (peak-to-valley, RMS, µm).

    One line per disk as it is registered (--json: one JSON object per disk); nothing is written to the lake.

    Exit codes: 0 registered, 2 bad trace file, config or --plot folder (one line naming it), 1 unexpected failure.
    """
    from engine.registration import filter_trace, register

    if filter_cutoff_mm is not None and not filter_cutoff_mm > 0:
        fail(f"--filter-cutoff-mm: must be a positive number of mm, got {filter_cutoff_mm}")
    from ..support.outputs import OutputError, check_output_dir

    try:
        if plot is not None:
            check_output_dir(plot, "--plot")
        cfg = load_config(config, {}, [])
        design, modification = cfg.design.engine(), cfg.modification.engine()
        frame, _ = load_traces(paths, design, modification)
    except (ConfigError, IngestError, OutputError) as exc:
        fail(str(exc))
    from ..support.progress import Steps

    step = Steps(not as_json, "register")
    n_disks = frame["disk_serial"].n_unique()
    for k, ((serial,), rows) in enumerate(frame.group_by(["disk_serial"], maintain_order=True), start=1):
        step(f"disk {serial} ({k} of {n_disks})")
        teeth = [rows.filter(rows["tooth"] == k).select("x_mm", "y_mm").to_numpy() for k in range(1, design.nc + 1)]
        if filter_cutoff_mm is not None:
            teeth = filter_trace(teeth, design, modification, filter_cutoff_mm)
        fit = register(teeth, design, modification)
        record = {
            "disk_serial": serial, "D_A_mm": fit.D_A_mm, "Fp_mm": fit.Fp_mm,
            "pitch_deviation_mm": fit.pitch_deviation_mm.tolist(), "tooth_angle_rad": fit.tooth_angle_rad.tolist(),
            "centre_mm": list(fit.centre_mm), "rotation_rad": fit.rotation_rad,
            "form_pv_um": fit.form_pv_um.tolist(), "form_rms_um": fit.form_rms_um.tolist(),
            "filter_cutoff_mm": filter_cutoff_mm,
        }
        if plot is not None:
            from ..views.measured_plots import plot_form_deviation

            from ..support.outputs import write_output

            title = f"{serial}: D_A = {fit.D_A_mm * 1e3:.2f} µm, Fp = {fit.Fp_mm * 1e3:.2f} µm"
            try:
                Path(plot).mkdir(parents=True, exist_ok=True)
                record["plot"] = str(write_output(Path(plot) / f"{serial}.png",
                                                  lambda tmp: plot_form_deviation(fit, tmp, title), "--plot"))
            except OutputError as exc:
                fail(str(exc))
            except OSError as exc:
                fail(f"--plot {plot}: cannot be written ({exc.strerror})")
        if as_json:
            typer.echo(json.dumps(record))
        else:
            typer.echo(f"{serial}: D_A {fit.D_A_mm * 1e3:+.3f} µm, Fp {fit.Fp_mm * 1e3:.3f} µm, form p-p "
                       f"{fit.form_pv_um.max():.3f} µm (worst tooth {int(fit.form_pv_um.argmax()) + 1}), "
                       f"centre ({fit.centre_mm[0] * 1e3:+.2f}, {fit.centre_mm[1] * 1e3:+.2f}) µm")
