"""The double limit of the free-path chains: N -> infinity at each lateral drag c_lat, then c_lat ->
infinity, against the paper's continuum, the tail-free one (tail='free') and, per c_lat, the tail-layer
one (tail='layer', docs/tail-layer.md), against the layer width l = (EJ/(c_lat V))^(1/3) over L.

Runs go through comparisons.study (make_spec, run_specs: cached, on the local pool or Dask).
Measurements and the command that makes them: docs/free-path-limits.md.
"""
from __future__ import annotations

import math
from functools import lru_cache
import time
from pathlib import Path

import numpy as np

from ...continuum.freepath.resolved import solve_resolved
from ..study.cache import RunCache
from ..cases.registry import CROSS_STUDY_ENGINE, get_case
from ..metrics.convergence import observed_order, richardson
from ..metrics.errors import s0_error
from ..metrics.reference import s0_of, solve_continuum
# the requirements live in limits_checks; STATEMENT, _check, limit_checks stay importable from here
from .limits_checks import (STATEMENT, _check, _finite, layer_goals, layer_requirement, limit_checks,  # noqa: F401
                            limits_requirement)
from ..study.runner import jsonable, make_executor, make_spec, reference, run_metrics, run_specs

ENGINE = CROSS_STUDY_ENGINE["free_path_limits"]
CASES = ("serpentine", "serpentine-bend")
LINKS = (32, 64, 128, 256, 512)
C_LATS = (1e3, 1e4, 1e5, 1e6)
LAYOUTS = ("uniform", "end-corrected")
# horizons that cover the stall: the alpha_act chains stall within 2 s; serpentine-bend does not
# stall, and 1.5 s (a third of its 4.33 s period) holds its s0' oscillation twice over
HORIZONS = {"serpentine": 2.0, "serpentine-bend": 1.5}
# the tail layer's region: LAYER_WIDTHS x l from the tail (the derived layer's dissipation density
# decays about like exp(-sigma/l): 92 % of it lies within 3 l; docs/free-path-limits.md), or the tail
# link where that is longer
LAYER_WIDTHS = 3.0
REFS = {"paper": {}, "tail_free": {"tail": "free"}}
# the study's time step: the engine's default (1e-3 s halved below the joint springs' explicit limit,
# which falls like ds^2: 1.25e-4 s at N = 256, 3.1e-5 s at N = 512), but on serpentine-bend no finer
# than DT_MIN: there the dt probe at N = 512 moves s0 far less than N = 256 -> 512 does; on the
# stalling serpentine it does not (its stall is dt-sensitive at stiff drag), so it keeps the default
# (docs/free-path-limits.md, section 5)
DT_MIN = 1.25e-4
DT_FLOOR_CASES = ("serpentine-bend",)
# the finest N of the list runs at a c_lat only where the layer is unresolved (ds/l > RESOLVED) at the
# second-finest: elsewhere the finest three N below it already lie in the resolved range
RESOLVED = 1.0
END_LOADS_T = 0.4          # s: the end loads' snapshot, before the alpha_act chains' stalls (>= 0.63 s)


def layer_width(params: dict, c_lat: float) -> float:
    """The tail layer's width l = (EJ/(c_lat V))^(1/3) [m] (docs/chains-free-path.md, 3.3)."""
    return (float(params["EJ"]) / (float(c_lat) * float(params["V"]))) ** (1.0 / 3.0)


@lru_cache(maxsize=None)
def _problem(case_name: str):
    return get_case(case_name).problem()


@lru_cache(maxsize=32)
def layer_reference(case_name: str, c_lat: float, horizon: float):
    """The tail-layer continuum (solve_free_path's tail='layer') of a case at c_lat, to the horizon."""
    return solve_continuum(get_case(case_name).problem({}, t_end=horizon), tail="layer", c_lat=float(c_lat))


@lru_cache(maxsize=32)
def resolved_reference(case_name: str, c_lat: float, horizon: float):
    """The free-end rod with lateral drag resolved on a grid (continuum.freepath.resolved) at c_lat."""
    return solve_resolved(get_case(case_name).problem({}, t_end=horizon), float(c_lat))


def _end_state(ref) -> dict:
    return {"s0_end": float(ref.s0[-1]), "status": ref.status,
            "stall_time": ref.t_final if ref.status == "stalled" else None}


def study_dt(case_name: str, rod, N: int, layout: str):
    """The study's time step at N [s]: None (the engine's default), or DT_MIN on the cases of
    DT_FLOOR_CASES where the default is finer."""
    from ...multibody.engine import RunSettings, get_engine
    if case_name not in DT_FLOOR_CASES:
        return None
    eng, case = get_engine(ENGINE), get_case(case_name)
    settings = RunSettings(N=N, layout=layout)
    if eng.default_dt(_problem(case_name), settings, eng.options(dict(case.study(ENGINE).options))) >= DT_MIN:
        return None
    return DT_MIN


def links_needed(links, c_lat: float, params: dict, resolved: float = RESOLVED) -> tuple:
    """The N of the list the limit at c_lat needs: all of them, but the finest (of four or more) only
    where the second-finest leaves the tail layer unresolved, ds/l > resolved (ds = L/N)."""
    N = sorted(set(int(n) for n in links))
    if len(N) < 4:
        return tuple(N)
    unresolved = float(params["L"]) / N[-2] / layer_width(params, c_lat) > resolved
    return tuple(N if unresolved else N[:-1])


def limit_specs(case_name: str, links=LINKS, c_lats=C_LATS, layouts=LAYOUTS, t_end=None, options=None,
                prune: bool = True) -> list:
    """One spec per (layout, c_lat, N) of a case, MuJoCo drag chain, at the study's horizon and time
    step; prune=True leaves out the N links_needed() does not need."""
    case = get_case(case_name)
    t_end = HORIZONS.get(case_name, 2.0) if t_end is None else float(t_end)
    params = case.resolved()
    rod = case.problem({}, t_end=t_end).rod
    specs = []
    for lay in layouts:
        for c in c_lats:
            for N in (links_needed(links, c, params) if prune else links):
                specs.append(make_spec(case, ENGINE, N, lay, "full", dt=study_dt(case_name, rod, N, lay), t_end=t_end,
                                       options={"friction": "drag", "c_lat": float(c), **(options or {})}))
    if case.study(ENGINE).finding:
        # a stalling gait: a snapshot before every stall, for the end loads (a snapshot does not
        # change a run; the case's own snapshots come after the stalls)
        for sp in specs:
            sp["snapshots"] = sorted(set(sp["snapshots"]) | {min(END_LOADS_T, sp["t_end"])})
    return specs


def skipped_cells(case_name: str, links, c_lats, layouts) -> list:
    """(layout, c_lat, N) of the grid that links_needed() leaves out."""
    params = get_case(case_name).resolved()
    return [(lay, float(c), int(N)) for lay in layouts for c in c_lats for N in sorted(set(links))
            if N not in links_needed(links, c, params)]


# ---- one run: s0, stall, the tail layer's dissipation -----------------------------------------
def _tail_work(ref, t_stop: float) -> float:
    """int_0^t_stop P_tail dt [J], P_tail = (EJ/2)(k(s0) - alpha(0,t))^2 s0' along the tail-free
    continuum (the term it leaves out, driving_terms()['tail_drag'])."""
    d = ref.driving_terms
    t = np.asarray(d["t"])
    p = np.asarray(d["tail_drag"]) * np.asarray(ref.s0_dot)[: len(t)]
    keep = t <= t_stop
    return float(np.trapezoid(p[keep], t[keep])) if keep.sum() > 1 else 0.0


def end_loads(case, spec: dict, traj: dict) -> dict | None:
    """The lateral-force resultants [N] over the tail and head windows (L/8 each) at the first
    snapshot after t = 0: the chain's, and each continuum's with its end loads (-H(0), +H(L))."""
    from ...multibody.chain import build_chain
    from ...multibody.record import Snapshot
    from ..metrics import errors as M
    snaps = [sn for sn in traj.get("snapshots") or [] if sn["t"] > 0]
    if not snaps:
        return None
    sn = Snapshot.from_dict(min(snaps, key=lambda d: abs(d["t"] - END_LOADS_T)))
    rod = case.problem(spec["overrides"], t_end=spec["t_end"]).rod
    R = M.window_resultants_chain(sn, build_chain(rod, spec["links"], spec["layout"]).link_lengths, rod.L)
    out = {"t": sn.t, "chain": [float(R[0]), float(R[-1])]}
    for label, ov in REFS.items():
        ref = reference(case, {**spec["overrides"], **ov}, spec["t_end"])
        if sn.t > ref.t_final:      # a stalled continuum has no fields after its stall
            out[label] = None
            continue
        Rr = M.window_resultants_ref(M.reference_loads(ref.fields(min(sn.t, ref.t_final)), True), rod.L)
        out[label] = [float(Rr[0]), float(Rr[-1])]
    return out


def run_record(case, spec: dict, result: dict) -> dict:
    """The numbers the study keeps of one run."""
    m = run_metrics(case, spec, result)
    rec = {"N": spec["links"], "layout": spec["layout"], "c_lat": spec["options"]["c_lat"], "status": m["status"],
           "message": m["message"], "wall": m.get("wall"), "cpu": m.get("cpu"), "cached": m.get("cached"),
           "dt": m.get("dt"), "t_last": m.get("t_last"),
           "s0_err_paper": m.get("s0"), "s0_err_free": m.get("s0_tail_free"), "s0_end": m.get("q_s0_end"),
           "stall_time": m.get("stall_time"), "ref_free_stall_time": m.get("ref_tail_free_stall_time")}
    for k in ("force_weak", "force_weak_tail_free", "force_strong", "force_strong_tail_free", "force_window",
              "force_window_tail_free", "head_path"):
        if k in m:
            rec[k] = m[k]
    traj = result.get("trajectory") or {}
    rec["s0_err_layer"] = None
    if traj.get("time") is not None and len(traj["time"]) >= 2:
        from ...multibody.record import Trajectory
        rec["s0_err_layer"] = s0_error(Trajectory.from_dict(traj), layer_reference(case.name, rec["c_lat"], spec["t_end"]))
    rec["end_loads"] = end_loads(case, spec, traj)
    diss = (traj.get("diagnostics") or {}).get("lateral_dissipation_J")
    if diss is not None and rec["t_last"] is not None:
        from ...multibody.chain import build_chain
        rod = case.problem(spec["overrides"], t_end=spec["t_end"]).rod
        s = build_chain(rod, spec["links"], spec["layout"]).link_centre_s
        diss = np.asarray(diss)
        free = reference(case, {**spec["overrides"], **REFS["tail_free"]}, spec["t_end"])
        w = _tail_work(free, rec["t_last"])
        layer = s <= max(LAYER_WIDTHS * layer_width(spec["params"], rec["c_lat"]), float(s[0]))
        d_layer = float(diss[layer].sum())
        rec["tail_layer"] = {"D_layer": d_layer, "D_2cm": float(diss[s <= 0.02].sum()), "D_total": float(diss.sum()),
                             "layer_links": int(layer.sum()), "W_tail": w, "ratio": d_layer / w if w > 0 else None,
                             "ratio_total": float(diss.sum()) / w if w > 0 else None,
                             "ds_over_l": float(rod.L / spec["links"] / layer_width(spec["params"],
                                                                                    rec["c_lat"]))}
    return rec


# ---- per c_lat: the N -> infinity limit ---------------------------------------------------------
def n_limit(rows: list, asymptotic_from: int | None = None) -> dict:
    """The N -> infinity behaviour at one c_lat: orders of the s0 errors over the finest three N,
    Richardson limits of s0 at the horizon, of the stall time and of the errors, where asymptotic."""
    N = [r["N"] for r in rows]
    lo = N[-3] if asymptotic_from is None and len(N) >= 3 else asymptotic_from
    out = {"links": N}
    for key in ("s0_err_paper", "s0_err_free"):
        e = [r[key] if _finite(r[key]) else float("nan") for r in rows]
        out[key] = e
        out["order_" + key] = observed_order(N, e, asymptotic_from=lo)
    for key in ("s0_end", "stall_time", "s0_err_paper", "s0_err_free", "s0_err_layer"):
        q = [r.get(key) if _finite(r.get(key)) else float("nan") for r in rows]
        out.setdefault("values", {})[key] = q
        rich = richardson(N, q) if len(N) >= 3 else None
        out.setdefault("richardson", {})[key] = rich
        # the limit: Richardson where asymptotic, else the finest N's value (said so)
        ok = [x for x in q if math.isfinite(x)]
        if rich and rich.get("limit") is not None and key.startswith("s0_err") and rich["limit"] < 0:
            rich["note"] = f"withheld: the extrapolated error {rich['limit']:.3g} is negative"
            rich["limit"] = None
        if rich and rich.get("limit") is not None:
            out.setdefault("limit", {})[key] = {"value": rich["limit"], "how": f"Richardson, order {rich['order']:.2f}"}
        elif ok:
            out.setdefault("limit", {})[key] = {"value": ok[-1], "how": f"finest N = {N[len(ok) - 1]}"}
    return out


def continua_gap(case, horizon: float, n: int = 1500) -> dict:
    """sup_t |s0_paper - s0_tail_free| [m] over [0, horizon] (a stalled continuum held at its last s0)
    and each continuum's distance (the s0 errors' normalisation, comparisons.metrics.s0_error)."""
    t = np.linspace(0.0, horizon, n)
    s0 = {k: s0_of(reference(case, ov, horizon), np.minimum(t, reference(case, ov, horizon).t_final))[0]
          for k, ov in REFS.items()}
    return {"gap": float(np.max(np.abs(s0["paper"] - s0["tail_free"]))),
            "dist": {k: max(float(np.max(np.abs(v - v[0]))), 1e-300) for k, v in s0.items()}}


TRIANGLE_TOL = 0.02    # the errors' sup is over sampled times: a 2 % slack on the triangle inequality


def check_triangle(limit: dict, gap: dict) -> dict:
    """Withhold the Richardson limits of the two s0 errors where they break the triangle inequality
    (|chain - paper| + |chain - tail-free| >= |paper - tail-free|, in metres): an error sequence
    still bending towards its floor extrapolates past it. The finest N's value stands in, said so."""
    lim = limit.get("limit", {})
    keys = ("s0_err_paper", "s0_err_free")
    if not all(k in lim for k in keys):
        return limit
    dist = {"s0_err_paper": gap["dist"]["paper"], "s0_err_free": gap["dist"]["tail_free"]}
    total = sum(lim[k]["value"] * dist[k] for k in keys)
    if total >= (1.0 - TRIANGLE_TOL) * gap["gap"]:
        return limit
    for k in keys:
        if lim[k]["how"].startswith("Richardson"):
            finite = [(n, v) for n, v in zip(limit["links"], limit["values"][k]) if math.isfinite(v)]
            rich = limit["richardson"][k]
            rich["note"] = (f"withheld: {lim[k]['value']:.3g} with the other error's limit is {total:.3g} m apart, "
                            f"less than the continua's own {gap['gap']:.3g} m (triangle inequality)")
            lim[k] = {"value": finite[-1][1], "how": f"finest N = {finite[-1][0]}"}
            rich["limit"] = None
    return limit


def gap_rate(l_over_L, gaps) -> dict:
    """Fit gap ~ C (l/L)^q over the c_lat with a finite positive gap (q > 0: the gap closes as c_lat
    grows); None with fewer than two."""
    x = np.asarray(l_over_L, float)
    y = np.asarray([g if _finite(g) else np.nan for g in gaps], float)
    ok = np.isfinite(y) & (y > 0)
    if ok.sum() < 2:
        return {"rate": None, "points": int(ok.sum())}
    lx, ly = np.log(x[ok]), np.log(y[ok])
    q, c = np.polyfit(lx, ly, 1)
    n = int(ok.sum())
    # the slope's standard error from the fit's residuals (none with two points)
    err = (math.sqrt(float(np.sum((ly - q * lx - c) ** 2)) / (n - 2) / float(np.sum((lx - lx.mean()) ** 2)))
           if n > 2 else None)
    return {"rate": float(q), "C": float(math.exp(c)), "points": n, "rate_err": err}


def summarise_case(case_name: str, specs: list, results: list) -> dict:
    """Per layout: the c_lat x N table, the per-c_lat N-limits, their errors against both continua
    against l/L and the rate at which each closes."""
    case = get_case(case_name)
    records = [run_record(case, spec, res) for spec, res in zip(specs, results)]
    return summarise_records(case_name, specs[0]["t_end"], specs[0]["params"], records)


def summarise_records(case_name: str, horizon: float, params: dict, records: list) -> dict:
    """summarise_case from the runs' records (run_record), e.g. records of several invocations."""
    layouts: dict = {}
    for rec in records:
        layouts.setdefault(rec["layout"], {}).setdefault(float(rec["c_lat"]), []).append(rec)
    out = {"case": case_name, "horizon": horizon, "params": params, "layouts": {}}
    case = get_case(case_name)
    # the continua's s0 at the horizon (a stalled one stays where it stopped, as a stalled chain does)
    s0_ref = {k: float(reference(case, ov, horizon).s0[-1]) for k, ov in REFS.items()}
    out["s0_ref_end"] = s0_ref
    free_ref = reference(case, REFS["tail_free"], horizon)
    stall_ref = free_ref.t_final if free_ref.status == "stalled" else None
    s0_start = float(reference(case, {}, horizon).s0[0])
    dist = s0_ref["paper"] - s0_start
    # what the figures draw the s0 gaps against: the start, the paper's travel, each continuum's stall
    out["s0_start"], out["travel"] = s0_start, dist
    out["stall_ref"] = {k: _end_state(reference(case, ov, horizon))["stall_time"] for k, ov in REFS.items()}
    out["continua_gap"] = gap = continua_gap(case, horizon)
    for lay, by_c in layouts.items():
        c_lats = sorted(by_c)
        per_c = {}
        for c in c_lats:
            rows = sorted(by_c[c], key=lambda r: r["N"])
            per_c[repr(c)] = {"c_lat": c, "l": layer_width(params, c), "l_over_L": layer_width(params, c) / params["L"],
                              "rows": rows, "limit": check_triangle(n_limit(rows), gap),
                              "layer": _end_state(layer_reference(case_name, c, horizon)),
                              "resolved": _end_state(resolved_reference(case_name, c, horizon))}
        x = [per_c[repr(c)]["l_over_L"] for c in c_lats]
        gaps = {key: [per_c[repr(c)]["limit"].get("limit", {}).get(key, {}).get("value") for c in c_lats]
                for key in ("s0_err_paper", "s0_err_free")}
        # the same at the horizon, signed: (N -> inf limit of s0(end) - the continuum's) / distance
        lims = [per_c[repr(c)]["limit"].get("limit", {}).get("s0_end", {}).get("value") for c in c_lats]
        for key, ref in (("end_gap_paper", "paper"), ("end_gap_free", "tail_free")):
            gaps[key] = [None if v is None else (v - s0_ref[ref]) / dist for v in lims]
        gaps["s0_err_layer"] = [per_c[repr(c)]["limit"].get("limit", {}).get("s0_err_layer", {}).get("value")
                                for c in c_lats]
        for key in ("layer", "resolved"):
            gaps["end_gap_" + key] = [None if v is None else (v - per_c[repr(c)][key]["s0_end"]) / dist
                                      for c, v in zip(c_lats, lims)]
        gaps.update(_stall_gaps(per_c, c_lats, stall_ref))
        out["layouts"][lay] = {"c_lats": c_lats, "per_c_lat": per_c, "l_over_L": x, "gaps": gaps,
                               "rates": {k: gap_rate(x, [None if g is None else abs(g) for g in v])
                                         for k, v in gaps.items()}}
    return out


def _stall_gaps(per_c: dict, c_lats, stall_free) -> dict:
    """Signed stall-time gaps [s] of the chain's N -> infinity limit to the tail-free, the layer and
    the resolved continuum, per c_lat (None where either does not stall)."""
    out = {"stall_gap_free": [], "stall_gap_layer": [], "stall_gap_resolved": []}
    for c in c_lats:
        pc = per_c[repr(c)]
        v = pc["limit"].get("limit", {}).get("stall_time", {}).get("value")
        out["stall_gap_free"].append(None if v is None or stall_free is None else v - stall_free)
        for key in ("layer", "resolved"):
            st = pc[key]["stall_time"]
            out["stall_gap_" + key].append(None if v is None or st is None else v - st)
    return out


def table_rows(summary: dict) -> list:
    """Rows (layout, c_lat, N, s0 at the horizon, stall time, s0 error vs paper / tail-free) of a case."""
    rows = []
    for lay, d in summary["layouts"].items():
        for c in d["c_lats"]:
            for r in d["per_c_lat"][repr(c)]["rows"]:
                rows.append({"layout": lay, "c_lat": c, "N": r["N"], "s0_end": r["s0_end"], "stall_time": r["stall_time"],
                             "s0_err_paper": r["s0_err_paper"], "s0_err_free": r["s0_err_free"], "status": r["status"],
                             "wall": r["wall"]})
    return rows


# ---- the study ---------------------------------------------------------------------------------
def run_limits(cases=CASES, links=LINKS, c_lats=C_LATS, layouts=LAYOUTS, jobs: int = 1, cache: RunCache | None = None,
               scheduler: str | None = None, t_end=None, progress: bool = False, prune: bool = True) -> dict:
    """Run the double-limit study; returns {"cases": {name: summary}, "requirement", "cost", "skipped"}.
    prune=False runs every N at every c_lat (links_needed() otherwise)."""
    cache = cache if cache is not None else RunCache(disabled=True)
    specs = {c: limit_specs(c, links, c_lats, layouts, t_end if t_end is not None else HORIZONS.get(c), prune=prune)
             for c in cases}
    flat = [s for c in cases for s in specs[c]]
    t0, cpu0 = time.perf_counter(), time.process_time()
    executor = make_executor(jobs, scheduler)
    try:     # run_specs hands the runs out costliest first (study.estimated_cost)
        results = run_specs(flat, cache, executor, progress=progress, desc="limits")
    finally:
        executor.close()
    wall = time.perf_counter() - t0
    by_case, i = {}, 0
    for c in cases:
        n = len(specs[c])
        by_case[c] = summarise_case(c, specs[c], results[i:i + n])
        i += n
    cost = _cost(flat, results, wall, time.process_time() - cpu0)
    cost["wall_total"] = time.perf_counter() - t0      # with the metrics and the references
    skipped = {c: [] if not prune else skipped_cells(c, links, c_lats, layouts) for c in cases}
    return {"cases": by_case, "requirement": limits_requirement(list(by_case.values())),
            "layer_requirement": layer_requirement(list(by_case.values())),
            "layer_goals": layer_goals(list(by_case.values())), "cost": cost,
            "links": list(links), "c_lats": list(c_lats), "layouts": list(layouts), "skipped": skipped}


def _cost(specs, results, wall, cpu_parent) -> dict:
    """Wall time of the study, CPU seconds of the runs (as run, cached or not) and per N."""
    per_N: dict = {}
    for s, r in zip(specs, results):
        d = per_N.setdefault(str(s["links"]), {"runs": 0, "cpu": 0.0, "wall": 0.0})
        d["runs"] += 1
        d["cpu"] += float(r.get("cpu") or 0.0)
        d["wall"] += float(r.get("wall") or 0.0)
    return {"wall": wall, "cpu_runs": sum(d["cpu"] for d in per_N.values()), "cpu_parent": cpu_parent,
            "per_N": per_N, "cached": sum(1 for r in results if r.get("cached"))}


