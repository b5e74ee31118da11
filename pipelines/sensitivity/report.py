"""The sensitivity report page: ``sensitivity.html`` and its PNG figures for some runs."""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from ..lake import Lake
from .plots import sensitivity_report_section


def write_report(lake: Lake, run_ids: list[str], report_dir: Path) -> Path:
    """``sensitivity.html`` + PNGs for ``run_ids`` in ``report_dir``; files appear only when complete."""
    report_dir.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".sensitivity-", dir=report_dir))
    try:
        fragments, pngs = [], []
        for rid in run_ids:
            fragment, paths = sensitivity_report_section(lake, rid, staging, embed=False)
            fragments.append(f'<section id="{rid}"><p class="run">run <code>{rid}</code></p>{fragment}</section>')
            pngs.extend(paths)
        page = ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>cyclo sensitivity</title>"
                "<style>body{font-family:sans-serif;max-width:1200px;margin:auto}table{border-collapse:collapse}"
                "td,th{border:1px solid #ccc;padding:2px 6px;font-size:12px}figure{margin:1em 0}</style></head>"
                "<body><h1>cyclo sensitivity</h1>" + "\n".join(fragments) + "</body></html>")
        (staging / "sensitivity.html").write_text(page)
        for p in pngs:
            os.replace(p, report_dir / p.name)
        os.replace(staging / "sensitivity.html", report_dir / "sensitivity.html")
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return report_dir / "sensitivity.html"
