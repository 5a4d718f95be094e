"""`activerod validate`: run every study, check every requirement, write the report.

Outputs in DIR: report.html (self-contained, figures embedded), metrics.json (schema below) and the
figures as PNG files. metrics.json schema (version 1):
  {"schema": 1, "tier", "generated", "wall_time", "cpu_by_engine": {engine: s}, "versions", "machine",
   "passed", "failures": [text], "findings": [text],
   "cases": {name: {"title", "kind", "figure", "requirement", "params",
                    "continuum": {"residuals": {...}, "checks": [{"text", "passed", "detail"}], "passed"},
                    "studies": {engine: <converge summary, see comparisons.study.summarise>}}}}
"""
from __future__ import annotations

import base64
import datetime as _dt
import json
import os
import platform
import sys
import time
from pathlib import Path


from .figures import continuum_figure, study_figures
from .html import write_html
from .cache import RunCache, artifact_key, run_key, versions
from .cases import CASES, get_case
from .study import (DETERMINISTIC_FAILURES, floor_probe_specs, jsonable, make_executor, run_specs,
                    study_specs, summarise)

# the continuum model's own requirements: residual name -> tolerance
CONTINUUM_TOL = {
    "s0_vs_analytic_over_L": 1e-5,
    "exit_speed_vs_V": 1e-5,
    "N_vs_closed_form": 1e-5,
    "H_vs_closed_form": 1e-5,
    "f_vs_closed_form": 1e-5,
    "residual_L_rel": 1e-5,
    "created_path_vs_sinusoid": 1e-5,
}
FREE_PATH_S0_TOL = 1e-6   # serpentine: s0 = V t to 1e-6 L


def machine() -> dict:
    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "python": sys.version.split()[0]}


def continuum_check(case, out_dir: Path, tier: str):
    """Solve the continuum problem, check it against the closed forms, draw the paper's figure."""
    from .continuum_output import continuum_output
    out, sol, fields = continuum_output(case, None)
    res = out["residuals"]
    checks = []
    expected_status = ("completed", "target")
    checks.append({"text": "the direct solution covers the horizon", "passed": sol.status in expected_status,
                   "detail": f"{sol.status}: {sol.message}"})
    for name, tol in CONTINUUM_TOL.items():
        v = res.get(name)
        if v is None:
            continue
        if name == "s0_vs_analytic_over_L" and case.kind == "free-path":
            tol = FREE_PATH_S0_TOL
        checks.append({"text": f"{name} <= {tol:g}", "passed": bool(v <= tol), "detail": f"{v:.3e}"})
    fig = continuum_figure(case, fields, out_dir)
    return {"residuals": res, "checks": checks, "passed": all(c["passed"] for c in checks),
            "figure": fig.name, "wall_time": out["wall_time"]}


def _bar(total, desc):
    if total == 0 or not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="task", file=sys.stderr)


def _postprocess_safe(task: dict) -> dict:
    try:
        return postprocess(task)
    except Exception as exc:   # recorded in the report, the others carry on
        return {"error": f"{type(exc).__name__}: {exc}", "files": {}, "doc": None, "cpu": 0.0}


def postprocess(task: dict) -> dict:
    """One post-processing task, run in a worker: a continuum check or a study's tables and figures.
    Files are returned as bytes (a Dask worker may not share the client's disk)."""
    import tempfile
    t0 = time.process_time()
    case = get_case(task["case"])
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        if task["kind"] == "continuum":
            doc = continuum_check(case, d, task["tier"])
            names = [doc["figure"]]
        else:
            doc = summarise(case, task["engine"], task["tier"], task["specs"], task["results"], task.get("probes"))
            doc["figures"] = study_figures(case, task["engine"], doc, task["specs"], task["results"], d)
            names = [f for f, _ in doc["figures"]]
        files = {n: base64.b64encode((d / n).read_bytes()).decode() for n in names if n and (d / n).exists()}
    return {"doc": jsonable(doc), "files": files, "cpu": time.process_time() - t0}


def validate(quick=False, out="report", jobs=2, cases=None, engines=None, scheduler=None, cache_dir=None,
             no_cache=False) -> int:
    t_start = time.perf_counter()
    tier = "quick" if quick else "full"
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = cases or list(CASES)
    selected = [get_case(n) for n in names]
    from ..multibody.engine import engine_names
    engines = engines or ["continuum", *engine_names()]
    cache = RunCache(cache_dir, disabled=no_cache)
    doc = {"schema": 1, "tier": tier, "generated": _dt.datetime.now().isoformat(timespec="seconds"),
           "versions": versions(), "machine": machine(), "cases": {}, "failures": [], "findings": []}
    # 1. every study's runs, all in one pool
    plan = []
    for case in selected:
        for st in case.studies:
            if st.engine in engines and st.links.get(tier):
                plan.append((case, st.engine, study_specs(case, st.engine, tier)))
    all_specs = [s for _, _, specs in plan for s in specs]
    ex = make_executor(jobs, scheduler)
    try:
        all_results = run_specs(all_specs, cache, ex, progress=True, desc=f"validate ({tier})")
        # the full tier probes each study's error floor at its finest N (dt/2; 10 c_lat for MuJoCo)
        probes = {}
        if tier == "full":
            pos, pplan = 0, []
            for case, engine, specs in plan:
                res = all_results[pos: pos + len(specs)]
                pos += len(specs)
                pplan += [((case.name, engine), k, lay, p) for k, lay, p in floor_probe_specs(case, engine, specs, res)]
            pres = run_specs([p for *_, p in pplan], cache, ex, progress=True, desc="floor probes")
            for (key, k, lay, p), r in zip(pplan, pres):
                probes.setdefault(key, []).append((k, lay, p, r))
            all_specs_probes = [p for *_, p in pplan]
            all_results_probes = pres
        else:
            all_specs_probes, all_results_probes = [], []
        cpu_by_engine = {}
        for s, r in zip(all_specs + all_specs_probes, all_results + all_results_probes):
            if not r.get("cached"):
                cpu_by_engine[s["engine"]] = cpu_by_engine.get(s["engine"], 0.0) + float(r.get("cpu") or 0.0)
        # 2. continuum checks, study tables and figures: independent tasks on the same executor,
        #    each reused from the cache when its inputs (run keys, parameters, code) are unchanged
        tasks, pos = [], 0
        for case, engine, specs in plan:
            res = all_results[pos: pos + len(specs)]
            pos += len(specs)
            reusable = all(r["status"] != "failed" or r.get("error_type") in DETERMINISTIC_FAILURES for r in res)
            key = artifact_key("study", {"case": case.name, "engine": engine, "tier": tier,
                                         "runs": [run_key(s) for s in specs]})
            pr = probes.get((case.name, engine), [])
            key = artifact_key("study", {"case": case.name, "engine": engine, "tier": tier,
                                         "runs": [run_key(s) for s in specs],
                                         "probes": [run_key(p) for _, _, p, _ in pr]})
            tasks.append({"kind": "study", "case": case.name, "engine": engine, "tier": tier, "specs": specs,
                          "results": res, "probes": pr, "key": key if reusable else None})
        if "continuum" in engines:
            for case in selected:
                tasks.append({"kind": "continuum", "case": case.name, "tier": tier,
                              "key": artifact_key("continuum", {"case": case.name, "params": case.resolved()})})
        done, todo = {}, []
        for i, tk in enumerate(tasks):
            hit = cache.get(tk["key"]) if tk["key"] else None
            if hit is not None:
                done[i] = hit
            else:
                todo.append(i)
        bar = _bar(len(todo), "figures and checks")
        for tk, res in ex.map_unordered(_postprocess_safe, [tasks[i] for i in todo]):
            i = next(j for j in todo if tasks[j] is tk)     # executors hand back the submitted item
            done[i] = res
            if tk["key"] and "error" not in res:
                cache.put(tk["key"], res)
            cpu_by_engine["report"] = cpu_by_engine.get("report", 0.0) + res.get("cpu", 0.0)
            if bar is not None:
                bar.set_postfix_str(f"{tk['case']} {tk.get('engine', 'continuum')}")
                bar.update(1)
        if bar is not None:
            bar.close()
    finally:
        ex.close()
    per_case = {c.name: {} for c in selected}
    continuum_docs = {}
    for i, tk in enumerate(tasks):
        res = done[i]
        for name, data in res.get("files", {}).items():
            (out_dir / name).write_bytes(base64.b64decode(data))
        if tk["kind"] == "study":
            per_case[tk["case"]][tk["engine"]] = res["doc"] if "error" not in res else {
                "requirement": get_case(tk["case"]).study(tk["engine"]).requirement, "finding": False,
                "passed": False, "layouts": {}, "checks": [{"text": "post-processing", "passed": False,
                                                           "layout": "-", "detail": res["error"]}],
                "horizon": tk["specs"][0]["t_end"], "options": {}}
        else:
            continuum_docs[tk["case"]] = res["doc"] if "error" not in res else {
                "residuals": {}, "passed": False, "figure": None,
                "checks": [{"text": "continuum solve", "passed": False, "detail": res["error"]}]}
    for case in selected:
        entry = {"title": case.title, "kind": case.kind, "figure": case.figure, "requirement": case.requirement,
                 "params": dict(case.params), "studies": per_case[case.name]}
        if case.name in continuum_docs:
            entry["continuum"] = continuum_docs[case.name]
            if not entry["continuum"]["passed"]:
                bad = [c["text"] + " (" + c["detail"] + ")" for c in entry["continuum"]["checks"] if not c["passed"]]
                doc["failures"].append(f"{case.name} continuum: " + "; ".join(bad))
        for eng, s in per_case[case.name].items():
            for c in s["checks"]:
                if c.get("finding"):
                    doc["findings"].append(f"{case.name} [{eng}, {c['layout']}]: {c['text']}: {c['detail']} -> "
                                           f"{'holds' if c['passed'] else 'NOT reproduced'}")
            for c in s["checks"]:
                if c.get("goal"):
                    doc.setdefault("goals", []).append(f"{case.name} [{eng}, {c['layout']}]: {c['text']}: "
                                                       f"{c['detail']} -> {'met' if c['passed'] else 'missed'}")
            if not s["passed"]:
                bad = [f"{c['text']} ({c['layout']}: {c['detail']})" for c in s["checks"]
                       if not c["passed"] and not c.get("goal")]
                for lay, d in s["layouts"].items():
                    bad += [f"run failed: {lay} N={n}: {m}" for n, m, st in zip(d["links"], d["messages"], d["status"])
                            if st == "failed"]
                doc["failures"].append(f"{case.name} [{eng}]: " + "; ".join(bad))
        doc["cases"][case.name] = entry
    doc["cpu_by_engine"] = cpu_by_engine
    doc["passed"] = not doc["failures"]
    doc["wall_time"] = time.perf_counter() - t_start
    with open(out_dir / "metrics.json", "w") as fh:
        json.dump(jsonable(doc), fh, indent=1)
    page = write_html(doc, out_dir)
    print(f"wrote {page}, {out_dir / 'metrics.json'} and {len(list(out_dir.glob('*.png')))} figures")
    for name, c in doc["cases"].items():
        parts = []
        if c.get("continuum"):
            parts.append("continuum " + ("PASS" if c["continuum"]["passed"] else "FAIL"))
        for eng, s in c["studies"].items():
            parts.append(f"{eng} " + (("finding holds" if s["passed"] else "finding NOT reproduced") if s["finding"]
                                      else ("PASS" if s["passed"] else "FAIL")))
        print(f"  {name:20s} " + ", ".join(parts))
    for f in doc["findings"]:
        print(f"  finding: {f}")
    for f in doc.get("goals", []):
        print(f"  goal: {f}")
    for f in doc["failures"]:
        print(f"  FAILED: {f}")
    print(f"wall time {doc['wall_time']:.1f} s; CPU by engine (new runs): " +
          ", ".join(f"{k} {v:.1f} s" for k, v in cpu_by_engine.items()))
    return 0 if doc["passed"] else 1
