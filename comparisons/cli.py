"""The `activerod` command line.

  activerod cases                         the validation cases and their requirement lines
  activerod continuum CASE                solve the continuum model of a case (JSON, figure)
  activerod simulate CASE --engine E      run one chain simulation (JSON, figure)
  activerod converge CASE --engine E      a convergence study over N (JSON, log-log figure)
  activerod validate [--quick]            every study, checked, with an HTML report
  activerod regress [--update]            check (or rewrite) the quick-tier regression baselines
  activerod sweep CASE --engine E --grid  a parameter grid, one table

Exit status: 0 success, 1 a requirement or run failed, 2 usage or parameter error.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path


EPILOG = "Units are SI throughout. Run `activerod cases` for the case names."

# commands that live in their own modules: each module has add_command(subparsers), which adds
# its subparser and sets func (and, optionally, a module-level docstring line for --help)
COMMAND_MODULES = ()


class UsageError(Exception):
    pass


def _parse_sets(items) -> dict:
    out = {}
    for it in items or ():
        if "=" not in it:
            raise UsageError(f"--set expects NAME=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            out[k.strip()] = v.strip()
    return out


def _write_json(path, data):
    from .study import jsonable
    p = Path(path)
    if p.parent and not p.parent.exists():
        p.parent.mkdir(parents=True, exist_ok=True)
    with open(p, "w") as fh:
        json.dump(jsonable(data), fh, indent=1)
    print(f"wrote {p}", file=sys.stderr)


# ---- cases -----------------------------------------------------------------------------------------
def cmd_cases(args):
    from .cases import CASES
    rows = []
    for c in CASES.values():
        rows.append({"name": c.name, "kind": c.kind, "title": c.title, "figure": c.figure,
                     "requirement": c.requirement,
                     "studies": [{"engine": s.engine, "requirement": s.requirement, "finding": s.finding,
                                  "links": dict(s.links), "layouts": list(s.layouts)} for s in c.studies]})
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    for r in rows:
        print(f"{r['name']}  [{r['kind']}, {r['figure']}]")
        print(f"    {r['requirement']}")
        for s in r["studies"]:
            tag = "finding" if s["finding"] else s["engine"]
            print(f"    [{tag}] {s['requirement']}")
    return 0


# ---- continuum -------------------------------------------------------------------------------------
def cmd_continuum(args):
    from .cases import get_case
    from . import plots
    case = get_case(args.case)
    overrides = _parse_sets(args.set)
    if args.tail:
        overrides["tail"] = args.tail
    if args.perturb is not None:
        overrides["perturb"] = args.perturb
    from .continuum_output import continuum_output
    out, sol, fields = continuum_output(case, overrides, args.times, n_panels=args.panels)
    if args.out:
        _write_json(args.out, out)
    if args.plot:
        problem = case.problem(overrides)
        plots.plot_snapshots(fields, f"{case.name}: {case.title} (continuum)", args.plot,
                             problem.rod.L, channel_xy_fn=plots.channel_walls(problem))
        print(f"wrote {args.plot}", file=sys.stderr)
    res = out["residuals"]
    print(f"{case.name}: {sol.status} ({sol.message}); solve {out['wall_time']:.3f} s")
    for k, v in res.items():
        print(f"  {k}: {v:.3e}" if isinstance(v, float) else f"  {k}: {v}")
    if not args.out and not args.plot:
        print("(use --out FILE.json for the data, --plot FILE.png for the figure)")
    return 0 if sol.status in ("completed", "target") else 1


# ---- simulate --------------------------------------------------------------------------------------
def _engine_options(args, case):
    opts = {}
    if getattr(args, "channel", None):
        opts["channel"] = args.channel
    if getattr(args, "friction", None):
        opts["friction"] = args.friction
    if getattr(args, "c_lat", None) is not None:
        opts["c_lat"] = args.c_lat
    return opts


def _engine(args, case):
    """The engine named by --engine (default: the one of the case's kind), checked against the case."""
    from ..multibody.engine import default_engine, get_engine
    eng = get_engine(args.engine or default_engine(case.kind))
    if case.kind not in eng.kinds:
        raise UsageError(f"engine {eng.name!r} does not run {case.kind} cases (it runs: {', '.join(eng.kinds)})")
    return eng


def cmd_simulate(args):
    from ..multibody.record import Trajectory
    from . import plots
    from .cases import get_case
    from .study import make_spec, reference, run_metrics, simulate_spec
    case = get_case(args.case)
    eng = _engine(args, case)
    engine = eng.name
    args.layout = args.layout or eng.default_layout
    overrides = _parse_sets(args.set)
    spec = make_spec(case, engine, args.links, args.layout, "full", args.dt, overrides,
                     _engine_options(args, case), args.t_end)
    t0 = time.perf_counter()
    try:
        traj = simulate_spec(spec, progress=True)
        result = {"status": traj.status, "message": traj.message, "trajectory": traj.to_dict()}
    except Exception as exc:
        from ..continuum.rod import ParameterError
        if isinstance(exc, ParameterError):
            raise
        partial = getattr(exc, "partial", None)
        print(f"activerod: simulation failed: {exc}", file=sys.stderr)
        result = {"status": "failed", "message": str(exc),
                  "trajectory": partial.to_dict() if partial is not None else None}
    result["wall"] = time.perf_counter() - t0
    metrics = run_metrics(case, spec, result) if result["trajectory"] else {}
    doc = dict(result["trajectory"] or {})
    doc.update({"case": case.name, "engine": engine, "links": args.links, "layout": args.layout,
                "status": result["status"], "message": result["message"], "metrics": metrics,
                "wall_time": result["wall"]})
    doc.setdefault("params", {})
    doc["case_params"] = spec["params"]
    doc["options"] = spec["options"]
    if "channel" in spec["options"]:
        doc["channel"] = spec["options"]["channel"]
    if args.out:
        _write_json(args.out, doc)
    if args.plot and result["trajectory"]:
        traj = Trajectory.from_dict(result["trajectory"])
        ref = reference(case, overrides, spec["t_end"])
        fl = [ref.fields(min(s.t, ref.t_final)) for s in traj.snapshots]
        pr = case.problem(overrides)
        plots.plot_snapshots(fl, f"{case.name}: continuum (shaded, red) and {engine} chain N = {args.links} "
                             f"(blue)", args.plot, pr.rod.L, channel_xy_fn=plots.channel_walls(pr),
                             chain_snaps=traj.snapshots, chain_label=f"chain N={args.links}")
        print(f"wrote {args.plot}", file=sys.stderr)
    print(f"{case.name} [{engine}, N={args.links}, {args.layout}]: {result['status']} "
          f"{('- ' + result['message']) if result['message'] else ''} ({result['wall']:.1f} s)")
    for k, v in metrics.items():
        if isinstance(v, float) and k not in ("wall", "cpu"):
            print(f"  {k}: {v:.4g}")
    return 0 if result["status"] == "completed" else 1


# ---- converge --------------------------------------------------------------------------------------
def print_summary(summary, file=sys.stdout):
    """One table per layout: a row per metric, a column per N, then the fitted order and local orders."""
    print(f"{summary['case']} [{summary['engine']}, {summary['tier']}, horizon {summary['horizon']:.3g} s]",
          file=file)
    print(f"  requirement: {summary['requirement']}", file=file)
    fmt = lambda v: "nan" if v is None or not math.isfinite(v) else f"{v:.4g}"
    for lay, d in summary["layouts"].items():
        N = d["links"]
        print(f"  layout {lay}:", file=file)
        print("    " + "metric".ljust(30) + "".join(f"N={n}".rjust(11) for n in N) + "      order  local orders",
              file=file)
        for name, e in d["errors"].items():
            o = d["order"].get(name, {})
            order = fmt(o.get("order")) if o else "-"
            local = ", ".join(fmt(x) for x in o.get("local", [])) if o else ""
            print("    " + name[:30].ljust(30) + "".join(fmt(v).rjust(11) for v in e) + order.rjust(11) +
                  "  " + local, file=file)
        print("    " + "status".ljust(30) + "".join(st.rjust(11) for st in d["status"]), file=file)
        for name, fl in d.get("floor", {}).items():
            if name in ("s0", "exit_speed", "force_weak", "head_path") or fl["at_floor"]:
                sens = (f"; change at 10 c_lat: {fl['c_lat_sensitivity']:.2g}" if "c_lat_sensitivity" in fl else "")
                print(f"    time-step floor of {name}: {fl['value']:.2g} (change at dt/2){sens}"
                      + ("  <- the finest N is AT this floor" if fl["at_floor"] else ""), file=file)
        for q, r in d["richardson"].items():
            if r and r.get("limit") is not None:
                print(f"    Richardson {q}: limit {r['limit']:.6g} (order {r['order']:.2f}, N = {r['from']})", file=file)
        for n, msg, st in zip(N, d["messages"], d["status"]):
            if msg and st != "completed":
                print(f"    N={n}: {msg}", file=file)
    for c in summary["checks"]:
        tag = ("GOAL " + ("MET" if c["passed"] else "MISSED")) if c.get("goal") else \
            (("FINDING " if c.get("finding") else "") + ("PASS" if c["passed"] else "FAIL"))
        print(f"  [{tag}] {c['text']} ({c['layout']}): {c['detail']}", file=file)


def cmd_converge(args):
    from .cache import RunCache
    from .cases import get_case
    from .executors import make_executor
    from .study import run_study
    from . import plots
    case = get_case(args.case)
    engine = _engine(args, case).name
    overrides = _parse_sets(args.set)
    ex = make_executor(args.jobs, args.scheduler)
    try:
        summary = run_study(case, engine, tier=args.tier, links=args.links, layouts=args.layout, dt=args.dt,
                            overrides=overrides, options=_engine_options(args, case), t_end=args.t_end,
                            cache=RunCache(args.cache, disabled=args.no_cache), executor=ex, progress=True,
                            floors=not args.no_floors)
    finally:
        ex.close()
    print_summary(summary)
    if args.out:
        _write_json(args.out, summary)
    if args.plot:
        plots.plot_convergence(summary, args.plot)
        print(f"wrote {args.plot}", file=sys.stderr)
    failed = any(d["failed"] for d in summary["layouts"].values())
    return 0 if summary["passed"] and not failed else 1


# ---- sweep -----------------------------------------------------------------------------------------
def cmd_sweep(args):
    import itertools
    from .cache import RunCache
    from .cases import get_case
    from .executors import make_executor
    from .study import make_spec, run_metrics, run_specs
    case = get_case(args.case)
    eng = _engine(args, case)
    engine = eng.name
    args.layout = args.layout or eng.default_layout
    grid = {}
    for g in args.grid:
        if "=" not in g:
            raise UsageError(f"--grid expects NAME=v1,v2,..., got {g!r}")
        k, vs = g.split("=", 1)
        grid[k] = [v for v in vs.split(",") if v]
    names = list(grid)
    specs, rows = [], []
    engine_keys = {"c_lat", "dt", "links", "layout", "channel", "friction"}
    for combo in itertools.product(*[grid[n] for n in names]):
        ov, opts = {}, _engine_options(args, case)
        N, dt, layout = args.links, args.dt, args.layout
        for k, v in zip(names, combo):
            if k == "links":
                N = int(v)
            elif k == "dt":
                dt = float(v)
            elif k == "layout":
                layout = v
            elif k in engine_keys:
                opts[k] = float(v) if k == "c_lat" else v
            else:
                ov.update(_parse_sets([f"{k}={v}"]))
        case.resolved(ov)
        specs.append(make_spec(case, engine, N, layout, args.tier, dt, ov, opts, args.t_end))
        rows.append(dict(zip(names, combo)))
    ex = make_executor(args.jobs, args.scheduler)
    try:
        results = run_specs(specs, RunCache(args.cache, disabled=args.no_cache), ex, progress=True, desc="sweep")
    finally:
        ex.close()
    table = []
    for row, spec, res in zip(rows, specs, results):
        m = run_metrics(case, spec, res)
        table.append({**row, **{k: v for k, v in m.items() if k not in ("message",)}, "message": m["message"]})
    cols = list(dict.fromkeys(k for r in table for k in r if k != "message"))
    print("\t".join(cols))
    for r in table:
        print("\t".join(f"{r.get(c):.4g}" if isinstance(r.get(c), float) else str(r.get(c)) for c in cols))
    if args.out:
        if args.out.endswith(".csv"):
            import csv
            with open(args.out, "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=cols + ["message"])
                w.writeheader()
                for r in table:
                    w.writerow(r)
            print(f"wrote {args.out}", file=sys.stderr)
        else:
            _write_json(args.out, {"case": case.name, "engine": engine, "grid": grid, "rows": table})
    return 0 if all(r["status"] != "failed" for r in table) else 1


# ---- validate / regress ----------------------------------------------------------------------------
def cmd_validate(args):
    from .report import validate
    return validate(quick=args.quick, out=args.out, jobs=args.jobs, cases=args.cases, engines=args.engines,
                    scheduler=args.scheduler, cache_dir=args.cache, no_cache=args.no_cache)


def cmd_regress(args):
    from .regression import check_baselines, update_baselines
    if args.update:
        return update_baselines(jobs=args.jobs, cache_dir=args.cache, path=args.baseline)
    return check_baselines(jobs=args.jobs, cache_dir=args.cache, path=args.baseline)


# ---- parser ----------------------------------------------------------------------------------------
def _positive_int(v):
    try:
        n = int(v)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {v!r}")
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return n


def _positive_float(v):
    try:
        x = float(v)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {v!r}")
    if not (x > 0 and math.isfinite(x)):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {v}")
    return x


def build_parser():
    p = argparse.ArgumentParser(prog="activerod", description=__doc__.split("\n\n")[0] +
                                " Validates the continuum theory of snake-like locomotion (Cicconofri & "
                                "DeSimone 2015) against N-link chains in pymunk and MuJoCo.",
                                epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    c = sub.add_parser("cases", help="list the validation cases and their requirements")
    c.add_argument("--json", action="store_true", help="machine-readable list")
    c.set_defaults(func=cmd_cases)

    def add_case(sp):
        sp.add_argument("case", help="case name (see `activerod cases`)")
        sp.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help="override a case parameter (repeatable), e.g. --set EJ=1e-4")

    c = sub.add_parser("continuum", help="solve a case's continuum model",
                       description="Solve the case's continuum direct problem with its alpha(s,t): the channel "
                       "ODE (s0channel) or the free-path equation (s0snake). Writes s0(t), the fields N, H, f, "
                       "theta, x, y at the snapshot times and residuals against the corrected closed forms.")
    add_case(c)
    c.add_argument("--out", metavar="FILE.json", help="write the solution as JSON")
    c.add_argument("--times", type=float, nargs="+", metavar="T", help="snapshot times [s] (default: the case's)")
    c.add_argument("--plot", metavar="FILE.png", help="draw the snapshots as the paper's figures")
    c.add_argument("--panels", type=_positive_int, default=400, help="grid panels along the body (default 400)")
    c.add_argument("--tail", choices=("paper", "free"), help="free-path cases: keep (paper) or delete (free) "
                   "the tail term of the driving force")
    c.add_argument("--perturb", type=float, metavar="REL", help="free-path cases: scale s0'(0) by 1 + REL")
    c.set_defaults(func=cmd_continuum)

    def add_engine(sp, links_many=False):
        from ..multibody.engine import engine_names
        sp.add_argument("--engine", choices=engine_names(),
                        help="pymunk (channel cases) or mujoco (free-path cases); default by case kind")
        if links_many:
            sp.add_argument("--links", type=_positive_int, nargs="+", metavar="N", help="numbers of links")
            sp.add_argument("--layout", nargs="+", choices=("uniform", "end-corrected", "tiled"),
                            help="chain layouts (default: the study's)")
        else:
            sp.add_argument("--links", type=_positive_int, required=True, metavar="N", help="number of links")
            sp.add_argument("--layout", choices=("uniform", "end-corrected", "tiled"),
                            help="chain layout: uniform (first order), end-corrected or tiled (second order); "
                                 "default: the engine's")
        sp.add_argument("--channel", choices=("groove", "walls"), help="pymunk channel model (default groove)")
        sp.add_argument("--friction", choices=("drag", "contact"), help="mujoco friction model (default drag)")
        sp.add_argument("--c-lat", type=_positive_float, dest="c_lat", metavar="C",
                        help="mujoco lateral drag per unit length [N s/m^2]")
        sp.add_argument("--dt", type=_positive_float, metavar="DT", help="time step [s] (default: stable step)")
        sp.add_argument("--t-end", type=_positive_float, dest="t_end", metavar="T", help="horizon [s]")
        sp.add_argument("--out", metavar="FILE.json", help="write the result as JSON")
        sp.add_argument("--plot", metavar="FILE.png", help="write a figure")

    c = sub.add_parser("simulate", help="run one chain simulation of a case",
                       description="Run the N-link chain of a case and compare it with the continuum.")
    add_case(c)
    add_engine(c)
    c.set_defaults(func=cmd_simulate)

    def add_study(sp):
        sp.add_argument("--tier", choices=("quick", "full"), default="full",
                        help="quick: small N, short horizons; full: the study's N (default)")
        sp.add_argument("--jobs", type=_positive_int, default=1, help="parallel runs on local cores")
        sp.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster at ADDRESS")
        sp.add_argument("--cache", metavar="DIR", help="run cache directory (default .activerod-cache)")
        sp.add_argument("--no-cache", action="store_true", help="do not read or write the run cache")

    c = sub.add_parser("converge", help="convergence study over N",
                       description="Run the chain at several N, report errors against the continuum, observed "
                       "orders (least squares over the asymptotic points), Richardson limits and floors.")
    add_case(c)
    add_engine(c, links_many=True)
    add_study(c)
    c.add_argument("--no-floors", action="store_true",
                   help="skip the floor probes (the finest N again at dt/2, and at 10 c_lat for MuJoCo)")
    c.set_defaults(func=cmd_converge)

    c = sub.add_parser("sweep", help="a parameter grid, one table",
                       description="Runs every combination of --grid values (case parameters such as EJ or "
                       "zeta, or links, dt, c_lat, layout) and writes one table (CSV or JSON by extension).")
    add_case(c)
    add_engine(c)
    c.add_argument("--grid", action="append", required=True, metavar="NAME=v1,v2",
                   help="values of one parameter (repeatable)")
    add_study(c)
    c.set_defaults(func=cmd_sweep)

    c = sub.add_parser("validate", help="run every study and write the validation report",
                       description="Runs the registry's studies (quick tier with --quick), checks every "
                       "requirement and writes DIR/report.html, DIR/metrics.json and DIR/*.png.")
    c.add_argument("--quick", action="store_true", help="small N and short horizons (about 2 minutes)")
    c.add_argument("--out", default="report", metavar="DIR", help="output directory (default ./report)")
    c.add_argument("--cases", nargs="+", metavar="CASE", help="only these cases")
    c.add_argument("--engines", nargs="+", help="only these engines ('continuum' for the continuum checks)")
    c.add_argument("--jobs", type=_positive_int, default=2, help="parallel runs (default 2)")
    c.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster at ADDRESS")
    c.add_argument("--cache", metavar="DIR", help="run cache directory (default .activerod-cache)")
    c.add_argument("--no-cache", action="store_true", help="do not read or write the run cache")
    c.set_defaults(func=cmd_validate)

    c = sub.add_parser("regress", help="check the quick-tier regression baselines",
                       description="Recomputes the quick-tier metrics and compares them with the stored "
                       "baselines within their tolerances; --update rewrites the baselines and prints what "
                       "changed.")
    c.add_argument("--update", action="store_true", help="rewrite the baselines")
    c.add_argument("--baseline", metavar="FILE.json",
                   help="baseline file (default: comparisons/baselines/quick.json of the installed package; "
                        "give the source tree's file with --update)")
    c.add_argument("--jobs", type=_positive_int, default=1, help="parallel runs")
    c.add_argument("--cache", metavar="DIR", help="run cache directory (default .activerod-cache)")
    c.set_defaults(func=cmd_regress)
    import importlib
    for mod in COMMAND_MODULES:
        importlib.import_module(f".{mod}", __package__).add_command(sub)
    return p


def main(argv=None) -> int:
    from ..continuum.rod import ParameterError
    from .cases import UnknownCaseError
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (UsageError, UnknownCaseError, ParameterError) as exc:
        print(f"activerod: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("activerod: interrupted (finished runs are cached; run again to resume)", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
