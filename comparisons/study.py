"""Convergence studies: run a case's chain model at growing N, measure it against the continuum.

A run is a plain dict (its specification), so runs are independent and serialisable: they go to a
local process pool or to a Dask cluster, and their results are cached on disk (comparisons.cache).
A run that fails (NaN, drift, engine error) is recorded with its message and the study carries on.
"""
from __future__ import annotations

import math
import sys
import time
import traceback
from functools import lru_cache

import numpy as np

from . import metrics as M
from .cache import RunCache, run_key, versions
from .executors import SerialExecutor, make_executor  # noqa: F401 (re-exported)
from .cases import Case, get_case
from .convergence import observed_order, richardson
from .reference import solve_continuum

RECORD_POINTS = 1000   # time-series samples kept per run
DETERMINISTIC_FAILURES = ("SimulationError", "ParameterError", "SolverError")
# metrics also computed against a study's extra continuum references (suffix _label)
REFERENCE_METRICS = ("s0", "head_path", "shape", "force_weak", "force_window", "force_strong")


# ---- one run ----------------------------------------------------------------------------------
def make_spec(case: Case, engine: str, N: int, layout: str, tier: str = "quick", dt=None,
              overrides=None, options=None, t_end=None) -> dict:
    study = case.study(engine, default=True)
    horizon = t_end if t_end is not None else study.horizon.get(tier)
    params = case.resolved(overrides)
    horizon = float(horizon if horizon is not None else params["t_end"])
    opts = dict(study.options)
    opts.update(options or {})
    return {"case": case.name, "overrides": dict(overrides or {}), "params": params, "engine": engine,
            "links": int(N), "layout": layout, "dt": dt, "t_end": horizon,
            "snapshots": _snapshots(case, overrides, horizon), "options": opts}


def _snapshots(case, overrides, horizon):
    """The case's snapshot times within the horizon; when none after t = 0 is within it (a short
    quick-tier run), the horizon too, so that forces are compared after the start-up."""
    times = list(case.snapshot_times(overrides, horizon))
    if not any(t > 0 for t in times):
        times.append(horizon)
    return times


def settings_of(spec: dict, progress: bool = False):
    """The engine, its RunSettings and Options for a spec (ParameterError on bad values)."""
    from ..multibody.engine import RunSettings, get_engine
    eng = get_engine(spec["engine"])
    settings = RunSettings(N=spec["links"], layout=spec["layout"], dt=spec["dt"], t_end=spec["t_end"],
                           snapshot_times=tuple(spec["snapshots"]), progress=progress)
    return eng, settings, eng.options(spec["options"])


def check_spec(spec: dict) -> None:
    """Refuse, before any run, a spec its engine cannot run (ParameterError): unknown options, a
    problem kind the engine does not run, a time step beyond its stability limit."""
    case = get_case(spec["case"])
    eng, settings, options = settings_of(spec)
    eng.check(case.problem(spec["overrides"], t_end=spec["t_end"]), settings, options)


def simulate_spec(spec: dict, progress: bool = False):
    """Run the engine a spec names on the case's problem; returns its Trajectory (may raise)."""
    case = get_case(spec["case"])
    problem = case.problem(spec["overrides"], t_end=spec["t_end"])
    eng, settings, options = settings_of(spec, progress)
    return eng.run(problem, settings, options)


def _thin(d: dict) -> dict:
    """Keep at most RECORD_POINTS samples of the time series (snapshots are kept whole)."""
    n = len(d.get("time") or [])
    if n > RECORD_POINTS:
        idx = M.subsample(np.arange(n), RECORD_POINTS)
        for k in ("time", "s0", "s0_dot", "slip"):
            if d.get(k) is not None:
                d[k] = np.asarray(d[k])[idx].tolist()
        if d.get("head") is not None:
            d["head"] = {c: np.asarray(d["head"][c])[idx].tolist() for c in ("x", "y")}
    return d


def execute_run(spec: dict, progress: bool = False) -> dict:
    """Run one simulation; never raises: failures come back as status 'failed' with the message."""
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    try:
        traj = simulate_spec(spec, progress)
        out = {"status": traj.status, "message": traj.message, "trajectory": _thin(traj.to_dict())}
    except Exception as exc:  # recorded, the study carries on
        partial = getattr(exc, "partial", None)
        out = {"status": "failed", "message": f"{type(exc).__name__}: {exc}", "error_type": type(exc).__name__,
               "trajectory": _thin(partial.to_dict()) if partial is not None else None,
               "traceback": traceback.format_exc(limit=4)}
    out["wall"] = time.perf_counter() - t0
    out["cpu"] = time.process_time() - cpu0
    out["spec"] = spec
    return out


def _progress(total, desc, enabled):
    if not enabled:
        return None
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="run", file=sys.stderr, disable=not sys.stderr.isatty())


def run_specs(specs: list, cache: RunCache, executor=None, progress: bool = False, desc="runs") -> list:
    """Results for specs in order, from the cache where possible; new results are cached at once."""
    results = [None] * len(specs)
    todo = []
    for i, spec in enumerate(specs):
        hit = cache.get(run_key(spec))
        if hit is not None:
            hit["cached"] = True
            results[i] = hit
        else:
            todo.append(i)
    bar = _progress(len(specs), desc, progress)
    if bar is not None:
        bar.update(len(specs) - len(todo))
    executor = executor or SerialExecutor()
    index = {id(specs[i]): i for i in todo}
    for spec, res in executor.map_unordered(execute_run, [specs[i] for i in todo]):
        i = index[id(spec)] if id(spec) in index else specs.index(spec)
        res["cached"] = False
        # a simulation's own failure is deterministic and worth keeping; other errors are retried
        if res["status"] != "failed" or res.get("error_type") in DETERMINISTIC_FAILURES:
            cache.put(run_key(specs[i]), res)
        results[i] = res
        if bar is not None:
            bar.set_postfix_str(f"{spec['case']} {spec['layout']} N={spec['links']}")
            bar.update(1)
    if bar is not None:
        bar.close()
    return results


# ---- the continuum reference ---------------------------------------------------------------------
@lru_cache(maxsize=64)
def _reference_cached(case_name: str, overrides_items: tuple, t_end: float):
    case = get_case(case_name)
    return solve_continuum(case.problem(dict(overrides_items), t_end=t_end))


def reference(case: Case, overrides: dict | None, t_end: float):
    return _reference_cached(case.name, tuple(sorted((overrides or {}).items())), float(t_end))


# ---- metrics of one run ---------------------------------------------------------------------------
def run_metrics(case: Case, spec: dict, result: dict) -> dict:
    """Every metric the case's study names, for one finished run (NaN where not computable)."""
    from ..multibody.chain import build_chain
    from ..multibody.record import Trajectory

    study = case.study(spec["engine"], default=True)
    out = {"status": result["status"], "message": result["message"], "wall": result.get("wall"),
           "cpu": result.get("cpu"), "cached": result.get("cached", False)}
    if result.get("trajectory") is None:
        return out
    traj = Trajectory.from_dict(result["trajectory"])
    from ..multibody.engine import get_engine
    diag = get_engine(spec["engine"]).diagnostics(traj)
    out["dt"] = traj.dt
    out["t_last"] = float(traj.time[-1]) if len(traj.time) else float("nan")
    if len(traj.time) < 2:
        return out
    problem = case.problem(spec["overrides"], t_end=spec["t_end"])
    rod = problem.rod
    chain = build_chain(rod, spec["links"], spec["layout"])
    ref = reference(case, spec["overrides"], spec["t_end"])
    p = spec["params"]
    snaps = list(traj.snapshots)
    force_snaps = [s for s in snaps if s.t > 0] or snaps
    fields = {s.t: ref.fields(min(s.t, ref.t_final)) for s in snaps}

    def safe(fn):
        try:
            return float(fn())
        except Exception as exc:  # a metric that cannot be computed is NaN, with the reason kept
            out.setdefault("metric_errors", {})[fn.__name__ if hasattr(fn, "__name__") else "metric"] = str(exc)
            return float("nan")

    refs = {"": ref}
    for label, ov in study.continuum.items():
        ov2 = dict(spec["overrides"])
        ov2.update(ov)
        refs["_" + label] = reference(case, ov2, spec["t_end"])
    for suffix, r in refs.items():
        if suffix:
            out[f"ref{suffix}_status"] = r.status
            out[f"ref{suffix}_t_final"] = r.t_final
        flds = fields if not suffix else {s.t: r.fields(min(s.t, r.t_final)) for s in snaps}
        for name in study.metrics:
            if suffix and name not in REFERENCE_METRICS:
                continue
            key = name + suffix
            if name == "s0":
                out[key] = safe(lambda: M.s0_error(traj, r))
            elif name == "head_path" and traj.head is not None:
                def head(r=r):
                    cp = r.created_path
                    xi = np.linspace(cp.xi_min, cp.xi_max, 4000)
                    return M.head_path_error(traj.head, cp.point(xi), rod.L)
                out[key] = safe(head)
            elif name == "shape":
                out[key] = safe(lambda: M.shape_error(snaps, flds, chain.node_s, rod.L))
            elif name == "force_weak":
                out[key] = safe(lambda: max(M.force_weak_error(s, chain.link_lengths, flds[s.t], rod.L)
                                            for s in force_snaps))
                out["force_weak_no_end_loads" + suffix] = safe(lambda: max(
                    M.force_weak_error(s, chain.link_lengths, flds[s.t], rod.L, with_end_loads=False)
                    for s in force_snaps))
            elif name == "force_window":
                out[key] = safe(lambda: max(M.force_window_error(s, chain.link_lengths, flds[s.t], rod.L)
                                            for s in force_snaps))
            elif name == "force_strong":
                out[key] = safe(lambda: max(M.force_strong_error(s, flds[s.t]) for s in force_snaps))
            elif name == "zigzag":
                out[key] = safe(lambda: max(M.zigzag(s, flds[s.t]) for s in force_snaps))
    for name in study.metrics:
        if name == "s0":
            out["q_s0_end"] = float(traj.s0[-1])
        elif name == "exit_speed":
            v_ref = ref.state(ref.t_final)[1]
            out["q_exit_speed"] = safe(lambda: M.exit_speed(traj, p["xi2"]))
            out["exit_speed"] = abs(out["q_exit_speed"] - v_ref) / abs(v_ref)
            out["v_ref"] = v_ref
        elif name == "energy_balance":
            out["energy_balance"] = diag.energy_balance
        elif name == "stall_time":
            st = M.stall_time(traj)
            out["stalled"] = st is not None
            out["stall_time"] = float("nan") if st is None else st
            slow = diag.stall_time
            if st is not None and slow is not None:
                # with regularised friction a stuck chain creeps: s0' first falls below the
                # regularisation speed, then reaches 0 later; the first instant is the stall
                out["stall_time"] = float(slow)
            for suffix, r in refs.items():
                if r.status == "stalled":
                    out[f"ref{suffix}_stall_time"] = r.t_final
    return out


# ---- a study ------------------------------------------------------------------------------------
def study_specs(case: Case, engine: str, tier: str = "quick", links=None, layouts=None, dt=None,
                overrides=None, options=None, t_end=None) -> list:
    study = case.study(engine)
    links = tuple(links or study.links[tier])
    layouts = tuple(layouts or study.layouts)
    return [make_spec(case, engine, N, lay, tier, dt, overrides, options, t_end)
            for lay in layouts for N in links]


def _nan_to_none(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def summarise(case: Case, engine: str, tier: str, specs: list, results: list, probes=None) -> dict:
    """Errors per layout and N, observed orders, Richardson limits, floors and the checks.

    probes: [(kind, layout, spec, result)] of the floor probes (see floor_probe_specs)."""
    study = case.study(engine, default=True)
    by_layout: dict[str, dict] = {}
    for spec, res in zip(specs, results):
        m = run_metrics(case, spec, res)
        d = by_layout.setdefault(spec["layout"], {"links": [], "runs": []})
        d["links"].append(spec["links"])
        d["runs"].append(m)
    metric_names = list(study.metrics)
    extra = ["force_weak_no_end_loads"]
    for label in study.continuum:
        extra += [f"{m}_{label}" for m in study.metrics if m in REFERENCE_METRICS]
        extra += [f"force_weak_no_end_loads_{label}", f"ref_{label}_stall_time"]
    floors = {}
    for kind, lay, spec, res in probes or ():
        m = run_metrics(case, spec, res)
        floors.setdefault(lay, {})[kind] = {"links": spec["links"], "dt": m.get("dt"),
                                            "options": spec["options"], "status": m["status"], "metrics": m}
    for lay, d in by_layout.items():
        N = d["links"]
        d["errors"] = {}
        for name in metric_names + extra:
            vals = [r.get(name) for r in d["runs"]]
            if all(v is None for v in vals):
                continue
            d["errors"][name] = [float("nan") if v is None else float(v) for v in vals]
        d["floor"] = _floors(d, floors.get(lay, {}))
        d["order"] = {name: observed_order(N, e, floor=d["floor"].get(name, {}).get("value"),
                                           asymptotic_from=study.asymptotic_from.get(tier))
                      for name, e in d["errors"].items()
                      if name not in ("stall_time", "energy_balance") and not name.startswith("ref_")}
        d["richardson"] = {}
        for q in ("q_exit_speed", "q_s0_end"):
            vals = [r.get(q) for r in d["runs"]]
            if all(v is not None and math.isfinite(v) for v in vals) and len(vals) >= 3:
                d["richardson"][q[2:]] = richardson(N, vals)
        d["status"] = [r["status"] for r in d["runs"]]
        d["messages"] = [r["message"] for r in d["runs"]]
        d["failed"] = [n for n, r in zip(N, d["runs"]) if r["status"] == "failed"]
    summary = {"case": case.name, "engine": engine, "tier": tier, "requirement": study.requirement,
               "finding": study.finding, "params": specs[0]["params"] if specs else {},
               "options": specs[0]["options"] if specs else {},
               "horizon": specs[0]["t_end"] if specs else None, "layouts": by_layout,
               "versions": versions()}
    summary["checks"] = evaluate_checks(study, tier, by_layout)
    summary["passed"] = all(c["passed"] for c in summary["checks"] if not c.get("goal")) and not any(
        d["failed"] for d in by_layout.values())
    first = next(iter(by_layout.values()), None)
    if first is not None:   # the first layout's numbers at top level, as the converge JSON promises
        summary.update({"links": first["links"], "errors": first["errors"], "floor": first["floor"],
                        "order": {k: v["order"] for k, v in first["order"].items()},
                        "richardson": first["richardson"]})
    return summary


FLOOR_TEXT = {
    "dt": "time step: the change of the error at the finest N when dt is halved (lower it with --dt)",
    "c_lat": "lateral drag: the change of the error at the finest N when c_lat is raised tenfold "
             "(towards the no-slip limit; a model parameter, set it with --c-lat)",
}


def _floors(d, probes) -> dict:
    """Per metric: the error floors the probes measured, and which one dominates."""
    out = {}
    if not d["links"] or not probes:
        return out
    base = d["runs"][-1]
    for name, e in d["errors"].items():
        if name in ("stall_time", "energy_balance") or name.startswith("ref_"):
            continue
        parts = {}
        for kind, pr in probes.items():
            v = pr["metrics"].get(name)
            b = base.get(name)
            if v is not None and b is not None and math.isfinite(v) and math.isfinite(b):
                parts[kind] = abs(v - b)
        if "dt" not in parts:
            continue
        # only the time step is a numerical floor; c_lat is a model parameter (finite anisotropy),
        # whose tenfold change is reported as a sensitivity, not used to cut points from the fit
        finest = e[-1]
        out[name] = {"value": parts["dt"], "source": "dt", "parts": parts, "explain": FLOOR_TEXT["dt"],
                     "at_floor": bool(math.isfinite(finest) and finest <= 3 * parts["dt"])}
        if "c_lat" in parts:
            out[name]["c_lat_sensitivity"] = parts["c_lat"]
    return out


def floor_probe_specs(case: Case, engine: str, specs: list, results: list) -> list:
    """Probes of the error floor at the finest N of each layout: the same run at dt/2 and, for
    MuJoCo's drag model, at 10 c_lat. Returns [(kind, layout, spec)]."""
    out = []
    for lay in dict.fromkeys(s["layout"] for s in specs):
        pairs = [(s, r) for s, r in zip(specs, results) if s["layout"] == lay]
        spec, res = max(pairs, key=lambda sr: sr[0]["links"])
        if res.get("status") == "failed" or not res.get("trajectory"):
            continue
        p = dict(spec)
        p["dt"] = 0.5 * float(res["trajectory"]["dt"])
        out.append(("dt", lay, p))
        eng, _, options = settings_of(spec)
        for kind, change in eng.floor_probes(options):
            q = dict(spec)
            q["options"] = {**spec["options"], **change}
            out.append((kind, lay, q))
    return out


def evaluate_checks(study, tier, by_layout) -> list:
    out = []
    checks = study.checks.get(tier, ())
    for chk in checks:
        lays = [chk.layout] if chk.layout else list(by_layout)
        for lay in lays:
            d = by_layout.get(lay)
            if d is None:
                continue
            N = d["links"]
            e = d["errors"].get(chk.metric)
            res = {"text": chk.text or f"{chk.kind} {chk.metric}", "layout": lay, "metric": chk.metric,
                   "kind": chk.kind, "finding": chk.finding, "goal": chk.goal}
            if chk.kind == "stall":
                sel = [i for i, n in enumerate(N) if not chk.at or n in chk.at]
                st = [d["runs"][i].get("stalled", False) for i in sel]
                res["passed"] = bool(st) and all(st)
                res["detail"] = "stall times " + ", ".join(
                    f"N={n}: {r.get('stall_time', float('nan')):.3g} s" for n, r in zip(N, d["runs"]))
            elif chk.kind == "no_stall":
                st = [r.get("stalled", False) for r in d["runs"]]
                res["passed"] = not any(st)
                res["detail"] = f"stalled: {[n for n, s in zip(N, st) if s]}"
            elif e is None:
                res["passed"] = False
                res["detail"] = f"metric {chk.metric} was not computed"
            elif chk.kind in ("max", "min"):
                sel = [i for i, n in enumerate(N) if (n in chk.at if chk.at else n == max(N))]
                if not sel:
                    res["passed"] = False
                    res["detail"] = f"no run at N in {chk.at}"
                else:
                    vals = [e[i] for i in sel]
                    ok = all(math.isfinite(v) and (v <= chk.value if chk.kind == "max" else v >= chk.value)
                             for v in vals)
                    res["passed"] = ok
                    res["detail"] = ", ".join(f"N={N[i]}: {e[i]:.3g}" for i in sel) + \
                        f" ({'<=' if chk.kind == 'max' else '>='} {chk.value:g})"
            elif chk.kind == "order":
                p = d["order"].get(chk.metric, {}).get("order")
                res["passed"] = p is not None and chk.value <= p <= chk.upper
                res["detail"] = f"order {p:.2f}" if p is not None else "order not computable"
                res["detail"] += f" (required [{chk.value:g}, {chk.upper:g}])"
            elif chk.kind == "below":
                other = d["errors"].get(chk.other)
                i = len(N) - 1
                ok = other is not None and math.isfinite(e[i]) and math.isfinite(other[i]) and e[i] < other[i]
                res["passed"] = bool(ok)
                res["detail"] = (f"N={N[i]}: {chk.metric} {e[i]:.3g} vs {chk.other} "
                                 f"{other[i] if other is not None else float('nan'):.3g}")
            elif chk.kind == "near":
                other = d["errors"].get(chk.other)
                i = len(N) - 1
                ok = other is not None and math.isfinite(e[i]) and abs(e[i] - other[i]) <= chk.value
                res["passed"] = bool(ok)
                res["detail"] = (f"N={N[i]}: {chk.metric} {e[i]:.3g} vs {chk.other} "
                                 f"{other[i] if other is not None else float('nan'):.3g} (within {chk.value:g})")
            elif chk.kind == "shrinks":
                ok = len(e) >= 2 and math.isfinite(e[0]) and math.isfinite(e[-1]) and e[-1] * chk.value <= e[0] \
                    and e[-1] < e[0]
                res["passed"] = bool(ok)
                res["detail"] = " -> ".join(f"{v:.3g}" for v in e) + f" (N = {N[0]} .. {N[-1]})"
            else:
                res["passed"] = False
                res["detail"] = f"unknown check kind {chk.kind!r}"
            out.append(res)
    return out


def run_study(case: Case | str, engine: str, tier: str = "quick", links=None, layouts=None, dt=None,
              overrides=None, options=None, t_end=None, cache: RunCache | None = None, executor=None,
              progress: bool = False, floors: bool = False) -> dict:
    """Run a study; floors=True adds the floor probes (dt/2, and 10 c_lat for MuJoCo) at the finest N."""
    case = get_case(case) if isinstance(case, str) else case
    cache = cache or RunCache(disabled=True)
    specs = study_specs(case, engine, tier, links, layouts, dt, overrides, options, t_end)
    results = run_specs(specs, cache, executor, progress, desc=f"{case.name} ({engine})")
    probes = []
    if floors:
        plan = floor_probe_specs(case, engine, specs, results)
        res = run_specs([p for _, _, p in plan], cache, executor, progress, desc="floor probes")
        probes = [(k, lay, p, r) for (k, lay, p), r in zip(plan, res)]
    return summarise(case, engine, tier, specs, results, probes)


def jsonable(obj):
    """Replace NaN/inf by None and numpy scalars by Python ones, recursively."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return _nan_to_none(float(obj))
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    return obj
