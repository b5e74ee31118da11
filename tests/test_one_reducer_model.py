"""One reducer model (issue 19): the single disk is the N = 1 geometry with the ideal output, one type,
one record builder, one batch path; the optimisation's two reducer specs answer the same questions."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.analysis import input_grid_deg
from engine.assembly import AssemblyGeometry as ReexportedGeometry
from engine.assembly_batch import evaluate_assemblies
from engine.batch import evaluate
from engine.geometry import AssemblyGeometry, Design, Modification, ReducerGeometry, geometry_from_errors
from engine.records import assembly_batch, single_disk_batch

THESIS = Design(nc=10, Rp=30.0, Rrp=3.0, e=1.1)
MOD = Modification(0.01, 0.03)


def _random_geometry(seed: int, n: int) -> ReducerGeometry:
    rng = np.random.default_rng(seed)
    return geometry_from_errors(
        THESIS, MOD, n=n, A_Rrp=rng.uniform(-0.01, 0.01, (n, 11)), A_Rp=rng.uniform(-0.01, 0.01, (n, 11)),
        Re=rng.uniform(0.0, 0.01, (n, 11)), Re_theta=rng.uniform(0, 2 * np.pi, (n, 11)),
        D_A=rng.uniform(-0.01, 0.01, n), Fp=rng.uniform(-0.01, 0.01, n), A_A=rng.uniform(-0.01, 0.01, n))


def test_one_geometry_type_lives_in_engine_geometry():
    """AssemblyGeometry is the geometry type of engine.geometry (engine.assembly re-exports the same class)."""
    assert ReexportedGeometry is AssemblyGeometry
    g = _random_geometry(0, 3)
    a = g.as_assembly()
    assert isinstance(a, AssemblyGeometry) and (a.n, a.disks, a.nw) == (3, 1, 0)
    for i in range(3):  # disk(0, i) is reducer i, view for view
        back = a.disk(0, i)
        for f in dataclasses.fields(ReducerGeometry):
            assert np.array_equal(getattr(back, f.name), getattr(g[i], f.name)), f.name


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 5), lo=st.integers(0, 4))
def test_single_disk_record_is_the_assembly_record(seed, n, lo):
    """The one-disk record builder is the assembly's on the N = 1 geometry: every array equal, any cut."""
    g = _random_geometry(seed, n + lo)
    idx = slice(lo, lo + n)
    one, asm = single_disk_batch(g, idx), assembly_batch(AssemblyGeometry.of_single_disk(g), idx)
    for part in ("ring", "disks", "output"):
        for name, x, y in zip(getattr(one, part)._fields, getattr(one, part), getattr(asm, part)):
            if name in ("kappa", "has_pitch", "w_len", "w_arg"):  # work arrays the kernels fill
                assert np.shape(x) == np.shape(y), (part, name)
                continue
            assert np.array_equal(x, y), (part, name)


@pytest.mark.parametrize("solver", ["exact", "tpdpm"])
def test_batch_evaluate_is_the_assembly_batch_bit_for_bit(solver):
    """engine.batch.evaluate (the thesis API) and evaluate_assemblies of the same reducers as N = 1
    geometries give the same summary bits, whatever the chunk."""
    g = _random_geometry(7, 9)
    grid = input_grid_deg(0.0, 360.0, 5.0 if solver == "exact" else 20.0)
    asm = evaluate_assemblies(g.as_assembly(), grid, solver)
    for chunk in (1, 4, 256):
        one = evaluate(g, grid, solver, chunk=chunk)
        for c in ("max_ke_arcsec", "max_backlash_arcsec", "n_interfering_angles", "min_clearance_mm",
                  "is_interfering"):
            assert np.array_equal(one[c], asm[c], equal_nan=True), (chunk, c)
            assert one[c].dtype == asm[c].dtype, c


def test_optimisation_reducer_specs_are_twins():
    """OptimizeConfig.reducer is an AssemblySpec or the ONE_DISK spec: both answer every question the
    optimisation asks (a method added to one only would make a module test the kind again)."""
    from pipelines.jobs.optimize.assembly import ONE_DISK, AssemblySpec

    asked = ("disks", "nw", "registry", "tolerances", "output", "zones", "margin_models", "subset_simulation",
             "sample_flags", "recommended", "zones_of", "result_columns", "summary", "variable_names",
             "fixed_zones")
    spec = AssemblySpec(disks=2)
    for name in asked:
        assert hasattr(ONE_DISK, name) and hasattr(spec, name), name
    assert ONE_DISK.output() is None and ONE_DISK.summary() is None and ONE_DISK.result_columns(None) == {}
    assert ONE_DISK.margin_models and not spec.margin_models
    tol = ONE_DISK.tolerances(*[0.01] * len(ONE_DISK.registry.zone_names))
    row = {f"tz_{k}_mm": v for k, v in tol.as_dict().items()}
    assert ONE_DISK.recommended(row) == tol and ONE_DISK.zones_of(row) == tol.as_dict()
    zones = [0.01] * len(spec.registry.zone_names)
    atol = spec.tolerances(*zones)
    assert spec.recommended(spec.result_columns(atol)) == atol
    assert spec.zones_of(spec.result_columns(atol)) == atol.as_dict()
