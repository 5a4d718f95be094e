"""The figure design, stated once: a style, figures on a fixed grid layout (figures.layout), log axes
that always carry labelled ticks, legends naming every line, captions built from what was drawn, PNGs
no wider than the page shows them. Matplotlib, Agg backend, SI units on every axis."""
from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, MaxNLocator, NullFormatter, NullLocator  # noqa: E402

from .layout import fixed_layout  # noqa: E402

# one style for every figure: sizes chosen for a figure shown 900-1100 px wide; titles at the top of
# their axes (no axes has ticks on top), which spares matplotlib its search for overlaps at each draw
STYLE = {"axes.titley": 1.0, "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 7.5,
         "xtick.labelsize": 8, "ytick.labelsize": 8, "figure.titlesize": 10, "lines.linewidth": 1.2,
         "axes.grid": True, "grid.linewidth": 0.3, "grid.alpha": 0.5, "legend.frameon": False,
         "axes.spines.top": False, "axes.spines.right": False, "savefig.facecolor": "white"}
DPI = 110
# the page's figure width [px] (report.html: 1100 px less its padding): a wider figure is saved at
# the resolution that width gives, not at DPI, since the browser would only scale it down
PAGE_PX = 1068
COLORS = {8: "#9467bd", 16: "#1f77b4", 32: "#2ca02c", 64: "#ff7f0e", 128: "#d62728", 256: "#8c564b"}
LAYOUT_STYLE = {"uniform": "--", "end-corrected": "-", "tiled": ":"}
REF_STYLE = {"": dict(color="k", ls="-", lw=1.8), "tail_free": dict(color="0.45", ls="-.", lw=1.6)}
REF_NAME = {"": "paper's continuum", "tail_free": "tail-free continuum"}
# axis labels of the error metrics (all dimensionless, see comparisons.metrics)
METRIC_AXIS = {"s0": "max |s0 - s0_ref| / distance [-]", "exit_speed": "|v_exit - V| / V [-]",
               "head_path": "head distance from created path / L [-]",
               "shape": "body distance / L [-]", "force_weak": "weak lateral-load error [-]",
               "force_window": "windowed lateral-load error [-]", "force_strong": "rms f error / max|f| [-]",
               "zigzag": "link-scale zig-zag / rms f [-]"}
METRIC_TITLE = {"s0": "s0(t)", "exit_speed": "exit speed", "head_path": "head path", "shape": "body shape",
                "force_weak": "weak lateral force", "force_window": "windowed lateral force",
                "force_strong": "pointwise lateral force", "zigzag": "zig-zag"}
# the metrics that carry a study's requirement, in the order panels are chosen
PANEL_METRICS = ("s0", "exit_speed", "head_path", "force_weak")
MAX_PANELS = 4


def n_color(N):
    return COLORS.get(int(N), "#7f7f7f")


def new_figure(nrows=1, ncols=1, width=7.5, height=None, layout="fixed", panels=None, **kw):
    """A figure in the style. layout "fixed": the grid is placed once, at finish, from the sizes of
    its titles, labels and legends (figures.layout: no drawing pass, a third of the cost of a saved
    figure under constrained layout); "constrained": matplotlib's, for a figure that needs it.
    panels: only the first so many cells of the grid get an axes (None in the others), since an
    empty axes costs as much to create as a drawn one."""
    size, mode = (width, height or 3.0 * nrows + 0.4), "constrained" if layout == "constrained" else None
    with plt.rc_context(STYLE):
        if panels is None or panels >= nrows * ncols:
            fig, axes = plt.subplots(nrows, ncols, figsize=size, layout=mode, squeeze=False, **kw)
        else:
            fig = plt.figure(figsize=size, layout=mode)
            gs = fig.add_gridspec(nrows, ncols, **kw.pop("gridspec_kw", {}))
            axes = np.full((nrows, ncols), None, dtype=object)
            for i in range(panels):
                axes.flat[i] = fig.add_subplot(gs[i // ncols, i % ncols], **kw)
    fig._fixed_layout = layout == "fixed"
    for ax in axes.ravel():
        if ax is not None:
            _restyle(ax)
    fig._captions = []   # (artist, text): a caption phrase per drawn element
    return fig, axes


def _restyle(ax):
    # rc_context only covers creation; apply the style's artists settings to the axes explicitly
    ax.grid(True, which="major", lw=STYLE["grid.linewidth"], alpha=STYLE["grid.alpha"])
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    ax.tick_params(labelsize=STYLE["xtick.labelsize"])


def note(fig, artist, text):
    """Register the caption phrase of a drawn element (only elements with data are named)."""
    fig._captions.append((artist, text))
    return artist


def has_data(artist) -> bool:
    if hasattr(artist, "get_xydata"):
        xy = np.asarray(artist.get_xydata(), dtype=float)
        return xy.size > 0 and bool(np.isfinite(xy).all(axis=-1).any())
    if hasattr(artist, "get_segments"):
        return len(artist.get_segments()) > 0
    if hasattr(artist, "get_paths"):
        return len(artist.get_paths()) > 0
    return True


def caption(fig, lead: str, notes=()) -> str:
    """The caption: a lead sentence, a phrase per drawn element that has data, and notes."""
    seen, parts = set(), []
    for artist, text in getattr(fig, "_captions", []):
        if text not in seen and has_data(artist):
            seen.add(text)
            parts.append(text)
    out = lead.rstrip(".") + "."
    if parts:
        out += " Drawn: " + "; ".join(parts) + "."
    for n in notes:
        if n:
            out += " " + n[0].upper() + n[1:].rstrip(".") + "."
    return out


def _fmt_tick(v, pos=None):
    if v == 0 or not math.isfinite(v):
        return ""
    e = math.floor(math.log10(abs(v)) + 1e-9)
    m = v / 10 ** e
    if -3 <= e <= 3:
        return f"{v:.{max(0, -e)}f}" if abs(m - round(m)) < 1e-6 else f"{v:.{max(0, 1 - e)}f}"
    return f"{m:.0f}e{e}" if abs(m - round(m)) < 1e-6 else f"{m:.1f}e{e}"


def _log_ticks_between(lo, hi):
    """Tick values 1-2-5 (or 1..9 when needed) x 10^k within [lo, hi], at least two when possible."""
    k0, k1 = math.floor(math.log10(lo)) - 1, math.ceil(math.log10(hi)) + 1
    for subs in ((1.0,), (1.0, 2.0, 5.0), (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0)):
        vals = [m * 10.0 ** k for k in range(k0, k1 + 1) for m in subs]
        inside = [v for v in vals if lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9)]
        if len(inside) >= 2:
            return inside
    return None


def _widened(lo, hi):
    """(lo, hi, ticks): the view widened around its centre, by 1.6 each way or, where the span is
    already that wide (0.1017 .. 0.2603 holds only 0.2), by 1.25 more each time, until two 1..9 x 10^k
    ticks fit (a span of a decade always holds them)."""
    c, f = math.sqrt(lo * hi), 1.6
    while f * f < hi / lo * (1 + 1e-9):
        f *= 1.25
    while True:
        ticks = _log_ticks_between(c / f, c * f)
        if ticks:
            return c / f, c * f, ticks
        f *= 1.25


def finish_log_axis(axis, values=None):
    """Labelled ticks on a log axis: at the given values (e.g. the runs' N), else decades, else
    1-2-5 or 1..9 x 10^k when the span is under a decade; plain-text labels (mathtext is slow)."""
    lo, hi = sorted(axis.get_view_interval())
    if lo <= 0:
        return
    if values is not None:
        ticks = sorted(set(float(v) for v in values if lo <= v <= hi))
        if len(ticks) < 2:
            ticks = _log_ticks_between(lo, hi) or ticks
    else:
        ticks = _log_ticks_between(lo, hi)
    if len(ticks or ()) < 2:   # a span too narrow for two 1..9 ticks: widen it around the centre
        lo, hi, ticks = _widened(lo, hi)
        axis.set_view_interval(lo, hi, ignore=True)
    axis.set_major_locator(FixedLocator(ticks))
    axis.set_major_formatter(FuncFormatter(_fmt_tick))
    # the 2..9 x 10^k minor ticks inside the view only: LogLocator also returns a decade beyond each
    # end, and every tick matplotlib makes (drawn or not) costs five artists
    minor = np.asarray(LogLocator(subs=np.arange(2, 10) * 1.0).tick_values(lo, hi), dtype=float)
    axis.set_minor_locator(FixedLocator(minor[(minor >= lo * (1 - 1e-9)) & (minor <= hi * (1 + 1e-9))]))
    axis.set_minor_formatter(NullFormatter())


# per figure file written: the number of labelled ticks on each of its log axes, as drawn
LOG_TICKS: dict = {}


def labelled_ticks(axis) -> int:
    """Ticks of an axis, as last drawn, inside its view with a non-empty visible label."""
    lo, hi = sorted(axis.get_view_interval())
    n = 0
    for tick in list(axis.get_major_ticks()) + list(axis.get_minor_ticks()):
        v = tick.get_loc()
        if v is not None and lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9) and tick.label1.get_visible() \
                and tick.label1.get_text().strip():
            n += 1
    return n


def page_dpi(fig, dpi=DPI) -> float:
    """dpi, or less for a figure wider than the page shows (PAGE_PX)."""
    return min(dpi, PAGE_PX / fig.get_figwidth())


def view_ticks(axis):
    """A linear axis' major ticks fixed at its locator's values inside the final view: a locator
    also returns a tick beyond each end, and matplotlib makes (five artists for) every one."""
    lo, hi = sorted(axis.get_view_interval())
    if isinstance(axis.get_major_locator(), (FixedLocator, NullLocator)):
        return
    tol = 1e-10 * max(abs(lo), abs(hi), hi - lo)
    vals = [v for v in axis.get_major_locator()() if lo - tol <= v <= hi + tol]
    axis.set_major_locator(FixedLocator(vals))


def finish(fig, file, dpi=DPI):
    """Labelled ticks on every log axis, linear axes' ticks only inside the view, the fixed layout,
    then save (recording the labelled ticks) at the page's resolution and close."""
    for ax in fig.axes:
        if ax.get_xscale() == "log":
            finish_log_axis(ax.xaxis, getattr(ax, "_tick_values_x", None))
        elif ax.get_xscale() == "linear":
            view_ticks(ax.xaxis)
        if ax.get_yscale() == "log":
            finish_log_axis(ax.yaxis)
        elif ax.get_yscale() == "linear":
            view_ticks(ax.yaxis)
    if getattr(fig, "_fixed_layout", False):
        fixed_layout(fig)
    fig.savefig(file, dpi=page_dpi(fig, dpi))
    LOG_TICKS[str(file)] = [(f"{i}{a}", labelled_ticks(getattr(ax, a + "axis")))
                            for i, ax in enumerate(fig.axes) for a in ("x", "y")
                            if (ax.get_xscale() if a == "x" else ax.get_yscale()) == "log"]
    plt.close(fig)
