"""Render a report page in a real headless Chromium and say what went wrong (for the browser tests).

The page is copied next to itself with a checking script appended; Chromium loads it from disk,
runs it (``--virtual-time-budget``) and dumps the DOM, where the script has written: errors thrown,
images that did not decode, references to files that are missing. Console messages come from
Chromium's log on stderr.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

BROWSERS = ("chromium-headless-shell", "chromium", "chromium-browser", "google-chrome")
_CHECK = """<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message || e.target.src || e)), true);
window.addEventListener('load', () => {
  const images = [...document.images].map(i => ({src: i.src.slice(0, 60), ok: i.complete && i.naturalWidth > 0}));
  const refs = [...document.querySelectorAll('[src],[href]')].map(e => e.getAttribute('src') || e.getAttribute('href'));
  document.documentElement.setAttribute('data-check', JSON.stringify({errors: window.__errors, images, refs,
    verdict: !!document.getElementById('verdict'), text: document.body.innerText.length}));
});
</script>"""


def browser() -> str | None:
    """Path of a headless Chromium, or None."""
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


def render(page: Path, screenshot: Path | None = None, width: int = 1280, height: int = 2400) -> dict:
    """Load ``page``; returns errors, images (src, ok), refs, verdict, console lines and missing files."""
    exe = browser()
    probe = page.with_name(f".probe-{page.name}")
    text = page.read_text(encoding="utf-8")
    probe.write_text(text.replace("</body>", _CHECK + "</body>"), encoding="utf-8")
    common = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--hide-scrollbars",
              "--allow-file-access-from-files", "--enable-logging=stderr", "--v=0", "--virtual-time-budget=5000"]
    env = {**os.environ, "HOME": str(page.parent)}
    try:
        run = subprocess.run([*common, "--dump-dom", probe.as_uri()], capture_output=True, text=True, timeout=90,
                             env=env)
        if screenshot is not None:
            screenshot.parent.mkdir(parents=True, exist_ok=True)
            subprocess.run([*common, f"--window-size={width},{height}", f"--screenshot={screenshot}", page.as_uri()],
                           capture_output=True, text=True, timeout=90, env=env)
    finally:
        probe.unlink(missing_ok=True)
    m = re.search(r"data-check=\"(.*?)\"", run.stdout, re.S)
    if not m:
        raise AssertionError(f"{page}: the check did not run (chromium stderr: {run.stderr[-2000:]})")
    import html

    result = json.loads(html.unescape(m.group(1)))
    result["console"] = [line for line in run.stderr.splitlines() if ":CONSOLE" in line]
    local = [r for r in result["refs"] if r and not r.startswith(("data:", "#", "http:", "https:", "mailto:"))]
    result["missing"] = [r for r in local if not (page.parent / r.split("#")[0]).is_file()]
    return result
