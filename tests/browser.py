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
  const width = document.documentElement.clientWidth;
  const wide = [...document.querySelectorAll('table, img, pre, p, div')].filter(e => e.getBoundingClientRect().right > width + 1)
    .map(e => e.tagName + ': ' + (e.innerText || e.getAttribute('src') || '').slice(0, 60));
  const headings = [...document.querySelectorAll('h1, h2, h3')].map(h => h.innerText.trim());
  document.documentElement.setAttribute('data-check', JSON.stringify({errors: window.__errors, images, refs,
    verdict: !!document.getElementById('verdict'), text: document.body.innerText.length,
    overflow_px: document.documentElement.scrollWidth - width, wide, headings,
    boxes: [...document.body.innerText].filter(c => '\u2316\ufffd'.includes(c)).length}));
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
    """Load ``page`` in a ``width`` px window; returns errors, images (src, ok), refs, verdict, console
    lines, missing files, ``overflow_px`` (how far the page is wider than the window), ``wide`` (the
    elements reaching past its right edge), ``headings`` (h1-h3 texts) and ``boxes`` (characters that
    the page's fonts lack and render as a box: the position sign ⌖, U+FFFD)."""
    exe = browser()
    probe = page.with_name(f".probe-{page.name}")
    text = page.read_text(encoding="utf-8")
    probe.write_text(text.replace("</body>", _CHECK + "</body>"), encoding="utf-8")
    common = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--hide-scrollbars",
              "--allow-file-access-from-files", "--enable-logging=stderr", "--v=0", "--virtual-time-budget=5000",
              f"--window-size={width},{height}"]
    env = {**os.environ, "HOME": str(page.parent)}
    try:
        run = subprocess.run([*common, "--dump-dom", probe.as_uri()], capture_output=True, text=True, timeout=90,
                             env=env)
        if screenshot is not None:
            screenshot.parent.mkdir(parents=True, exist_ok=True)
            subprocess.run([*common, f"--screenshot={screenshot}", page.as_uri()],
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


#: the sections (h1-h3 headings, by their start) every page of a kind shows (issue 22: every page kind
#: that `./run main` and README's quality-engineer sequences write)
PAGE_SECTIONS = {
    "index": ["cyclo reports"],
    "lot": ["Reliability of lot", "Failing and near-limit reducers", "Reliability", "Run", "Design",
            "Distributions", "Pareto of out-of-zone features", "Control charts (I-MR)"],
    "two-disk": ["Reliability of lot", "Failing and near-limit reducers", "Reliability", "Design"],
    "monte-carlo": ["Reliability", "Run", "Design", "Distributions"],
    "recommendation": ["Recommendation of", "Recommendation (f = ", "Verification plan",
                       "Every verification of this run"],
    "predicted-vs-measured": ["Predicted vs measured"],
}


def page_problems(page: Path, kind: str, screenshot: Path | None = None, width: int = 1280) -> list[str]:
    """What is wrong with ``page`` (a page of ``kind``, :data:`PAGE_SECTIONS`) in a ``width`` px window:
    console messages, errors, missing files, undecoded images, horizontal overflow (and what sticks
    out), a missing section, a character drawn as a box. Empty: nothing."""
    got = render(page, screenshot, width=width)
    out = [f"console: {c}" for c in got["console"]] + [f"error: {e}" for e in got["errors"]]
    out += [f"missing file: {m}" for m in got["missing"]]
    out += [f"image not decoded: {i['src']}" for i in got["images"] if not i["ok"]]
    if got["overflow_px"] > 0:
        out.append(f"{got['overflow_px']} px wider than {width} px: {got['wide'][:3]}")
    for want in PAGE_SECTIONS[kind]:
        if not any(h.startswith(want) for h in got["headings"]):
            out.append(f"no section {want!r} (headings: {got['headings']})")
    if got["boxes"]:
        out.append(f"{got['boxes']} character(s) the fonts lack (drawn as a box)")
    return out
