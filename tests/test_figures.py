"""The figure design on real figures: labelled ticks on every log axis, captions naming only what
is drawn, at most four convergence panels with orders fitted only from three points, the paper's
t = 16 s frame of Fig. 3B, the commands' figures and the report page (size, contents, captions)."""
import re

import numpy as np
import pytest

from activerod.comparisons.figures import study_figures as figures

from activerod.comparisons.report import html

from activerod.comparisons.figures import plots
from activerod.comparisons.study.cache import RunCache
from activerod.comparisons.cases.registry import get_case
from activerod.comparisons.report.continuum_output import continuum_output
from activerod.comparisons.study.runner import make_spec, run_specs, run_study


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return RunCache(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def passive_study(cache):
    """A real three-N study of the passive spiral (end-corrected chain, short runs)."""
    case = get_case("spiral-passive")
    return case, run_study(case, "pymunk", tier="quick", links=(16, 32, 64), layouts=("end-corrected",),
                           cache=cache)


def _log_axes_ok(file):
    counts = plots.LOG_TICKS[str(file)]
    assert counts, f"{file} has no log axis"
    for axis, n in counts:
        assert n >= 2, f"{file}: log axis {axis} has {n} labelled tick(s)"


def test_convergence_panels_ticks_and_fit(passive_study, tmp_path):
    case, summary = passive_study
    f = tmp_path / "conv.png"
    cap = plots.plot_convergence(summary, f, study=case.study("pymunk"))
    assert f.exists() and cap
    _log_axes_ok(f)
    # the panels are the requirement's metrics only: exit speed and s0, no energy balance
    assert len(plots.panel_metrics(summary, case.study("pymunk"))) <= plots.MAX_PANELS
    assert "energy_balance" not in plots.panel_metrics(summary)
    assert "fitted order as a line over the points it used" in cap     # three N: a fit
    assert "2-point" not in cap


def test_two_points_are_an_estimate_not_a_fit(cache, tmp_path):
    case = get_case("spiral-passive")
    summary = run_study(case, "pymunk", tier="quick", links=(16, 32), layouts=("end-corrected",), cache=cache)
    f = tmp_path / "conv2.png"
    cap = plots.plot_convergence(summary, f)
    _log_axes_ok(f)
    assert "2-point order estimate" in cap and "fitted order as a line" not in cap


def test_narrow_log_span_still_has_two_labels(tmp_path):
    # a span of a factor 1.3, well under a decade: the minor 1..9 ticks must carry labels
    f = tmp_path / "narrow.png"
    plots.plot_xy(f, [("e", [16, 32, 64], [0.30, 0.26, 0.23])], "N", "error [-]", "narrow", logx=True, logy=True)
    _log_axes_ok(f)


@pytest.mark.parametrize("lo, hi", [(0.1016937510823303, 0.2603360027707656), (0.205, 0.29), (3.1, 3.3), (91.0, 99.0)])
def test_log_axis_of_any_span_gets_two_labelled_ticks(lo, hi):
    """A view that holds one 1..9 x 10^k value and is already as wide as the first widening (the CPU
    seconds of a work-precision diagram, 0.1017 .. 0.2603 s, held only 0.2) is widened until two fit."""
    from activerod.comparisons.figures.style import finish_log_axis
    fig, axes = plots.new_figure(1, 1)
    ax = axes[0, 0]
    ax.set_xscale("log")
    ax.set_xlim(lo, hi)
    finish_log_axis(ax.xaxis)
    v0, v1 = sorted(ax.xaxis.get_view_interval())
    ticks = [t for t in ax.xaxis.get_major_locator()() if v0 * (1 - 1e-9) <= t <= v1 * (1 + 1e-9)]
    import matplotlib.pyplot as plt
    plt.close(fig)
    assert len(ticks) >= 2 and v0 <= lo * (1 + 1e-12) and v1 >= hi * (1 - 1e-12)


def test_caption_names_only_drawn_lines():
    fig, axes = plots.new_figure(1, 1)
    ax = axes[0, 0]
    plots.note(fig, ax.plot([0, 1], [0, 1], label="a")[0], "line a (drawn)")
    plots.note(fig, ax.plot([], [], label="b")[0], "line b (empty)")
    plots.note(fig, ax.plot([np.nan], [np.nan], label="c")[0], "line c (no finite point)")
    cap = plots.caption(fig, "Lead")
    import matplotlib.pyplot as plt
    plt.close(fig)
    assert "line a" in cap and "line b" not in cap and "line c" not in cap


def test_s0_figure_passive_has_no_analytic_line_and_no_snap_back(passive_study, cache, tmp_path):
    case, summary = passive_study
    specs = [make_spec(case, "pymunk", N, "end-corrected", "quick") for N in (16, 32, 64)]
    results = run_specs(specs, cache)
    refs = figures._refs(case, specs, specs[0]["t_end"], case.study("pymunk"))
    cap = figures.s0_figure(case, "pymunk", summary, specs, results, refs, tmp_path / "s0.png")
    assert "analytic" not in cap          # the passive spiral has no inverse-problem s0
    assert "paper's continuum" in cap
    # where a chain runs on after the continuum stops at xi2, the differences end there (no snap back
    # to 0), and the caption says so; where none does, it says nothing of it
    t_chain = max(r["trajectory"]["time"][-1] for r in results)
    t_ref = refs[0][2].t_final
    assert ("the differences end there" in cap) == (t_chain > 1.02 * t_ref)


def test_s0_figure_of_a_stall_marks_the_tail_free_stall(cache, tmp_path):
    case = get_case("serpentine")
    spec = make_spec(case, "mujoco", 16, "uniform", "quick")
    res = run_specs([spec], cache)[0]
    cap = figures.simulate_figure(case, spec, res, tmp_path / "sim.png")
    assert (tmp_path / "sim.png").exists() and (tmp_path / "sim-snapshots.png").exists()
    assert "tail-free continuum" in cap
    assert re.search(r"tail-free continuum's stall at t = 1\.1\d s", cap), cap


def test_fig3b_replica_keeps_the_16_s_frame(tmp_path):
    case = get_case("spiral-alpha2")
    out, sol, fields = continuum_output(case, None)
    assert [round(f.t, 6) for f in fields] == [0.0, 8.0, 16.0]
    f = figures.continuum_figure(case, fields, tmp_path)
    assert f.exists()
    cap = figures.continuum_caption(case)
    assert "Fig. 3" in cap and "Snapshots for solutions generated by A) alpha_1" in cap
    assert "inertia is kept" in cap     # the parameter that differs from the paper's


def test_free_path_replica_draws_the_created_path(tmp_path):
    case = get_case("serpentine")
    out, sol, fields = continuum_output(case, None)
    frames, _ = figures._frames(case, fields)
    paths = figures._path_lines(sol, frames)
    assert len(paths) == 3 and all(p[0][1] is not None and len(p[0][1]) > 10 for p in paths)
    assert "the path created so far by the head" in figures.continuum_caption(case)


def test_sweep_figure(tmp_path):
    rows = [{"EJ": "0.0001", "links": 16, "s0": 0.02}, {"EJ": "0.001", "links": 16, "s0": 0.01},
            {"EJ": "0.0001", "links": 32, "s0": 0.005}, {"EJ": "0.001", "links": 32, "s0": 0.0025}]
    f = tmp_path / "sweep.png"
    from activerod.comparisons.figures.sweep import sweep_figure
    cap = sweep_figure(rows, "EJ", "s0", f)
    assert f.exists() and "links = 16" in cap and "links = 32" in cap
    _log_axes_ok(f)


def test_report_page_is_small_has_contents_and_captions(passive_study, cache, tmp_path):
    case, summary = passive_study
    summary = dict(summary)
    specs = [make_spec(case, "pymunk", N, "end-corrected", "quick") for N in (16, 32, 64)]
    summary["figures"] = figures.study_figures(case, "pymunk", summary, specs, run_specs(specs, cache), tmp_path)
    doc = {"tier": "quick", "generated": "now", "wall_time": 1.0, "passed": True, "findings": [], "failures": [],
           "versions": {}, "machine": {}, "cases": {case.name: {"title": case.title, "kind": case.kind,
                                                               "figure": case.figure, "requirement": case.requirement,
                                                               "params": dict(case.params),
                                                               "studies": {"pymunk": summary}}}}
    page = html.write_html(doc, tmp_path)
    text = page.read_text()
    assert page.stat().st_size < 1_000_000
    assert "How to read this report" in text and "<nav>" in text
    imgs = re.findall(r"<figure><img src=\"([^\"]+)\"[^>]*><figcaption>([^<]+)</figcaption>", text)
    assert len(imgs) == len(summary["figures"]) >= 3
    assert all((tmp_path / src).exists() and len(cap) > 20 for src, cap in imgs)
    single = html.write_html(doc, tmp_path, single_file=True).read_text()
    assert single.count("data:image/png;base64,") == len(imgs)


def test_animation_of_a_stalling_chain_holds_it_while_the_continuum_glides(cache, tmp_path):
    from PIL import Image

    from activerod.comparisons.report.animation import animate_spec, frame_spec
    case = get_case("serpentine")
    spec = make_spec(case, "mujoco", 16, "uniform", "quick")
    f = tmp_path / "run.gif"
    cap = animate_spec(spec, f, cache, frames=8)
    with Image.open(f) as im:
        assert im.n_frames == 8
    # the frames span the horizon although the chain stalls before it (the chain stays put)
    res = run_specs([frame_spec(spec, 8)], cache)[0]
    assert res["status"] == "stalled" and res["trajectory"]["time"][-1] < spec["t_end"] - 0.2
    assert f"over {spec['t_end']:.3g} s" in cap and "tail-free continuum" in cap


def test_walls_against_groove_side_by_side(cache, tmp_path):
    from activerod.comparisons.report.sections import walls_comparison
    out = walls_comparison(get_case("spiral-passive"), "pymunk", 16, tmp_path, cache=cache)
    assert (tmp_path / out["figure"]).exists() and out["status"] == {"groove": "completed", "walls": "completed"}
    t = out["table"]
    assert {"s0", "exit_speed"} <= set(t["groove"]) and {"s0", "exit_speed"} <= set(t["walls"])
    assert t["walls - groove"]["exit_speed"] == pytest.approx(t["walls"]["exit_speed"] - t["groove"]["exit_speed"])
    assert "walls minus groove" in out["caption"] and "continuum" in out["caption"]
