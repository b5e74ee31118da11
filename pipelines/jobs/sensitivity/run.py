"""Run sweeps: evaluate every point with the engine and commit one ``sensitivity`` lake run.

One run holds any number of sweeps (``cyclo sensitivity --all`` puts all of thesis §3.3 in one
run). Tables written: ``samples`` (the geometry of every point), ``results`` (max KE, max
backlash, interference; ``sample_run_id`` is the run itself), ``sweep_points`` (which sweep and
which parameter values each sample stands for) and, when every sweep shares one design and
modification, the run's ``designs`` row. Assembly sweeps write their points as assemblies
(``pipelines.lake.assembly_convert``) evaluated by ``engine.assembly_batch`` on the input grid (grid
maxima, as ``cyclo analyze`` of a case file), followed by their one-disk twins
(``compare_one_disk``, :func:`.spec.with_twins`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.analysis import input_grid_deg
from engine.assembly_batch import evaluate_assemblies
from pipelines.executor import Executor, executor_or_local
from pipelines.lake import Lake
from pipelines.lake.assembly_convert import assembly_to_table
from pipelines.lake.convert import design_to_table, geometry_to_table, results_to_table
from pipelines.support.progress import progress_bar

from .assembly import take
from .points import SweepPoints, expand
from .spec import SweepError, SweepSpec, with_twins

RUN_KIND = "sensitivity"
BLOCK = 64  # reducers per progress update


@dataclass(frozen=True)
class InputOverride:
    """Command-line replacements of every sweep's input grid and solver (None: keep the sweep's)."""

    start_deg: float | None = None
    stop_deg: float | None = None
    step_deg: float | None = None
    solver: str | None = None

    def apply(self, spec: SweepSpec) -> tuple[dict, str]:
        grid = dict(spec.base.input)
        for k in ("start_deg", "stop_deg", "step_deg"):
            if getattr(self, k) is not None:
                grid[k] = float(getattr(self, k))
        return grid, self.solver or spec.solver

    def as_dict(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if v is not None}


def input_grid(spec: SweepSpec, override: InputOverride) -> tuple[np.ndarray, dict, str]:
    """Input angles (deg), the grid as a dict, and the solver of ``spec`` after ``override``."""
    grid, solver = override.apply(spec)
    try:
        angles = input_grid_deg(**grid)
    except ValueError as exc:
        raise SweepError(spec.origin, "base." + str(exc).split(":")[0], str(exc).split(": ", 1)[-1]) from None
    return angles, grid, solver


def evaluate_points(points: SweepPoints, input_deg: np.ndarray, solver: str, executor: Executor,
                    advance=None) -> dict[str, np.ndarray]:
    """``executor.evaluate`` over the points in blocks; ``advance(k)`` after each block of k."""
    g = points.geometry
    parts = []
    for lo in range(0, g.n, BLOCK):
        hi = min(lo + BLOCK, g.n)
        if points.is_assembly:  # on the calling thread, as cyclo evaluate does for assemblies
            parts.append(evaluate_assemblies(take(g, slice(lo, hi)), input_deg, solver))
        else:
            parts.append(executor.evaluate(g[lo:hi], input_deg, solver))
        if advance is not None:
            advance(hi - lo)
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def run_parameters(specs: list[SweepSpec], override: InputOverride) -> dict:
    """The manifest parameters of a sensitivity run (the sweep definitions as given, and the base
    case of each sweep that read one from a case file)."""
    out = {"sweeps": [s.raw for s in specs], "override": override.as_dict()}
    cases = {s.name: s.base_case for s in specs if s.base_case is not None}
    if cases:
        out["base_cases"] = cases
    return out


def run_sweeps(lake: Lake, specs: list[SweepSpec], *, run_id: str | None = None,
               override: InputOverride = InputOverride(), threads: int | None = None,
               progress: bool = True, executor: Executor | None = None) -> str:
    """Evaluate ``specs`` and commit them as one ``sensitivity`` run; returns its run id.

    ``executor`` runs the points (None: a local one of ``threads`` threads); it changes only speed.

    Sweep names must be unique within the run. Every point is validated before anything is
    evaluated; nothing becomes visible in the lake unless the whole run succeeds.
    """
    if not specs:
        raise ValueError("no sweeps given")
    given = list(specs)
    specs = with_twins(given)
    names = [s.name for s in specs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SweepError(next(s.origin for s in specs if s.name == dup[0]), "name",
                         f"sweep name {dup[0]!r} is used twice in one run")
    prepared, start = [], 0
    for spec in specs:  # validate everything first: a bad sweep fails before any work
        angles, grid, solver = input_grid(spec, override)
        points = expand(spec, start)
        prepared.append((spec, points, angles, grid, solver))
        start += points.geometry.n
    designs = {(s.base.design, s.base.modification) for s in specs}
    with executor_or_local(executor, threads) as executor, \
            lake.run(RUN_KIND, run_parameters(given, override), run_id=run_id) as run:
        for spec, points, angles, grid, solver in prepared:
            # pipelines.support.progress: a bar on a terminal, a line every 10 s in a log, nothing with --quiet
            with progress_bar(progress, f"sweep {spec.name} ({solver}, {angles.size} angles)",
                              points.geometry.n) as advance:
                out = evaluate_points(points, angles, solver, executor, advance if progress else None)
            n = points.geometry.n
            run.write("samples", assembly_to_table(points.geometry, start_index=int(points.sample_index[0]))
                      if points.is_assembly else geometry_to_table(points.geometry, sample_index=points.sample_index))
            run.write("results", results_to_table(
                out, sample_run_id=run.run_id, sample_index=points.sample_index, serial=[None] * n,
                solver=solver, ke_limit_arcsec=None, backlash_limit_arcsec=None, **grid))
            run.write("sweep_points", points.table)
        if len(designs) == 1:
            design, modification = next(iter(designs))
            run.write("designs", design_to_table(design, modification))
        return run.run_id
