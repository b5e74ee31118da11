"""Progress on stderr, or nothing: one place builds every live display of the pipelines.

On a terminal, a rich bar; when stderr is not a terminal (cron, the nightly's log, a pipe), one
plain line every :data:`LINE_INTERVAL_S` seconds and one at the end, so a long run shows it is
alive in its log. ``cyclo --quiet`` turns progress off everywhere (:func:`set_verbosity`).
"""
from __future__ import annotations

import sys
import time
from contextlib import contextmanager

#: seconds between two progress lines when stderr is not a terminal
LINE_INTERVAL_S = 10.0
#: 0 quiet (no progress), 1 normal, 2 verbose (progress lines every second off a terminal)
_VERBOSITY = 1


def set_verbosity(level: int) -> None:
    """0: no progress anywhere; 1: the default; 2: progress lines every second when not on a terminal."""
    global _VERBOSITY
    _VERBOSITY = level


def _interval_s() -> float:
    return 1.0 if _VERBOSITY >= 2 else LINE_INTERVAL_S


def _fmt_rate(per_s: float) -> str:
    """At most 4 characters below a million per second, and never 0.0 for a slow but moving rate (the
    margin driver's exact passes take minutes each): ``<.01``, ``0.05``, ``2.5``, ``123``, ``1.2k``, ``12k``."""
    if per_s <= 0:
        return "0"
    if per_s < 0.995:
        return f"{per_s:.2f}" if per_s >= 0.0095 else "<.01"
    if per_s < 9.95:
        return f"{per_s:.1f}"
    if per_s < 999.5:
        return f"{per_s:.0f}"
    if per_s < 9950:
        return f"{per_s / 1000:.1f}k"
    return f"{per_s / 1000:.0f}k"


def _fmt_s(seconds: float) -> str:
    m, s = divmod(int(seconds), 60)
    return f"{m}:{s:02d}"


class LineProgress:
    """Plain progress lines on ``stream`` at most every ``interval_s`` (and at :meth:`close`):
    ``evaluate R 20/100 reducers, 0:10, eta 0:40`` (elapsed m:ss, then the estimated rest)."""

    def __init__(self, description: str, total: int, unit: str, stream=None, interval_s: float | None = None,
                 clock=time.monotonic):
        self.description, self.total, self.unit = description, total, unit
        self.stream = stream or sys.stderr
        self.interval_s = _interval_s() if interval_s is None else interval_s
        self.clock = clock
        self.started = self.last = clock()
        self.done, self.status = 0, ""

    def line(self) -> str:
        elapsed = self.clock() - self.started
        eta = ""
        if 0 < self.done < self.total:
            eta = f", eta {_fmt_s(elapsed * (self.total - self.done) / self.done)}"
        status = f", {self.status}" if self.status else ""
        return f"{self.description} {self.done}/{self.total} {self.unit}{status}, {_fmt_s(elapsed)}{eta}"

    def update(self, done: int | None = None, advance: int = 0, status: str | None = None) -> None:
        self.done = done if done is not None else self.done + advance
        if status is not None:
            self.status = status
        if self.clock() - self.last >= self.interval_s:
            self.last = self.clock()
            print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        print(self.line(), file=self.stream, flush=True)


def _lines_wanted() -> bool:
    return not sys.stderr.isatty()


@contextmanager
def _rich_progress(columns, description: str, total: int, **fields):
    """A rich ``Progress`` on stderr with one task; yields ``(progress, task)``."""
    from rich.console import Console
    from rich.progress import Progress

    with Progress(*columns, console=Console(stderr=True), transient=False) as progress:
        yield progress, progress.add_task(description, total=total, **fields)


@contextmanager
def progress_bar(enabled: bool, description: str, total: int):
    """A rich progress bar on stderr (``advance(n)``), progress lines off a terminal, or a no-op when
    ``enabled`` is false (or ``--quiet``)."""
    if not enabled or _VERBOSITY == 0:
        yield lambda n: None
        return
    if _lines_wanted():
        lines = LineProgress(description, total, "reducers")
        try:
            yield lambda n: lines.update(advance=n)
        finally:
            lines.close()
        return
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("reducers"),
               TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn())
    with _rich_progress(columns, description, total) as (progress, task):
        yield lambda n: progress.advance(task, n)


@contextmanager
def optimize_progress(enabled: bool, budget: int, label: str, unit: str = "evals"):
    """Live display on stderr: evaluations (``unit``: what the budget counts, e.g. the margin driver's
    exact passes), best feasible objective, feasible count, rate (progress lines off a terminal;
    nothing when ``enabled`` is false or ``--quiet``)."""
    if not enabled or _VERBOSITY == 0:
        yield None
        return
    if _lines_wanted():
        lines = LineProgress(label, budget, unit)

        def update_line(p) -> None:
            best = f"{p.best.objective_mm:.4f} mm" if p.best is not None else "none yet"
            rate = p.computed / p.elapsed_s if p.elapsed_s > 0 and p.computed else 0.0
            hot = " hot start" if p.is_hot_start else ""
            lines.update(done=p.done, status=f"best f {best}, {p.n_feasible} feasible, {_fmt_rate(rate)}/s{hot}")

        try:
            yield update_line
        finally:
            lines.close()
        return
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    # compact enough for an 80-column terminal: rich truncates (and drops the count) when it overflows
    columns = (TextColumn("{task.description} {task.completed}/{task.total} " + unit + ","), TextColumn("{task.fields[status]}"),
               BarColumn(bar_width=None), TimeElapsedColumn())
    with _rich_progress(columns, label, budget, status="") as (progress, task):

        def update(p) -> None:
            best = f"{p.best.objective_mm:.4f} mm" if p.best is not None else "none yet"
            rate = p.computed / p.elapsed_s if p.elapsed_s > 0 and p.computed else 0.0
            hot = " hot start" if p.is_hot_start else ""
            progress.update(task, completed=p.done,
                            status=f"best f {best}, {p.n_feasible} feasible, {_fmt_rate(rate)}/s{hot}")

        yield update


def kernels_cached() -> bool:
    """Whether this install's numba cache (``engine.accelerate``: one directory per engine source hash)
    holds compiled kernels already."""
    from pathlib import Path

    import numba

    import engine.accelerate  # noqa: F401  (sets numba.config.CACHE_DIR)

    d = Path(numba.config.CACHE_DIR)
    return d.is_dir() and next(d.rglob("*.nbi"), None) is not None


def compile_notice(stream=None) -> bool:
    """One line on stderr before the first compilation of the kernels (nothing with ``--quiet`` or once
    they are cached): a first run is otherwise silent for tens of seconds. True if printed."""
    if _VERBOSITY == 0 or kernels_cached():
        return False
    import numba

    print(f"compiling cyclo's kernels, once per install or engine change (about 10 s to a minute; cached in "
          f"{numba.config.CACHE_DIR})", file=stream or sys.stderr, flush=True)
    return True


class Steps:
    """Progress of work made of a few named steps (a report's figures, a registration per disk): one
    line per step on stderr, ``report R: histograms (0:02)``, on a terminal and in a log alike;
    nothing when disabled or with ``--quiet``. ``steps("histograms")`` announces the step begun."""

    def __init__(self, enabled: bool, what: str, stream=None, clock=time.monotonic):
        self.enabled, self.what, self.stream, self.clock = enabled, what, stream, clock
        self.t0 = clock()

    def __call__(self, step: str) -> None:
        if self.enabled and _VERBOSITY > 0:
            print(f"{self.what}: {step} ({_fmt_s(self.clock() - self.t0)})", file=self.stream or sys.stderr, flush=True)
