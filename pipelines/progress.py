"""Progress on stderr (rich), or nothing: one place builds every live display of the pipelines."""
from __future__ import annotations

from contextlib import contextmanager


@contextmanager
def _rich_progress(columns, description: str, total: int, **fields):
    """A rich ``Progress`` on stderr with one task; yields ``(progress, task)``."""
    from rich.console import Console
    from rich.progress import Progress

    with Progress(*columns, console=Console(stderr=True), transient=False) as progress:
        yield progress, progress.add_task(description, total=total, **fields)


@contextmanager
def progress_bar(enabled: bool, description: str, total: int):
    """A rich progress bar on stderr (``advance(n)``), or a no-op when ``enabled`` is false."""
    if not enabled:
        yield lambda n: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("reducers"),
               TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn())
    with _rich_progress(columns, description, total) as (progress, task):
        yield lambda n: progress.advance(task, n)


@contextmanager
def optimize_progress(enabled: bool, budget: int, label: str):
    """Live display on stderr: evaluations, best feasible objective, feasible count, rate."""
    if not enabled:
        yield None
        return
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    # compact enough for an 80-column terminal: rich truncates (and drops the count) when it overflows
    columns = (TextColumn("{task.description} {task.completed}/{task.total} evals,"), TextColumn("{task.fields[status]}"),
               BarColumn(bar_width=None), TimeElapsedColumn())
    with _rich_progress(columns, label, budget, status="") as (progress, task):

        def update(p) -> None:
            best = f"{p.best.objective_mm:.4f} mm" if p.best is not None else "none yet"
            rate = p.computed / p.elapsed_s if p.elapsed_s > 0 and p.computed else 0.0
            hot = " hot start" if p.is_hot_start else ""
            progress.update(task, completed=p.done,
                            status=f"best f {best}, {p.n_feasible} feasible, {rate:.1f}/s{hot}")

        yield update
