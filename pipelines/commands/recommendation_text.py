"""How ``cyclo optimize`` and ``cyclo verify`` print a recommendation: the drawing form of its zones, the
verification plan with its operating characteristic, every verification of the run."""
from __future__ import annotations


def drawing_lines(callouts: list[dict]) -> list[str]:
    """The drawing form for the terminal: each zone ± µm around nominal, its callout, the warnings."""
    out = ["  as a drawing states them (each zone ±TZ/2 around nominal):"]
    for d in callouts:
        out.append(f"    {d['zone']:<22} {d['callout']}")
    out += [f"  warning: {d['warning']}" for d in callouts if d["warning"]]
    return out


def plan_lines(plan: dict) -> list[str]:
    """The plan and its operating characteristic, as a quality engineer reads them (ISO 2859-1 terms)."""
    return [f"  plan (single sampling by attributes, per failure mode): n = {plan['n']:,}, c = {plan['c']} — "
            f"accept a mode when at most {plan['c']} of {plan['n']:,} fresh reducers fail it",
            f"  AQL {plan['aql']:.3g} (margin·Pc): P(accept) = {plan['p_accept_at_aql']:.3f} "
            f"(producer's risk α = {plan['producer_risk']:.3g})",
            f"  LTPD {plan['ltpd']:.3g} (Pc): P(accept) = {plan['p_accept_at_ltpd']:.4f} "
            f"(consumer's risk β = {plan['consumer_risk']:.3g} for this attempt)"]


def history_lines(history: list[dict], pooled: dict) -> list[str]:
    """Every recorded verification of the run, then the pooled count (information only)."""
    out = [f"  every verification of this recommendation's run ({len(history)}):"]
    for r in history:
        out.append(f"    {r['recorded_by']:<13} attempt {r['attempt']:>5}: n {r['plan_samples'] or r['samples']:>9,}"
                   f", c {'—' if r['acceptance_number'] is None else r['acceptance_number']}, judged "
                   f"{r['samples']:,}{' (curtailed)' if r['is_curtailed'] else ''}: KE {r['ke_failures']}, "
                   f"backlash {r['backlash_failures']}: {r['verdict']}")
    out.append(f"  pooled over the {pooled['verifications']} fresh streams (information, not a verdict): "
               f"KE {pooled['ke_failures']}, backlash {pooled['backlash_failures']} failures of "
               f"{pooled['samples']:,}; {pooled['passes']} of {pooled['verifications']} passed")
    return out
