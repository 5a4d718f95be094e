"""`activerod limits CASE [CASE ...] --links ... --c-lat ...`: the free-path chains' double limit
(N -> infinity at each c_lat, then c_lat -> infinity) against the paper's, the tail-free and the
tail-layer continuum (comparisons/studies/limits.py); cached runs on local processes or a Dask cluster."""
from __future__ import annotations

import math


def _num(v, width=8, fmt=".4g") -> str:
    return f"{'-':>{width}}" if v is None or not math.isfinite(v) else f"{v:{width}{fmt}}"


def format_limits(out: dict) -> str:
    lines = []
    for name, s in out["cases"].items():
        lines.append(f"{name} (MuJoCo drag chain, horizon {s['horizon']:g} s)")
        for lay, d in s["layouts"].items():
            lines.append(f"  layout {lay}")
            lines.append("    c_lat     l/L        N  status    s0(end) [m]  stall [s]  err vs paper  vs tail-free"
                         "  vs tail-layer")
            for c in d["c_lats"]:
                pc = d["per_c_lat"][repr(c)]
                for r in pc["rows"]:
                    lines.append(f"    {c:7.0e}  {pc['l_over_L']:.2e}  {r['N']:5d}  {r['status']:<9} "
                                 f"{_num(r['s0_end'], 11)}  {_num(r['stall_time'], 9)}  {_num(r['s0_err_paper'], 12)}  "
                                 f"{_num(r['s0_err_free'], 12)}  {_num(r.get('s0_err_layer'), 12)}")
                lim = pc["limit"].get("limit", {})
                lines.append("      N -> inf: " + "; ".join(f"{k} {v['value']:.4g} ({v['how']})" for k, v in lim.items()))
                lines.append(_layer_line(d, c, pc))
            for k, r in d["rates"].items():
                q, e = r["rate"], r.get("rate_err")
                lines.append(f"    limit's {k} ~ (l/L)^q: q = {'-' if q is None else f'{q:.2f}'}"
                             f"{'' if e is None else f' +- {e:.2f}'} ({r['points']} c_lat)")
    for name, cells in (out.get("skipped") or {}).items():
        if cells:
            lines.append(f"not run ({name}; the second-finest N resolves the tail layer, ds/l <= 1; --every-n "
                         "runs them): " + ", ".join(f"{lay} c_lat {c:g} N = {n}" for lay, c, n in cells))
    from ..checks.requirements import tag
    for req in (out["requirement"], out.get("layer_requirement")):
        if req is None:
            continue
        lines.append(f"requirement [{req['status']}]: {req['statement']}")
        for c in req["checks"]:
            lines.append(f"  [{tag(c)}] {c['statement']}: {c['detail']}" + (f" ({c['needs']})" if c.get("needs") else ""))
    if out.get("layer_goals"):
        lines.append("goals (the tail-layer model within a quarter of the tail-free gap; a miss fails nothing):")
        lines += [f"  [{tag(c)}] {c['statement']}: {c['detail']}" for c in out["layer_goals"]]
    cost = out["cost"]
    total = f" ({cost['wall_total']:.1f} s with the metrics)" if cost.get("wall_total") is not None else ""
    lines.append(f"wall {cost['wall']:.1f} s{total}; CPU of the runs {cost['cpu_runs']:.1f} s ({cost['cached']} cached); per N: "
                 + ", ".join(f"{n}: {d['cpu']:.1f} s / {d['runs']} runs" for n, d in cost["per_N"].items()))
    return "\n".join(lines)


def _sg(v, fmt="+.3g") -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:{fmt}}"


def _layer_line(d: dict, c: float, pc: dict) -> str:
    """The tail-layer and the resolved continuum at c_lat: s0 at the horizon and stall, and the
    N -> infinity limit's gaps to them and to the tail-free continuum (s0 over the travel; stall in s)."""
    g, i = d["gaps"], d["c_lats"].index(c)
    get = lambda k: (g.get(k) or [None] * (i + 1))[i]
    out = []
    for key, label in (("layer", "tail-layer"), ("resolved", "resolved")):
        ref = pc.get(key)
        if ref is None:
            continue
        out.append(f"      {label} continuum: s0(end) {ref['s0_end']:.5g} m, stall {_sg(ref['stall_time'], '.4g')} s;"
                   f" limit's gap at the horizon {_sg(get('end_gap_' + key))} (tail-free {_sg(get('end_gap_free'))});"
                   f" stall gap {_sg(get('stall_gap_' + key))} s (tail-free {_sg(get('stall_gap_free'))} s)")
    return "\n".join(out) or "      tail-layer continuum: -"


def cmd_limits(args):
    from ..cli import common as cli
    from ..cases.registry import get_case
    from ..figures.limits import plot_limits
    from ..studies.limits import run_limits
    for name in args.case:
        if get_case(name).kind != "free-path":
            raise cli.UsageError(f"case {name!r} is a channel case; the double limit is for free-path cases")
    if any(n < 2 for n in args.links):
        raise cli.UsageError(f"--links: every N must be at least 2, got {' '.join(map(str, args.links))}")
    if any(not (math.isfinite(c) and c > 0) for c in args.c_lat):
        raise cli.UsageError("--c-lat: every value must be a finite drag > 0 N s/m^2")
    if args.t_end is not None and not (math.isfinite(args.t_end) and args.t_end > 0):
        raise cli.UsageError(f"--t-end {args.t_end:g}: must be a finite time > 0 s")
    cli._check_outputs(args, "out", "plot", "plot_layer")
    from ..studies.limits import limit_specs
    cli._check_specs([s for name in args.case for s in
                      limit_specs(name, sorted(set(args.links)), args.c_lat, args.layout, args.t_end,
                                  prune=not args.every_n)])
    out = run_limits(tuple(args.case), tuple(sorted(set(args.links))), tuple(sorted(set(args.c_lat))),
                     tuple(args.layout), jobs=args.jobs, cache=cli._cache(args), scheduler=args.scheduler,
                     t_end=args.t_end, progress=True, prune=not args.every_n)
    print(format_limits(out))
    if args.out:
        cli._write_json(args.out, out)
    if args.plot:
        cli._draw(args.plot, lambda p: plot_limits(out, p))
    if args.plot_layer:
        from ..figures.tail_layer import plot_tail_layer
        cli._draw(args.plot_layer, lambda p: plot_tail_layer(out, p))
    return 0


def add_command(subparsers):
    from ..studies.limits import C_LATS, DT_FLOOR_CASES, DT_MIN, HORIZONS, LAYOUTS, LINKS, RESOLVED
    c = subparsers.add_parser("limits", help="the free-path chains' double limit: N -> inf at each c_lat, then c_lat",
                              description="Runs the MuJoCo drag chain of each free-path CASE over N x c_lat for each "
                              "layout; at each c_lat the N -> infinity limit of s0 (orders over the finest three N, "
                              "Richardson where asymptotic), the stall time, and that limit against the paper's and "
                              "the tail-free continuum over the tail-layer width l/L, l = (EJ/(c_lat V))^(1/3), and beside them, per c_lat, "
                              "the tail-layer continuum (tail='layer', first order in l) and the resolved free-end "
                              "rod (docs/tail-layer.md). "
                              "Horizons: " + ", ".join(f"{k} {v:g} s" for k, v in HORIZONS.items()) + " (a "
                              "stalling chain stops at its stall). Time step: the engine's default (on "
                              + ", ".join(DT_FLOOR_CASES) + f" no finer than {DT_MIN:g} s, where a probe showed "
                              "that finer steps change nothing measurable). The finest N (of four or more) runs at a c_lat only where the "
                              f"second-finest leaves the tail layer unresolved (ds/l > {RESOLVED:g}); --every-n "
                              "runs it everywhere.")
    c.add_argument("case", nargs="+", help="free-path case(s), e.g. serpentine serpentine-bend")
    c.add_argument("--links", type=int, nargs="+", default=list(LINKS), help="N (default %(default)s)")
    c.add_argument("--c-lat", type=float, nargs="+", dest="c_lat", default=list(C_LATS),
                   help="lateral drags c_lat [N s/m^2] (default %(default)s)")
    c.add_argument("--layout", nargs="+", default=list(LAYOUTS), choices=("uniform", "end-corrected", "tiled"),
                   help="chain layouts (default %(default)s)")
    c.add_argument("--every-n", action="store_true", dest="every_n",
                   help="run every N at every c_lat (default: the finest N only where it is needed, above)")
    c.add_argument("--t-end", type=float, dest="t_end", help="horizon [s] (default: the case's, above)")
    c.add_argument("--jobs", type=int, default=1, help="local processes (default 1)")
    c.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster at ADDRESS")
    c.add_argument("--connect-timeout", type=float, dest="connect_timeout", default=None,
                   metavar="S", help="seconds to wait for the --scheduler to answer (default 10)")
    c.add_argument("--cache", metavar="DIR", help="run cache directory (default $ACTIVEROD_CACHE, else the user cache directory: ~/.cache/activerod; `activerod cache info` says where)")
    c.add_argument("--no-cache", action="store_true", dest="no_cache", help="do not read or write the cache")
    c.add_argument("--out", metavar="FILE.json", help="write the study as JSON")
    c.add_argument("--plot", metavar="FILE.png", help="draw the limits against l/L")
    c.add_argument("--plot-layer", metavar="FILE.png", dest="plot_layer",
                   help="draw the limits' gaps to the tail-free, tail-layer and resolved continua against l/L")
    c.set_defaults(func=cmd_limits)
    return c
