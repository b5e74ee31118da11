"""Each error's share of the variance of max KE and max backlash in a Monte Carlo run.

Method: first-order group indices S_G = Var(E[Y | X_G]) / Var(Y) (Sobol) of the six errors G,
estimated from the run's own samples — no special design (Saltelli) and no extra evaluations.

* The six errors are sampled independently (DESIGN.md §5), so the ANOVA terms E[Y | X_G] are
  uncorrelated and their variances add up; 1 − Σ S_G is the share of interactions (max KE is a
  peak-to-peak over pins and teeth, so errors combine non-additively) and is reported as its own
  ``interactions`` row.
* E[Y | X_G] is approximated by least squares on a fixed basis per error: x, |x|, x² for the
  scalar errors (D_A, Fp, A_A: captures the V-shaped trends of §3.3, e.g. Fp, which a plain
  linear regression reads as "no effect"); for per-pin errors, statistics that do not depend on
  which pin is which (mean, standard deviation, two smallest and two largest values, two smallest
  and two largest differences between neighbouring pins), since over 0–360° every pin meets the disk.
* The fit is cross-fitted (K folds): S_G is the held-out covariance of the fitted term with Y
  over Var(Y). Held-out, fitting noise does not inflate S_G (with 100+ basis columns an in-sample
  R² decomposition would credit every error with ~p/N); the estimate is the variance of the
  projection of E[Y | X_G] on the basis, i.e. a lower bound of S_G that is tight when the basis
  spans it. ``tests/test_sensitivity_contribution.py`` checks it against a pick-freeze estimate.

Error values: for a ``sample`` run the exact draws are regenerated from its seed and tolerance
zones (common random numbers, pipelines.model.sampling) and checked against the stored geometry; for
other runs (ingested parts) they are read back from the geometry: A_Rrp = r − Rrp, the radial
deviation of each pin centre stands for A_Rp (it holds the radial part of Re too), the tangential
deviation for Re, D_A = eg − e, A_A = ea − e, Fp from the tooth angles (Eq. 3.2).

Assemblies (samples with ``disks`` set, docs/assemblies.md): the groups are the pin ring's errors,
each disk's errors and each disk's holes (``D_A[disk 2]``, ``A_Th[disk 1]``) and the output pins'
errors (:mod:`.contribution_assembly`); binding samples are left out with the interfering ones.
"""
from __future__ import annotations


import numpy as np
import polars as pl
import pyarrow as pa

from engine.errors import ERRORS as REGISTRY
from engine.errors import Registry
from engine.geometry import Design, Modification, ReducerGeometry, errors_from_geometry, geometry_from_errors
from pipelines.lake import Lake, LakeError
from pipelines.lake.convert import table_to_geometry
from pipelines.model.sampling import Tolerances, errors_from_draws, standard_draws

from ...lake.assembly_convert import is_assembly_table, table_to_assembly
from ...lake.find import runs_with
from ...lake.schema import file_schema
from ...model.assembly_errors import errors_from_assembly
from .contribution_assembly import assembly_errors_from_draws, assembly_features, run_assembly

RUN_KIND = "contribution"
ERRORS = REGISTRY.zone_names
RESPONSES = ("max_ke_arcsec", "max_backlash_arcsec")
INTERACTIONS = "interactions"
METHOD = "first-order group Sobol indices, cross-fitted additive least squares (pipelines/jobs/sensitivity/contribution.py)"
MIN_SAMPLES = 50
DESCRIPTIONS = {
    "draws": {
        **{k: REGISTRY[k].description + (" (per pin)" if REGISTRY[k].per_pin else "") for k in ERRORS},
        "Re": "pin-hole position degree (per pin, radius and direction)",
    },
    "geometry": {
        "A_Rrp": "pin radius deviation from Rrp (per pin)",
        "A_Rp": "radial deviation of the pin centres (A_Rp plus the radial part of Re)",
        "Re": "tangential deviation of the pin centres (the tangential part of Re)",
        "D_A": "profile eccentricity deviation eg − e",
        "Fp": "max cumulative pitch error from the tooth angles",
        "A_A": "crank eccentricity deviation ea − e",
    },
}


def pin_statistics(a: np.ndarray) -> np.ndarray:
    """(n, 10) statistics of per-pin values (n, np) that do not depend on the pin numbering."""
    s = np.sort(a, axis=1)
    d = np.sort(a - np.roll(a, 1, axis=1), axis=1)
    return np.column_stack([a.mean(1), a.std(1), s[:, :2], s[:, -2:], d[:, :2], d[:, -2:]])


def scalar_basis(x: np.ndarray) -> np.ndarray:
    """(n, 3) basis x, |x|, x² of a scalar error (V shapes and parabolas around the nominal)."""
    return np.column_stack([x, np.abs(x), x * x])


def error_features(errors: dict[str, np.ndarray], registry: Registry = REGISTRY) -> dict[str, np.ndarray]:
    """Basis columns of each error with a zone from per-sample errors; an error given as its
    tangential and radial components (``Re_t``, ``Re_r``) gets the columns of both."""
    out = {}
    for name in registry.zone_names:
        basis = pin_statistics if registry[name].per_pin else scalar_basis
        parts = [errors[name]] if name in errors else [errors[name + "_t"], errors[name + "_r"]]
        out[name] = basis(parts[0]) if len(parts) == 1 else np.hstack([basis(p) for p in parts])
    return out


def first_order_shares(features: dict[str, np.ndarray], y: np.ndarray, folds: int = 5) -> dict[str, float]:
    """Cross-fitted first-order share of Var(y) of every feature group (see the module docstring)."""
    y = np.asarray(y, dtype=float)
    n = y.size
    if n < max(MIN_SAMPLES, 2 * folds):
        raise ValueError(f"need at least {max(MIN_SAMPLES, 2 * folds)} non-interfering samples, got {n}")
    var_y = y.var()
    names = list(features)
    blocks = []
    for name in names:
        f = np.asarray(features[name], dtype=float)
        sd = f.std(axis=0)
        keep = sd > 1e-12 * np.maximum(1.0, np.abs(f).max(axis=0))
        blocks.append((f[:, keep] - f[:, keep].mean(axis=0)) / sd[keep] if keep.any() else np.zeros((n, 0)))
    if var_y == 0:
        return {name: 0.0 for name in names}
    X = np.hstack([np.ones((n, 1)), *blocks])
    bounds = np.cumsum([1] + [b.shape[1] for b in blocks])
    shares = np.zeros(len(names))
    fold = np.arange(n) % folds
    for k in range(folds):
        test = fold == k
        coef, *_ = np.linalg.lstsq(X[~test], y[~test], rcond=None)
        yt = y[test] - y[test].mean()
        for j in range(len(names)):
            lo, hi = bounds[j], bounds[j + 1]
            if hi > lo:
                term = X[test, lo:hi] @ coef[lo:hi]
                shares[j] += np.sum((term - term.mean()) * yt) / var_y / n
    return {name: float(s) for name, s in zip(names, shares)}


def errors_from_sample_run(info: dict, design_row: dict, sample_index: np.ndarray, g: ReducerGeometry,
                           design: Design, modification: Modification) -> dict[str, np.ndarray] | None:
    """The exact sampled errors of a ``sample`` run (regenerated draws), or None if they do not
    reproduce the stored geometry (then the caller reads the errors back from the geometry)."""
    tz = [design_row.get(f"tz_{k}_mm") for k in ERRORS]
    if info.get("kind") != "sample" or info.get("seed") is None or any(v is None for v in tz):
        return None
    lo, hi = int(sample_index.min()), int(sample_index.max())
    draws = standard_draws(int(info["seed"]), lo, hi - lo + 1, design.np)
    draws = {k: v[sample_index - lo] for k, v in draws.items()}
    e = errors_from_draws(draws, Tolerances(**dict(zip(ERRORS, tz))))
    check = geometry_from_errors(design, modification, **e)
    if not all(np.allclose(getattr(check, f), getattr(g, f), rtol=0, atol=1e-9)
               for f in ("pin_x_mm", "pin_y_mm", "pin_radius_mm", "profile_eg_mm", "crank_eccentricity_mm",
                         "tooth_angle_rad")):
        return None
    out = {k: e[k] for k in ERRORS if k != "Re"}
    out["Re_t"], out["Re_r"] = e["Re"] * np.cos(e["Re_theta"]), -e["Re"] * np.sin(e["Re_theta"])
    return out


def locate_runs(lake: Lake, run_id: str) -> tuple[str, str]:
    """(sample run, results run) for ``run_id``: an evaluate run, or a sample run (latest evaluation)."""
    if not lake.has_run(run_id):
        raise LakeError(f"run {run_id!r} is not in the lake at {lake.root}")
    if lake.count("results", run_id):
        own = lake.read("results", run_id, columns=["sample_run_id"])["sample_run_id"].unique().to_list()
        if len(own) > 1:
            raise LakeError(f"run {run_id!r} holds results of several sample runs ({', '.join(sorted(own))}); "
                            "give one of them")
        return own[0], run_id
    for rid in runs_with(lake, sample_run_id=run_id):  # evaluate runs record the run they evaluated
        if lake.count("results", rid):
            return run_id, rid
    runs = lake.runs().sort("committed_at_utc", descending=True)
    for row in runs.iter_rows(named=True):  # otherwise look at the results themselves
        rid = row["run_id"]
        if rid != run_id and lake.count("results", rid) and run_id in set(
                lake.read("results", rid, columns=["sample_run_id"])["sample_run_id"]):
            return run_id, rid
    raise LakeError(f"run {run_id!r} has no results: evaluate it first (cyclo evaluate {run_id})")


def contribution_table(lake: Lake, run_id: str, folds: int = 5) -> pa.Table:
    """Contribution rows (file schema less run_id) for the samples/results behind ``run_id``."""
    sample_run, results_run = locate_runs(lake, run_id)
    designs = lake.read("designs", sample_run)
    if designs.height != 1:
        raise LakeError(f"run {sample_run!r}: needs exactly one designs row (the nominal design) to recover "
                        f"the errors, found {designs.height}")
    d = designs.row(0, named=True)
    design = Design(int(d["nc"]), d["Rp_mm"], d["Rrp_mm"], d["e_mm"])
    modification = Modification(d["dRp_mm"], d["dRrp_mm"])
    samples = lake.read("samples", sample_run).sort("sample_index")
    results = lake.read("results", results_run).filter(pl.col("sample_run_id") == sample_run)
    binding = "is_binding" in results.columns
    results = results.select("sample_index", "is_interfering", *(["is_binding"] if binding else []), *RESPONSES)
    joined = samples.join(results, on="sample_index", how="inner").sort("sample_index")
    if joined.height == 0:
        raise LakeError(f"run {results_run!r} has no results for the samples of {sample_run!r}")
    table = joined.select(samples.columns).to_arrow()
    index = joined["sample_index"].to_numpy()
    info = lake.run_info(sample_run)
    ok = ~joined["is_interfering"].to_numpy()
    descriptions = None
    if is_assembly_table(table):
        features, descriptions, source = _assembly_groups(table, info, index, design, modification)
        if binding:
            ok &= ~joined["is_binding"].fill_null(False).to_numpy()
    else:
        g = table_to_geometry(table)
        errors = errors_from_sample_run(info, d, index, g, design, modification)
        source = "draws"
        if errors is None:
            errors, source = errors_from_geometry(g, design), "geometry"
        features = error_features(errors)
    descriptions = descriptions or DESCRIPTIONS[source]
    features = {k: v[ok] for k, v in features.items()}
    rows = []
    for response in RESPONSES:
        y = joined[response].to_numpy()[ok].astype(float)
        shares = first_order_shares(features, y, folds)
        rest = 1.0 - sum(shares.values())
        for name, share in [*shares.items(), (INTERACTIONS, rest)]:
            rows.append({
                "source_run_id": sample_run, "results_run_id": results_run, "response": response, "error": name,
                "description": descriptions.get(name, "interactions between errors and what the basis misses"),
                "share_of_variance": share, "n_samples": int(ok.sum()), "n_interfering_excluded": int((~ok).sum()),
                "response_std_arcsec": float(y.std()), "method": f"{METHOD}; errors from {source}; {folds} folds",
            })
    schema = file_schema("contributions")
    return pa.Table.from_pylist(rows, schema=schema)


def _assembly_groups(table: pa.Table, info: dict, index: np.ndarray, design: Design,
                     modification: Modification) -> tuple[dict, dict, str]:
    """(feature groups, descriptions, error source) of assembly samples (:mod:`.contribution_assembly`)."""
    g = table_to_assembly(table)
    errors, source = assembly_errors_from_draws(info, index, g, design, modification), "draws"
    if errors is None:
        config = (info.get("parameters") or {}).get("config")
        output = run_assembly(config)[1] if config else None
        errors, source = errors_from_assembly(g, design, output), "geometry"
    features, descriptions = assembly_features(errors, g.disks, pin_statistics, scalar_basis)
    return features, descriptions, source


def contribution_run(lake: Lake, run_id: str, *, out_run_id: str | None = None, folds: int = 5) -> str:
    """Compute the contributions behind ``run_id`` and commit them as a ``contribution`` run."""
    table = contribution_table(lake, run_id, folds)
    source = table.column("source_run_id")[0].as_py()
    results_run = table.column("results_run_id")[0].as_py()
    params = {"source_run_id": source, "results_run_id": results_run, "folds": folds, "method": METHOD}
    with lake.run(RUN_KIND, params, run_id=out_run_id) as run:
        run.write("contributions", table)
    return run.run_id
