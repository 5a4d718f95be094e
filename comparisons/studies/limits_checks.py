"""The requirements of the free-path double-limit study (studies.limits): the chains' N -> infinity
limit against the paper's and the tail-free continuum, and the tail-layer continuum's share of the gap
that remains (docs/free-path-limits.md, docs/tail-layer.md).
"""
from __future__ import annotations

import math

from ..checks.requirements import requirement


def _finite(v) -> bool:
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def _check(statement, ran, passed, value, detail, layout, metric, needs=None) -> dict:
    return {"statement": statement, "ran": bool(ran), "passed": (bool(passed) if ran else None), "value": value,
            "detail": detail, "needs": needs, "layout": layout, "kind": "limit", "metric": metric,
            "finding": True, "goal": False, "text": statement}


def _fmt(v) -> str:
    return "nan" if not _finite(v) else f"{v:.3g}"


def limit_checks(summary: dict) -> list:
    """The checks of one case: at every c_lat the N-limit is closer to the tail-free continuum than
    to the paper's, and the gap to the tail-free continuum closes as c_lat grows (l/L -> 0)."""
    checks = []
    for lay, d in summary["layouts"].items():
        gp, gf = d["gaps"]["s0_err_paper"], d["gaps"]["s0_err_free"]
        pairs = [(c, p, f) for c, p, f in zip(d["c_lats"], gp, gf) if _finite(p) and _finite(f)]
        ok = [f < p for _, p, f in pairs]
        detail = "; ".join(f"c_lat {c:g}: {_fmt(f)} vs {_fmt(p)}" for c, p, f in pairs)
        checks.append(_check(f"{summary['case']} ({lay}): at every c_lat the chain's N -> infinity limit of s0 is "
                             "closer to the tail-free continuum than to the paper's", bool(pairs), all(ok) and bool(ok),
                             sum(ok) / len(ok) if ok else None, "limit s0 error tail-free vs paper: " + detail, lay,
                             "s0_err_free", needs=None if pairs else "needs runs at one c_lat or more"))
        rate = d["rates"]["s0_err_free"]
        ran = rate["rate"] is not None and rate["points"] >= 3
        checks.append(_check(f"{summary['case']} ({lay}): the limit's s0 error against the tail-free continuum "
                             "closes as c_lat grows, like (l/L)^q with q > 0", ran, ran and rate["rate"] > 0,
                             rate["rate"], f"fitted q = {_fmt(rate['rate'])} over {rate['points']} c_lat; "
                             f"paper's: q = {_fmt(d['rates']['s0_err_paper']['rate'])}", lay, "s0_err_free",
                             needs=None if ran else "needs three c_lat or more with a finite limit"))
        qp = d["rates"]["s0_err_paper"]["rate"]
        ran2 = ran and qp is not None
        checks.append(_check(f"{summary['case']} ({lay}): the gap to the tail-free continuum closes faster than the "
                             "gap to the paper's (q_free > q_paper)", ran2, ran2 and rate["rate"] > qp,
                             (rate["rate"] - qp) if ran2 else None,
                             f"q_free = {_fmt(rate['rate'])}, q_paper = {_fmt(qp)}", lay, "s0_err_paper",
                             needs=None if ran2 else "needs three c_lat or more with a finite limit"))
    return checks


LAYER_C_MIN = 1e4     # the tail-layer model is measured where l/lam <= 0.15 (c_lat >= 1e4)
# what a first-order correction claims: nearer the chains' limit than the tail-free model at every c_lat
# (share of its gap < 1), and a gap that closes faster in l/L; the target, a quarter of the
# tail-free gap, is a goal: met or missed, listed apart, it fails nothing
LAYER_CLAIM = 1.0
LAYER_FRACTION = 0.25
# the models are free-end rods: the uniform chain's ends are free; the end-corrected layout's stiffer
# end joint is not, and its limits are drawn beside them but not held to them (docs/tail-layer.md)
LAYER_LAYOUTS = ("uniform",)


def _ratio_check(case, lay, what, c, g_layer, g_free, unit, model="tail-layer", fraction=LAYER_FRACTION,
                 goal=False) -> dict:
    ran = _finite(g_layer) and _finite(g_free)
    ok = ran and abs(g_layer) <= fraction * abs(g_free)
    within = "nearer it than the tail-free one" if fraction == 1.0 else f"within {fraction:g} of the tail-free one's gap"
    chk = _check(f"{case} ({lay}), c_lat {c:g}: the {model} continuum's {what} lies {within} from the chain's "
                 "N -> infinity limit", ran, ok, abs(g_layer) / abs(g_free) if ran and g_free else None,
                 f"gap {_fmt(g_layer)} against {_fmt(g_free)} {unit}", lay, "s0_end",
                 needs=None if ran else "needs a finite limit and gap to both continua")
    # what the verdict counts by: the model and the claim ('share' of the tail-free gap, or 'rate')
    chk.update(goal=bool(goal), model=model, claim="share")
    return chk


def _per_c_lat(summary: dict, model: str, fraction: float, goal: bool = False) -> list:
    """A model's share checks at every c_lat >= LAYER_C_MIN: s0 at the horizon (or the stall) and
    the stall time, its gap from the chain's N -> infinity limit against the tail-free model's."""
    name = "tail-layer" if model == "layer" else "resolved"
    checks = []
    for lay, d in summary["layouts"].items():
        g = d["gaps"]
        if "end_gap_" + model not in g or lay not in LAYER_LAYOUTS:
            continue
        for i, c in enumerate(d["c_lats"]):
            if c < LAYER_C_MIN:
                continue
            checks.append(_ratio_check(summary["case"], lay, "s0 at the horizon", c, g["end_gap_" + model][i],
                                       g["end_gap_free"][i], "of the travel", name, fraction, goal))
            if g["stall_gap_free"][i] is not None:
                checks.append(_ratio_check(summary["case"], lay, "stall time", c, g["stall_gap_" + model][i],
                                           g["stall_gap_free"][i], "s", name, fraction, goal))
    return checks


def _rate_checks(summary: dict) -> list:
    checks = []
    for lay, d in summary["layouts"].items():
        if lay not in LAYER_LAYOUTS:
            continue
        ql, qf = d["rates"]["end_gap_layer"], d["rates"]["end_gap_free"]
        ran = ql["rate"] is not None and qf["rate"] is not None and ql["points"] >= 3
        checks.append(_check(f"{summary['case']} ({lay}): the gap that remains to the tail-layer continuum closes "
                             "faster in l/L than the gap to the tail-free one", ran, ran and ql["rate"] > qf["rate"],
                             (ql["rate"] - qf["rate"]) if ran else None,
                             f"q_layer = {_fmt(ql['rate'])} +- {_fmt(ql.get('rate_err'))}, q_free = {_fmt(qf['rate'])} "
                             f"+- {_fmt(qf.get('rate_err'))} (s0 at the horizon)", lay, "s0_end",
                             needs=None if ran else "needs three c_lat or more with a finite limit"))
        checks[-1].update(model="tail-layer", claim="rate")
    return checks


def layer_checks(summary: dict) -> list:
    """The tail-layer model's requirement checks of one case, per layout: at every c_lat >=
    LAYER_C_MIN it lies nearer the chain's N -> infinity limit than the tail-free model (s0 at the
    horizon or the stall, stall time), its remaining gap closes faster in l/L; and the resolved rod
    (continuum.freepath.resolved) lies within LAYER_FRACTION of the tail-free gap."""
    return _per_c_lat(summary, "layer", LAYER_CLAIM) + _rate_checks(summary) + _per_c_lat(summary, "resolved",
                                                                                          LAYER_FRACTION)


def layer_goals(summaries: list) -> list:
    """The target as goals: the tail-layer model within LAYER_FRACTION of the tail-free
    model's gap at every c_lat >= LAYER_C_MIN (met or missed; a miss fails nothing)."""
    return [c for s in summaries for c in _per_c_lat(s, "layer", LAYER_FRACTION, goal=True)]


LAYER_STATEMENT = ("The tail-layer continuum (the tail-free reduced equation with the first-order effect of the "
                   "ends' boundary layers, docs/tail-layer.md) lies nearer the chains' N -> infinity limit than "
                   "the tail-free continuum at every c_lat >= 1e4, and the gap it leaves closes faster in l/L; the "
                   "resolved free-end rod lies within a quarter of the tail-free gap (uniform layout: free ends).")


def layer_requirement(summaries: list) -> dict:
    return requirement(LAYER_STATEMENT, [c for s in summaries for c in layer_checks(s)], finding=True)


STATEMENT = ("The free-path chains' double limit (N -> infinity at fixed c_lat, then c_lat -> infinity) is the "
             "tail-free continuum, not the paper's: at each c_lat the chain's limit is closer to the tail-free "
             "model, and the remaining gap closes as the tail layer l = (EJ/(c_lat V))^(1/3) shrinks.")


def limits_requirement(summaries: list) -> dict:
    checks = [c for s in summaries for c in limit_checks(s)]
    return requirement(STATEMENT, checks, finding=True)


