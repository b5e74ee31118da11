"""Case files with per-disk measured profiles (``profiles``): parsed, checked, analysed by ``cyclo analyze``."""
import json

import pytest
from typer.testing import CliRunner

from engine.casefile import CaseFileError, parse_case
from engine.measured_profile import synthetic_trace
from pipelines.cli import app
from tests.test_measured_assembly import DESIGN, EXACT_TOL_ARCSEC, MOD

DISKS = [{"D_A": -0.007, "Fp": 0.006, "A_A": 0.0016}, {"D_A": 0.004, "Fp": 0.005, "A_A": -0.0012,
                                                       "crank_phase_error_rad": 0.0003}]
OUTPUT = {"nw": 8, "Rw": 18.0, "rw": 3.0, "rh": 4.11}


def _case(disks, profiles=None, **extra):
    case = {"design": {"nc": DESIGN.nc, "Rp": DESIGN.Rp, "Rrp": DESIGN.Rrp, "e": DESIGN.e, "disks": len(disks)},
            "modification": {"dRp": MOD.dRp, "dRrp": MOD.dRrp},
            "errors": {"A_Rrp": [0.001 * (i % 3) for i in range(DESIGN.np)], "disk": disks},
            "input": {"start_deg": 0.0, "stop_deg": 360.0, "step_deg": 6.0}, "output": OUTPUT}
    if profiles is not None:
        case["profiles"] = profiles
    case.update(extra)
    return case


def _traced(disks, which):
    """The case with disks ``which`` (0-based) given by traces of their parametric profiles."""
    profiles, errors = [], []
    for d, e in enumerate(disks):
        if d in which:
            teeth = synthetic_trace(DESIGN, MOD, D_A=e["D_A"], Fp=e["Fp"], points_per_tooth=200)
            profiles.append({"teeth": [t.tolist() for t in teeth]})
            errors.append({k: v for k, v in e.items() if k not in ("D_A", "Fp")})
        else:
            profiles.append(None)
            errors.append(e)
    return _case(errors, profiles)


def _analyze(tmp_path, case, name):
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(case))
    result = CliRunner().invoke(app, ["analyze", "--case", str(path), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.output.strip().splitlines()[-1])


@pytest.mark.parametrize("which", [(0,), (1,), (0, 1)])
def test_cyclo_analyze_of_traced_disks_gives_the_parametric_assembly(tmp_path, which):
    ref = _analyze(tmp_path, _case(DISKS), "parametric")
    got = _analyze(tmp_path, _traced(DISKS, which), "traced")
    assert got["profile_model"] == "measured"
    assert got["disk_profile_models"] == ["measured" if d in which else "parametric" for d in range(2)]
    assert "profile_model" not in ref
    assert abs(got["max_ke_arcsec"] - ref["max_ke_arcsec"]) < 2 * EXACT_TOL_ARCSEC
    assert abs(got["max_backlash_arcsec"] - ref["max_backlash_arcsec"]) < 2 * EXACT_TOL_ARCSEC
    assert got["n_binding_angles"] == ref["n_binding_angles"]


def test_a_one_disk_assembly_takes_its_trace_as_profile():
    disk = {"A_A": 0.001}
    teeth = synthetic_trace(DESIGN, MOD, D_A=0.003, points_per_tooth=100)
    case = parse_case(_case([disk], profile={"teeth": [t.tolist() for t in teeth]}))
    assert case.profile is None and len(case.profiles) == 1 and case.profiles[0].nc == DESIGN.nc


@pytest.mark.parametrize("edit, field", [
    (lambda c: c.update(profiles=c["profiles"][:1]), "profiles"),
    (lambda c: c["errors"]["disk"][1].update(Fp=0.002), "errors.disk[2].Fp"),
    (lambda c: c.update(profile=c["profiles"][1]), "profile"),
    (lambda c: c["profiles"][1]["teeth"][2][5].__setitem__(0, c["profiles"][1]["teeth"][2][5][0] + 1.0),
     "profiles[2].teeth[3][6]"),
    (lambda c: c["profiles"][1]["teeth"].pop(), "profiles[2].teeth"),
    (lambda c: c["profiles"].__setitem__(1, {"points": []}), "profiles[2].points"),
])
def test_bad_per_disk_profiles_name_their_field(edit, field):
    case = _traced(DISKS, (1,))
    edit(case)
    with pytest.raises(CaseFileError) as exc:
        parse_case(case)
    assert exc.value.field == field, str(exc.value)


def test_profiles_without_an_assembly_are_refused():
    case = _traced(DISKS, (0,))
    for key in ("output",):
        case.pop(key)
    case["design"].pop("disks")
    single = {k: v for k, v in case["errors"]["disk"][0].items()}
    case["errors"] = single
    case["profiles"] = case["profiles"][:1]
    with pytest.raises(CaseFileError) as exc:
        parse_case(case)
    assert exc.value.field == "profiles"
