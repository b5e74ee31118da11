"""``index.html`` of a report directory: one link to every page under it, grouped by kind.

Pages are found on disk (``*/report.html`` of ``cyclo report`` and the nightly, ``sensitivity.html``
of ``cyclo sensitivity --report``, any other ``*.html`` one level down); each is listed with its
<title> and verdict line, newest first. Rewritten whenever a page is written, so the index of
``out/reports/`` always lists what is there.
"""
from __future__ import annotations

import html
import os
import re
from pathlib import Path

from ..support.html_page import render_page

_TITLE = re.compile(r"<title>(.*?)</title>", re.S)
_VERDICT = re.compile(r'<p class="verdict [a-z]+" id="verdict"><strong>(PASS|FAIL)</strong>:(.*?)</p>', re.S)
INDEX = "index.html"


def _kind(title: str) -> str:
    for word, kind in (("predicted vs measured", "End-of-line tests"), ("sensitivity", "Sensitivity"),
                       ("verification", "Verification"),
                       ("optimi", "Optimisation"), ("lot ", "Inspection lots")):
        if word in title.lower():
            return kind
    return "Monte Carlo runs"


def pages(report_dir: Path) -> list[Path]:
    """Every HTML page under ``report_dir`` (itself and one level down), except the index."""
    found = [p for p in report_dir.glob("*.html") if p.name != INDEX]
    found += [p for p in report_dir.glob("*/*.html") if not p.name.startswith(".")]
    return sorted(found, key=lambda p: (p.stat().st_mtime, str(p)), reverse=True)


def write_index(report_dir: str | Path) -> Path:
    """Write ``report_dir/index.html`` linking every page; returns its path."""
    report_dir = Path(report_dir)
    groups: dict[str, list[str]] = {}
    for page in pages(report_dir):
        text = page.read_text(encoding="utf-8", errors="replace")
        m = _TITLE.search(text)
        title = html.unescape(m.group(1)) if m else page.stem
        v = _VERDICT.search(text)
        verdict = f' <span class="badge {v.group(1).lower()}">{v.group(1)}</span>' if v else ""
        href = html.escape(page.relative_to(report_dir).as_posix())
        groups.setdefault(_kind(title), []).append(f'<li><a href="{href}">{html.escape(title)}</a>{verdict}</li>')
    order = ["Inspection lots", "End-of-line tests", "Monte Carlo runs", "Optimisation", "Verification", "Sensitivity"]
    sections = [f"<h2>{k}</h2><ul>{''.join(groups[k])}</ul>" for k in order if k in groups] or ["<p>No reports yet.</p>"]
    page = render_page("cyclo reports", "cyclo reports", sections,
                       lead="Every report page in this directory, newest first; each page is one self-contained file.")
    path = report_dir / INDEX
    tmp = path.with_name(f".{INDEX}.{os.getpid()}.tmp")
    tmp.write_text(page, encoding="utf-8")
    os.replace(tmp, path)
    return path
