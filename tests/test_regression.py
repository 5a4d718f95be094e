"""The quick tier against its stored baselines, and the observed orders it must show.

The quick tier runs once per session (tests/conftest.py) into a temporary cache.
"""
import math

from activerod.comparisons.regression import compare, load_baseline, values_of
from activerod.comparisons.study import jsonable


def test_quick_tier_matches_the_baselines(quick):
    base = load_baseline()
    diffs = compare(jsonable(values_of(quick)), base)
    assert not diffs, "\n".join(f"{k}: {a} -> {b} ({why})" for k, a, b, why in diffs[:20])


def test_every_quick_requirement_holds(quick):
    failed = [f"{key}: {c['text']} ({c['layout']}): {c['detail']}"
              for key, s in quick.items() for c in s["checks"] if not c["passed"]]
    assert not failed, "\n".join(failed)


def test_channel_orders(quick):
    """Passive spiral, N = 16..32: end-corrected and tiled chains second order, uniform near first."""
    lay = quick["spiral-passive/pymunk"]["layouts"]
    p_uni = lay["uniform"]["order"]["exit_speed"]["order"]
    for name in ("end-corrected", "tiled"):
        p = lay[name]["order"]["exit_speed"]["order"]
        assert 1.8 <= p <= 2.6, (name, p)
        assert p > p_uni + 0.8
    assert 0.6 <= p_uni <= 1.2


def test_free_path_order(quick):
    """serpentine-bend: the s0 error falls with N at order > 1 against either continuum."""
    d = quick["serpentine-bend/mujoco"]["layouts"]["uniform"]
    for metric in ("s0", "s0_tail_free"):
        p = d["order"][metric]["order"]
        assert p is not None and p > 1.0, (metric, p)


def test_free_path_finding(quick):
    """serpentine (alpha_act): every chain stalls, near the tail-free continuum's stall time."""
    s = quick["serpentine/mujoco"]
    for lay, d in s["layouts"].items():
        assert all(st == "stalled" for st in d["status"]), lay
    uni = s["layouts"]["uniform"]
    t_free = uni["errors"]["ref_tail_free_stall_time"][-1]
    assert abs(t_free - 1.176) < 0.01
    assert abs(uni["errors"]["stall_time"][-1] - t_free) < 0.2
    assert not any(math.isnan(x) for x in uni["errors"]["s0_tail_free"])
