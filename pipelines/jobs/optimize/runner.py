"""One optimisation run: problem + driver + recorder, hot start, commit to the lake.

``optimize(config, lake)`` is what ``cyclo optimize`` and the nightly pipeline call. The driver's
optimum is the best feasible recorded evaluation (largest f = Σ w·TZ; ties: the earliest); the
run's recommendation (its ``optimize_results`` row) is that optimum rounded down, verified on fresh
reducers and backed off until it passes (:mod:`pipelines.jobs.optimize.repair`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Callable

import numpy as np
import pyarrow as pa

from ...lake import Lake, make_run_id
from .config import OptimizeConfig
from .driver import MeritRule, run_direct
from .problem import Evaluation, ToleranceProblem, maxima_method, split_design_vector
from .repair import Recommendation, recommend
from ..reliability.plan import SamplingPlan
from .margin import verification_plan
from ...lake.schema import file_schema
from .recorder import Journal, evaluation_rows, evaluations_from_lake, verification_table

RUN_KIND = "optimize"


class HotStartMismatch(RuntimeError):
    """The driver asked for a point other than the recorded one (config or code changed)."""


@dataclass
class Progress:
    """What a live display shows after each evaluation."""

    done: int
    budget: int
    n_feasible: int
    best: Evaluation | None
    last: Evaluation
    is_hot_start: bool
    elapsed_s: float
    computed: int  # evaluations computed by this process (not hot-started)


@dataclass
class OptimizeResult:
    run_id: str
    config: OptimizeConfig
    best: Evaluation | None
    best_index: int | None
    records: list = field(repr=False)  # (evaluation, merit, is_hot_start)
    n_hot_start: int
    wall_seconds: float
    driver_message: str
    committed: bool
    recommendation: Recommendation | None = None
    plan: SamplingPlan | None = None  # margin driver: the plan of each fresh verification attempt
    attempts: int | None = None  # margin driver: the declared maximum of attempts (β split over them)
    stream_allowance: int | None = None  # margin driver: failures per mode accepted on the stream

    @property
    def n_feasible(self) -> int:
        return sum(1 for e, _, _ in self.records if e.is_feasible)

    @property
    def stream_note(self) -> str:
        """The optimisation stream's size and why it is that size."""
        from ...settings.sections import samples_needed

        c = self.config
        if self.plan is not None:
            return (f"stream of N = {c.samples:,} reducers: at least the verification plan's n = {self.plan.n:,} "
                    f"(common random numbers: every point rescales the same draws); a point is accepted with at "
                    f"most {self.stream_allowance} failures per mode there, the most whose one-sided 95 % "
                    f"Clopper–Pearson bound is ≤ AQL {self.plan.aql:g} (the plan's c = {self.plan.c}: the rest is "
                    f"room for the selection bias of the best of many points on one stream)")
        auto = samples_needed(c.max_failure_rate, c.confidence)
        why = (f"the fewest that can show Pc = {c.max_failure_rate:g} at {100 * c.confidence:g} % with no failure "
               f"([optimize] samples = \"auto\")" if c.samples == auto else "[optimize] samples as set")
        note = f"stream of N = {c.samples:,} reducers: {why}"
        if c.verify:
            n = c.verification_plan().n
            if n > c.samples:
                note += (f"; the DIRECT drivers take N as given, below the verification plan's n = {n:,}, so the "
                         f"claim rests on the fresh verification alone (the margin driver uses at least the plan's n)")
        return note


def best_feasible(records) -> tuple[int | None, Evaluation | None]:
    best_i, best = None, None
    for i, (e, *_) in enumerate(records):
        if e.is_feasible and (best is None or e.objective_mm > best.objective_mm):
            best_i, best = i, e
    return best_i, best


def least_infeasible(records) -> Evaluation | None:
    """The evaluation of smallest merit (first of equals), the repair's start when none is feasible."""
    best = None
    for e, merit, *_ in records:
        if best is None or merit < best[1]:
            best = (e, merit)
    return None if best is None else best[0]


class _Session:
    """The merit function DIRECT calls: hot start from recorded rows, else compute and record."""

    def __init__(self, problem: ToleranceProblem, rule: MeritRule, recorded, journal: Journal | None,
                 on_progress: Callable[[Progress], None] | None, compute: bool = True):
        self.problem, self.rule, self.journal = problem, rule, journal
        self.recorded = recorded
        self.records: list[tuple[Evaluation, float, bool]] = []
        self.on_progress = on_progress
        self.compute = compute
        self.t0 = time.perf_counter()
        self.last: Evaluation | None = None
        self.best: Evaluation | None = None
        self.n_feasible = 0

    def __call__(self, x: np.ndarray) -> float:
        k = len(self.records)
        x = tuple(float(v) for v in x)
        if k < len(self.recorded):
            e, _ = self.recorded[k]
            if e.x != x:
                raise HotStartMismatch(f"evaluation {k}: the driver asked for x = {x}, the record has {e.x}")
            hot = True
        elif self.compute:
            e = self.problem.evaluate(x)
            hot = False
        else:
            raise HotStartMismatch(f"evaluation {k}: not in the record (replay computes nothing)")
        merit = self.rule(e)
        if not hot and self.journal is not None:
            self.journal.append(e, merit)
        self.records.append((e, merit, hot))
        self.last = e
        if e.is_feasible:
            self.n_feasible += 1
            if self.best is None or e.objective_mm > self.best.objective_mm:
                self.best = e
        if self.on_progress is not None:
            self.on_progress(Progress(k + 1, self.problem.config.evaluations, self.n_feasible, self.best, e, hot,
                                      time.perf_counter() - self.t0, sum(1 for r in self.records if not r[2])))
        return merit

    def constraints(self, x) -> tuple[float, float]:
        return self.rule.constraints(self.last)


def _drive(problem: ToleranceProblem, session: _Session) -> str:
    """DIRECT over the free variables (lower < upper); a variable with lower == upper is fixed."""
    c = problem.config
    free = problem.lower < problem.upper
    if not free.any():
        session(problem.lower.copy())
        return "every variable is fixed (lower == upper): one evaluation"

    def full(z) -> np.ndarray:
        x = problem.lower.copy()
        x[free] = z
        return x

    outcome = run_direct(c.driver, lambda z: session(full(z)), problem.lower[free], problem.upper[free],
                         c.evaluations,
                         constraints=session.constraints if c.driver == "nlopt-orig-direct" else None)
    return outcome.message


def make_rule(problem: ToleranceProblem) -> MeritRule:
    c = problem.config
    return MeritRule(c.infeasible, problem.allowed_failures, c.penalty_mm_per_failure)


def optimize(config: OptimizeConfig, lake: Lake | None = None, *, on_progress=None, fresh: bool = False,
             run_id: str | None = None, commit: bool = True, executor=None) -> OptimizeResult:
    """Run DIRECT on ``config``; with a lake, journal every evaluation and commit the run.

    ``executor`` (a ``pipelines.executor.Executor``, e.g. Dask workers) runs each Monte Carlo pass;
    it changes only speed, so it is not part of the fingerprint.

    An interrupted run of the same problem (same fingerprint) is resumed from its journal
    unless ``fresh``. ``KeyboardInterrupt`` propagates after the journal is closed (resumable).
    """
    if config.driver == MARGIN_DRIVER:
        return optimize_margin(config, lake, on_progress=on_progress, run_id=run_id, commit=commit, executor=executor,
                               fresh=fresh)
    t0 = time.perf_counter()
    problem = ToleranceProblem(config, executor=executor)
    rule = make_rule(problem)
    fingerprint = config.fingerprint()
    journal, recorded = None, []
    started = datetime.now(timezone.utc)
    run_id = run_id or make_run_id(RUN_KIND, config.as_dict(), config.seed, started)
    if lake is not None:
        journal = Journal(Journal.path_for(lake.root, fingerprint))
        header = {"format": "cyclo-optimize-journal/1", "fingerprint": fingerprint, "run_id": run_id,
                  "started_at_utc": started.isoformat(), "parameters": config.as_dict()}
        header, recorded = journal.open(header, fresh=fresh)
        run_id = header["run_id"]
    session = _Session(problem, rule, recorded, journal, on_progress)
    ok = False
    try:
        message = _drive(problem, session)
        ok = True
    finally:
        if journal is not None and not ok:
            journal.close()
    best_i, best = best_feasible(session.records)
    start = best if best is not None else least_infeasible(session.records)
    recommendation = recommend(problem, start.x) if start is not None else None
    result = OptimizeResult(run_id, config, best, best_i, session.records, len(recorded), time.perf_counter() - t0,
                            message, committed=False, recommendation=recommendation)
    if lake is not None:
        try:
            if commit:
                write_run(lake, result)
                result.committed = True
        finally:
            journal.close(delete=result.committed)
    return result


# --- the margin-guided driver (pipelines.jobs.optimize.margin) ---------------------------------------
MARGIN_DRIVER = "margin"


def progress_budget(config: OptimizeConfig) -> tuple[int, str]:
    """What a progress display counts for ``config``'s driver: DIRECT's evaluation budget, or the
    margin driver's exact passes at most (``pipelines.jobs.optimize.margin.MAX_PASSES``)."""
    if config.driver == MARGIN_DRIVER:
        from .margin import MAX_PASSES

        return MAX_PASSES, "exact passes"
    return config.evaluations, "evals"


def _evaluation(p, problem: ToleranceProblem, ls) -> Evaluation:
    """The recorder row of one exact pass of the margin-guided search."""
    from ...model.bounds import upper_bound

    n = problem.config.samples
    failed = tuple(sorted(set(int(i) for f in p.failed for i in f)))
    return Evaluation(
        x=tuple(float(v) for v in p.x), objective_mm=problem.objective_mm(p.x), is_feasible=p.accepted,
        n_ke_failures=int(p.failures[0]), n_backlash_failures=int(p.failures[1]), n_interfering=0,
        n_samples_evaluated=p.n_seen, is_count_partial=not p.complete, worst_ke_arcsec=math.nan,
        worst_backlash_arcsec=math.nan, failed_samples=failed, seconds=p.seconds, samples=n, n_refined=p.n_refined,
        ke_bound=upper_bound(int(p.failures[0]), n, problem.config.confidence),
        backlash_bound=upper_bound(int(p.failures[1]), n, problem.config.confidence))


def optimize_margin(config: OptimizeConfig, lake: Lake | None = None, *, on_progress=None, run_id: str | None = None,
                    commit: bool = True, executor=None, fresh: bool = False) -> OptimizeResult:
    """The margin-guided search (:func:`pipelines.jobs.optimize.margin.sound_optimize`) on a stream of at
    least the plan's n reducers, then :func:`~pipelines.jobs.optimize.margin.verify_and_repair` with the
    plan of :func:`verification_plan`. With a lake every completed step of the search (the start
    screen, each exact pass) is journalled (:class:`pipelines.jobs.optimize.recorder.PassStore`): an
    interrupted run of the same problem resumes from its last completed pass (unless ``fresh``),
    the same result as an uninterrupted one; so do completed fresh verification attempts."""
    from dataclasses import replace

    from .margin import sound_optimize
    from .problem import StreamLimitState

    t0 = time.perf_counter()
    plan, attempts = verification_plan(config)
    config = replace(config, samples=max(config.samples, plan.n))
    problem = ToleranceProblem(config, executor=executor)
    ls = StreamLimitState(problem)
    started = datetime.now(timezone.utc)
    run_id = run_id or make_run_id(RUN_KIND, config.as_dict(), config.seed, started)
    store = None
    if lake is not None:
        from .recorder import PassStore

        fingerprint = config.fingerprint()
        store = PassStore(PassStore.path_for(lake.root, fingerprint))
        header = store.open({"format": "cyclo-margin-journal/1", "fingerprint": fingerprint, "run_id": run_id,
                             "started_at_utc": started.isoformat()}, fresh=fresh)
        run_id = header["run_id"]
    records: list = []

    def on_pass(p):
        e = _evaluation(p, problem, ls)
        merit = -e.objective_mm if e.is_feasible else -e.objective_mm + config.penalty_mm_per_failure
        records.append((e, merit, p.replayed))
        if on_progress is not None:
            feasible = [r[0] for r in records if r[0].is_feasible]
            best = max(feasible, key=lambda r: r.objective_mm) if feasible else None
            on_progress(Progress(len(records), progress_budget(config)[0], len(feasible), best, e, False,
                                 time.perf_counter() - t0, len(records)))

    ls.store = store
    try:
        outcome = sound_optimize(ls, plan, on_pass=on_pass, store=store)
        return _margin_result(config, lake, problem, ls, plan, attempts, outcome, records, run_id, t0, commit, store)
    finally:
        if store is not None:
            store.close()  # the lock; a committed run's journal was removed by _margin_result


def _margin_result(config, lake, problem, ls, plan, attempts, outcome, records, run_id, t0, commit, store):
    """Verify and repair the search's outcome, and commit the run (then its journal goes)."""
    from .margin import verify_and_repair

    best_i, best = best_feasible(records)
    recommendation = None
    if outcome.feasible:
        tol, mod = problem.split(outcome.x)
        objective = problem.objective_mm(outcome.x)
        if config.verify:
            r = verify_and_repair(ls, outcome.x, plan, attempts, outcome.allowed)
            tol, mod = problem.split(r.x)
            objective = problem.objective_mm(r.x)
            recommendation = Recommendation(tol, mod, objective, len(r.counts) - 1,
                                            [c.extra["verification"] for c in r.counts])
        else:
            recommendation = Recommendation(tol, mod, objective, 0)
    message = (f"margin-guided search, stream allowance {outcome.allowed} per mode of {config.samples} "
               f"(plan n = {plan.n}, c = {plan.c} per attempt, {attempts} attempts): {outcome.message}")
    result = OptimizeResult(run_id, config, best, best_i, records, sum(1 for r in records if r[2]),
                            time.perf_counter() - t0, message, committed=False, recommendation=recommendation)
    result.plan, result.attempts, result.stream_allowance = plan, attempts, outcome.allowed
    if lake is not None and commit:
        write_run(lake, result)
        result.committed = True
        if store is not None:
            store.close(delete=True)
    return result


def write_run(lake: Lake, result: OptimizeResult) -> None:
    """Commit the run: its evaluations and its result row, atomically."""
    c = result.config
    with lake.run(RUN_KIND, {**c.as_dict(), "fingerprint": c.fingerprint()}, seed=c.seed, run_id=result.run_id) as run:
        run.write("optimize_evaluations", evaluation_rows(c, result.records))
        run.write("optimize_results", result_row(result))
        rec = result.recommendation
        if rec is not None and rec.verifications:  # every fresh verification of the run, failed ones too
            run.write("optimize_verifications", verification_table(c, result.run_id, rec.verifications))


def result_row(result: OptimizeResult) -> pa.Table:
    c, best = result.config, result.best
    row = {"problem_class": c.problem_class, "driver": c.driver, "best_evaluation_index": result.best_index,
           "maxima_method": maxima_method(c).label, "confidence": c.confidence,
           "max_failure_rate": c.max_failure_rate}
    rec = result.recommendation
    if best is not None or rec is not None:
        if rec is not None:
            tol, mod, objective = rec.tolerances, rec.modification, rec.objective_mm
        else:
            tol, mod = split_design_vector(c, best.x)
            objective = best.objective_mm
        row |= {f"tz_{k}_mm": v for k, v in tol.as_dict().items()}
        row |= {"dRp_mm": mod.dRp, "dRrp_mm": mod.dRrp, "objective_mm": objective}
        row |= c.reducer.result_columns(tol)
    if best is not None:
        row |= {"optimum_objective_mm": best.objective_mm, "n_ke_failures": best.n_ke_failures,
                "n_backlash_failures": best.n_backlash_failures}
    if rec is not None and rec.verification is not None:
        v = rec.verification
        row |= {"repair_steps": rec.steps, "verify_seed": v.seed, "verify_samples": v.n,
                "verify_ke_failures": v.ke.failures, "verify_backlash_failures": v.backlash.failures,
                "ke_failure_bound": v.ke.upper, "backlash_failure_bound": v.backlash.upper,
                "verify_verdict": v.verdict}
    records = result.records
    row |= {"samples": c.samples, "n_evaluations": len(records), "n_feasible": result.n_feasible,
            "n_hot_start": result.n_hot_start, "n_samples_evaluated": sum(e.n_samples_evaluated for e, _, _ in records),
            "compute_seconds": math.fsum(e.seconds for e, _, _ in records), "wall_seconds": result.wall_seconds,
            "driver_message": result.driver_message}
    schema = file_schema("optimize_results")
    return pa.Table.from_pylist([{f.name: row.get(f.name) for f in schema}], schema=schema)


def load_run(lake: Lake, run_id: str) -> tuple[OptimizeConfig, list[tuple[Evaluation, float]], dict]:
    """A committed optimize run: its config, (evaluation, merit) records and result row."""
    info = lake.run_info(run_id)
    if info["kind"] != RUN_KIND:
        raise ValueError(f"run {run_id}: is a {info['kind']!r} run, not an optimize run")
    params = {k: v for k, v in info["parameters"].items() if k != "fingerprint"}
    config = OptimizeConfig.from_dict(params)
    records = evaluations_from_lake(lake.read("optimize_evaluations", run_id), config.samples)
    result = lake.read("optimize_results", run_id).to_dicts()[0]
    return config, records, result


def replay(lake: Lake, run_id: str, on_progress=None) -> OptimizeResult:
    """Re-run the driver against a committed run's records, computing nothing.

    Proves the run is reproducible from its rows: DIRECT must ask for exactly the recorded
    points (else :class:`HotStartMismatch`) and the optimum must come out the same.
    """
    t0 = time.perf_counter()
    config, recorded, _ = load_run(lake, run_id)
    problem = ToleranceProblem(config)
    session = _Session(problem, make_rule(problem), recorded, None, on_progress, compute=False)
    message = _drive(problem, session)
    best_i, best = best_feasible(session.records)
    return OptimizeResult(run_id, config, best, best_i, session.records, len(recorded), time.perf_counter() - t0,
                          message, committed=True)
