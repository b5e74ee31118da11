"""The error registry: an extra error flows to the draws, the errors, the config and the optimisation vector."""
import dataclasses
import doctest

import numpy as np
import pytest

import engine
import engine.errors
import engine.geometry
import pipelines.support.jsonable
from engine.errors import ERRORS, ErrorSpec, Registry, allowed_failures, is_failure
from engine.geometry import Design, Modification, geometry_from_errors
from pipelines.jobs.optimize.config import OptimizeConfig, design_variable_names
from pipelines.settings.sections import bounds_section, tolerances_section, weights_section
from pipelines.jobs.optimize.problem import split_design_vector
from pipelines.model.sampling import (
    Tolerances,
    errors_from_draws,
    sample_geometry,
    standard_draws,
    tolerances_class,
)
from pipelines.jobs.sensitivity.contribution import error_features

DESIGN = Design(10, 30.0, 3.0, 1.1)
DUMMY = ErrorSpec("Z_dummy", "reducer", "mm", "dummy error", "none", 99, "normal", "no geometry", 0.004, (0.001, 0.008),
                  1.5)
REGISTRY = ERRORS.extended(DUMMY)
BUILT_IN_STREAMS = {"A_Rrp": 1, "A_Rp": 2, "Re": 3, "Re_theta": 4, "D_A": 5, "Fp": 6, "A_A": 7}


def test_built_in_registry_keeps_names_order_and_streams():
    assert {k: s.stream_id for k, s in ERRORS.items()} == BUILT_IN_STREAMS
    assert ERRORS.zone_names == ("A_Rrp", "A_Rp", "Re", "D_A", "Fp", "A_A")
    assert not ERRORS["Re_theta"].has_zone and ERRORS["Re"].nonnegative


def test_extra_error_flows_to_draws_and_errors():
    base = standard_draws(3, 10, 40, DESIGN.np)
    extra = standard_draws(3, 10, 40, DESIGN.np, REGISTRY)
    assert set(extra) == set(base) | {"Z_dummy"} and extra["Z_dummy"].shape == (40,)
    for k in base:  # its own stream: the other draws do not move
        np.testing.assert_array_equal(extra[k], base[k])
    tol = tolerances_class(REGISTRY)(**Tolerances(0.0025, 0.0015, 0.0015, 0.0122, 0.0167, 0.0043).as_dict(),
                                     Z_dummy=0.006)
    e = errors_from_draws(extra, tol)
    np.testing.assert_array_equal(e["Z_dummy"], extra["Z_dummy"] * (0.006 / 6.0))
    assert abs(e["Z_dummy"].std() - 0.001) < 0.0005
    g = sample_geometry(DESIGN, Modification(0.01, 0.03), tol, 3, start=10, count=40)
    assert g.n == 40 and {"Z_dummy"} == set(error_features({**e, "Re_t": e["Re"], "Re_r": e["Re"]}, REGISTRY)) - set(
        ERRORS.zone_names)


def test_extra_error_flows_to_config_sections():
    section = tolerances_section(REGISTRY)
    assert [f.name for f in dataclasses.fields(section)][-1] == "Z_dummy"
    assert section().Z_dummy == 0.004 and section().engine().Z_dummy == 0.004
    with pytest.raises(ValueError, match="Z_dummy"):
        section(Z_dummy=-1.0)
    assert bounds_section(REGISTRY)().Z_dummy == [0.001, 0.008]
    assert weights_section(REGISTRY)().Z_dummy == 1.5


def test_extra_error_flows_to_the_optimisation_vector():
    names = design_variable_names(2, REGISTRY)
    assert names[:7] == (*ERRORS.zone_names, "Z_dummy") and names[7:] == ("dRp", "dRrp_minus_dRp")
    x = np.arange(1, len(names) + 1) / 1000.0
    tol, mod = split_design_vector(OptimizeConfig(problem_class=2), x, REGISTRY)
    assert tol.Z_dummy == x[6] and (mod.dRp, mod.dRrp) == (x[7], x[7] + x[8])


def test_geometry_accepts_only_registry_errors():
    with pytest.raises(TypeError, match="Z_dummy"):
        geometry_from_errors(DESIGN, Z_dummy=0.001)
    a = geometry_from_errors(DESIGN, registry=REGISTRY, Z_dummy=0.001, A_A=0.002)
    b = geometry_from_errors(DESIGN, A_A=0.002)
    np.testing.assert_array_equal(a.crank_eccentricity_mm, b.crank_eccentricity_mm)


def test_registry_refuses_reused_names_and_streams():
    with pytest.raises(ValueError, match="stream"):
        ERRORS.extended(dataclasses.replace(DUMMY, stream_id=3))
    with pytest.raises(ValueError, match="unique"):
        Registry([DUMMY, dataclasses.replace(DUMMY, stream_id=100)])
    with pytest.raises(ValueError, match="needs default_zone_mm"):
        dataclasses.replace(DUMMY, weight=None)


def test_failure_rule():
    interf = np.array([False, False, True, False])
    assert is_failure(interf, np.array([149.0, 151.0, np.nan, 150.0]), 150.0).tolist() == [False, True, True, False]
    assert allowed_failures(0.0001, 1000) == 0 and allowed_failures(0.01, 1000) == 10


@pytest.mark.parametrize("module", [engine, engine.errors, engine.geometry, pipelines.support.jsonable])
def test_docstring_examples_run(module):
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


def _case(**errors):
    return {"design": {"nc": 10, "Rp": 30.0, "Rrp": 3.0, "e": 1.1}, "modification": {"dRp": 0.01, "dRrp": 0.03},
            "errors": errors}


@pytest.mark.parametrize("errors, field", [
    ({"Z_dummy": 0.1}, "errors.Z_dummy"),
    ({"Re": [0.001] * 4 + [-0.001] + [0.0] * 6}, "errors.Re[5]"),
    ({"A_Rrp": [-3.5] * 11}, "errors.A_Rrp"),
    ({"A_A": -1.2}, "errors.A_A"),
    ({"A_Rp": [0.0] * 10}, "errors.A_Rp"),
])
def test_case_file_errors_name_the_case_field(errors, field):
    from engine.casefile import CaseFileError, parse_case

    with pytest.raises(CaseFileError) as info:
        parse_case(_case(**errors), "x.json")
    assert info.value.field == field and info.value.path == "x.json"
