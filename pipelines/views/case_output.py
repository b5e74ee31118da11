"""What ``cyclo analyze`` says of a case: its ``--json`` record and its summary lines, for every reducer kind.

The analysis of a case is an :class:`engine.analysis.Analysis` (one disk) or an
:class:`engine.assembly.AssemblyAnalysis` (N disks, output pins); the command passes it on and this
module decides, once per case (:func:`assembly_of`), which keys and lines it gets: the output's
(every kind) and, for an assembly, its own.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import orjson

from engine.analysis import Analysis
from engine.assembly import AssemblyAnalysis

from ..model.reducer import Reducer
from ..support.jsonable import null_if_nan


def json_line(record: dict) -> str:
    """One ``--json`` line: compact JSON (orjson: about 30x faster than ``json.dumps`` on the curves,
    which dominated the time per case of a directory). The records hold the curves as numpy arrays, which
    orjson writes itself: a non-finite float as null (the rule of ``support.jsonable``), the same digits as
    ``tolist()`` would give (``tests/test_analyze_dir_bytes.py`` pins the bytes)."""
    return orjson.dumps(record, option=orjson.OPT_SERIALIZE_NUMPY).decode()


def _curve(values) -> np.ndarray:
    """A curve as ``json_line`` writes it: a C-contiguous numpy array (NaN → null when written)."""
    return np.ascontiguousarray(values)


def assembly_of(a: Analysis) -> AssemblyAnalysis | None:
    """``a`` when it is an assembly's analysis, else None (the test is the dispatch point's:
    :meth:`pipelines.model.reducer.Reducer.assembly_analysis`)."""
    return Reducer.assembly_analysis(a)


def analysis_record(name: str, a: Analysis) -> dict:
    """The ``--json`` keys of the output of any reducer (NaN written as null)."""
    return {
        "case": name,
        "solver": a.solver,
        "max_ke_arcsec": a.max_ke_arcsec,
        "max_backlash_arcsec": a.max_backlash_arcsec,
        "interference": a.interference,
        "n_interfering_angles": a.n_interfering_angles,
        "min_clearance_mm": null_if_nan(a.min_clearance_mm),
        "input_deg": _curve(a.input_deg),
        "ke_arcsec": _curve(a.ke_arcsec),
        "lag_arcsec": _curve(a.lag_arcsec),
        "lead_arcsec": _curve(a.lead_arcsec),
        "backlash_arcsec": _curve(a.backlash_arcsec),
        "contact_pin_lag": _curve(a.contact_pin_lag),
        "contact_pin_lead": _curve(a.contact_pin_lead),
    }


def assembly_fields(a: AssemblyAnalysis) -> dict:
    """The ``--json`` keys an assembly adds to its output's."""
    return {
        "disks": a.disks,
        "is_binding": a.is_binding,
        "n_binding_angles": a.n_binding_angles,
        "max_binding_overlap_arcsec": a.max_binding_overlap_arcsec,
        "n_hole_interfering_angles": a.n_hole_interfering_angles,
        "binding_overlap_arcsec": _curve(a.binding_overlap_arcsec),
        "contact_disk_lag": _curve(a.contact_disk_lag),
        "contact_disk_lead": _curve(a.contact_disk_lead),
        "disk_curves": [
            {
                "disk": d + 1,
                "lag_arcsec": _curve(a.disk_lag_arcsec[d]),
                "lead_arcsec": _curve(a.disk_lead_arcsec[d]),
                "contact_pin_lag": _curve(a.disk_contact_pin_lag[d]),
                "contact_pin_lead": _curve(a.disk_contact_pin_lead[d]),
                "min_clearance_mm": null_if_nan(float(a.disk_clearance_mm[d].min())),
                "hole_play_arcsec": _curve(a.hole_play_arcsec[d]),
            }
            for d in range(a.disks)
        ],
    }


def assembly_record(name: str, a: AssemblyAnalysis) -> dict:
    """The ``--json`` object of an assembly: the output's keys, then the assembly's own."""
    return analysis_record(name, a) | assembly_fields(a)


def case_record(name: str, a: Analysis, refined: dict | None = None, profile_fields: dict | None = None) -> dict:
    """The ``--json`` object of one case of any kind; ``refined``: the suprema over every angle (key
    ``refined``), ``profile_fields``: the case's profile keys."""
    record = analysis_record(name, a)
    asm = assembly_of(a)
    if asm is not None:
        record.update(assembly_fields(asm))
    if refined is not None:
        record["refined"] = {k: (null_if_nan(v) if isinstance(v, float) else v) for k, v in refined.items()}
    record.update(profile_fields or {})
    return record


def summary_lines(name: str, path: Path, a: Analysis, refined: dict | None = None) -> list[str]:
    """The readable summary of one case of any kind (the assembly's lines after the output's)."""
    def f(v):
        return "n/a (every angle interferes)" if v is None or v != v else f"{v:.3f} arcsec"

    lines = [
        f"{name}  ({path}, solver {a.solver}, {a.input_deg[0]:g}..{a.input_deg[-1]:g} deg, {a.input_deg.size} angles)",
        f"  max kinematic error : {f(a.max_ke_arcsec)}",
        f"  max backlash        : {f(a.max_backlash_arcsec)}",
        f"  min clearance       : {a.min_clearance_mm * 1000:.3f} µm",
        f"  interference        : {'YES at ' + str(a.n_interfering_angles) + ' angles' if a.interference else 'no'}",
    ]
    if refined is not None:
        lines.insert(3, f"  over every angle    : max KE {f(refined['max_ke_arcsec'])}, max backlash "
                        f"{f(refined['max_backlash_arcsec'])} (refined between {a.input_deg[0]:g} and "
                        f"{a.input_deg[-1]:g} deg, {refined['solver']})")
    asm = assembly_of(a)
    if asm is not None:
        play = asm.hole_play_arcsec[~np.isnan(asm.hole_play_arcsec)]
        binding = (f"YES at {asm.n_binding_angles} angles, overlap up to {asm.max_binding_overlap_arcsec:.3f} arcsec"
                   if asm.is_binding else "no")
        lines += [f"  disks               : {asm.disks}", f"  binding             : {binding}"]
        if play.size:
            lines.append(f"  hole play           : {play.min():.3f}..{play.max():.3f} arcsec")
    return lines
