"""Recorder: every evaluation a row, crash-safe while running, committed to the lake at the end.

While DIRECT runs, each evaluation is appended to a journal (one JSON line, flushed and fsynced)
at ``<lake>/_journal/optimize-<problem fingerprint>.jsonl``; a crash or Ctrl-C loses at most the
evaluation in flight. Running the same problem again finds the journal and hot-starts: DIRECT
asks for the same points in the same order (deterministic), and every point already in the
journal is answered from it without computing (pyoptsparse's hot start). At the end the rows go
into the lake atomically as one ``optimize`` run (tables ``optimize_evaluations`` and
``optimize_results``) and the journal is removed. JSON keeps every float exactly (repr round
trip), so a replayed x is bit-identical to the computed one.
"""
from __future__ import annotations

import fcntl
import json
import math
import os
from pathlib import Path

import pyarrow as pa

from engine.errors import ERRORS

from ..lake import register_table
from .problem import Evaluation, split_design_vector

JOURNAL_FORMAT = "cyclo-optimize-journal/1"

_f64 = pa.float64()


def _field(name: str, type_: pa.DataType, nullable: bool, doc: str) -> pa.Field:
    return pa.field(name, type_, nullable=nullable, metadata={"doc": doc})


_TZ = [_field(f"tz_{k}_mm", _f64, False, f"tolerance zone of {k}") for k in ERRORS.zone_names]

OPTIMIZE_EVALUATIONS = pa.schema([
    _field("run_id", pa.string(), False, "optimize run"),
    _field("evaluation_index", pa.int64(), False, "0-based order in which the driver asked for the point"),
    _field("design_vector", pa.list_(_f64), False, "x exactly as the driver gave it (variable order in the manifest)"),
    *_TZ,
    _field("dRp_mm", _f64, False, "pin-circle profile modification at this point"),
    _field("dRrp_mm", _f64, False, "equidistant profile modification at this point"),
    _field("objective_mm", _f64, False, "f = Σ w·TZ (maximised; the thesis prints −f)"),
    _field("merit", _f64, False, "value returned to the driver (−f, penalised or replaced when infeasible)"),
    _field("is_feasible", pa.bool_(), False, "N_fKE ≤ Pc·Ns and N_fBL ≤ Pc·Ns (exact even when counts are partial)"),
    _field("n_samples_evaluated", pa.int64(), False, "Monte Carlo samples computed at this point"),
    _field("is_count_partial", pa.bool_(), False, "the pass stopped early: n_* count only the evaluated samples"),
    _field("n_ke_failures", pa.int64(), False, "KE failures (interference or max KE > limit) among the evaluated samples"),
    _field("n_backlash_failures", pa.int64(), False, "backlash failures among the evaluated samples"),
    _field("n_interfering", pa.int64(), False, "interfering samples among the evaluated samples"),
    _field("ke_failure_rate", _f64, False, "N_fKE/Ns (estimated as N/n when partial)"),
    _field("backlash_failure_rate", _f64, False, "N_fBL/Ns (estimated as N/n when partial)"),
    _field("ke_constraint", _f64, False, "g_KE = rate − Pc (≤ 0 feasible, Eq. 4.1)"),
    _field("backlash_constraint", _f64, False, "g_BL = rate − Pc (≤ 0 feasible, Eq. 4.2)"),
    _field("worst_max_ke_arcsec", _f64, True, "largest max KE among evaluated non-interfering samples"),
    _field("worst_max_backlash_arcsec", _f64, True, "largest max backlash among evaluated non-interfering samples"),
    _field("failed_sample_indices", pa.list_(pa.int64()), False, "sample indices of the failures found"),
    _field("seconds", _f64, False, "wall time of the Monte Carlo pass when it was computed"),
    _field("is_hot_start", pa.bool_(), False, "taken from the journal of an interrupted run, not recomputed now"),
])

OPTIMIZE_RESULTS = pa.schema([
    _field("run_id", pa.string(), False, "optimize run"),
    _field("problem_class", pa.int32(), False, "1: fixed modification, 2: modification optimised"),
    _field("driver", pa.string(), False, "DIRECT backend"),
    _field("best_evaluation_index", pa.int64(), True, "optimize_evaluations row of the optimum; null if none feasible"),
    *[pa.field(f.name, f.type, True, metadata=f.metadata) for f in _TZ],
    _field("dRp_mm", _f64, True, "modification of the optimum"),
    _field("dRrp_mm", _f64, True, "modification of the optimum"),
    _field("objective_mm", _f64, True, "f = Σ w·TZ of the optimum"),
    _field("n_ke_failures", pa.int64(), True, "KE failures of the optimum (all Ns samples)"),
    _field("n_backlash_failures", pa.int64(), True, "backlash failures of the optimum (all Ns samples)"),
    _field("samples", pa.int64(), False, "Ns per evaluation"),
    _field("n_evaluations", pa.int64(), False, "evaluations done"),
    _field("n_feasible", pa.int64(), False, "feasible evaluations"),
    _field("n_hot_start", pa.int64(), False, "evaluations taken from an interrupted run's journal"),
    _field("n_samples_evaluated", pa.int64(), False, "reducer evaluations over the run (Σ n_samples_evaluated)"),
    _field("compute_seconds", _f64, False, "Σ seconds of all evaluations (including those of an interrupted process)"),
    _field("wall_seconds", _f64, False, "wall time of this process's run"),
    _field("driver_message", pa.string(), False, "why the driver stopped"),
])

register_table("optimize_evaluations", OPTIMIZE_EVALUATIONS)
register_table("optimize_results", OPTIMIZE_RESULTS)


def _nan_to_none(v: float):
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else v


def evaluation_to_json(e: Evaluation) -> dict:
    return {
        "x": list(e.x), "objective_mm": e.objective_mm, "is_feasible": e.is_feasible,
        "n_ke_failures": e.n_ke_failures, "n_backlash_failures": e.n_backlash_failures,
        "n_interfering": e.n_interfering, "n_samples_evaluated": e.n_samples_evaluated,
        "is_count_partial": e.is_count_partial, "worst_ke_arcsec": _nan_to_none(e.worst_ke_arcsec),
        "worst_backlash_arcsec": _nan_to_none(e.worst_backlash_arcsec), "failed_samples": list(e.failed_samples),
        "seconds": e.seconds, "samples": e.samples,
    }


def evaluation_from_json(d: dict) -> Evaluation:
    return Evaluation(
        x=tuple(float(v) for v in d["x"]), objective_mm=d["objective_mm"], is_feasible=d["is_feasible"],
        n_ke_failures=d["n_ke_failures"], n_backlash_failures=d["n_backlash_failures"],
        n_interfering=d["n_interfering"], n_samples_evaluated=d["n_samples_evaluated"],
        is_count_partial=d["is_count_partial"],
        worst_ke_arcsec=math.nan if d["worst_ke_arcsec"] is None else d["worst_ke_arcsec"],
        worst_backlash_arcsec=math.nan if d["worst_backlash_arcsec"] is None else d["worst_backlash_arcsec"],
        failed_samples=tuple(d["failed_samples"]), seconds=d["seconds"], samples=d["samples"],
    )


class JournalBusy(RuntimeError):
    """Another process is running the same problem (it holds the journal lock)."""


class Journal:
    """Append-only, fsynced JSON-lines record of one problem's evaluations (exclusive while open)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._fh = None
        self._lock = None

    @staticmethod
    def path_for(lake_root: Path, fingerprint: str) -> Path:
        return Path(lake_root) / "_journal" / f"optimize-{fingerprint[:20]}.jsonl"

    def open(self, header: dict, fresh: bool = False) -> tuple[dict, list[tuple[Evaluation, float]]]:
        """Lock the journal and load it; returns (header, recorded evaluations with their merits).

        A new journal (or ``fresh``) starts with ``header``; an existing one keeps its own
        header (its run id and start time), and must be for the same problem fingerprint. The
        lock is on a sibling ``.lock`` file that is never replaced, held until :meth:`close`.
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        lock = open(self.path.with_name(self.path.name + ".lock"), "a")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            raise JournalBusy(f"another 'cyclo optimize' is running this problem (journal {self.path} is locked)") from None
        self._lock = lock
        lines = [] if fresh or not self.path.exists() else self.path.read_text(encoding="utf-8").split("\n")
        recorded, old_header = [], None
        for i, line in enumerate(lines):
            if not line.strip():
                continue
            try:
                d = json.loads(line)
            except json.JSONDecodeError:
                if i >= len(lines) - 2:  # a line torn by a crash: the evaluation in flight is lost
                    break
                self.close()
                raise RuntimeError(f"{self.path}: line {i + 1} is corrupt; delete the journal or use --fresh") from None
            if old_header is None:
                if d.get("format") != JOURNAL_FORMAT or d.get("fingerprint") != header["fingerprint"]:
                    self.close()
                    raise RuntimeError(f"{self.path}: not a journal of this problem; delete it or use --fresh")
                old_header = d
                continue
            recorded.append((evaluation_from_json(d["evaluation"]), d["merit"]))
        header = old_header or header
        # rewrite cleanly (drops a torn last line), atomically, then append from here on
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w", encoding="utf-8") as out:
            out.write(json.dumps(header, allow_nan=False) + "\n")
            for e, merit in recorded:
                out.write(json.dumps({"evaluation": evaluation_to_json(e), "merit": merit}) + "\n")
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, self.path)
        self._fh = open(self.path, "a", encoding="utf-8")
        return header, recorded

    def append(self, e: Evaluation, merit: float) -> None:
        self._fh.write(json.dumps({"evaluation": evaluation_to_json(e), "merit": merit}) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self, delete: bool = False) -> None:
        """Release the journal; ``delete`` (after a commit) removes it."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        if delete:
            self.path.unlink(missing_ok=True)
        if self._lock is not None:
            self._lock.close()  # releases the flock
            self._lock = None


def evaluation_rows(c, records: list[tuple[Evaluation, float, bool]]) -> pa.Table:
    """The ``optimize_evaluations`` rows of (evaluation, merit, is_hot_start) records of config ``c``."""
    cols: dict[str, list] = {f.name: [] for f in OPTIMIZE_EVALUATIONS if f.name != "run_id"}
    for k, (e, merit, hot) in enumerate(records):
        tol, mod = split_design_vector(c, e.x)
        g_ke, g_bl = e.constraint_values(c.max_failure_rate)
        row = {
            "evaluation_index": k, "design_vector": list(e.x),
            **{f"tz_{n}_mm": v for n, v in tol.as_dict().items()},
            "dRp_mm": mod.dRp, "dRrp_mm": mod.dRrp, "objective_mm": e.objective_mm, "merit": merit,
            "is_feasible": e.is_feasible, "n_samples_evaluated": e.n_samples_evaluated,
            "is_count_partial": e.is_count_partial, "n_ke_failures": e.n_ke_failures,
            "n_backlash_failures": e.n_backlash_failures, "n_interfering": e.n_interfering,
            "ke_failure_rate": e.estimated_ke_failures / e.samples,
            "backlash_failure_rate": e.estimated_backlash_failures / e.samples,
            "ke_constraint": g_ke, "backlash_constraint": g_bl,
            "worst_max_ke_arcsec": _nan_to_none(e.worst_ke_arcsec),
            "worst_max_backlash_arcsec": _nan_to_none(e.worst_backlash_arcsec),
            "failed_sample_indices": list(e.failed_samples), "seconds": e.seconds, "is_hot_start": hot,
        }
        for name, v in row.items():
            cols[name].append(v)
    schema = OPTIMIZE_EVALUATIONS.remove(0)
    return pa.Table.from_pydict(cols, schema=schema)


def evaluations_from_lake(table, samples: int) -> list[tuple[Evaluation, float]]:
    """(evaluation, merit) records of a committed run's ``optimize_evaluations`` (polars), in order."""
    out = []
    for r in table.sort("evaluation_index").iter_rows(named=True):
        out.append((Evaluation(
            x=tuple(r["design_vector"]), objective_mm=r["objective_mm"], is_feasible=r["is_feasible"],
            n_ke_failures=r["n_ke_failures"], n_backlash_failures=r["n_backlash_failures"],
            n_interfering=r["n_interfering"], n_samples_evaluated=r["n_samples_evaluated"],
            is_count_partial=r["is_count_partial"],
            worst_ke_arcsec=math.nan if r["worst_max_ke_arcsec"] is None else r["worst_max_ke_arcsec"],
            worst_backlash_arcsec=math.nan if r["worst_max_backlash_arcsec"] is None else r["worst_max_backlash_arcsec"],
            failed_samples=tuple(r["failed_sample_indices"]), seconds=r["seconds"], samples=samples,
        ), r["merit"]))
    return out
