"""The rod as in the paper's Figs. 2-7 (centreline, alpha and f along the body, channel walls),
chains beside it, and the force profiles along s."""
from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from matplotlib.ticker import MaxNLocator  # noqa: E402

from .style import COLORS, caption, finish, has_data, n_color, new_figure, note  # noqa: E402,F401

# ---- the rod and the chain ------------------------------------------------------------------
def _normals(x, y):
    dx, dy = np.gradient(x), np.gradient(y)
    n = np.hypot(dx, dy)
    n[n == 0] = 1.0
    return -dy / n, dx / n


def _band(ax, xy, **kw):
    """A filled polygon, as ax.fill draws it, with the data limits taken from its vertices at once
    (ax.fill walks the outline's segments one by one in Python: 30 ms for a 1200-vertex band)."""
    from matplotlib.patches import Polygon
    band = ax.add_artist(Polygon(xy, closed=True, **kw))
    ax.update_datalim(xy)
    ax._request_autoscale_view()
    return band


def draw_rod(ax, fields, alpha_scale: float, force_scale: float, channel_xy=None, width=0.006,
             every: int = 4, label_forces=True, fig=None):
    """The rod along its centreline, alpha shaded as a band of half-width alpha*alpha_scale on the
    left-normal side, and segments f*force_scale along b (the force the rod exerts on its
    surroundings is +f b)."""
    from matplotlib.collections import LineCollection
    x, y = np.asarray(fields.x), np.asarray(fields.y)
    bx, by = _normals(x, y)
    if channel_xy is not None:
        cx, cy = channel_xy[:, 0], channel_xy[:, 1]
        nx, ny = _normals(cx, cy)
        for sgn in (1, -1):
            w = ax.plot(cx + sgn * width * nx, cy + sgn * width * ny, color="0.7", lw=0.8,
                        label="channel walls" if sgn == 1 else None)[0]
            if fig is not None and sgn == 1:
                note(fig, w, "channel walls (light grey)")
    a = np.asarray(fields.alpha) * alpha_scale
    poly_x = np.concatenate([x, (x + a * bx)[::-1]])
    poly_y = np.concatenate([y, (y + a * by)[::-1]])
    sh = _band(ax, np.column_stack([poly_x, poly_y]), color="0.55", alpha=0.45, lw=0, label="alpha (shaded)")
    rod = ax.plot(x, y, color="k", lw=1.6, label="continuum rod")[0]
    f = np.asarray(fields.f) * force_scale
    i = np.arange(0, len(x), every)
    segs = np.stack([np.stack([x[i], y[i]], -1), np.stack([x[i] + f[i] * bx[i], y[i] + f[i] * by[i]], -1)], 1)
    fc = ax.add_collection(LineCollection(segs, colors="tab:red", linewidths=0.7,
                                          label="f (segments)" if label_forces else None))
    ax.plot(x[-1], y[-1], "o", color="k", ms=3)
    ax.set_aspect("equal")
    if fig is not None:
        note(fig, rod, "continuum rod (black, head dot)")
        note(fig, sh, f"spontaneous curvature alpha shaded on the left normal (x {alpha_scale:.3g} m^2)")
        note(fig, fc, f"lateral force f as red segments along the normal (x {force_scale:.3g} m^2/N)")


def draw_chain(ax, snapshot, color="tab:blue", label=None, fig=None):
    ln = ax.plot(snapshot.x, snapshot.y, "-o", color=color, ms=1.5, lw=0.8, label=label)[0]
    if fig is not None and label:
        note(fig, ln, f"{label} (blue, nodes as dots)")
    return ln


def scales_for(fields_list, L):
    amax = max(float(np.max(np.abs(f.alpha))) for f in fields_list) or 1.0
    fmax = max(float(np.max(np.abs(f.f))) for f in fields_list) or 1.0
    return 0.025 * L / amax, 0.05 * L / fmax


def channel_walls(problem):
    """For a channel problem, fields -> the centreline around the rod (0.15 L beyond each end), for
    drawing the walls; None for a free-path problem (no channel)."""
    path = getattr(problem, "path", None)
    if path is None or getattr(problem, "kind", "") != "channel":
        return None
    L = problem.rod.L

    def walls(fl):
        xi = np.linspace(max(path.xi_min + 1e-6, fl.s0 - 0.15 * L), fl.s0 + 1.15 * L, 600)
        return path.point(xi)
    return walls


def created_path_upto(ref, xi_end, n=1500):
    """Points of a free-path solution's created path from its start to xi_end (None for a channel)."""
    cp = getattr(ref, "created_path", None)
    if cp is None:
        return None
    hi = min(float(xi_end), cp.xi_max)
    if hi <= cp.xi_min:
        return None
    return cp.point(np.linspace(cp.xi_min, hi, n))


def _label_outer(ax, stacked: bool, first: bool, last: bool):
    """Axis labels and tick labels on the outer panels only: every frame has the same limits, and
    each tick label laid out and drawn is a text artist (the stacked frames' x below the last, the
    side-by-side frames' y left of the first)."""
    if stacked and not last:
        ax.tick_params(labelbottom=False)
    else:
        ax.set_xlabel("x [m]")
    if not stacked and not first:
        ax.tick_params(labelleft=False)
    else:
        ax.set_ylabel("y [m]")


def plot_snapshots(fields_list, title, file, L, channel_xy_fn=None, chain_snaps=None, chain_label=None,
                   paths=None, trails=None, lead=None):
    """One panel per snapshot time (the paper's figure layout). paths: per panel a list of
    (label, xy, style) of created paths; trails: per panel the chain head's (x, y) so far.
    Returns the caption."""
    n = len(fields_list)
    # every frame on the same limits (the union of the bodies), so that the frames compare at a glance
    xs = np.concatenate([np.asarray(f.x) for f in fields_list])
    ys = np.concatenate([np.asarray(f.y) for f in fields_list])
    pad = 0.08 * max(np.ptp(xs), np.ptp(ys))
    xlim, ylim = (xs.min() - pad, xs.max() + pad), (ys.min() - pad, ys.max() + pad)
    aspect = (ylim[1] - ylim[0]) / max(xlim[1] - xlim[0], 1e-9)
    if aspect > 0.45:    # compact bodies (the spirals): the frames side by side, as in the paper
        w = min(11.0, 3.8 * n)
        fig, axes = new_figure(1, n, width=w, height=w / n * 0.85 * min(aspect, 1.3) + 1.5)
        panels, stacked = axes[0, :], False
        ncols = 4 if n >= 3 else 2
    else:                # long bodies (the sinusoids, serpentines): the frames one above the other
        fig, axes = new_figure(n, 1, width=7.5, height=2.1 * n + 1.1)
        panels, stacked = axes[:, 0], True
        ncols = 2
    a_s, f_s = scales_for(fields_list, L)
    for k, (ax, fl) in enumerate(zip(panels, fields_list)):
        ch = channel_xy_fn(fl) if channel_xy_fn else None
        for label, xy, style in (paths[k] if paths else ()):
            if xy is not None:
                note(fig, ax.plot(xy[:, 0], xy[:, 1], label=label, **style)[0], label)
        draw_rod(ax, fl, a_s, f_s, channel_xy=ch, fig=fig)
        if chain_snaps is not None and k < len(chain_snaps) and chain_snaps[k] is not None:
            draw_chain(ax, chain_snaps[k], label=chain_label, fig=fig)
        if trails and trails[k] is not None and len(trails[k][0]):
            note(fig, ax.plot(trails[k][0], trails[k][1], color="tab:blue", lw=0.7, ls=":",
                              label="chain head trail")[0], "the chain head's trail (blue dotted)")
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.set_title(f"({k + 1}) t = {fl.t:.3g} s,  s0 = {fl.s0:.4g} m", loc="left")
        _label_outer(ax, stacked, first=k == 0, last=k == n - 1)
    handles = {}
    for ax in panels:
        for hd, lb in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lb, hd)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncols=min(ncols, len(handles)))
    import textwrap
    fig.suptitle("\n".join(textwrap.wrap(title, int(12 * fig.get_figwidth()))))
    finish(fig, file)
    return caption(fig, lead or title)


def plot_force_profiles(fields_list, chain_snaps, file, title, chain_label="chain"):
    """Lateral force f(s) of the continuum and of the chain per snapshot, all panels clipped alike
    at 3 max|f| of the continuum (the end links carry the end loads as large force pairs)."""
    n = len(fields_list)
    fig, axes = new_figure(1, n, width=max(7.0, min(4.0 * n, 12.0)), height=3.4, sharey=True)
    lim = 3.0 * max(max(float(np.max(np.abs(fl.f))) for fl in fields_list), 1e-12)
    notes = []
    for k, (ax, fl) in enumerate(zip(axes[0], fields_list)):
        note(fig, ax.plot(fl.s, fl.f, "k-", lw=1.6, label="continuum f")[0], "continuum f (black)")
        if chain_snaps is not None and k < len(chain_snaps) and chain_snaps[k] is not None:
            sn = chain_snaps[k]
            fl_link = np.asarray(sn.f_link, dtype=float)
            note(fig, ax.plot(sn.s_link, fl_link, ".-", color="tab:blue", ms=3, lw=0.6, label=chain_label)[0],
                 f"{chain_label} per-link values, unsmoothed (blue)")
            off = int(np.sum(np.abs(fl_link) > lim))
            if off:
                ax.text(0.98, 0.03, f"{off} link value(s) off scale", transform=ax.transAxes, fontsize=7,
                        color="tab:blue", ha="right")
            fmax_ref = float(np.max(np.abs(fl.f)))
            interior = np.abs(fl_link[3:-3]) if fl_link.size > 6 else np.abs(fl_link)
            if fl.t == 0 and interior.size and float(np.median(interior)) < 0.1 * fmax_ref:
                ax.text(0.02, 0.97, "start-up: first step,\ncontact forces not yet built up",
                        transform=ax.transAxes, fontsize=7, va="top", color="tab:blue")
                notes.append("At t = 0 the chain's forces are those of its first step, before its constraint "
                             "and contact impulses have built up (start-up): its interior reads about 0 against "
                             "the continuum's f")
        ax.set_ylim(-lim, lim)
        ax.set_xlabel("s [m]")
        ax.set_title(f"t = {fl.t:.3g} s")
    axes[0, 0].set_ylabel("f [N/m]")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncols=2)
    import textwrap
    fig.suptitle("\n".join(textwrap.wrap(title, int(12 * fig.get_figwidth()))))
    finish(fig, file)
    return caption(fig, title, [f"Every panel is clipped at +-3 max|f| of the continuum ({lim:.3g} N/m); "
                                "the end links carry the end loads as large force pairs"] + notes)
