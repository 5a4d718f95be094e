"""The report's cross-case sections: each runs its study (comparisons.studies), draws its figures
(comparisons.figures) and returns the section's numbers, figures and statements."""
from __future__ import annotations

import time
from pathlib import Path

from ...continuum.rod import require
from ..cases.registry import free_path_cases
from ..checks.requirements import requirement
from ..figures.budget import plot_map, plot_slip_sweep
from ..figures.limits import plot_limits
from ..figures.tail_layer import plot_tail_layer
from ..figures.walls import walls_figure
from ..studies import budget as B
from ..studies import limits as LIM
from ..studies import walls as W
from ..study.cache import RunCache
from ..study.executors import make_executor
from ..study.runner import jsonable, run_metrics as _run_metrics, run_specs


def budget_section(out_dir, tier: str = "quick", jobs: int = 1, cache: RunCache | None = None,
                   executor=None) -> dict:
    """The numbers, figures (file names with captions) and statements of the report's section
    "Lateral-force budget". quick: serpentine-bend's budget and a 4-point sweep at N = 16 over 0.6 s;
    full: every free-path case, the sweep at N = 32, 64, 128 over 1.5 s, the feasibility map with
    chain thresholds at N = 32 on it (MAP_SWEEPS)."""
    require(tier in B.TIERS, "tier", tier, "one of " + ", ".join(B.TIERS))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    own = executor is None
    executor = executor or make_executor(jobs)
    try:
        names = [c.name for c in free_path_cases()] if tier == "full" else [B.CASE]
        # every continuum budget the section needs, on the workers at once (they are independent)
        sweeps = [None] + [{name: value} for name, value in B.MAP_SWEEPS] if tier == "full" else [None]
        items = ([B.budget_item(n, samples=B.TIERS[tier]["samples"]) for n in names]
                 + [B.sweep_budget_item(B.CASE, tier, overrides=ov) for ov in sweeps])
        done = B.continuum_budgets(items, executor)
        budgets = dict(zip(names, done[:len(names)]))
        sweep_budgets = done[len(names):]
        sweep = B.slip_sweep(B.CASE, tier, cache=cache, executor=executor, budget=sweep_budgets[0])
        figures = [{"file": "budget_sweep.png", "caption": plot_slip_sweep(sweep, out_dir / "budget_sweep.png")}]
        fmap, points, probe = None, [], None
        if tier == "full":
            fmap = B.feasibility_map(B.CASE, executor=executor)
            for N, d in sweep["per_n"].items():
                if d["threshold"]["path_paper"]["mu_lat"] is not None:
                    points.append((None, None, d["threshold"]["path_paper"]["mu_lat"], N))
            for (name, value), b in zip(B.MAP_SWEEPS, sweep_budgets[1:]):
                sw = B.slip_sweep(B.CASE, tier, links=(32,), overrides={name: value}, cache=cache, executor=executor,
                                budget=b)
                t = sw["per_n"][32]["threshold"]["path_paper"]
                points.append((name, value, t["mu_lat"], 32))
            points = [p for p in points if p[2] is not None]
            figures.append({"file": "budget_map.png", "caption": plot_map(fmap, out_dir / "budget_map.png", points)})
            probe = B.dt_probe(sweep, cache, executor)
    finally:
        if own:
            executor.close()
    mu = budgets[B.CASE]["mu"]
    return {"title": "Lateral-force budget", "tier": tier, "budgets": budgets, "sweep": sweep, "map": fmap,
            "map_points": [{"parameter": p[0], "value": p[1], "mu_lat": p[2], "links": p[3]} for p in points],
            "B.feasibility": B.feasibility(budgets, mu), "figures": figures, "B.dt_probe": probe, "wall": time.perf_counter() - t0,
            "B.statements": B.statements(sweep, budgets, mu), "requirement": B.budget_requirement(sweep)}


def limits_section(out_dir, tier: str = "full", jobs: int = 1, cache: RunCache | None = None) -> dict:
    """The report's section: the study (full tier only), its requirement, table, figure limits.png."""
    if tier != "full":
        checks = [LIM._check("the double-limit study runs in the full tier", False, None, None, "", None, "s0",
                         needs="needs the full tier")]
        return {"requirement": requirement(LIM.STATEMENT, checks, finding=True), "ran": False}
    out = LIM.run_limits(jobs=jobs, cache=cache)
    fig = plot_limits(out, Path(out_dir) / "limits.png")
    out["figure"] = fig.name
    # the chains' limits beside the three continua and the resolved rod, the verdict in its caption
    out["layer_figure"] = "limits-tail-layer.png"
    out["layer_caption"] = plot_tail_layer(out, Path(out_dir) / out["layer_figure"])
    out["tables"] = {c: LIM.table_rows(s) for c, s in out["cases"].items()}
    out["ran"] = True
    return jsonable(out)


def walls_comparison(case, engine: str, N: int, out_dir, tier: str = "quick", layout: str = "end-corrected",
                     cache: RunCache | None = None, executor=None) -> dict:
    """Run both representations at N, draw them side by side against the continuum and write
    out_dir/CASE-ENGINE-walls.png. Returns {"links", "layout", "figure", "caption", "table":
    {"groove": {metric: value}, "walls": {...}, "walls - groove": {...}}, "status": {rep: status}}."""
    if case.kind != "channel":
        raise ValueError(f"case {case.name!r} is not a channel case: no walls to compare")
    specs = W.walls_specs(case, engine, N, tier, layout)
    results = run_specs(specs, cache or RunCache(), executor)
    table, status = {}, {}
    for rep, spec, res in zip(W.REPRESENTATIONS, specs, results):
        status[rep] = res["status"]
        m = _run_metrics(case, spec, res) if res.get("trajectory") else {}
        table[rep] = {k: m.get(k) for k in W.TABLE_METRICS if m.get(k) is not None}
    table["walls - groove"] = {k: table["walls"][k] - table["groove"][k] for k in table["groove"]
                               if k in table["walls"]}
    fig_file = Path(out_dir) / f"{case.name}-{engine}-walls.png"
    caption = walls_figure(case, specs, results, fig_file)
    return {"links": int(N), "layout": layout, "figure": fig_file.name, "caption": caption, "table": table,
            "status": status}
