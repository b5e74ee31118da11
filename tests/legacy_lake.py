"""The samples writer of lakes written before the one layout (issue 19.5), for tests that read such lakes."""
from __future__ import annotations

import pyarrow as pa

from pipelines.lake.convert import table_to_geometry
from pipelines.lake.schema import ASSEMBLY_COLUMNS, file_schema


def old_writer(t: pa.Table) -> pa.Table:
    """The samples rows as the writer before the one layout wrote them (pipelines/lake/convert.py and
    assembly_convert.py at 64c500c): disk 1's profile, crank and tooth angles in scalar columns; for a
    single disk ``disks`` and every per-disk and output column null, for an assembly its lists too."""
    g = table_to_geometry(t)
    n = t.num_rows
    one_disk = int(t.column("disks")[0].as_py()) == 1 and t.column("output_pin_x_mm").null_count == n
    schema = file_schema("samples")
    cols = {c: t.column(c) for c in ("sample_index", "serial", "nc", "pin_x_mm", "pin_y_mm", "pin_radius_mm")}
    cols |= {"profile_generating_radius_mm": pa.array(g.profile_Rg_mm),
             "profile_generating_pin_radius_mm": pa.array(g.profile_rg_mm),
             "profile_generating_eccentricity_mm": pa.array(g.profile_eg_mm),
             "crank_eccentricity_mm": pa.array(g.crank_eccentricity_mm),
             "tooth_angle_rad": pa.array(list(g.tooth_angle_rad), pa.list_(pa.float64()))}
    cols["disks"] = pa.nulls(n, pa.int32()) if one_disk else t.column("disks")
    for c in ASSEMBLY_COLUMNS.values():
        cols[c] = pa.nulls(n, schema.field(c).type) if one_disk else t.column(c)
    return pa.table(cols)
