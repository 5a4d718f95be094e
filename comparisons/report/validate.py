"""`activerod validate`: run every study, check every requirement, write the report.

Outputs in DIR: report.html (the figures beside it, referenced; with single_file, embedded and
nothing else written but metrics.json), metrics.json and the figures as PNG files (and a GIF per
free-path finding). metrics.json schema (version 1):
  {"schema": 1, "tier", "generated", "wall_time", "wall_by_phase": {phase: s} (set-up, runs (to the
   last run's end), figures and checks (what is left after it), cross-case sections, summary),
   "cpu_by_engine": {engine: s} (of what ran now; "continuum": the continuum solutions of the checks
   and references, "report": the figures, tables and checks), "task_wall" (the tier's shape,
   comparisons.report.pipeline.shape: "total", "critical_path", "critical_chain", "speedup": {k: x},
   "workers"), "versions", "machine",
   "overall": {"status": STATUS, "counts": {"pass": n, "partial": n, "not-checked": n, "fail": n}},
   "passed": bool (no requirement failed and no run failed), "failures": [text], "findings": [text],
   "goals": [text], "glossary": {metric: {"name", "label", "definition", "units", "good", "group"}},
   "cases": {name: {"title", "kind", "figure", "requirement" (the case's line, text), "params",
                    "continuum": {"requirement": REQUIREMENT, "residuals": {name: value}, "figure",
                                  "wall_time", "passed"},
                    "studies": {engine: STUDY}}},
   "lateral_force_budget" (full tier): {"budgets", "sweep", "map", "map_points", "feasibility", "figures",
                                        "statements", ...} (comparisons.report.sections.budget_section) or {"error"},
   the three parts of V&V (comparisons.report.vv, each with its "statement"):
   "code_verification": {"manufactured": {"rows": [order_table row + "holds"], "tolerance", "status"},
                         "conformance": {"ran", "needs", "engines": {engine: {"status", "counts", "properties"}}},
                         "status"},
   "solution_verification": {"studies": {case: {engine: {layout: {metric: GCI}}}}, "counts"},
   "validation": {"requirements": [{"case", "model", "status", "finding"}], "overall", "cross_case": [key],
                  "weighed": [{"case", "engine", "layout", "statement", "N", "E", "X", "u_num", "resolved",
                               "resolve_N", "status"}]}}
  The continuum part also carries "caption" and "lateral_budget" ({tail: continuum.budget numbers}
  for free-path cases); a free-path MuJoCo STUDY carries "model_file" ({"file", "links", "layout",
  "model", "dt"}: the chain as an MJCF file beside the report, report.model_file); a channel STUDY carries "walls" (comparisons.report.sections.walls_comparison: groove
  against walls at the study's finest N, at most 32 quick, 64 full).
  STATUS is one of "pass" (every check ran and held), "partial" (some ran, all held, others could
  not run at this tier or with these N), "not-checked" (none could run), "fail" (one ran and failed).
  REQUIREMENT = {"statement": str, "status": STATUS, "finding": bool, "checks": [CHECK, ...]}
  CHECK = {"statement": str, "ran": bool, "passed": bool or None (None when not run),
           "value": number, str or None (the checked number: the worst value, the order, the ratio),
           "detail": str, "needs": str or None (what it needs to run, e.g. "needs N = 64: the full tier"),
           "layout": str or None, "kind": str (comparisons.requirements.CHECK_KINDS), "metric": str,
           "finding": bool, "goal": bool, "text": the statement again (older readers),
           "status": pass, partial (held, not resolved), not-checked, fail, goal-met or goal-missed;
           a 'max' check also "E", "X", "N", "u_num", "uncertainty" (GCI), "resolved", "resolve_N";
           a 'runs' check "runs_total", "runs_failed"}
  STUDY (also the output of `activerod converge --out`, comparisons.study.summarise):
   {"case", "engine", "tier", "horizon", "finding", "params", "options", "versions",
    "requirement": REQUIREMENT, "goals": [CHECK, ...] (met/missed, apart from the requirement),
    "checks": requirement checks + goals (flat, older readers), "passed": bool,
    "layouts": {layout: {"links": [N...], "status": [run status...], "messages", "failed": [N...],
                         "errors": {metric: [value per N]} (chain against continuum: fitted, plotted),
                         "diagnostics": {metric: [...]} (engine health: energy balance, joint gap),
                         "references": {metric: [...]} (continuum values: v_ref, ref_*_stall_time),
                         "quantities": {metric: [...]} (chain values: q_exit_speed, stall_time),
                         "order": {error metric: {"order" (None below three N), "stderr", "estimate"
                                   (a 2-point estimate, never used by a check), "note", "points",
                                   "range", "local", "at_floor"}},
                         "richardson": {quantity: {"order", "limit" (None when withheld), "from",
                                        "range", "note" (why it is withheld)}},
                         "floor": {metric: {...}}, "runs": [per-run metrics],
                         "gci": {error metric: GCI or None}}},
   GCI = {"method" (three-grid, Fs 1.25; two-grid, Fs 3 with an assumed order), "fs", "p", "gci_fine",
          "asymptotic_ratio", "asymptotic", "f_ext", "f_fine", "u_gci", "floor", "u_num" (u_gci + floor),
          "from": [N], "N_fine", "status", "note"} (comparisons.metrics.convergence.numerical_uncertainty)
    "links", "errors", "order", "floor", "richardson" (the first layout's, at top level)}
  Metric names are those of the registry (comparisons.metric_registry; `activerod metrics`).
"""
from __future__ import annotations

import base64
import datetime as _dt
import json
import os
import platform
import sys
import threading
import time
from pathlib import Path


from ...continuum.rod import ParameterError
from ...multibody.engine import engine_names, get_engine
from ..cases.registry import CASES, CROSS_STUDY_ENGINE, get_case
from ..checks.requirements import overall, requirement
from ..report.console import print_report_summary
from ..report.html import write_html
from ..report.outputs import ensure_writable_dir
from ..report.pipeline import Graph, shape, shape_line
from ..report.vv import code_failures, code_verification, mark_statuses, vv_parts
from ..studies.walls import walls_specs
from ..study.cache import RunCache, artifact_key, run_key, versions
from ..study.executors import LazyExecutor
from ..study.runner import DETERMINISTIC_FAILURES, floor_probe_specs, jsonable, study_specs, summarise
from ..study.sizing import check_name


def machine() -> dict:
    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "python": sys.version.split()[0]}


def _plan(selected, engines, tier, plain=()):
    """(planned studies [(case, engine, specs)], studies with no runs at this tier [(case, engine)]).
    plain: engines named by the user that get the plain comparison on the cases of their kind where
    the case has no study of theirs (a plugin engine, say)."""
    plan, idle = [], []
    for case in selected:
        studies = [st for st in case.studies if st.engine in engines]
        have = {st.engine for st in studies}
        studies += [case.study(e, default=True) for e in plain
                    if e != "continuum" and e not in have and case.kind in get_engine(e).kinds]
        for st in studies:
            if st.links.get(tier):
                plan.append((case, st.engine, study_specs(case, st.engine, tier)))
            else:
                idle.append((case, st.engine))
    return plan, idle


# the largest N of the walls comparison per tier: the walls model at N = 128 costs minutes; 64
# shows its difference in the full tier, 32 keeps the quick tier near a minute
WALLS_MAX_N = {"quick": 32, "full": 64}


def _walls_links(case, engine, specs, tier) -> int | None:
    """N of a channel study's walls comparison (its finest N, at most WALLS_MAX_N); None elsewhere."""
    if "channel" not in case.study(engine, default=True).options:
        return None
    return min(max(x["links"] for x in specs), WALLS_MAX_N[tier])


def _study_runs(case, engine, specs, tier):
    """The runs a study's post-processing reads besides its own: the full tier's floor probes at
    its finest N (dt/2; 10 c_lat for MuJoCo), and for a channel study the literal walls beside the
    grooves at its finest N (at most WALLS_MAX_N[tier]). Returns (probes [(kind, layout, spec)], walls specs)."""
    probes = floor_probe_specs(case, engine, specs) if tier == "full" else []
    N = _walls_links(case, engine, specs, tier)
    return probes, (walls_specs(case, engine, N, tier) if N else [])


def _graph(plan, selected, engines, tier, cache, cpu) -> Graph:
    """Every run of the tier and the post-processing tasks built on them (study tables and figures,
    continuum checks), each task with the cache key that lets a later validate reuse it when its
    inputs (runs, parameters, code) are unchanged."""
    specs, needs, meta = [], [], []
    for case, engine, sp in plan:
        probes, walls = _study_runs(case, engine, sp, tier)
        needs.append(list(range(len(specs), len(specs) + len(sp) + len(probes) + len(walls))))
        specs += list(sp) + [p for *_, p in probes] + walls
        meta.append(probes)

    def make_task(i, res):
        case, engine, sp = plan[i]
        runs = res[:len(sp)]
        pr = [(k, lay, p, r) for (k, lay, p), r in zip(meta[i], res[len(sp):len(sp) + len(meta[i])])]
        reusable = all(r["status"] != "failed" or r.get("error_type") in DETERMINISTIC_FAILURES for r in runs)
        # keyed by what the runs contain, not only by what they were asked: a changed run entry
        # (recomputed, or edited by hand) recomputes the tables and figures built on it
        key = artifact_key("study", {"case": case.name, "engine": engine, "tier": tier,
                                     "runs": [[run_key(s), cache.checksum(run_key(s), r)] for s, r in zip(sp, runs)],
                                     "probes": [[run_key(p), cache.checksum(run_key(p), r)] for _, _, p, r in pr]})
        return {"kind": "study", "case": case.name, "engine": engine, "tier": tier, "specs": sp,
                "results": runs, "probes": pr, "key": key if reusable else None,
                "walls_links": _walls_links(case, engine, sp, tier), "cache": [str(cache.dir), cache.disabled]}
    extra = [{"kind": "continuum", "case": case.name, "tier": tier,
              "key": artifact_key("continuum", {"case": case.name, "params": case.resolved()})}
             for case in selected] if "continuum" in engines else []
    return Graph(specs, needs, make_task, extra, cache, cpu)


def _failed_post(statement, error) -> dict:
    chk = {"statement": "post-processing", "text": "post-processing", "ran": True, "passed": False,
           "value": None, "detail": error, "needs": None, "layout": None, "kind": "runs", "metric": "-",
           "finding": False, "goal": False, "status": "fail"}
    return requirement(statement, [chk])


def _study_doc(tk, res) -> dict:
    if "error" not in res:
        return res["doc"]
    st = get_case(tk["case"]).study(tk["engine"], default=True)
    req = _failed_post(st.requirement, res["error"])
    return {"case": tk["case"], "engine": tk["engine"], "tier": tk["tier"], "requirement": req, "goals": [],
            "finding": st.finding, "passed": False, "layouts": {}, "checks": req["checks"],
            "horizon": tk["specs"][0]["t_end"], "options": {}}


def _continuum_doc(tk, res) -> dict:
    if "error" not in res:
        return res["doc"]
    req = _failed_post(get_case(tk["case"]).requirement, res["error"])
    return {"requirement": req, "residuals": {}, "passed": False, "figure": None, "checks": req["checks"]}


def _collect(doc, name, label, part):
    """Failures, findings and goals of one requirement (continuum or a study) into the document."""
    req = part["requirement"]
    for c in req["checks"]:
        if c.get("finding"):
            doc["findings"].append(f"{name} [{label}, {c['layout']}]: {c['statement']}: "
                                   + (f"{c['detail']} -> {'holds' if c['passed'] else 'NOT reproduced'}"
                                      if c["ran"] else f"not run ({c['needs']})"))
        if c["ran"] and not c["passed"]:
            doc["failures"].append(f"{name} [{label}]: {c['statement']}" +
                                   (f" ({c['layout']})" if c.get("layout") else "") + f": {c['detail']}")
    for c in part.get("goals", []):
        doc["goals"].append(f"{name} [{label}, {c['layout']}]: {c['statement']}: " +
                            (f"{c['detail']} -> {'met' if c['passed'] else 'missed'}" if c["ran"]
                             else f"not run ({c['needs']})"))


def _assemble(doc, selected, tasks, done, idle, out_dir, single_file=False) -> dict:
    """The tasks' documents into doc; their files written into out_dir, or with single_file
    returned (name -> bytes) for the page to embed. Returns the files kept in memory."""
    per_case = {c.name: {} for c in selected}
    continuum_docs, files = {}, {}
    for tk, res in zip(tasks, done):
        for name, data in res.get("files", {}).items():
            if single_file:
                files[name] = base64.b64decode(data)
            else:
                (out_dir / name).write_bytes(base64.b64decode(data))
        if tk["kind"] == "study":
            per_case[tk["case"]][tk["engine"]] = _study_doc(tk, res)
        else:
            continuum_docs[tk["case"]] = _continuum_doc(tk, res)
    for case, engine in idle:       # no runs at this tier: every check listed with what it needs
        per_case[case.name][engine] = jsonable(summarise(case, engine, doc["tier"], [], []))
    statuses = []
    for case in selected:
        entry = {"title": case.title, "kind": case.kind, "figure": case.figure, "requirement": case.requirement,
                 "params": dict(case.params), "studies": per_case[case.name]}
        if case.name in continuum_docs:
            entry["continuum"] = continuum_docs[case.name]
            _collect(doc, case.name, "continuum", entry["continuum"])
            statuses.append(entry["continuum"]["requirement"]["status"])
        for eng, s in per_case[case.name].items():
            _collect(doc, case.name, eng, s)
            statuses.append(s["requirement"]["status"])
            for lay, d in s["layouts"].items():
                doc["failures"] += [f"{case.name} [{eng}]: run failed: {lay} N={n}: {m}"
                                    for n, m, st in zip(d["links"], d["messages"], d["status"]) if st == "failed"]
        doc["cases"][case.name] = entry
    doc["statuses"] = statuses
    doc["overall"] = overall(statuses)
    doc["passed"] = not doc["failures"]
    return files


def _glossary(doc) -> dict:
    from ..metrics.registry import glossary
    shown = set()
    for c in doc["cases"].values():
        for s in c["studies"].values():
            for d in s["layouts"].values():
                for g in ("errors", "diagnostics", "references", "quantities"):
                    shown.update(d.get(g, {}))
    return glossary(shown)


def _extra_sections(out_dir, tier, jobs, cache, ex, engines, limits=False) -> dict:
    """The studies across cases: in the full tier the lateral-force budget (contact-model chains
    against the continuum's required lateral friction); with limits=True (the limits tier) the
    free-path double limit N -> infinity, then c_lat -> infinity (comparisons.limits, several
    minutes). A section that fails is recorded with its error; the report goes on."""
    out = {}
    if tier == "full" and CROSS_STUDY_ENGINE["lateral_force_budget"] in engines:
        from ..report.sections import budget_section
        try:
            out["lateral_force_budget"] = jsonable(budget_section(out_dir, tier, jobs, cache, executor=ex))
        except Exception as exc:   # recorded in the report, the others carry on
            out["lateral_force_budget"] = {"error": f"{type(exc).__name__}: {exc}"}
    if tier == "full" and CROSS_STUDY_ENGINE["outside_reference"] in engines:
        from ..report.outside import outside_section
        try:
            out["outside_model"] = outside_section(out_dir, tier, cache, ex)
        except Exception as exc:   # recorded in the report, the others carry on
            out["outside_model"] = {"error": f"{type(exc).__name__}: {exc}"}
    if limits and CROSS_STUDY_ENGINE["free_path_limits"] in engines:
        from ..report.sections import limits_section
        try:
            out["free_path_limits"] = jsonable(limits_section(out_dir, "full", jobs, cache))
        except Exception as exc:
            out["free_path_limits"] = {"error": f"{type(exc).__name__}: {exc}"}
    return out


def _code_verification(tier, engines, cache, ex) -> dict:
    """comparisons.report.vv.code_verification; one that fails to compute is recorded, the report goes on."""
    try:
        return code_verification(tier, engines, cache, ex)
    except Exception as exc:   # recorded in the report (a failure), the others carry on
        return {"statement": "", "status": "fail", "error": f"{type(exc).__name__}: {exc}"}


def _selection(cases, engines, tier):
    """The cases and engines asked for, each name checked (UnknownNameError with the nearest valid
    name); a selection with nothing to run or check at this tier is a ParameterError, not an
    empty report."""
    valid = ["continuum", *engine_names()]
    for name in cases or ():
        check_name("case", name, list(CASES))
    for name in engines or ():
        check_name("engine", name, valid)
    selected = [get_case(n) for n in dict.fromkeys(cases or list(CASES))]
    named = tuple(engines or ())
    engines = list(dict.fromkeys(engines or valid))
    plan, idle = _plan(selected, engines, tier, plain=named)
    if not plan and not idle and "continuum" not in engines:
        raise ParameterError(f"nothing to run: no study of engine(s) {', '.join(engines)} on case(s) "
                             f"{', '.join(c.name for c in selected)}; `activerod cases` lists the studies")
    return selected, engines, plan, idle


def _finish(doc, extra, code) -> None:
    """The cross-case requirements and code verification into the overall status, failures and the
    three V&V parts, then the glossary."""
    statuses = doc.pop("statuses")
    for key, part in (("lateral_force_budget", "requirement"), ("free_path_limits", "requirement"),
                      ("free_path_limits", "layer_requirement")):
        req = (extra.get(key) or {}).get(part)
        if req:
            statuses.append(req["status"])
            doc["findings" if req.get("finding") else "goals"].append(f"{key}: {req['statement']} -> {req['status']}")
        elif part == "requirement" and (extra.get(key) or {}).get("error"):
            doc["failures"].append(f"{key}: {extra[key]['error']}")
    goals = (extra.get("free_path_limits") or {}).get("layer_goals") or []
    if goals:                           # the tail-layer model's goals: listed, they fail nothing
        met = sum(bool(c.get("passed")) for c in goals if c.get("ran"))
        doc["goals"].append(f"free_path_limits: the tail-layer model within a quarter of the tail-free gap: "
                            f"{met} of {sum(bool(c.get('ran')) for c in goals)} met")
    out_req = (extra.get("outside_model") or {}).get("requirement")
    if out_req:                         # a goal: an outside code's agreement is listed, it fails nothing
        doc["goals"].append(f"outside_model: {out_req['statement']} -> {out_req['status']}")
    doc["failures"] += code_failures(code)
    doc["overall"] = overall(statuses)
    doc["passed"] = not doc["failures"]
    mark_statuses(doc)
    doc.update(vv_parts(doc, code, [k for k in ("lateral_force_budget", "free_path_limits", "outside_model")]))
    doc["glossary"] = _glossary(doc)


def _take_section_figures(extra, out_dir: Path, files: dict) -> None:
    """A single-file page embeds the cross-case sections' figures too (the sections draw them into
    out_dir): read into files and removed from the folder, so that only the page stays."""
    for sec in extra.values():
        names = [f.get("file") for f in (sec or {}).get("figures") or []] + [(sec or {}).get(k)
                                                                           for k in ("figure", "layer_figure")]
        for name in filter(None, names):
            p = out_dir / name
            if p.is_file() and name not in files:
                files[name] = p.read_bytes()
                p.unlink()


def _write(doc, out_dir: Path, single_file: bool, files: dict) -> None:
    """The summary and the timing lines on the terminal, then metrics.json and the page."""
    cpu, phases = doc["cpu_by_engine"], doc["wall_by_phase"]
    print_report_summary(doc)          # the verdicts reach the terminal before any file is written
    print(f"wall time {doc['wall_time']:.1f} s ("
          + ", ".join(f"{k} {v:.1f}" for k, v in phases.items()) + "); CPU by engine (new runs): "
          + ", ".join(f"{k} {v:.1f} s" for k, v in cpu.items()))
    print("tier shape: " + shape_line(doc["task_wall"], cpu))
    with open(out_dir / "metrics.json", "w") as fh:
        json.dump(jsonable(doc), fh, indent=1)
    page = write_html(jsonable(doc), out_dir, single_file=single_file, files=files)
    if single_file:
        print(f"wrote {page} ({page.stat().st_size / 1e6:.1f} MB, its {len(files)} figures and model files "
              f"inside) and {out_dir / 'metrics.json'}")
    else:
        print(f"wrote {page}, {out_dir / 'metrics.json'} and {len(list(out_dir.glob('*.png')))} figures")


def validate(quick=False, out="report", jobs=2, cases=None, engines=None, scheduler=None, cache_dir=None,
             no_cache=False, single_file=False, limits=False) -> int:
    """Run the tier's studies and continuum checks, write DIR/metrics.json, report.html (figures
    beside it, or embedded with single_file) and the figures, print the summary; 0 when no
    requirement fails and no run fails, 1 otherwise."""
    t_start = time.perf_counter()
    tier = "quick" if quick else "full"
    selected, engines, plan, idle = _selection(cases, engines, tier)
    out_dir = Path(out)
    ensure_writable_dir(out_dir)
    cache = RunCache(cache_dir, disabled=no_cache)
    doc = {"schema": 1, "tier": tier, "generated": _dt.datetime.now().isoformat(timespec="seconds"),
           "versions": versions(), "machine": machine(), "cases": {}, "failures": [], "findings": [], "goals": []}
    ex = LazyExecutor(jobs, scheduler)     # a rerun that finds everything cached starts no workers
    phases, t_phase = {}, t_start

    def phase(name):                   # wall time of each phase [s], in the summary and metrics.json
        nonlocal t_phase
        now = time.perf_counter()
        phases[name] = now - t_phase
        t_phase = now

    phase("set-up")
    cpu, cross = {}, {}

    def cross_case():
        cross["extra"] = _extra_sections(out_dir, tier, jobs, cache, ex, engines, limits)
        cross["code"] = _code_verification(tier, engines, cache, ex)
    # with workers elsewhere the cross-case sections run beside the studies (their runs share the
    # pool); in one process they come after, since figures are drawn here and pyplot is not thread-safe
    beside = threading.Thread(target=cross_case, daemon=True) if ex.elsewhere else None
    try:
        if beside is not None:
            beside.start()
        # a study's figures and checks start when its own runs are done, beside the other runs:
        # "runs" ends with the last run, "figures and checks" is what is left after it
        graph = _graph(plan, selected, engines, tier, cache, cpu).run(ex, desc=f"validate ({tier})")
        phases["runs"] = max(0.0, (graph.t_runs_done or t_phase) - t_phase)
        t_phase += phases["runs"]
        phase("figures and checks")
        beside.join() if beside is not None else cross_case()
        phase("cross-case sections")
    finally:
        ex.close()
    extra, code = cross["extra"], cross["code"]
    files = _assemble(doc, selected, graph.tasks, graph.done, idle, out_dir, single_file)
    doc.update(extra)
    if single_file:
        _take_section_figures(extra, out_dir, files)
    _finish(doc, extra, code)
    doc["cpu_by_engine"] = cpu
    doc["task_wall"] = shape(graph, ex.slots or jobs or 1)
    phase("summary")
    doc["wall_by_phase"] = phases
    doc["wall_time"] = time.perf_counter() - t_start
    _write(doc, out_dir, single_file, files)
    return 0 if doc["passed"] else 1
