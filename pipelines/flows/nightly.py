"""The nightly pipeline: ingest → evaluate → reliability → optimise → verify → report.

Each stage has an *input key* (sha256 of everything it reads: file contents, upstream run ids,
settings). A stage whose key matches one recorded by an earlier nightly run, whose output run is
still in the lake, is skipped and its output reused; otherwise it runs and commits its own lake
run (the ingest, evaluate, optimize, sample/evaluate/verify runs of the other modules). Every
stage — ran, skipped or failed — is a row of the ``nightly_stages`` table of one ``nightly`` run,
committed at the end, also when a stage failed: a failure stops the chain with a message naming
the stage, and the runs committed by earlier stages stay. Interrupting the optimisation leaves
its journal: the next nightly resumes it without recomputing.

Config: the shared sections plus ``[nightly]`` (inspection lots, report directory). Relative
inspection paths are relative to the config file's directory.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import time
import uuid
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import pyarrow as pa

from ..settings.config import Config
from ..lake import Lake, LakeError, make_run_id
from ..lake.find import runs_with
from ..lake.schema import file_schema
from ..lake.store import canonical_json

STAGES = ("ingest", "evaluate", "reliability", "optimize", "verify", "report")



class StageFailed(Exception):
    def __init__(self, stage: str, message: str, exit_code: int = 1):
        super().__init__(f"stage {stage} failed: {message}")
        self.stage, self.message, self.exit_code = stage, message, exit_code


def stage_error(exc: Exception) -> tuple[str, int]:
    """(message, exit code) of a stage's own error, in words (no class names): 2 for bad input and for a
    stage another process holds (a concurrent nightly), 1 for anything else."""
    from ..lake.store import RunConflict
    from ..jobs.optimize.recorder import JournalBusy

    text = str(exc) or type(exc).__name__
    if isinstance(exc, JournalBusy):
        return (f"{text}: another process (a concurrent nightly?) is running the same optimisation; "
                "nothing of this stage was written: run the nightly again once it is done"), 2
    if isinstance(exc, RunConflict):
        return (f"{text} (another process, e.g. a concurrent nightly, committed it meanwhile; nothing of this "
                "stage was written: run the nightly again)"), 2
    return text, 2 if isinstance(exc, ValueError) else 1


def _key(*parts) -> str:
    return hashlib.sha256(canonical_json(list(parts)).encode()).hexdigest()


@dataclass
class StageRecord:
    stage: str
    lot: str | None
    status: str
    input_key: str | None
    output_run_id: str | None
    seconds: float
    message: str
    summary: dict


def prior_stages(lake: Lake) -> dict:
    """(stage, input_key) -> (output_run_id, summary) of stages that ran or were skipped before."""
    out = {}
    if lake.runs(kind="nightly").height == 0:
        return out
    df = lake.read("nightly_stages").sort(["run_id", "stage_index"])
    for r in df.iter_rows(named=True):
        if r["status"] in ("ran", "skipped") and r["input_key"]:
            out[(r["stage"], r["input_key"])] = (r["output_run_id"], json.loads(r["summary_json"]))
    return out


class Nightly:
    """One nightly pass over a config; ``run()`` returns the stage records."""

    def __init__(self, lake: Lake, cfg: Config, *, progress: bool = False, echo: Callable[[str], None] = print,
                 executor: Callable[[], object] | None = None):
        """``executor``: a factory of the ``pipelines.executor.Executor`` of the evaluate, optimize and
        verify stages (None: threads here), called only when a stage that needs it runs."""
        self.lake, self.cfg, self.progress, self.echo = lake, cfg, progress, echo
        self._executor_factory, self._executor = executor, None
        self.base = Path(cfg.source).parent if cfg.source else Path.cwd()
        self.records: list[StageRecord] = []
        self.prior = prior_stages(lake)

    def executor(self):
        """The executor (opened on first use; it changes only speed, so it is in no stage key)."""
        if self._executor is None and self._executor_factory is not None:
            self._executor = self._executor_factory()
        return self._executor

    # -- bookkeeping ------------------------------------------------------------------------------
    def _stage(self, stage: str, lot: str | None, key_fn: Callable[[], str], work: Callable[[], tuple[str | None, dict, str]],
               output_exists: Callable[[str | None], bool] | None = None,
               reuse: Callable[[str], tuple[str, dict] | None] | None = None):
        t0 = time.perf_counter()
        label = stage + (f" {lot}" if lot else "")
        key = None
        try:
            key = key_fn()
            prior = self.prior.get((stage, key)) or (reuse(key) if reuse else None)
            exists = output_exists or (lambda rid: rid is None or self.lake.has_run(rid))
            if prior is not None and exists(prior[0]):
                rec = StageRecord(stage, lot, "skipped", key, prior[0], time.perf_counter() - t0,
                                  "inputs unchanged since a committed run", prior[1])
                self.echo(f"[{label}] skipped: inputs unchanged" + (f" (reusing {prior[0]})" if prior[0] else ""))
            else:
                self.echo(f"[{label}] running")
                out_run, summary, message = work()
                rec = StageRecord(stage, lot, "ran", key, out_run, time.perf_counter() - t0, message, summary)
                self.echo(f"[{label}] {message}")
        except StageFailed as exc:
            self._fail(stage, lot, key, t0, exc.message)
            raise
        except KeyboardInterrupt:
            self._fail(stage, lot, key, t0, "interrupted")
            raise
        except Exception as exc:  # a stage's own error: record it, stop the chain
            message, code = stage_error(exc)
            self._fail(stage, lot, key, t0, message)
            raise StageFailed(stage if not lot else f"{stage} ({lot})", message, code) from exc
        self.records.append(rec)
        self.prior[(stage, key)] = (rec.output_run_id, rec.summary)
        return rec

    def _fail(self, stage, lot, key, t0, message):
        self.records.append(StageRecord(stage, lot, "failed", key, None, time.perf_counter() - t0, message, {}))

    # -- stages -----------------------------------------------------------------------------------
    def ingest(self, lot: str) -> StageRecord:
        from ..jobs.ingest import Layout, load_inspection
        from ..jobs.ingest.lake_io import default_lot, find_ingest, write_inspection

        path = Path(lot) if Path(lot).is_absolute() else self.base / lot
        cfg = self.cfg
        state = {}

        def key():
            if not path.exists():
                raise ValueError(f"[nightly] inspection: {path} does not exist")
            layout = Layout(cfg["assembly"].disks, cfg["assembly"].output())  # docs/assemblies.md
            state["inspection"] = load_inspection([path], cfg["design"].engine(), cfg["modification"].engine(),
                                                  layout=layout)
            return _key("ingest", state["inspection"].input_sha256)

        def work():
            insp = state["inspection"]
            earlier = find_ingest(self.lake, insp.input_sha256)
            if earlier is not None:
                return earlier, {"reducers": len(insp.serials)}, f"already ingested as {earlier}"
            limits = (cfg["limits"].ke_arcsec, cfg["limits"].backlash_arcsec)
            from ..jobs.ingest import DEFAULT_MAX_DEVIATION_MM

            name = default_lot([path])
            run_id = write_inspection(self.lake, insp, cfg.as_dict(), DEFAULT_MAX_DEVIATION_MM, limits=limits,
                                      lot=name)
            name = self.lake.run_info(run_id)["parameters"].get("lot") or name  # NAME-2 if the folder's was taken
            return run_id, {"reducers": len(insp.serials), "lot": name}, \
                f"lot {name}: {len(insp.serials)} reducers -> {run_id}"

        return self._stage("ingest", lot, key, work)

    def evaluate(self, lot: str, sample_run: str) -> StageRecord:
        from ..jobs.evaluate import EvaluationSettings, evaluate_run

        settings = dataclasses.replace(EvaluationSettings.from_config(self.cfg), step_deg=self.cfg["nightly"].lot_step_deg)

        def work():
            ex = self.executor()
            s = evaluate_run(self.lake, sample_run, settings, progress=self.progress, executor=ex)
            if ex is not None:
                s = {**s, "executor": ex.describe()}
            return s["run_id"], s, (f"{s['n_samples']} reducers: {s['n_ke_failures']} KE, "
                                    f"{s['n_backlash_failures']} backlash failures -> {s['run_id']}")

        return self._stage("evaluate", lot, lambda: _key("evaluate", sample_run, settings.recorded()), work)

    def reliability(self, lot: str, results_run: str) -> StageRecord:
        from ..lake.queries import run_query

        def work():
            row = run_query(self.lake, "reliability", {"run_id": results_run}).to_dicts()[0]
            msg = (f"KE failure rate {100 * row['ke_failure_rate']:.2f} % "
                   f"[{100 * row['ke_failure_rate_lower']:.2f}, {100 * row['ke_failure_rate_upper']:.2f}], backlash "
                   f"{100 * row['backlash_failure_rate']:.2f} % [{100 * row['backlash_failure_rate_lower']:.2f}, "
                   f"{100 * row['backlash_failure_rate_upper']:.2f}] (95 % Clopper–Pearson)")
            return None, row, msg

        return self._stage("reliability", lot, lambda: _key("reliability", results_run), work)

    def optimize(self) -> StageRecord:
        from ..jobs.optimize.config import optimize_config
        from ..jobs.optimize.runner import optimize, progress_budget

        problem = optimize_config(self.cfg)

        def work():
            from ..support.progress import optimize_progress

            budget, unit = progress_budget(problem)
            with optimize_progress(self.progress, budget, "optimize", unit) as update:
                result = optimize(problem, self.lake, on_progress=update, executor=self.executor())
            if result.recommendation is None or (result.best is None and result.recommendation.verdict is None):
                raise StageFailed("optimize", f"no feasible point in {problem.evaluations} evaluations "
                                  f"(run {result.run_id} is recorded); raise [optimize] evaluations", 3)
            rec = result.recommendation
            optimum = result.best.objective_mm if result.best is not None else float("nan")
            s = {"objective_mm": rec.objective_mm, "optimum_objective_mm": optimum,
                 "evaluations": len(result.records), "n_feasible": result.n_feasible,
                 "wall_seconds": result.wall_seconds, "repair_steps": rec.steps, "verdict": rec.verdict}
            if rec.verdict == "FAIL":
                raise StageFailed("optimize", f"no recommendation passed fresh verification in {rec.steps} repair "
                                  f"steps (run {result.run_id} is recorded)", 3)
            path = rec.objective_path(optimum if result.best is not None else None, problem.zone_step_mm)
            s |= {"rounded_objective_mm": rec.rounded_objective_mm, "stream": result.stream_note}
            return result.run_id, s, (f"recommendation f = {rec.objective_mm:.4f} mm ({path}), fresh "
                                      f"verification {rec.verdict}; {result.stream_note} -> {result.run_id}")

        def committed(_key_value):
            """An optimize run of this exact problem committed outside the nightly (cyclo optimize)."""
            for run_id in runs_with(self.lake, "optimize", fingerprint=problem.fingerprint()):
                row = self.lake.read("optimize_results", run_id).to_dicts()[0]
                if row["objective_mm"] is not None and row.get("verify_verdict") != "FAIL":
                    return run_id, {"objective_mm": row["objective_mm"], "evaluations": row["n_evaluations"],
                                    "n_feasible": row["n_feasible"], "wall_seconds": row["wall_seconds"],
                                    "verdict": row.get("verify_verdict")}
            return None

        return self._stage("optimize", None, lambda: _key("optimize", problem.fingerprint()), work, reuse=committed)

    def verify(self, optimize_run: str) -> StageRecord:
        """The gate: a fresh verification of the recommendation as its own ``verify`` run.

        Draws a new stream (``pipelines.jobs.optimize.verify.verify``: the next attempt of the run, seed
        derived from the optimisation's) and judges it by the run's acceptance-sampling plan; recorded
        with every other verification of the run. FAIL stops the chain with exit 3. Skipped (the
        recorded verification reused, nothing redrawn) when the recommendation and the plan are
        unchanged since a committed nightly.
        """
        from ..jobs.optimize.runner import load_run
        from ..jobs.optimize.verify import verify

        def key():
            config, _, _ = load_run(self.lake, optimize_run)
            plan = config.verification_plan()
            return _key("verify", optimize_run, plan.n, plan.c, plan.aql, plan.ltpd, plan.producer_risk,
                        plan.consumer_risk, config.verify_maxima, config.verify_step_deg)

        def work():
            s = verify(self.lake, optimize_run, executor=self.executor())
            v, p = s["verification"], s["plan"]
            summary = {"verify_run_id": s["run_id"], "optimize_run_id": optimize_run, "attempt": s["attempt"],
                       "seed": s["seed"], "plan": {k: p[k] for k in ("n", "c", "aql", "ltpd", "producer_risk",
                                                                     "consumer_risk")},
                       "samples": v["n"], "is_curtailed": v["is_curtailed"],
                       "ke_failures": v["ke"]["failures"], "backlash_failures": v["backlash"]["failures"],
                       "objective_mm": s["objective_mm"], "wall_seconds": s["wall_seconds"],
                       "verdict": s["verdict"]}
            text = (f"recommendation f = {s['objective_mm']:.4f} mm of {optimize_run}, plan n = {p['n']:,}, "
                    f"c = {p['c']} (LTPD {p['ltpd']:g}, AQL {p['aql']:g}): {v['ke']['failures']} KE, "
                    f"{v['backlash']['failures']} backlash failures of {v['n']:,} fresh reducers"
                    f"{' (curtailed)' if v['is_curtailed'] else ''}: {s['verdict']} -> {s['run_id']}")
            if s["verdict"] != "PASS":
                raise StageFailed("verify", f"the recommendation failed its fresh verification: {text}", 3)
            return s["run_id"], summary, text

        return self._stage("verify", None, key, work)

    def report(self, results_runs: list[str], also: list[str] = ()) -> StageRecord:
        """Pages of ``results_runs`` (results runs, and an optimize run's recommendation); ``also``: runs that
        change a page without being one (a new verification of the recommendation)."""
        from ..views.report import build_report

        out_dir = Path(self.cfg["nightly"].report_dir)

        def exists(_):
            return all((out_dir / r / "report.html").is_file() for r in results_runs)

        def work():
            pages = [build_report(self.lake, r, out_dir)["html"] for r in results_runs]
            return None, {"pages": pages}, f"{len(pages)} report pages under {out_dir}"

        return self._stage("report", None, lambda: _key("report", results_runs, str(out_dir.resolve()),
                                                        *([list(also)] if also else [])), work, exists)

    # -- the chain --------------------------------------------------------------------------------
    def run(self) -> list[StageRecord]:
        results_runs = []
        for lot in self.cfg["nightly"].inspection:
            sample_run = self.ingest(lot).output_run_id
            results_run = self.evaluate(lot, sample_run).output_run_id
            self.reliability(lot, results_run)
            results_runs.append(results_run)
        pages = list(results_runs)
        if self.cfg["nightly"].optimize:
            opt = self.optimize()
            gate = self.verify(opt.output_run_id)
            pages.append(opt.output_run_id)  # the recommendation's page: drawing form and every verification
            self.report(pages, also=[gate.output_run_id])
        else:
            self.report(pages)
        return self.records

    def commit(self) -> str:
        """Record every stage as one ``nightly`` run (done also after a failed stage)."""
        rows = [{"stage_index": i, "stage": r.stage, "lot": r.lot, "status": r.status, "input_key": r.input_key,
                 "output_run_id": r.output_run_id, "seconds": r.seconds, "message": r.message,
                 "summary_json": json.dumps(r.summary, default=str)} for i, r in enumerate(self.records)]
        params = {"config": self.cfg.as_dict(), "config_file": str(self.cfg.source) if self.cfg.source else None}
        params = json.loads(json.dumps(params, default=str))
        # unique per pass: two passes in one second must not replace each other's record
        run_id = f"{make_run_id('nightly', params, None)}-{uuid.uuid4().hex[:6]}"
        with self.lake.run("nightly", params, run_id=run_id) as run:
            run.write("nightly_stages", pa.Table.from_pylist(rows, schema=file_schema("nightly_stages")))
        return run.run_id


def nightly_verdict(records: list[StageRecord]) -> str | None:
    """PASS / FAIL of the verify stage (its fresh verification), None when it did not run (or failed otherwise)."""
    for r in records:
        if r.stage == "verify":
            if r.status == "failed":
                return "FAIL" if "failed its fresh verification" in r.message else None
            return r.summary.get("verdict")
    return None


def _compact_small_runs(lake: Lake, echo) -> list[dict]:
    """The nightly's last step: the lake's small runs and segments compacted once past the thresholds
    of :func:`pipelines.lake.compact.auto_compact` (atomic; a failure leaves every run as it was and
    is a warning, not the night's verdict)."""
    from ..lake.compact import auto_compact

    try:
        done = auto_compact(lake)
    except (LakeError, OSError) as exc:
        echo(f"warning: lake compaction skipped: {exc}")
        return []
    if done:
        echo(f"lake: {sum(len(ids) for _, ids in done)} small run(s) compacted into {len(done)} segment(s)")
    return [{"segment": sid, "run_ids": ids} for sid, ids in done]


def run_nightly(lake: Lake, cfg: Config, *, progress: bool = False, echo=print, executor=None) -> dict:
    """Run the chain and record it; raises :class:`StageFailed` (after recording) if a stage fails.

    ``executor``: see :class:`Nightly` (a factory, so a run that skips every stage opens no cluster).
    """
    n = Nightly(lake, cfg, progress=progress, echo=echo, executor=executor)
    t0 = time.perf_counter()
    failure = None
    try:
        n.run()
    except StageFailed as exc:
        failure = exc
    finally:
        run_id = n.commit() if n.records else None
    compacted = _compact_small_runs(lake, echo)
    summary = {"run_id": run_id, "seconds": time.perf_counter() - t0,
               "stages": [{**asdict(r)} for r in n.records], "failed": failure is not None,
               "verdict": nightly_verdict(n.records), "compacted": compacted}
    if failure is not None:
        failure.summary = summary
        raise failure
    return summary
