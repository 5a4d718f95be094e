"""Tests of the double-limit study (comparisons.limits, `activerod limits`) and of the MuJoCo chain's
drag moment option: real MuJoCo runs at small N, short horizons; the full study is marked slow."""
from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from activerod.comparisons.cli import main as cli
from activerod.comparisons.cli.cmd_limits import add_command, format_limits
from activerod.comparisons.studies.limits import (DT_MIN, LINKS, check_triangle, gap_rate, layer_width, limit_specs, limits_requirement,
                                          links_needed, n_limit, skipped_cells)
from activerod.comparisons.checks.requirements import STATUSES
from activerod.continuum.actuation import UserActuation
from activerod.continuum.paths import Circle
from activerod.continuum.problems import FreePathProblem
from activerod.continuum.rod import Rod
from activerod.multibody.engines.mujoco.engine import simulate


def _parse(argv):
    p = argparse.ArgumentParser()
    add_command(p.add_subparsers())
    return p.parse_args(argv)


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    """serpentine, uniform, N = 16, 32 at c_lat = 1e4, 1e5 over 2 s (every chain stalls by then),
    through the command with --out and --plot."""
    d = tmp_path_factory.mktemp("limits")
    args = _parse(["limits", "serpentine", "--links", "16", "32", "--c-lat", "1e4", "1e5", "--layout", "uniform",
                   "--cache", str(d / "cache"), "--out", str(d / "out.json"), "--plot", str(d / "limits.png")])
    assert args.func(args) == 0
    return d, json.loads((d / "out.json").read_text())


def test_small_study_every_chain_stalls_nearer_the_tail_free_continuum(small_study):
    _, out = small_study
    lay = out["cases"]["serpentine"]["layouts"]["uniform"]
    assert lay["c_lats"] == [1e4, 1e5]
    for c in lay["c_lats"]:
        rows = lay["per_c_lat"][repr(c)]["rows"]
        assert [r["N"] for r in rows] == [16, 32]
        for r in rows:
            # the alpha_act serpentine stalls within 2 s (the paper's continuum keeps s0 = V t)
            assert r["status"] == "stalled" and 0.3 < r["stall_time"] < 2.0
            # the run stops at its stall: no step is spent on a chain standing still
            assert r["t_last"] == pytest.approx(r["stall_time"], abs=2 * r["dt"])
        # the sign of the gap: at N = 32 the chain is nearer the tail-free continuum than the paper's
        r32 = rows[-1]
        assert r32["s0_err_free"] < 0.6 * r32["s0_err_paper"]
    # at N = 32 (ds = 41 mm, several layer widths) the stiffer drag stalls later: measured 1.16 s at
    # c_lat = 1e4 against 1.37 s at 1e5 (docs/free-path-limits.md)
    st = [lay["per_c_lat"][repr(c)]["rows"][-1]["stall_time"] for c in lay["c_lats"]]
    assert st[1] > st[0] + 0.1


def test_small_study_tail_layer_and_cost_are_recorded(small_study):
    _, out = small_study
    lay = out["cases"]["serpentine"]["layouts"]["uniform"]
    for c in lay["c_lats"]:
        for r in lay["per_c_lat"][repr(c)]["rows"]:
            tl = r["tail_layer"]
            assert 0 < tl["D_layer"] <= tl["D_total"] and tl["W_tail"] > 0
            assert tl["ds_over_l"] == pytest.approx(1.3 / r["N"] / layer_width(out["cases"]["serpentine"]["params"], c))
    assert set(out["cost"]["per_N"]) == {"16", "32"} and out["cost"]["per_N"]["32"]["runs"] == 2
    # the end loads at 0.4 s, before every stall: both continua carry a positive tail-window
    # resultant (their -H(0) included) and a negative head-window one
    for c in lay["c_lats"]:
        e = lay["per_c_lat"][repr(c)]["rows"][-1]["end_loads"]
        assert e["t"] == pytest.approx(0.4)
        for ref in ("paper", "tail_free"):
            assert e[ref][0] > 0 > e[ref][1]
        assert all(math.isfinite(x) for x in e["chain"])


def test_small_study_requirement_has_the_report_schema(small_study):
    d, out = small_study
    req = out["requirement"]
    assert set(req) >= {"statement", "status", "checks"} and req["status"] in STATUSES
    for c in req["checks"]:
        assert set(c) >= {"statement", "ran", "passed", "value", "detail", "needs"}
        assert (c["passed"] is None) == (not c["ran"])
    # closer to the tail-free continuum at both c_lat (the finest N stands in for the limit)
    assert req["checks"][0]["ran"] and req["checks"][0]["passed"]
    # two c_lat are too few for a rate: reported as not run, with what it needs
    assert not req["checks"][1]["ran"] and "three c_lat" in req["checks"][1]["needs"]
    assert (d / "limits.png").stat().st_size > 10_000
    assert "N -> inf" in format_limits(out)


def test_cached_study_reruns_nothing(small_study):
    d, _ = small_study
    args = _parse(["limits", "serpentine", "--links", "16", "32", "--c-lat", "1e4", "1e5", "--layout", "uniform",
                   "--cache", str(d / "cache"), "--out", str(d / "again.json")])
    assert args.func(args) == 0
    assert json.loads((d / "again.json").read_text())["cost"]["cached"] == 4


@pytest.mark.parametrize("argv, msg", [(["sinusoid-act"], "channel case"),
                                       (["serpentine", "--links", "1"], "at least 2"),
                                       (["serpentine", "--c-lat", "-1"], "finite drag")])
def test_usage_errors_are_one_line(argv, msg):
    args = _parse(["limits"] + argv)
    with pytest.raises(cli.UsageError, match=msg):
        args.func(args)


def test_n_limit_richardson_and_gap_rate_on_known_sequences():
    """Q(N) = 1 + 3 N^-2 extrapolates to 1 at order 2; a gap C (l/L)^1.5 fits q = 1.5."""
    rows = [{"N": n, "s0_end": 1 + 3 / n ** 2, "stall_time": float("nan"), "s0_err_paper": 0.5 + 1 / n,
             "s0_err_free": 2 / n} for n in (32, 64, 128)]
    lim = n_limit(rows)
    assert lim["limit"]["s0_end"]["value"] == pytest.approx(1.0, abs=1e-12)
    assert lim["richardson"]["s0_end"]["order"] == pytest.approx(2.0)
    assert lim["order_s0_err_free"]["order"] == pytest.approx(1.0)
    assert gap_rate([0.1, 0.05, 0.02], [2 * x ** 1.5 for x in (0.1, 0.05, 0.02)])["rate"] == pytest.approx(1.5)
    assert gap_rate([0.1], [1.0])["rate"] is None


def test_the_finest_n_runs_only_where_the_second_finest_leaves_the_layer_unresolved():
    """ds/l at N = 256 (ds = 5.1 mm): 0.24 / 0.51 / 1.09 / 2.36 for c_lat = 1e3 .. 1e6, so N = 512 runs
    at 1e5 and 1e6 only; fewer than four N are all run."""
    p = {"L": 1.3, "EJ": 1e-3, "V": 0.1}
    assert [links_needed(LINKS, c, p)[-1] for c in (1e3, 1e4, 1e5, 1e6)] == [256, 256, 512, 512]
    assert links_needed((64, 128, 512), 1e3, p) == (64, 128, 512)
    assert links_needed((512, 32, 64, 128, 64), 1e6, p) == (32, 64, 128, 512)
    skipped = skipped_cells("serpentine", LINKS, (1e3, 1e5), ("uniform",))
    assert skipped == [("uniform", 1e3, 512)]
    specs = limit_specs("serpentine", LINKS, (1e3, 1e5), ("uniform",))
    assert [s["links"] for s in specs] == [32, 64, 128, 256, 32, 64, 128, 256, 512]
    assert len(limit_specs("serpentine", LINKS, (1e3, 1e5), ("uniform",), prune=False)) == 10


def test_time_step_floor_and_run_cost():
    """The engine's default dt is kept down to N = 256 (1.25e-4 s there); at N = 512 its default
    (3.1e-5 s) is below DT_MIN and serpentine-bend runs at DT_MIN, the serpentine (whose stall is
    dt-sensitive) at the default. The costliest runs go first."""
    from activerod.comparisons.cases.registry import get_case
    from activerod.multibody.chain import build_chain
    from activerod.multibody.engines.mujoco.build import default_dt
    specs = limit_specs("serpentine-bend", (64, 256, 512), (1e5,), ("uniform",))
    assert [s["dt"] for s in specs] == [None, None, DT_MIN]
    rod = get_case("serpentine-bend").problem({}).rod
    assert default_dt(build_chain(rod, 256, "uniform")) == pytest.approx(DT_MIN)
    assert default_dt(build_chain(rod, 512, "uniform")) < DT_MIN
    serp = limit_specs("serpentine", (64, 512), (1e5,), ("uniform",))
    assert [s["dt"] for s in serp] == [None, None]
    # the pool takes the costliest first (run_specs): the serpentine's N = 512 at its default step,
    # then serpentine-bend's at the floored one, then the rest by N
    from activerod.comparisons.study.runner import estimated_cost
    mixed = specs + serp
    order = sorted(range(len(mixed)), key=lambda i: -estimated_cost(mixed[i]))
    assert [(mixed[i]["links"], mixed[i]["case"]) for i in order][:2] == [(512, "serpentine"), (512, "serpentine-bend")]
    assert [mixed[i]["links"] for i in order] == sorted((s["links"] for s in mixed), reverse=True)


def test_richardson_limits_that_break_the_triangle_inequality_are_withheld():
    """Errors against two continua 1.6 mm apart (serpentine-bend's, over 0.15 m): the paper's error
    falling at order 0.8 towards its floor extrapolates to 3.5e-4 (measured, end-corrected, c_lat =
    1e6), which with the tail-free limit is 0.67 mm from both: impossible; the finest N stands in."""
    gap = {"gap": 1.66e-3, "dist": {"paper": 0.15, "tail_free": 0.15}}
    e = [0.0465, 0.0265, 0.0152]
    rows = [{"N": n, "s0_end": 0.1 + 1 / n ** 2, "stall_time": float("nan"), "s0_err_paper": ep,
             "s0_err_free": 0.004 + 2 / n ** 2} for n, ep in zip((128, 256, 512), e)]
    lim = n_limit(rows)
    assert lim["limit"]["s0_err_paper"]["how"].startswith("Richardson")
    assert lim["limit"]["s0_err_paper"]["value"] < 0.002
    checked = check_triangle(lim, gap)
    assert checked["limit"]["s0_err_paper"] == {"value": 0.0152, "how": "finest N = 512"}
    assert "triangle" in checked["richardson"]["s0_err_paper"]["note"]
    # consistent limits are kept
    ok = check_triangle(n_limit([dict(r, s0_err_paper=0.012 + 3 / r["N"] ** 2) for r in rows]), gap)
    assert ok["limit"]["s0_err_paper"]["how"].startswith("Richardson")


def test_requirement_fails_when_the_chain_is_nearer_the_paper():
    summary = {"case": "x", "layouts": {"uniform": {"c_lats": [1e4, 1e5, 1e6], "gaps": {
        "s0_err_paper": [0.1, 0.1, 0.1], "s0_err_free": [0.2, 0.05, 0.01]},
        "rates": {"s0_err_free": gap_rate([3e-3, 1.5e-3, 7e-4], [0.2, 0.05, 0.01]),
                  "s0_err_paper": gap_rate([3e-3, 1.5e-3, 7e-4], [0.1, 0.1, 0.1])}}}}
    req = limits_requirement([summary])
    assert req["status"] == "fail" and not req["checks"][0]["passed"] and req["checks"][1]["passed"]


def test_drag_moment_dissipates_c_l3_over_12_omega_squared():
    """A chain coasting around a circle turns each link at omega = V/R; the drag's moment about the
    link centre, c_lat l^3/12 omega, adds up to sum(c_lat l^3/12) (V/R)^2 to the lateral dissipation
    rate, and the energy balance (which counts it) still closes."""
    R, V, t_end, c = 0.5, 1.0, 0.1, 100.0
    rod = Rod(L=0.5, EJ=1e-3, rhoA=1.0, gamma=0.0)
    act = UserActuation(lambda s, t: np.full_like(s, 1 / R), lambda s, t: np.zeros_like(s),
                        lambda s, t: np.zeros_like(s), lambda s, t: np.zeros_like(s), name="constant")
    prob = FreePathProblem(rod, Circle(R), act, s0dot_init=V, t_end=t_end)
    runs = {dm: simulate(prob, 8, c_lat=c, dt=2.5e-4, drag_moment="link" if dm else "none", stall_speed=-1.0,
                         snapshot_times=(0.05, 0.1))
            for dm in (False, True)}
    D = {dm: sum(r.diagnostics["lateral_dissipation_J"]) for dm, r in runs.items()}
    l = rod.L / 8
    uniform_turn = 8 * c * l ** 3 / 12 * (V / R) ** 2 * t_end
    # the interior links turn at V/R (within 5 %); the free end links turn slower under the moment
    # (measured 1.5 and 1.0 rad/s for the last two), so the added dissipation is below the estimate
    a, b = runs[True].snapshots
    omega = (b.link_angle - a.link_angle) / 0.05
    assert np.allclose(omega[:6], V / R, rtol=0.05) and omega[-1] < 0.8 * V / R
    assert 0.75 * uniform_turn < D[True] - D[False] < uniform_turn
    # the balance closes only when the moment's dissipation is counted (it is 0.75 of the work
    # that flowed at least): measured 7e-5
    assert runs[True].diagnostics["energy_residual_rel"] < 1e-3
    assert runs[True].params["drag_moment"] == "link" and "drag_moment" not in runs[False].params
    # 'relative' charges only a link's rotation against its neighbours': a uniform turn costs
    # (almost) nothing (measured 1.4e-4 of the estimate), where 'link' adds 0.75-1 of it
    rel = simulate(prob, 8, c_lat=c, dt=2.5e-4, drag_moment="relative", stall_speed=-1.0)
    assert abs(sum(rel.diagnostics["lateral_dissipation_J"]) - D[False]) < 0.01 * uniform_turn
    assert rel.diagnostics["energy_residual_rel"] < 1e-3


@pytest.mark.slow
def test_full_double_limit_study(tmp_path):
    """The whole study (both cases, both layouts, N = 32..512, c_lat = 1e3..1e6): the requirement is
    checked at every c_lat and the rate fitted over four."""
    from activerod.comparisons.report.sections import limits_section
    sec = limits_section(tmp_path, "full", jobs=2)
    assert sec["ran"] and (tmp_path / "limits.png").exists()
    assert all(c["ran"] for c in sec["requirement"]["checks"])
    assert sec["requirement"]["checks"][0]["passed"]
    assert math.isfinite(sec["cost"]["wall"])


def test_limits_section_outside_the_full_tier_says_what_it_needs(tmp_path):
    from activerod.comparisons.report.sections import limits_section
    sec = limits_section(tmp_path, "quick")
    assert not sec["ran"] and sec["requirement"]["status"] == "not-checked"
    assert sec["requirement"]["checks"][0]["needs"] == "needs the full tier"


def test_tail_layer_figure_and_section_carry_the_computed_verdict(small_study):
    """The free-path section's figure (three continua, the resolved rod and the chains' limits over
    l/L) and its verdict: the counts in the caption are the layer checks' own, and the page shows
    the layer requirement's table and the figure."""
    from activerod.comparisons.figures.tail_layer import plot_tail_layer, verdict
    from activerod.comparisons.report.html import _extra_section
    from activerod.comparisons.report.outputs import PageFiles
    d, out = small_study
    summ = out["cases"]["serpentine"]
    # the fields the figure draws against: the paper's travel from s0(0), each continuum's stall
    assert summ["travel"] == pytest.approx(summ["s0_ref_end"]["paper"] - summ["s0_start"])
    assert summ["stall_ref"]["paper"] is None and 0.3 < summ["stall_ref"]["tail_free"] < 2.0
    cap = plot_tail_layer(out, d / "layer.png")
    assert (d / "layer.png").stat().st_size > 10_000
    near = [c for c in out["layer_requirement"]["checks"]
            if "tail-layer" in c["statement"] and "nearer" in c["statement"] and c["ran"]]
    goals = [c for c in out["layer_goals"] if c["ran"]]
    assert near and len(goals) == len(near), "the small study has c_lat >= 1e4: the layer checks ran"
    assert all(c["goal"] for c in goals) and not any(c.get("goal") for c in out["layer_requirement"]["checks"])
    n_near, n_goal = sum(bool(c["passed"]) for c in near), sum(bool(c["passed"]) for c in goals)
    assert f"in {n_near} of {len(near)} checks" in cap and f"in {n_goal} of {len(goals)}" in cap
    assert verdict(out) in cap and out["layer_requirement"]["status"] in cap
    # a goal is met only where the share is within the quarter, and the quarter is stricter than the claim
    for g, c in zip(goals, near):
        assert g["passed"] == (g["value"] <= 0.25) and (not g["passed"] or c["passed"])
    for model in ("tail-layer continuum", "resolved free-end rod", "tail-free continuum", "chains' N -> infinity"):
        assert model in cap
    sec = dict(out, layer_figure="layer.png", layer_caption=cap)
    page = _extra_section("free_path_limits", "Free-path double limit", sec, PageFiles(d), False)
    assert "layer.png" in page and html_escape(out["layer_requirement"]["statement"]) in page
    # a row per check of both requirements: the double limit's and the tail-layer model's
    assert page.count("<tr data-ran") == (len(out["requirement"]["checks"]) + len(out["layer_requirement"]["checks"])
                                          + len(out["layer_goals"]))


def html_escape(text):
    import html
    return html.escape(text)
