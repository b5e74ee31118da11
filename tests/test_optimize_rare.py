"""`cyclo verify --method subset` is judged by the run's plan: its LTPD at the confidence 1 − β of one attempt."""
from dataclasses import replace

from engine.errors import ERRORS
from pipelines.jobs.optimize import rare
from pipelines.jobs.optimize.config import OptimizeConfig


class FakeClaim:
    def __init__(self, passed):
        self.passed = passed

    def text(self):
        return "claim"

    def as_dict(self):
        return {"passed": self.passed}


def test_subset_verify_judges_by_the_plan(monkeypatch):
    config = replace(OptimizeConfig(), max_failure_rate=1e-4, verify_max_failure_rate=2e-4, verify_max_attempts=3)
    result = {f"tz_{k}_mm": 0.001 for k in ERRORS.zone_names} | {"dRp_mm": 0.02, "dRrp_mm": 0.03, "objective_mm": 0.019}
    monkeypatch.setattr(rare, "load_run", lambda lake, run_id: (config, [], result))
    asked = []

    def fake_rate(ls, *, target, confidence, **options):
        asked.append((target, confidence))
        return FakeClaim(passed=len(asked) == 1)

    monkeypatch.setattr(rare, "reducer_failure_rate", fake_rate)
    s = rare.subset_verify(None, "optimize-x", maxima="grid")
    plan = config.verification_plan()
    # the plan's LTPD (not Pc, not the optimisation's 95 %), at 1 − β / attempts
    assert asked == [(2e-4, 1 - plan.consumer_risk)] * 2
    assert abs(plan.consumer_risk - 0.05 / 3) < 1e-3
    assert s["verdict"] == "FAIL" and s["plan"]["ltpd"] == 2e-4
    assert any("judged by the run's plan" in line for line in s["lines"])
