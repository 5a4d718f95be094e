"""The literal channel beside the groove model: s0, speed and lateral force of both representations
against the continuum, and their difference."""
from __future__ import annotations

import numpy as np

from . import plots
from ..metrics.reference import s0_of
from ..study.runner import reference
from ..studies.walls import REPRESENTATIONS

COLOR = {"groove": "tab:blue", "walls": "tab:red"}


def _force_snapshot(traj):
    later = [s for s in traj.snapshots if s.t > 0]
    return later[-1] if later else (traj.snapshots[-1] if traj.snapshots else None)


def walls_figure(case, specs, results, file) -> str:
    """Four panels: s0 minus the continuum's (and walls minus groove), speed s0'(t) against the
    continuum's, the lateral force at the last snapshot, and the force difference walls - groove."""
    from ...multibody.record import Trajectory
    ref = reference(case, specs[0]["overrides"], specs[0]["t_end"])
    fig, axes = plots.new_figure(2, 2, width=11.0, height=7.2)
    (a_s0, a_v), (a_f, a_df) = axes
    tt = np.linspace(0.0, ref.t_final, 600)
    s_ref, v_ref = s0_of(ref, tt)
    plots.note(fig, a_v.plot(tt, v_ref, "k-", lw=1.8, label="continuum")[0], "the continuum (black)")
    trajs, labels = {}, {}
    for rep, spec, res in zip(REPRESENTATIONS, specs, results):
        if not res.get("trajectory"):
            continue
        tr = Trajectory.from_dict(res["trajectory"])
        trajs[rep] = tr
        t, s0 = np.asarray(tr.time), np.asarray(tr.s0)
        both = t <= ref.t_final + 1e-12    # only where the continuum run exists
        lab = labels[rep] = f"{rep} chain N = {spec['links']}"
        plots.note(fig, a_s0.plot(t[both], (s0[both] - np.interp(t[both], tt, s_ref)) * 1e3, color=COLOR[rep],
                                  label=lab)[0], f"the {rep} chain ({'blue' if rep == 'groove' else 'red'})")
        a_v.plot(t, np.asarray(tr.s0_dot), color=COLOR[rep], lw=1.0, label=lab)
    if len(trajs) == 2:
        g, w = trajs["groove"], trajs["walls"]
        t = np.asarray(g.time)
        t = t[t <= min(np.asarray(w.time)[-1], t[-1])]
        d = (np.interp(t, w.time, w.s0) - np.interp(t, g.time, g.s0)) * 1e3
        plots.note(fig, a_s0.plot(t, d, color="0.4", ls="--", label="walls - groove")[0],
                   "walls minus groove (grey dashed)")
    if "xi2" in specs[0]["params"]:
        a_v.axhline(float(v_ref[-1]), color="0.5", ls=":", lw=0.8)
        a_v.text(0.02, 0.95, f"continuum exit speed V = {float(v_ref[-1]):.4g} m/s", transform=a_v.transAxes,
                 va="top", fontsize=8)
    a_s0.axhline(0, color="k", lw=0.6)
    a_s0.set_xlabel("t [s]")
    a_s0.set_ylabel("s0 - s0_continuum [mm]")
    a_s0.set_title("s0: chains minus the continuum", loc="left")
    a_v.set_xlabel("t [s]")
    a_v.set_ylabel("s0' [m/s]")
    a_v.set_title("speed s0'(t)", loc="left")
    _force_panels(fig, a_f, a_df, ref, trajs, labels)
    # one legend for the four panels: a chain is the same colour and label in each
    handles = {}
    for ax in (a_s0, a_v, a_f, a_df):
        for hd, lb in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lb, hd)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncols=len(handles))
    fig.suptitle(f"{case.name}: {specs[0]['engine']} chain in the groove model and between literal walls")
    plots.finish(fig, file)
    return plots.caption(fig, f"{case.name}: the two channel representations of the " f"{specs[0]['engine']} chain side by side "
                              "against the continuum, and their difference",
                         ["Wall forces are averaged over the engine's force window (contacts chatter)"])


def _force_panels(fig, a_f, a_df, ref, trajs, labels):
    snaps = {rep: _force_snapshot(tr) for rep, tr in trajs.items()}
    snaps = {k: v for k, v in snaps.items() if v is not None}
    if not snaps:
        for a in (a_f, a_df):
            a.text(0.5, 0.5, "no snapshot recorded", ha="center", transform=a.transAxes)
        return
    t_snap = next(iter(snaps.values())).t
    fl = ref.fields(min(t_snap, ref.t_final))
    lim = 3.0 * max(float(np.max(np.abs(fl.f))), 1e-12)
    plots.note(fig, a_f.plot(fl.s, fl.f, "k-", lw=1.8, label="continuum")[0], "continuum f (black)")
    for rep, sn in snaps.items():
        a_f.plot(sn.s_link, sn.f_link, ".-", ms=3, lw=0.7, color=COLOR[rep], label=labels[rep])
    a_f.set_ylim(-lim, lim)
    a_f.set_xlabel("s [m]")
    a_f.set_ylabel("f [N/m]")
    a_f.set_title(f"lateral force at t = {t_snap:.3g} s (clipped at +-3 max|f|)", loc="left")
    if len(snaps) == 2 and len(snaps["groove"].f_link) == len(snaps["walls"].f_link):
        g, w = snaps["groove"], snaps["walls"]
        df = np.asarray(w.f_link) - np.asarray(g.f_link)
        plots.note(fig, a_df.plot(g.s_link, df, ".-", color="0.3", ms=3, lw=0.7, label="walls - groove")[0],
                   "the per-link force difference walls - groove (grey)")
        a_df.set_ylim(-lim, lim)
        a_df.axhline(0, color="k", lw=0.6)
    a_df.set_xlabel("s [m]")
    a_df.set_ylabel("f_walls - f_groove [N/m]")
    a_df.set_title("force difference, same scale", loc="left")
