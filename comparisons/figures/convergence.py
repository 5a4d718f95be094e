"""s0(t) against the continua, and the convergence figure: errors against N per layout, with the
fitted orders, the floors and the local orders."""
from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .style import (COLORS, LAYOUT_STYLE, MAX_PANELS, METRIC_AXIS, METRIC_TITLE, PANEL_METRICS, REF_NAME,  # noqa: E402,F401
                    REF_STYLE, caption, finish, finish_log_axis, has_data, labelled_ticks, n_color, new_figure,
                    note)

def plot_s0(refs, runs, file, title, analytic=None, diff_ref=0):
    """s0(t) of the continuum references and the chains, and below the chain minus a reference,
    only where both exist. refs: [(key, label, t, s0, stall_t or None)], key '' (the paper's) or a
    study's continuum label; runs: [(label, N, layout, t, s0, stall_t or None)]. Returns the caption."""
    fig, axes = new_figure(2, 1, width=7.5, height=6.0, sharex=True)
    a1, a2 = axes[:, 0]
    notes = []
    for key, label, t, s0, st in refs:
        style = REF_STYLE.get(key, dict(color="0.3", ls="-.", lw=1.4))
        ln = a1.plot(t, s0, label=label, **style)[0]
        note(fig, ln, f"{label} ({'black' if key == '' else 'grey dash-dot'})")
        if st is not None:
            i = min(int(np.searchsorted(t, st)), len(t) - 1)
            m = a1.plot([st], [s0[i]], marker="X", ms=9, color=style["color"], ls="none",
                        label=f"{label} stalls, t = {st:.3g} s")[0]
            note(fig, m, f"the {label}'s stall at t = {st:.3g} s (cross)")
    if analytic is not None:
        note(fig, a1.plot(analytic[0], analytic[1], color="0.6", ls="--", lw=1.0, label="analytic s0 (inverse problem)")[0],
             "the inverse problem's analytic s0 (light grey dashed)")
    _, dlabel, t_d, s0_d, _ = refs[diff_ref]
    t_d, s0_d = np.asarray(t_d), np.asarray(s0_d)
    for label, N, layout, t, s0, st in runs:
        t, s0 = np.asarray(t), np.asarray(s0)
        label = label if st is None else f"{label}, stalls t = {st:.3g} s"
        kw = dict(color=n_color(N), ls=LAYOUT_STYLE.get(layout, "-"), lw=1.0)
        note(fig, a1.plot(t, s0, label=label, **kw)[0], f"{label} (colour by N, line style by layout)")
        if st is not None:
            i = min(int(np.searchsorted(t, st)), len(t) - 1)
            note(fig, a1.plot([st], [s0[i]], marker="v", ms=6, color=n_color(N), ls="none")[0],
                 "each chain's stall (triangle)")
        both = t <= t_d[-1] + 1e-12    # the difference only where both runs exist
        a2.plot(t[both], (s0[both] - np.interp(t[both], t_d, s0_d)) * 1e3, label=label, **kw)
    if len(t_d) and any(np.asarray(r[3])[-1] > 0 and np.asarray(r[3])[0] >= 0 for r in runs):
        t_end_runs = max(float(np.asarray(r[3])[-1]) for r in runs) if runs else t_d[-1]
        if t_end_runs > 1.02 * t_d[-1]:   # visibly beyond it (a chain may overrun by a few steps)
            a2.axvline(t_d[-1], color="0.5", lw=0.8, ls=":")
            notes.append(f"the {dlabel} stops at t = {t_d[-1]:.3g} s; the differences end there")
    a1.set_ylabel("s0 [m]")
    a2.set_ylabel(f"s0 - s0 of the {dlabel} [mm]")
    a2.set_xlabel("t [s]")
    a2.axhline(0, color="k", lw=0.6)
    a1.legend(loc="best", ncols=2)
    a1.set_title(title, loc="left")
    finish(fig, file)
    return caption(fig, title, notes)


# ---- convergence -----------------------------------------------------------------------------
def panel_metrics(summary, study=None) -> list:
    """The metrics a study's convergence figure draws (at most four): those the study declares,
    else the ones that carry requirements (s0, exit speed, head path, weak force) present."""
    declared = getattr(study, "figure_metrics", None) if study is not None else None
    names = list(declared or summary.get("figure_metrics") or PANEL_METRICS)
    present = {m for d in summary["layouts"].values() for m, e in d["errors"].items()
               if any(v is not None and math.isfinite(v) and v > 0 for v in e)}
    return [m for m in names if m in present][:MAX_PANELS]


def _fit_points(N, e, order):
    """The (N, e) points an order was fitted over ("points" when the summary lists them, else the
    points of its "range" above the floor)."""
    if order.get("points"):
        use = set(int(n) for n in order["points"])
    else:
        rng = order.get("range") or [None, None]
        if rng[0] is None:
            return [], []
        fl = set(order.get("at_floor") or [])
        use = {n for n in N if rng[0] <= n <= rng[1] and n not in fl}
    pts = [(n, x) for n, x in zip(N, e) if n in use and x is not None and math.isfinite(x) and x > 0]
    return [p[0] for p in pts], [p[1] for p in pts]


def _draw_metric(ax, fig, lays, name, twin=None, floors=None, orders=None):
    anchor = None
    orders = [] if orders is None else orders
    floors = [] if floors is None else floors
    for lay, d in lays.items():
        for key, mk, fill in ((name, "o", True), (twin, "s", False)):
            if key is None or key not in d["errors"]:
                continue
            e = np.array([np.nan if v is None else v for v in d["errors"][key]], dtype=float)
            N = np.asarray(d["links"], dtype=float)
            ok = np.isfinite(e) & (e > 0)
            if not ok.any():
                continue
            ref = " vs tail-free continuum" if key != name else ""
            ls = LAYOUT_STYLE.get(lay, "-")
            color = "tab:blue" if lay == "uniform" else "tab:orange" if lay == "end-corrected" else "tab:green"
            pts = ax.loglog(N[ok], e[ok], mk, color=color, mfc=color if fill else "white", ms=5,
                            label=f"{lay} chain{ref}")[0]
            note(fig, pts, f"{lay} chain{ref} ({'filled circles' if fill else 'open squares'})")
            anchor = anchor or (N[ok][0], e[ok][0])
            o = d["order"].get(key, {})
            fn, fe = _fit_points(list(N.astype(int)), list(e), o)
            p = o.get("order") if o.get("order") is not None else o.get("estimate")
            if len(fn) >= 2 and p is not None:
                p = float(p)
                c = math.exp(np.mean(np.log(fe) + p * np.log(fn)))
                nn = np.array([min(fn), max(fn)], dtype=float)
                what = (f"p = {p:.2f} (fit, N = {min(fn)}-{max(fn)})" if len(fn) >= 3 else
                        f"p = {p:.2f} (2-point estimate)")
                orders.append(f"{lay}{' tail-free' if ref else ''}: {what}")
                ln = ax.loglog(nn, c * nn ** (-p), ls=ls if len(fn) >= 3 else ":", color=color, lw=1.4,
                               label="fitted order over its points" if len(fn) >= 3 else
                               "2-point order estimate (not a fit)")[0]
                note(fig, ln, ("the fitted order as a line over the points it used" if len(fn) >= 3 else
                               "a 2-point order estimate (dotted; not a fit)"))
            fl = d.get("floor", {}).get(key)
            if fl and fl.get("value"):
                floors.append((lay, color, 3 * float(fl["value"])))
    return anchor


def plot_convergence(summary, file, metrics=None, study=None):
    """Errors against N on log-log, one panel per metric that carries the requirement (at most
    four), fitted orders over the points used, slope-1 and slope-2 guides, the dt/2 floor as a band.
    Returns the caption, or None when there is nothing to draw."""
    lays = summary["layouts"]
    names = [m for m in (metrics or panel_metrics(summary, study))][:MAX_PANELS]
    names = [m for m in names if any(m in d["errors"] for d in lays.values())]
    if not names:
        return None
    ncol = min(2, len(names))
    nrow = int(math.ceil(len(names) / ncol))
    # at least 8 in wide: the shared legend below the panels must fit a one-panel figure too
    fig, axes = new_figure(nrow, ncol, width=max(5.0 * ncol + 0.6, 8.0), height=3.9 * nrow + 0.5, panels=len(names))
    allN = sorted({int(n) for d in lays.values() for n in d["links"]})
    for ax, name in zip(axes.ravel(), names):
        twin = f"{name}_tail_free" if any(f"{name}_tail_free" in d["errors"] for d in lays.values()) else None
        floors, orders = [], []
        anchor = _draw_metric(ax, fig, lays, name, twin, floors, orders)
        if orders:
            ax.text(0.02, 0.02, "\n".join(orders), transform=ax.transAxes, fontsize=7, va="bottom",
                    bbox=dict(facecolor="white", alpha=0.85, lw=0))
        ylim = ax.get_ylim()
        if anchor is not None:
            Nr = np.array([min(allN), max(allN)], dtype=float)
            n0, e0 = anchor
            for slope, st in ((1, "--"), (2, ":")):
                g = ax.loglog(Nr, e0 * (Nr / n0) ** (-slope), color="0.55", ls=st, lw=0.8,
                              label=f"slope -{slope} guide")[0]
                note(fig, g, f"slope -{slope} guide (grey {'dashed' if slope == 1 else 'dotted'})")
        lo = min(ylim[0], ax.get_ylim()[0])
        ax.set_ylim(max(lo, ylim[0] / 30), max(ylim[1], ax.get_ylim()[1]))
        for lay, color, top in floors:   # drawn once the limits are fixed: a band from the bottom
            bottom = ax.get_ylim()[0]
            if top > bottom:
                band = ax.axhspan(bottom, top, color=color, alpha=0.12, lw=0, label=f"{lay}: dt/2 floor x 3")
                note(fig, band, "the time-step floor (3 x the change at dt/2) as a band")
        ax.set_xlim(min(allN) / 1.25, max(allN) * 1.25)
        ax._tick_values_x = allN
        ax.set_xlabel("N (links)")
        ax.set_ylabel(METRIC_AXIS.get(name, f"{name} error [-]"))
        ax.set_title(METRIC_TITLE.get(name, name), loc="left")
    handles = {}
    for ax in axes.ravel()[:len(names)]:
        for hd, lb in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lb, hd)
    # a one-panel figure is narrow: two legend columns keep every entry inside it
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncols=3 if ncol > 1 else 2)
    fig.suptitle(f"{summary['case']} ({summary['engine']}, {summary['tier']} tier): errors against N")
    finish(fig, file)
    return caption(fig, f"Errors of the {summary['engine']} chains against N (log-log) for the metrics that "
                        "carry the requirement", ["Orders are fitted only where at least three points are "
                                                 "usable; the other metrics are in the table"])
