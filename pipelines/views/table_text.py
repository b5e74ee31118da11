"""A query's rows on the terminal: a rich table where it fits, one block per row where it is too wide,
aligned plain text for long listings (``cyclo query``; the lake benchmark times the same code)."""
from __future__ import annotations

import polars as pl


def print_table(df: pl.DataFrame) -> None:
    """A rich table if it fits the terminal (any width when piped), else one block per row."""
    import sys

    from rich.console import Console
    from rich.table import Table

    cells = [[_fmt(v) for v in row] for row in df.iter_rows()]
    widths = [max([len(c)] + [len(r[i]) for r in cells]) for i, c in enumerate(df.columns)]
    natural = sum(w + 3 for w in widths) + 1
    tty = sys.stdout.isatty()
    if df.height > _RICH_ROWS:  # a long listing (a year of runs): aligned plain text, not a rich table
        lines = ["  ".join(c.ljust(w) for c, w in zip(df.columns, widths)).rstrip(),
                 "  ".join("-" * w for w in widths)]
        lines += ["  ".join(v.ljust(w) for v, w in zip(row, widths)).rstrip() for row in cells]
        sys.stdout.write("\n".join(lines) + "\n")
        return
    console = Console() if tty else Console(width=max(natural, 40))
    if df.height == 0:
        console.print("(no rows)")
        return
    if natural > console.width:  # too wide: one block of "column  value" lines per row
        for i, row in enumerate(cells):
            t = Table(show_header=False, box=None, pad_edge=False, title=f"row {i + 1} of {df.height}",
                      title_justify="left")
            t.add_column(style="bold")
            t.add_column(overflow="fold")
            for k, v in zip(df.columns, row):
                t.add_row(k, v)
            console.print(t)
        return
    t = Table(*df.columns)
    for row in cells:
        t.add_row(*row)
    console.print(t)


_RICH_ROWS = 500  # rich lays out every cell: 10 000 rows take minutes


def _fmt(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)
