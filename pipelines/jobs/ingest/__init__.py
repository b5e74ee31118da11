"""Ingest of measured parts (CMM inspection data): CSV layout and Q-DAS AQDEF, docs/inspection-format.md.

Pure part: :func:`load_inspection` (files → checked measurements → reducer geometry), raising one
:class:`IngestError` that lists every problem (file, line, field). Lake part: :func:`write_inspection`.
"""
from .features import Layout
from .inspection import DEFAULT_MAX_DEVIATION_MM, Inspection, discover, load_inspection
from .problems import IngestError, Loc, Problem

__all__ = ["DEFAULT_MAX_DEVIATION_MM", "IngestError", "Inspection", "Layout", "Loc", "Problem", "discover", "load_inspection",
           "write_inspection", "find_ingest"]


def __getattr__(name):  # the lake is imported only when writing
    if name in ("write_inspection", "find_ingest"):
        from . import lake_io

        return getattr(lake_io, name)
    raise AttributeError(name)
