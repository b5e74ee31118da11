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

from ...support.jsonable import json_ready
from ...lake.schema import file_schema
from ...lake.store import LakeError, _io_error
from .problem import Evaluation, split_design_vector

JOURNAL_FORMAT = "cyclo-optimize-journal/1"



def evaluation_to_json(e: Evaluation) -> dict:
    return {
        "x": list(e.x), "objective_mm": e.objective_mm, "is_feasible": e.is_feasible,
        "n_ke_failures": e.n_ke_failures, "n_backlash_failures": e.n_backlash_failures,
        "n_interfering": e.n_interfering, "n_samples_evaluated": e.n_samples_evaluated,
        "is_count_partial": e.is_count_partial, "worst_ke_arcsec": json_ready(e.worst_ke_arcsec),
        "worst_backlash_arcsec": json_ready(e.worst_backlash_arcsec), "failed_samples": list(e.failed_samples),
        "seconds": e.seconds, "samples": e.samples, "n_refined": e.n_refined,
        "ke_bound": json_ready(e.ke_bound), "backlash_bound": json_ready(e.backlash_bound),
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
        n_refined=d["n_refined"], ke_bound=_nan(d["ke_bound"]), backlash_bound=_nan(d["backlash_bound"]),
    )


def _nan(v) -> float:
    return math.nan if v is None else float(v)



def lock_journal(path: Path):
    """The open, exclusively locked ``<journal>.lock`` file beside ``path`` (its folder made); JournalBusy
    when another process holds it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = open(path.with_name(path.name + ".lock"), "a")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        raise JournalBusy(f"another 'cyclo optimize' is running this problem (journal {path} is locked)") from None
    return lock

class JournalBusy(RuntimeError):
    """Another process is running the same problem (it holds the journal lock)."""


class JournalError(LakeError, RuntimeError):
    """The journal cannot be read or written (corrupt, another problem's, a read-only or full disk):
    one line, exit 2, as the lake's own write errors."""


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
        try:
            return self._open(header, fresh)
        except OSError as exc:
            self.close()
            raise JournalError(str(_io_error(exc, self.path, "writing the optimisation journal"))) from None

    def _open(self, header: dict, fresh: bool) -> tuple[dict, list[tuple[Evaluation, float]]]:
        self._lock = lock_journal(self.path)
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
                raise JournalError(f"{self.path}: line {i + 1} is corrupt; delete the journal or use --fresh") from None
            if old_header is None:
                if d.get("format") != JOURNAL_FORMAT or d.get("fingerprint") != header["fingerprint"]:
                    self.close()
                    raise JournalError(f"{self.path}: not a journal of this problem; delete it or use --fresh")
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
        try:
            self._fh.write(json.dumps({"evaluation": evaluation_to_json(e), "merit": merit}) + "\n")
            self._fh.flush()
            os.fsync(self._fh.fileno())
        except OSError as exc:
            raise JournalError(str(_io_error(exc, self.path, "journalling an evaluation"))) from None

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
    cols: dict[str, list] = {f.name: [] for f in file_schema("optimize_evaluations")}
    for k, (e, merit, hot) in enumerate(records):
        tol, mod = split_design_vector(c, e.x)
        g_ke, g_bl = e.constraint_values(c.max_failure_rate)
        row = {
            "evaluation_index": k, "design_vector": list(e.x),
            **{f"tz_{n}_mm": v for n, v in tol.as_dict().items() if n in ERRORS.zone_names},
            "dRp_mm": mod.dRp, "dRrp_mm": mod.dRrp, "objective_mm": e.objective_mm, "merit": merit,
            "is_feasible": e.is_feasible, "n_samples_evaluated": e.n_samples_evaluated,
            "is_count_partial": e.is_count_partial, "n_ke_failures": e.n_ke_failures,
            "n_backlash_failures": e.n_backlash_failures, "n_interfering": e.n_interfering,
            "ke_failure_rate": e.estimated_ke_failures / e.samples,
            "backlash_failure_rate": e.estimated_backlash_failures / e.samples,
            "ke_constraint": g_ke, "backlash_constraint": g_bl,
            "worst_max_ke_arcsec": json_ready(e.worst_ke_arcsec),
            "worst_max_backlash_arcsec": json_ready(e.worst_backlash_arcsec),
            "failed_sample_indices": list(e.failed_samples), "seconds": e.seconds, "is_hot_start": hot,
            "decision": e.decision, "n_refined": e.n_refined, "ke_failure_bound": json_ready(e.ke_bound),
            "backlash_failure_bound": json_ready(e.backlash_bound),
        }
        for name, v in row.items():
            cols[name].append(v)
    schema = file_schema("optimize_evaluations")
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
            n_refined=r.get("n_refined") or 0, ke_bound=_nan(r.get("ke_failure_bound")),
            backlash_bound=_nan(r.get("backlash_failure_bound")),
        ), r["merit"]))
    return out


# --- the optimisation's fresh verifications (rows of optimize_verifications) ------------------------
def verification_row(config: OptimizeConfig, optimize_run_id: str, v: Verification, step_deg: float) -> dict:
    """The ``optimize_verifications`` row of verification ``v`` of ``optimize_run_id``'s design."""
    p = v.plan
    row = {"optimize_run_id": optimize_run_id, "sample_run_id": None, "results_run_id": None, "seed": v.seed,
           "optimize_seed": config.seed, "samples": v.n, "step_deg": step_deg, "objective_mm": v.objective_mm,
           "n_ke_failures": v.ke.failures, "n_backlash_failures": v.backlash.failures,
           "n_interfering": v.n_interfering, "wall_seconds": v.seconds, "maxima_method": v.method,
           "attempt": v.attempt, "max_failure_rate": config.max_failure_rate, "confidence": v.ke.confidence,
           "ke_failure_lower": v.ke.lower, "ke_failure_bound": v.ke.upper,
           "backlash_failure_lower": v.backlash.lower, "backlash_failure_bound": v.backlash.upper,
           "verdict": v.verdict, "is_curtailed": v.is_curtailed,
           "recommended_zones": list(v.zones) or None,
           "dRp_mm": v.modification[0] if v.modification else None,
           "dRrp_mm": v.modification[1] if v.modification else None}
    if p is not None:
        row |= {"plan_samples": p.n, "acceptance_number": p.c, "aql": p.aql, "ltpd": p.ltpd,
                "producer_risk": p.producer_risk, "consumer_risk": p.consumer_risk,
                "max_attempts": config.verify_max_attempts}
    return row


def verification_table(config: OptimizeConfig, optimize_run_id: str, verifications) -> pa.Table:
    """Rows of an optimize run's own verifications (its repair attempts), in attempt order."""
    schema = file_schema("optimize_verifications")
    step = config.verify_step_deg
    rows = [verification_row(config, optimize_run_id, v, step) for v in verifications]
    return pa.Table.from_pylist([{f.name: r.get(f.name) for f in schema} for r in rows], schema=schema)


# --- the margin driver's journal: its exact passes, resumable -------------------------------------------
MARGIN_JOURNAL_FORMAT = "cyclo-margin-journal/1"


class PassStore:
    """The margin-guided search's journal (:func:`pipelines.jobs.optimize.margin.sound_optimize` ``store``):
    ``<lake>/_journal/margin-<fingerprint>/``, one ``<key>.npz`` per completed step (the start screen,
    each exact pass: its point, counts, failing reducers and the margins it found), written to a
    temporary file, fsynced and renamed (a crash loses at most the step in flight), and a
    ``header.json`` naming the problem. An interrupted run of the same problem resumes from its last
    completed pass; the directory is removed once the run is committed. Exclusive while open (a
    sibling ``.lock`` file, as :class:`Journal`)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._lock = None

    @staticmethod
    def path_for(lake_root: Path, fingerprint: str) -> Path:
        return Path(lake_root) / "_journal" / f"margin-{fingerprint[:20]}"

    def open(self, header: dict, fresh: bool = False) -> dict:
        """Lock and open the journal; returns its header (an existing journal's, with its run id)."""
        import shutil

        try:
            self._lock = lock_journal(self.path)
            head = self.path / "header.json"
            if self.path.exists() and (fresh or not head.exists()):
                shutil.rmtree(self.path)
            if head.exists():
                try:
                    old = json.loads(head.read_text(encoding="utf-8"))
                except json.JSONDecodeError:
                    old = None
                if (not isinstance(old, dict) or old.get("format") != MARGIN_JOURNAL_FORMAT
                        or old.get("fingerprint") != header["fingerprint"]):
                    self.close()
                    raise JournalError(f"{self.path}: not a journal of this problem; delete it or use --fresh")
                return old
            self.path.mkdir(parents=True, exist_ok=True)
            self._write(head, json.dumps(header, allow_nan=False).encode())
            return header
        except OSError as exc:
            self.close()
            raise JournalError(str(_io_error(exc, self.path, "writing the optimisation journal"))) from None

    @staticmethod
    def _write(path: Path, data: bytes) -> None:
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as out:
            out.write(data)
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, path)

    def keys(self) -> list[str]:
        return sorted(p.stem for p in self.path.glob("*.npz")) if self.path.exists() else []

    def save(self, key: str, arrays: dict) -> None:
        import io

        import numpy as np

        buf = io.BytesIO()
        np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
        try:
            self._write(self.path / f"{key}.npz", buf.getvalue())
        except OSError as exc:
            raise JournalError(str(_io_error(exc, self.path, "journalling an exact pass"))) from None

    def load(self, key: str):
        import numpy as np

        path = self.path / f"{key}.npz"
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except (OSError, ValueError, KeyError):  # torn or unreadable: recomputed
            return None

    def close(self, delete: bool = False) -> None:
        if delete and self.path.exists():
            import shutil

            shutil.rmtree(self.path, ignore_errors=True)
        if self._lock is not None:
            self._lock.close()
            self._lock = None
