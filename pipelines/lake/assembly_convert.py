"""Assemblies (``engine.assembly.AssemblyGeometry``) <-> samples rows (docs/assemblies.md).

Samples have one layout for every reducer (pipelines/lake/layout.py) and one converter
(:mod:`pipelines.lake.convert`); the names here are kept for their callers.
"""
from __future__ import annotations

from engine.assembly import AssemblyGeometry

from .convert import (NESTED_FIELDS, OUTPUT_PIN_FIELDS, PER_DISK_FIELDS, is_assembly_table, reducers_to_table,  # noqa: F401
                      table_to_assembly, table_to_reducers)


def assembly_to_table(geometry: AssemblyGeometry, start_index: int = 0, serials=None):
    """Samples rows (file schema) of assemblies: :func:`pipelines.lake.convert.reducers_to_table`."""
    return reducers_to_table(geometry, start_index, serials=serials)
