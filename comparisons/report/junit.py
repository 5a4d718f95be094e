"""JUnit XML from a metrics.json document (`activerod validate --junit FILE`): one testcase per check
of every requirement and goal (continuum, each engine's study, the cross-case sections), a failed check
a <failure>, a check that cannot run at this tier a <skipped> with what it needs, a missed goal a
<skipped type="goal-missed"> (a goal never fails the report); the verdicts' one naming, shared with
the pytest plugin (activerod.pytest_plugin)."""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

SECTIONS = ("lateral_force_budget", "free_path_limits")      # the cross-case sections with a requirement


def check_label(check: dict, goal: bool) -> str:
    """'requirement/STATEMENT [layout]' or 'goal/STATEMENT [layout]': a check's name within its part."""
    where = f" [{check['layout']}]" if check.get("layout") else ""
    return f"{'goal' if goal else 'requirement'}/{check['statement']}{where}"


def unique(names: list) -> list:
    """The names with ' #2', ' #3' ... appended to repeats, in order (two checks may read alike)."""
    seen, out = {}, []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        out.append(n if seen[n] == 1 else f"{n} #{seen[n]}")
    return out


def verdict(check: dict) -> tuple:
    """(outcome, message): 'passed', 'failed' (a requirement check that ran and did not hold),
    'skipped' (it could not run: the message says what it needs) or 'missed' (a goal not met)."""
    if not check.get("ran"):
        return "skipped", check.get("needs") or "not run"
    if check.get("passed"):
        return "passed", check.get("detail") or ""
    return ("missed" if check.get("goal") else "failed"), check.get("detail") or ""


def part_rows(case: str, part: str, doc_part: dict) -> list:
    """One row per check of a part (the continuum's, an engine's study, a section): suite, name,
    check, outcome, message, in the document's order."""
    checks = [(c, False) for c in doc_part.get("requirement", {}).get("checks", [])]
    checks += [(c, True) for c in doc_part.get("goals", [])]
    names = unique([check_label(c, g) for c, g in checks])
    rows = []
    for (c, _), n in zip(checks, names):
        outcome, message = verdict(c)
        rows.append({"suite": f"{case}/{part}", "name": f"{case}/{part}/{n}", "check": c, "outcome": outcome,
                     "message": message})
    return rows


def check_rows(doc: dict) -> list:
    """Every check of a metrics.json document as a row (part_rows), case by case, then the sections;
    a section that failed with an error is one failed row."""
    rows = []
    for case, entry in doc.get("cases", {}).items():
        if entry.get("continuum"):
            rows += part_rows(case, "continuum", entry["continuum"])
        for engine, study in entry.get("studies", {}).items():
            rows += part_rows(case, engine, study)
    for key in SECTIONS:
        sec = doc.get(key) or {}
        if sec.get("requirement"):
            rows += part_rows(key, "section", sec)
        if sec.get("layer_requirement"):     # the free-path limits' tail-layer model, its own suite
            rows += part_rows(key, "tail-layer", {"requirement": sec["layer_requirement"],
                                                  "goals": sec.get("layer_goals") or []})
        elif sec.get("error"):
            err = {"statement": "the section runs", "ran": True, "passed": False, "detail": sec["error"]}
            rows += [{"suite": f"{key}/section", "name": f"{key}/section/requirement/the section runs",
                      "check": err, "outcome": "failed", "message": sec["error"]}]
    return rows


def junit_tree(doc: dict) -> ET.ElementTree:
    """<testsuites> with one <testsuite> per case and part, one <testcase> per check."""
    top = ET.Element("testsuites", name=f"activerod validate ({doc.get('tier', '?')} tier)")
    suites = {}
    for row in check_rows(doc):
        suite = suites.get(row["suite"])
        if suite is None:
            suite = suites[row["suite"]] = ET.SubElement(top, "testsuite", name=row["suite"])
        case = ET.SubElement(suite, "testcase", classname=row["suite"].replace("/", "."),
                             name=row["name"].split("/", 2)[2])
        outcome, message = row["outcome"], row["message"]
        if outcome == "failed":
            ET.SubElement(case, "failure", message=message, type="check-failed").text = message
        elif outcome == "skipped":
            ET.SubElement(case, "skipped", message=message, type="not-run")
        elif outcome == "missed":
            ET.SubElement(case, "skipped", message=f"goal missed: {message}", type="goal-missed")
    for el in [top, *suites.values()]:
        cases = list(el.iter("testcase"))
        el.set("tests", str(len(cases)))
        el.set("failures", str(sum(c.find("failure") is not None for c in cases)))
        el.set("skipped", str(sum(c.find("skipped") is not None for c in cases)))
        el.set("errors", "0")
    if doc.get("wall_time") is not None:
        top.set("time", f"{float(doc['wall_time']):.3f}")
    ET.indent(top)
    return ET.ElementTree(top)


def write_junit(metrics_path, junit_path) -> Path:
    """Read metrics.json at metrics_path, write the JUnit XML at junit_path; returns its path."""
    doc = json.loads(Path(metrics_path).read_text())
    path = Path(junit_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    junit_tree(doc).write(path, encoding="utf-8", xml_declaration=True)
    return path
