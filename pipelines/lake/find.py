"""Finding runs by what they were run with: the one lookup over the manifest's ``parameters_json``."""
from __future__ import annotations

import json

from .store import Lake


def runs_with(lake: Lake, kind: str | None = None, **parameters) -> list[str]:
    """Ids of the committed runs (of ``kind``, if given), newest first, whose manifest parameters
    hold every given top-level ``key=value``.

    >>> runs_with(lake, "ingest", input_sha256=digest)  # doctest: +SKIP
    ['ingest-20260101T000000000-1a2b3c4d']
    """
    runs = lake.runs(kind=kind)
    found = []
    for run_id, text in zip(reversed(runs["run_id"].to_list()), reversed(runs["parameters_json"].to_list())):
        recorded = json.loads(text)
        if all(key in recorded and recorded[key] == value for key, value in parameters.items()):
            found.append(run_id)
    return found
