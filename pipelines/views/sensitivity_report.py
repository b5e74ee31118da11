"""The sensitivity report page: ``sensitivity.html`` and its PNG figures for some runs."""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from ..lake import Lake
from ..support.html_page import render_page
from .sensitivity_plots import sensitivity_report_section


def write_report(lake: Lake, run_ids: list[str], report_dir: Path) -> Path:
    """``sensitivity.html`` + PNGs for ``run_ids`` in ``report_dir``; files appear only when complete."""
    report_dir.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".sensitivity-", dir=report_dir))
    try:
        fragments, pngs = [], []
        for rid in run_ids:
            fragment, paths = sensitivity_report_section(lake, rid, staging, embed=True)
            fragments.append(f'<section id="{rid}"><p class="run">run <code>{rid}</code></p>{fragment}</section>')
            pngs.extend(paths)
        page = render_page("cyclo sensitivity", "cyclo sensitivity", fragments)
        (staging / "sensitivity.html").write_text(page)
        for p in pngs:
            os.replace(p, report_dir / p.name)
        os.replace(staging / "sensitivity.html", report_dir / "sensitivity.html")
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    from .report_index import write_index

    write_index(report_dir)
    if (report_dir.parent / "index.html").is_file():  # a sensitivity folder inside a report directory
        write_index(report_dir.parent)
    return report_dir / "sensitivity.html"
