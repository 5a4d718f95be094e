"""The free-path section's figure (`activerod limits --plot-layer`, `validate --limits`): the chains'
N -> infinity limits at each c_lat beside the paper's, the tail-free, the tail-layer and the resolved
continuum, against l/L: s0 at the horizon, the stall time, and the gaps that remain with their rates
(docs/tail-layer.md); its caption carries the verdict computed from the layer checks."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..studies.limits_checks import LAYER_LAYOUTS, _finite, layer_goals, layer_requirement
from .style import caption, finish, new_figure, note

# (gap key, marker, colour, name) of the per-c_lat continua; the paper's and the tail-free one do not
# depend on c_lat and are drawn as horizontal lines
MODELS = (("free", "s", "0.45", "tail-free continuum"), ("layer", "o", "#1f77b4", "tail-layer continuum (first order in l)"),
          ("resolved", "^", "#2ca02c", "resolved free-end rod (all orders)"))
LAYOUT_MARK = {"uniform": "D", "end-corrected": "P", "tiled": "X"}


def _limit(pc: dict, key: str):
    """(value, extrapolated?) of the chain's N -> infinity limit of key at one c_lat."""
    lim = pc["limit"].get("limit", {}).get(key)
    return (None, False) if not lim else (lim["value"], lim["how"].startswith("Richardson"))


def _models_and_chains(ax, fig, summ: dict, key: str, y_of, refs: dict) -> None:
    """One quantity (key: 's0_end' or 'stall_time', drawn as y_of(value)) over l/L: the chains'
    limits per layout, the per-c_lat continua, and the paper's and the tail-free one (refs: name ->
    value, no c_lat in them) as lines; a line far outside the data is named in the axes instead."""
    lays = summ["layouts"]
    first = next(iter(lays.values()))
    x = np.asarray(first["l_over_L"], float)
    ys = []
    for model, mk, col, name in MODELS[1:]:
        y = np.asarray([y_of(v) if _finite(v) else np.nan
                        for v in (first["per_c_lat"][repr(c)][model][key] for c in first["c_lats"])], float)
        if np.isfinite(y).any():
            note(fig, ax.semilogx(x, y, "-", marker=mk, color=col, ms=5, label=name)[0], name + " at each c_lat")
            ys.append(y)
    for lay, d in lays.items():
        xs = np.asarray(d["l_over_L"], float)
        vals = [_limit(d["per_c_lat"][repr(c)], key) for c in d["c_lats"]]
        y = np.asarray([y_of(float(v)) if _finite(v) else np.nan for v, _ in vals], float)
        rich = np.array([r for _, r in vals])
        mk = LAYOUT_MARK.get(lay, "o")
        line, = ax.semilogx(xs[rich], y[rich], mk, color="#d62728", ms=7, ls="none",
                            label=f"chains' N -> inf limit ({lay}), Richardson")
        note(fig, line, f"the chains' N -> infinity limits ({lay} layout, Richardson over the finest three N)")
        if (~rich).any():
            line, = ax.semilogx(xs[~rich], y[~rich], mk, mfc="white", mec="#d62728", ms=7, ls="none",
                                label=f"chains ({lay}): finest N (no Richardson limit)")
            note(fig, line, f"open: the finest N's value where no Richardson limit holds ({lay})")
        ys.append(y)
    data = np.concatenate(ys) if ys else np.array([])
    lo, hi = (np.nanmin(data), np.nanmax(data)) if np.isfinite(data).any() else (0.0, 1.0)
    span = max(hi - lo, 1e-12)
    for ref, ls, col, name in (("paper", "-", "k", "paper's continuum"), ("tail_free", "-.", "0.45", "tail-free continuum")):
        v = refs.get(ref)
        if not _finite(v):
            continue
        v = y_of(v)
        if lo - span <= v <= hi + span:
            note(fig, ax.axhline(v, ls=ls, color=col, lw=1.4, label=name), name + " (no c_lat in it)")
        else:
            ax.text(0.5, 0.9 if v > hi else 0.1, f"{name}: {v:+.3g}, {'above' if v > hi else 'below'} the axes",
                    transform=ax.transAxes, ha="center", fontsize=7)
    ax._tick_values_x = [float(v) for v in x]


def _gaps(ax, fig, d: dict) -> None:
    """|chain limit - model| at the horizon over the travel, log-log, with the fitted rates."""
    x = np.asarray(d["l_over_L"], float)
    for key, mk, col, name in MODELS:
        y = np.asarray([abs(v) if _finite(v) and v != 0 else np.nan for v in d["gaps"].get("end_gap_" + key, [])], float)
        if y.size == 0 or not np.isfinite(y).any():
            continue
        r = d["rates"].get("end_gap_" + key, {})
        q = (f" (l/L)^{r['rate']:.2f}" + (f" +- {r['rate_err']:.2f}" if r.get("rate_err") is not None else "")
             if r.get("rate") is not None else "")
        line, = ax.loglog(x, y, "-", marker=mk, color=col, ms=5, label=f"to the {name.split(' (')[0]}{q}")
        note(fig, line, f"the gap to the {name.split(' (')[0]}, fitted rate{q or ' -'}")
    ax._tick_values_x = [float(v) for v in x]


def verdict(out: dict) -> str:
    """The tail-layer model's verdict from its checks: the requirement's status (nearer the chains'
    limit than the tail-free model, faster closing), how many of the goals (within a quarter of the
    tail-free gap at c_lat >= 1e4) are met, which are missed and by what share, and the rates."""
    summaries = list(out["cases"].values())
    req = out.get("layer_requirement") or layer_requirement(summaries)
    goals = [c for c in (out.get("layer_goals") or layer_goals(summaries)) if c["ran"]]
    mine = [c for c in req["checks"] if c.get("model") == "tail-layer" and c["ran"]]
    nearer = [c for c in mine if c.get("claim") == "share"]
    miss = [c["statement"].split(": the")[0] + f" ({c['value']:.2f})" for c in goals if not c["passed"]]
    rates = [c["detail"].split(" (")[0] for c in mine if c.get("claim") == "rate"]
    text = (f"Verdict: requirement {req['status']}; the tail-layer model is nearer the chains' limit than the "
            f"tail-free model in {sum(bool(c['passed']) for c in nearer)} of {len(nearer)} checks, within a quarter of "
            f"the tail-free gap (the goal) in {sum(bool(c['passed']) for c in goals)} of {len(goals)} (s0 at the horizon, "
            "stall time, c_lat >= 1e4)")
    text += f"; the goal is missed at {', '.join(miss)}" if miss else ""
    if rates:
        text += "; the remaining gap closes at " + "; ".join(rates)
    return text


def plot_tail_layer(out: dict, path) -> str:
    """The figure at path; returns its caption. Three rows per case over l/L: s0 at the horizon or the
    stall relative to the tail-free continuum (over the paper's travel), the stall time, and the
    |gaps| to the tail-free, tail-layer and resolved continua with their rates."""
    cases = list(out["cases"])
    fig, axes = new_figure(3, len(cases), width=4.8 * len(cases), height=9.6)
    for j, name in enumerate(cases):
        summ = out["cases"][name]
        travel = summ["travel"]
        ax = axes[0, j]
        free = summ["s0_ref_end"]["tail_free"]
        _models_and_chains(ax, fig, summ, "s0_end", lambda v: (v - free) / travel, summ["s0_ref_end"])
        ax.set_title(f"{name}: s0 at the horizon or the stall")
        ax.set_ylabel("(s0 - tail-free s0) / travel [-]")
        ax = axes[1, j]
        if any(v is not None for v in summ["stall_ref"].values()) or any(
                _finite(_limit(pc, "stall_time")[0]) for d in summ["layouts"].values() for pc in d["per_c_lat"].values()):
            _models_and_chains(ax, fig, summ, "stall_time", float, summ["stall_ref"])
            ax.set_ylabel("stall time [s]")
        else:
            ax.text(0.5, 0.5, f"nothing stalls within the {summ['horizon']:g} s horizon", ha="center", va="center",
                    transform=ax.transAxes)
            ax.set_xticks([])
            ax.set_yticks([])
        ax.set_title(f"{name}: stall time")
        ax = axes[2, j]
        lay = next(iter(summ["layouts"]))
        _gaps(ax, fig, summ["layouts"][lay])
        ax.set_title(f"{name}: gap that remains, s0 ({lay})")
        ax.set_ylabel("|chain limit - model| / travel [-]")
        c_lats = next(iter(summ["layouts"].values()))["c_lats"]
        ax.set_xlabel("tail-layer width l / L,  l = (EJ / (c_lat V))^(1/3)\nticks at c_lat = "
                      + ", ".join(f"{c:.0e}".replace("e+0", "e") for c in sorted(c_lats, reverse=True)) + " N s/m^2")
        for i in range(3):
            if axes[i, j].lines:
                axes[i, j].legend(fontsize=6.5, loc="best")
    others = sorted({lay for s in out["cases"].values() for lay in s["layouts"]} - set(LAYER_LAYOUTS))
    text = caption(fig, "The chains' N -> infinity limits at each c_lat against the continua, over the tail-layer "
                   "width l/L", [verdict(out)] + ([f"the {', '.join(others)} chains' limits are drawn but not held to the "
                                                 "models: their stiffer end joint is not a free end"] if others else []))
    finish(fig, Path(path))
    return text
