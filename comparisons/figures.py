"""The report's figures of a case: the continuum's paper figure, and per study convergence, s0(t),
force profiles and snapshots. Drawing itself is in comparisons.plots."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import plots
from .study import reference


def continuum_figure(case, fields, out_dir: Path) -> Path:
    """The paper's figure of the case from its continuum snapshots."""
    fig = out_dir / f"{case.name}-continuum.png"
    problem = case.problem()
    plots.plot_snapshots(fields, f"{case.name}: {case.title}, continuum", fig, problem.rod.L,
                         channel_xy_fn=plots.channel_walls(problem))
    return fig


def study_figures(case, engine, summary, specs, results, out_dir: Path) -> list:
    """Convergence, s0(t), force profiles and rod snapshots (finest N) for one study."""
    from ..multibody.record import Trajectory
    figs = []
    f = out_dir / f"{case.name}-{engine}-convergence.png"
    if plots.plot_convergence(summary, f):
        figs.append((f.name, "Errors against N (log-log) with reference slopes 1 and 2."))
    lay0 = next(iter(summary["layouts"]))
    runs = [(s, r) for s, r in zip(specs, results) if s["layout"] == lay0 and r.get("trajectory")]
    if not runs:
        return figs
    horizon = specs[0]["t_end"]
    ref = reference(case, specs[0]["overrides"], horizon)
    tt = np.linspace(0, ref.t_final, 600)
    s0r, _, _ = ref.sample(tt)
    p = specs[0]["params"]
    analytic = None
    if "V" in p and case.name.startswith(("sinusoid", "serpentine")):
        analytic = (tt, p["V"] * tt)
    elif case.name.startswith("spiral-alpha"):
        analytic = (tt, p["s_in"] - p["V"] * tt)
    series = [(f"{engine} N={s['links']} ({s['layout']})", s["links"], r["trajectory"]["time"], r["trajectory"]["s0"])
              for s, r in runs]
    f = out_dir / f"{case.name}-{engine}-s0.png"
    plots.plot_s0(tt, s0r, series, f, f"{case.name}: s0(t), continuum direct solution and chains", analytic)
    figs.append((f.name, "s0(t) of the continuum direct solution (black), the chains (colour by N) and the "
                         "analytic s0 of the inverse problem (grey dashed); below, chain minus continuum."))
    spec_f, res_f = runs[-1]
    traj = Trajectory.from_dict(res_f["trajectory"])
    snaps = [s for s in traj.snapshots if s.t <= ref.t_final + 1e-9]
    if snaps:
        fl = [ref.fields(min(s.t, ref.t_final)) for s in snaps]
        f = out_dir / f"{case.name}-{engine}-forces.png"
        plots.plot_force_profiles(fl, snaps, f, f"{case.name}: lateral force f(s), continuum and {engine} chain "
                                  f"N = {spec_f['links']} (per-link values, unsmoothed)",
                                  chain_label=f"chain N={spec_f['links']}")
        figs.append((f.name, "Lateral force density along the body at the snapshot times; the chain's per-link "
                             "values are shown raw (link-scale zig-zag included)."))
        problem = case.problem(specs[0]["overrides"], t_end=horizon)
        f = out_dir / f"{case.name}-{engine}-snapshots.png"
        plots.plot_snapshots(fl, f"{case.name}: continuum (black, shaded alpha, red f) and {engine} chain "
                             f"N = {spec_f['links']} (blue)", f, problem.rod.L, channel_xy_fn=plots.channel_walls(problem),
                             chain_snaps=snaps, chain_label=f"chain N={spec_f['links']}")
        figs.append((f.name, f"The paper's figure with the discrete chain at N = {spec_f['links']} overlaid."))
    return figs


