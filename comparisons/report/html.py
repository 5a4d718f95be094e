"""The validation report page (report.html) from the metrics.json document: a how-to-read note, a
table of contents, the summary, then code verification, solution verification and validation (per
case its requirements, tables with metrics as rows and N as columns, every figure with its caption;
the cross-case sections), and the glossary. Figures are files beside the page, or embedded."""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from .outputs import PageFiles, optimised_png
from .page_parts import STATUSES, TERMS, badge as _badge, code_section, fmt as _fmt, glossary_section
from .page_parts import solution_section, term, validation_intro

READS_REQUIREMENTS = True   # reads requirement objects {"statement", "status", "checks"} (and plain text)

CSS = """*{box-sizing:border-box}
body{font-family:system-ui,sans-serif;max-width:1100px;margin:1.5em auto;padding:0 16px;color:#222;line-height:1.4}
h1{font-size:1.6em}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:2em}h3{margin-top:1.4em}
table{border-collapse:collapse;margin:.6em 0;max-width:100%;table-layout:auto}
td,th{border:1px solid #ccc;padding:3px 6px;font-size:13px;vertical-align:top;overflow-wrap:break-word}
td.nw{white-space:nowrap}
th{background:#f3f3f3;text-align:left}td.num{text-align:right;white-space:nowrap;font-variant-numeric:tabular-nums}
table.wide{width:100%}.scroll{max-width:100%;overflow-x:auto}
.st{display:inline-block;padding:0 .45em;border-radius:3px;font-weight:bold;font-size:12px;white-space:nowrap}
.pass{background:#e2f3e2;color:#176e17}.partial{background:#fff2cc;color:#7a5b00}
.not-checked{background:#eee;color:#555}.fail{background:#fbe0e0;color:#b00}
.finding{background:#f6e7d2;color:#8a4b00}.goal-met{background:#e2f3e2;color:#176e17}
.goal-missed{background:#f6e7d2;color:#8a4b00}
figure{margin:1em 0;max-width:100%}img{max-width:100%;height:auto;border:1px solid #eee}
figcaption{font-size:12.5px;color:#444;max-width:60em}
code{background:#f6f6f6;padding:1px 3px}.small{font-size:12px;color:#555}
nav ol{font-size:14px;columns:2;column-gap:3em;padding-left:2.5em}nav li{break-inside:avoid}
details{margin:.4em 0}summary{cursor:pointer;color:#225}.howto{background:#f7f9fc;border:1px solid #dde3ee;
padding:.6em 1em;border-radius:4px;font-size:14px}dl.gloss dt{font-weight:bold;margin-top:.4em}
dl.gloss dd{margin:0 0 0 1.5em;font-size:13.5px}a.term{color:inherit;text-decoration:underline dotted}"""

HOWTO = f"""<div class='howto'><b>How to read this report.</b> It has three parts. <i>Code verification</i>:
does the code solve its equations (manufactured solutions, engine conformance)? <i>Solution verification</i>:
how large is the numerical error of each result ({term('GCI')}, the grid convergence index over N, plus the
time-step floor: {term('u_num')})? <i>Validation</i>: how far is each chain from the continuum (the error
{term('E')} against its tolerance {term('X')} and u_num)? Each case is a problem of the paper
(Cicconofri &amp; DeSimone, Proc. R. Soc. A 2015). The <i>continuum</i> section checks the model against the
paper's closed forms (corrected where the printed ones are wrong) and shows the replica of the paper's figure
beside its caption. Each <i>chain</i> section runs N-link chains (pymunk in a channel, MuJoCo on a plane) with the
same alpha(s,t) and initial state ({term('uniform')}, {term('end-corrected')} and {term('tiled')} layouts; the
{term('tail-free')} continuum beside the paper's where a free tail matters) and compares them with the continuum
direct solution, forces as the {term('weak force')} and {term('window resultants')}: its requirement is a
list of checks, each <span class='st pass'>pass</span>, <span class='st partial'>partial</span> (all checks that
could run held; others need a finer N or the full tier, or hold only within u_num: {term('not resolved')}), <span class='st not-checked'>not-checked</span> (none
could run here) or <span class='st fail'>fail</span>. A <span class='st finding'>finding</span> is a measured
departure from the paper, held by checks like any requirement. Errors are dimensionless (see each metric's
label); tables list one metric per row and one N per column, with the order p fitted over at least three N
(a 2-point value is marked {term('est.')}), GCI_fine and u_num at the finest N; Richardson limits of a
quantity {term('Q')} below. Every term is in the <a href='#glossary'>glossary</a>. Figures: log-log convergence panels with slope-1 and slope-2 guides,
s0(t) of the chains against the continuum (stall times marked), the rod snapshots as in the paper, and, for
free-path findings, an animation.</div>"""

def _label(name: str, glossary: dict) -> str:
    g = glossary.get(name) if glossary else None
    if g and g.get("label"):
        return g["label"]
    try:
        from ..metrics.registry import label
        return label(name)
    except Exception:   # a name the registry does not know (or an older registry): the name itself
        return name


def _img(src_files: PageFiles, name: str, single_file: bool, alt: str) -> str:
    if single_file:
        gif = name.lower().endswith(".gif")
        data = src_files.read(name) if gif else optimised_png(src_files.read(name))
        src = f"data:{'image/gif' if gif else 'image/png'};base64,{base64.b64encode(data).decode()}"
    else:
        src = html.escape(name)
    return f'<img src="{src}" alt="{html.escape(alt)}" loading="lazy">'


def _model_link(out_dir: PageFiles, mf: dict, single_file: bool) -> str:
    """A study's MJCF model file: a link beside the page (a data: URI with single_file)."""
    name = mf["file"]
    if single_file:
        href = "data:application/xml;base64," + base64.b64encode(out_dir.read(name)).decode()
    else:
        href = html.escape(name)
    what = ("the MuJoCo-native drag chain (lateral drag as site actuators)" if mf.get("model") == "native"
            else "the contact model (a skate per link)")
    return (f"<p class='small'>Model file: <a href=\"{href}\" download=\"{html.escape(name)}\">{html.escape(name)}</a> "
            f"(MJCF, N = {_fmt(mf.get('links'))}, {html.escape(str(mf.get('layout')))}, dt = {_fmt(mf.get('dt'))} s: "
            f"{what}, the drive as position actuators on the bending tendons, the initial state as keyframe "
            f"'initial'; <code>python -m mujoco.viewer --mjcf={html.escape(name)}</code>)</p>")


def _req(obj, passed=None, finding=False):
    """(statement, status, checks) of a requirement object, or of an older plain-text requirement."""
    if isinstance(obj, dict):
        return obj.get("statement", ""), obj.get("status", "not-checked"), obj.get("checks", [])
    status = "not-checked" if passed is None else ("pass" if passed else "fail")
    return str(obj or ""), status, []


def _check_status(chk) -> str:
    """The check's own status word (metrics.json's), or the one its ran/passed give an older document."""
    if chk.get("status"):
        return chk["status"]
    if chk.get("ran") is False or chk.get("passed") is None:
        return "not-checked"
    if chk.get("goal"):
        return "goal-met" if chk.get("passed") else "goal-missed"
    if chk.get("ran") is False or chk.get("passed") is None:
        return "not-checked"
    return "pass" if chk.get("passed") else "fail"


def _checks_table(checks, with_layout=True) -> str:
    if not checks:
        return ""
    rows = ["<table class='wide'><tr><th>check</th>" + ("<th>layout</th>" if with_layout else "") +
            "<th>value</th><th>detail</th><th>status</th></tr>"]
    for c in checks:
        st = _check_status(c)
        text = c.get("statement") or c.get("text", "")
        ran = c.get("ran", True)
        tag = " " + _badge("finding") if c.get("finding") and ran else ""   # a finding only where it ran
        detail = c.get("detail") if ran else (c.get("needs") or c.get("detail"))
        value = (f"{c['runs_total'] - c['runs_failed']} of {c['runs_total']}" if c.get("runs_total") is not None
                 else _fmt(c.get("value")))
        rows.append(f"<tr data-ran='{int(bool(ran))}'><td>{html.escape(text)}{tag}</td>" +
                    (f"<td>{_fmt(c.get('layout'))}</td>" if with_layout else "") +
                    f"<td class='num'>{value}</td><td>{html.escape(str(detail or ''))}</td>"
                    f"<td>{_badge(st)}</td></tr>")
    rows.append("</table>")
    return "".join(rows)


def _order_cell(o, all_two_point=False) -> str:
    """The fitted order (+- its standard error); a 2-point estimate marked est., unless the column's
    head already says every order of the table is one."""
    if not o:
        return "-"
    if o.get("order") is not None:
        se = f" &plusmn; {o['stderr']:.2f}" if o.get("stderr") is not None else ""
        return _fmt(float(o["order"])) + se
    if o.get("estimate") is not None:
        return _fmt(float(o["estimate"])) + ("" if all_two_point else " <i>est.</i>")
    return "-"


def _order_head(d) -> tuple:
    """(column head, every order a 2-point estimate) of a layout's table."""
    orders = [o for o in (d.get("order") or {}).values() if o]
    two = bool(orders) and all(o.get("order") is None and o.get("estimate") is not None for o in orders)
    if not two:
        return "order p", False
    pts = next((o.get("points") for o in orders if o.get("points")), [])
    return f"order p (two-point, N = {_fmt(pts)}: the asymptotic range holds two of these N)", True


def _gci_cells(u) -> str:
    if not u:
        return "<td class='num'>-</td><td class='num'>-</td>"
    two = "" if u.get("method") == "three-grid" else " <i>2-pt</i>"
    return (f"<td class='num'>{_fmt(u.get('gci_fine'))}{two}</td>"
            f"<td class='num'>{_fmt(u.get('u_num'))}</td>")


def _run_message(st, msg) -> str:
    """A run's message for the page: a stall is the physical outcome a stall check expects, not a
    failure, so the engine's 'failed' wording of the head-first condition is not shown for it."""
    if st == "stalled":
        return "stalled: " + msg.replace(": the head-first motion (headfirst) failed", "") + \
            " (s0' fell to the stall speed: the head-first motion ended)"
    return msg


def _layout_table(lay, d, glossary) -> str:
    """One layout's numbers: a row per metric, a column per N, then the fitted order."""
    N = d.get("links", [])
    head, two = _order_head(d)
    lay_t = term(lay) if lay in TERMS else html.escape(lay)
    h = [f"<p><b>layout {lay_t}</b></p><div class='scroll'><table><tr><th>metric</th>" +
         "".join(f"<th>N = {n}</th>" for n in N) + f"<th>{html.escape(head)}</th><th>{term('GCI', 'GCI_fine')}</th>"
         f"<th>{term('u_num')}</th></tr>"]
    groups = [("errors", "chain against continuum"), ("quantities", "chain values"),
              ("references", "continuum values"), ("diagnostics", "engine diagnostics")]
    for key, what in groups:
        block = d.get(key) or {}
        if not block:
            continue
        if key != "errors" or any(k in d for k in ("quantities", "references", "diagnostics")):
            h.append(f"<tr><th colspan='{len(N) + 4}'>{html.escape(what)}</th></tr>")
        for name, vals in block.items():
            order = _order_cell(d.get("order", {}).get(name), two) if key == "errors" else ""
            g = _gci_cells((d.get("gci") or {}).get(name)) if key == "errors" else "<td></td><td></td>"
            h.append(f"<tr><td title='{html.escape(name)}'>{term(name, _label(name, glossary))}</td>" +
                     "".join(f"<td class='num'>{_fmt(v)}</td>" for v in vals) + f"<td class='num'>{order}</td>{g}</tr>")
    cpu = [r.get("cpu") for r in d.get("runs", [])]
    if any(c is not None for c in cpu):
        h.append("<tr><td>cpu [s]</td>" + "".join(f"<td class='num'>{_fmt(c)}</td>" for c in cpu) +
                 "<td></td><td></td><td></td></tr>")
    if d.get("status"):
        h.append("<tr><td>run status</td>" + "".join(f"<td>{html.escape(str(s))}</td>" for s in d["status"]) +
                 "<td></td><td></td><td></td></tr>")
    h.append("</table></div>")
    for name, fl in (d.get("floor") or {}).items():
        if fl.get("at_floor") or name in ("s0", "exit_speed", "force_weak", "head_path"):
            sens = "".join(f"; {what or kind}: {fl[kind + '_sensitivity']:.2g}"
                           for kind, what in (fl.get("probes") or {}).items()
                           if fl.get(kind + "_sensitivity") is not None)
            h.append(f"<p class='small'>floor of {html.escape(_label(name, glossary))}: {_fmt(fl.get('value'))}, "
                     f"{html.escape(fl.get('explain', ''))}{html.escape(sens)}"
                     + (" <b>: the finest N is at this floor</b>" if fl.get("at_floor") else "") + "</p>")
    for q, r in (d.get("richardson") or {}).items():
        if r:
            h.append(f"<p class='small'>Richardson extrapolation of {term('Q')} = {html.escape(q)} "
                     f"(N = {_fmt(r.get('from'))}): "
                     f"limit {_fmt(r.get('limit'))}, order {_fmt(r.get('order'))} {html.escape(r.get('note') or '')}</p>")
    for n, st, msg in zip(N, d.get("status", []), d.get("messages", [])):
        if st != "completed" and msg:
            h.append(f"<p class='small'>N = {n}: {html.escape(_run_message(st, msg))}</p>")
    return "".join(h)


def _figure(out_dir: PageFiles, name: str, caption: str, single_file: bool) -> str:
    if not out_dir.has(name):
        return f"<p class='small'>{html.escape(caption)}</p>" if caption else ""
    return (f"<figure>{_img(out_dir, name, single_file, name)}<figcaption>{html.escape(caption)}"
            f"</figcaption></figure>")


def _continuum_caption(name: str) -> str:
    try:
        from ..cases.registry import get_case
        from ..figures.study_figures import continuum_caption
        return continuum_caption(get_case(name))
    except Exception:   # a case this version does not know: a plain caption
        return f"Continuum direct solution of {name} at its snapshot times."


def _summary_rows(doc):
    for name, c in doc["cases"].items():
        cc = c.get("continuum")
        if cc:
            st, status, _ = _req(cc.get("requirement", c.get("requirement")), cc.get("passed"))
            yield name, "continuum", st or c.get("requirement", ""), status, False
        for eng, s in c.get("studies", {}).items():
            st, status, _ = _req(s.get("requirement"), s.get("passed"))
            yield name, f"{eng} chain", st, status, bool(s.get("finding"))


# sections of the full tier beyond the cases: (metrics.json key, title)
EXTRA_SECTIONS = (("lateral_force_budget", "Lateral-force budget"),
                  ("free_path_limits", "Free-path double limit: N to infinity, then c_lat to infinity"),
                  ("outside_model", "An outside model: a rod code nobody here wrote, beside the built-in chain"))


def _extra_section(key, title, sec, out_dir, single_file) -> str:
    """A study across cases (the lateral-force budget): its statements, its tables, its figures."""
    h = [f"<h2 id='{key}'>{html.escape(title)}</h2>"]
    if sec.get("error"):
        return h[0] + f"<p>{_badge('fail')} the section could not be computed: {html.escape(sec['error'])}</p>"
    h += [f"<p>{html.escape(t)}</p>" for t in sec.get("statements") or []]
    if sec.get("requirement"):
        req = sec["requirement"]
        h.append(f"<p>{html.escape(req.get('statement', ''))} {_badge(req.get('status', 'not-checked'))}</p>")
        h.append(_checks_table(req.get("checks") or []))
    for case, rows in (sec.get("tables") or {}).items():
        h.append(f"<p><b>{html.escape(case)}</b>: s0 at the horizon and stall time, per layout, c_lat and N</p>")
        h.append("<table><tr><th>layout</th><th>c_lat [N s/m^2]</th><th>N</th><th>s0 end [m]</th>"
                 "<th>stall [s]</th><th>s0 error vs paper</th><th>vs tail-free</th></tr>" + "".join(
                     f"<tr><td>{html.escape(str(r.get('layout')))}</td><td>{_fmt(r.get('c_lat'))}</td>"
                     f"<td>{_fmt(r.get('N'))}</td><td>{_fmt(r.get('s0_end'))}</td><td>{_fmt(r.get('stall_time'))}</td>"
                     f"<td>{_fmt(r.get('s0_err_paper'))}</td><td>{_fmt(r.get('s0_err_free'))}</td></tr>"
                     for r in rows) + "</table>")
    if sec.get("figure"):
        h.append(_figure(out_dir, sec["figure"], "s0 error of the chains' N -> infinity limits against the paper's "
                         "and the tail-free continuum as c_lat grows, against l/L (l = (EJ/(c_lat V))^(1/3)).",
                         single_file))
    if sec.get("layer_requirement"):      # the free-path section's third continuum (docs/tail-layer.md)
        req = sec["layer_requirement"]
        h.append(f"<p>{html.escape(req.get('statement', ''))} {_badge(req.get('status', 'not-checked'))}</p>")
        h.append(_checks_table(req.get("checks") or []))
    if sec.get("layer_goals"):
        h.append("<p>Goals (listed apart, a miss fails nothing): the tail-layer model within a quarter of the "
                 "tail-free model's gap</p>")
        h.append(_checks_table(sec["layer_goals"]))
    if sec.get("layer_figure"):
        h.append(_figure(out_dir, sec["layer_figure"], sec.get("layer_caption") or "", single_file))
    budgets = sec.get("budgets") or {}
    if budgets:
        h.append("<table><tr><th>case</th><th>continuum</th><th>status</th><th>max |f| [N/m]</th>"
                 "<th>mu_lat required</th></tr>")
        for case, b in budgets.items():
            for tail, v in (b.get("variants") or {}).items():
                h.append(f"<tr><td class='nw'>{html.escape(case)}</td><td>{'paper' if tail == 'paper' else 'tail-free'}"
                         f"</td><td>{html.escape(str(v.get('status')))}</td><td>{_fmt(v.get('max_f'))}</td>"
                         f"<td>{_fmt(v.get('mu_lat_required'))}</td></tr>")
        h.append("</table>")
    per_n = (sec.get("sweep") or {}).get("per_n") or {}
    if per_n:
        h.append("<table><tr><th>N</th><th>measured threshold mu_lat (aligned head path at 1 % of L)</th>"
                 "<th>/ required (paper's model)</th></tr>")
        req = (sec.get("sweep") or {}).get("mu_lat_required")
        req = req.get("paper") if isinstance(req, dict) else req
        for N, d in per_n.items():
            t = ((d.get("threshold") or {}).get("path_paper") or {}).get("mu_lat")
            ratio = t / req if (t is not None and req) else None
            h.append(f"<tr><td>{html.escape(str(N))}</td><td>{_fmt(t)}</td><td>{_fmt(ratio)}</td></tr>")
        h.append("</table>")
    for f in sec.get("figures") or []:
        h.append(_figure(out_dir, f["file"], f.get("caption", ""), single_file))
    return "\n".join(h)


def _toc(doc) -> list:
    toc = ["<nav><h2>Contents</h2><ol><li><a href='#summary'>Summary</a></li>"]
    for key, title in (("code_verification", "Part 1. Code verification"),
                       ("solution_verification", "Part 2. Solution verification"), ("validation", "Part 3. Validation")):
        if doc.get(key):
            toc.append(f"<li><a href='#{key}'>{html.escape(title)}</a></li>")
    for name, c in doc["cases"].items():
        toc.append(f"<li><a href='#{html.escape(name)}'>{html.escape(name)}</a>: {html.escape(c.get('title', ''))}</li>")
    for key, title in EXTRA_SECTIONS:
        if doc.get(key):
            toc.append(f"<li><a href='#{key}'>{html.escape(title)}</a></li>")
    toc.append("<li><a href='#glossary'>Glossary</a></li><li><a href='#versions'>Versions and machine</a></li></ol></nav>")
    return toc


NOT_RUN = ": not run ("     # how validate writes a finding or goal that did not run at this tier


def _lists(doc) -> list:
    """Findings and goals that ran (the others counted, each listed in its case), then failures."""
    h = []
    for title, key in (("Findings (departures from the paper, measured and held by checks)", "findings"),
                       ("Goals (aspirations beyond the requirements)", "goals"), ("Failures", "failures")):
        items = [t if isinstance(t, str) else json.dumps(t) for t in doc.get(key) or []]
        ran = [t for t in items if key == "failures" or NOT_RUN not in t]
        idle = len(items) - len(ran)
        if items:
            h.append(f"<h3>{title}</h3>" + ("<ul>" + "".join(f"<li>{html.escape(t)}</li>" for t in ran) + "</ul>"
                                            if ran else "")
                     + (f"<p class='small'>{idle} more not checked at this tier {_badge('not-checked')} "
                        "(each listed with what it needs in its case's table)</p>" if idle else ""))
    return h


def write_html(doc: dict, out_dir: Path, single_file: bool = False, files: dict | None = None) -> Path:
    """Write out_dir/report.html; figures are referenced beside it, or embedded with single_file
    (PNGs as palette PNGs), read from files (name -> bytes) when given, else from out_dir."""
    page = Path(out_dir) / "report.html"
    out_dir = PageFiles(out_dir, files if single_file else None)
    glossary = doc.get("glossary") or {}
    h = ["<!doctype html><html><head><meta charset='utf-8'><meta name='viewport' "
         "content='width=device-width,initial-scale=1'><title>activerod validation report</title>"
         f"<style>{CSS}</style></head><body>", "<h1>activerod validation report</h1>"]
    ov = doc.get("overall") or {}
    overall = ov.get("status") or ("pass" if doc.get("passed") else "fail")
    counts = ", ".join(f"{k} {v}" for k, v in (ov.get("counts") or {}).items())
    h.append(f"<p>Tier <b>{_fmt(doc.get('tier'))}</b>, generated {_fmt(doc.get('generated'))}, wall time "
             f"{_fmt(doc.get('wall_time'))} s. Overall: {_badge(overall)}"
             + (f" <span class='small'>({html.escape(counts)})</span>" if counts else "") + "</p>")
    h.append(HOWTO)
    h += _toc(doc)
    h.append("<h2 id='summary'>Summary</h2><table class='wide'><tr><th>case</th><th>model</th>"
             "<th>requirement</th><th>status</th></tr>")
    for name, model, st, status, finding in _summary_rows(doc):
        tag = " " + _badge("finding") if finding and status != "not-checked" else ""
        h.append(f"<tr><td class='nw'><a href='#{html.escape(name)}'>{html.escape(name)}</a></td>"
                 f"<td class='nw'>{html.escape(model)}</td><td>{html.escape(st)}</td><td>{_badge(status)}{tag}</td></tr>")
    h.append("</table>")
    if doc.get("code_verification"):
        h.append(code_section(doc["code_verification"]))
    if doc.get("solution_verification"):
        h.append(solution_section(doc["solution_verification"], lambda n: _label(n, glossary)))
    if doc.get("validation"):
        h.append(validation_intro(doc["validation"]))
    h += _lists(doc)
    for name, c in doc["cases"].items():
        h.append(_case_section(name, c, out_dir, glossary, single_file))
    for key, title in EXTRA_SECTIONS:
        if doc.get(key):
            h.append(_extra_section(key, title, doc[key], out_dir, single_file))
    h.append(glossary_section(glossary))
    v = {**(doc.get("versions") or {}), **(doc.get("machine") or {})}
    h.append("<h2 id='versions'>Versions and machine</h2><table>" + "".join(
        f"<tr><td>{html.escape(k)}</td><td>{_fmt(x)}</td></tr>" for k, x in v.items()) + "</table>")
    if doc.get("cpu_by_engine"):
        h.append("<p class='small'>CPU time by engine (new runs) [s]: " + html.escape(", ".join(
            f"{k} {x:.2f}" for k, x in doc["cpu_by_engine"].items())) + "</p>")
    if doc.get("wall_by_phase"):
        h.append("<p class='small'>Wall time by phase [s]: " + html.escape(", ".join(
            f"{k} {x:.1f}" for k, x in doc["wall_by_phase"].items())) + "</p>")
    h.append("</body></html>")
    page.write_text("\n".join(h))
    return page


def _case_section(name, c, out_dir, glossary, single_file) -> str:
    h = [f"<h2 id='{html.escape(name)}'>{html.escape(name)}: {html.escape(c.get('title', ''))}</h2>"]
    line = c.get("requirement")
    line = line.get("statement") if isinstance(line, dict) else line
    h.append(f"<p>{html.escape(line or '')} <span class='small'>({html.escape(str(c.get('figure', '')))})</span></p>")
    params = c.get("params") or {}
    h.append("<details><summary>parameters (SI)</summary><table>" + "".join(
        f"<tr><td>{html.escape(k)}</td><td>{_fmt(v)}</td></tr>" for k, v in params.items()) + "</table></details>")
    cc = c.get("continuum")
    if cc:
        st, status, checks = _req(cc.get("requirement"), cc.get("passed"))
        checks = checks or cc.get("checks", [])
        h.append(f"<h3 id='{html.escape(name)}-continuum'>Continuum model {_badge(status)}</h3>")
        if st:
            h.append(f"<p>{html.escape(st)}</p>")
        h.append(_checks_table(checks, with_layout=False))
        h.append(_figure(out_dir, cc.get("figure") or "", cc.get("caption") or _continuum_caption(name), single_file))
    for eng, s in c.get("studies", {}).items():
        st, status, checks = _req(s.get("requirement"), s.get("passed"))
        tag = " " + _badge("finding") if s.get("finding") and status != "not-checked" else ""
        h.append(f"<h3 id='{html.escape(name)}-{html.escape(eng)}'>{html.escape(eng)} chain {_badge(status)}{tag}</h3>")
        h.append(f"<p>{html.escape(st)}</p><p class='small'>horizon {_fmt(s.get('horizon'))} s; options "
                 f"{html.escape(json.dumps(s.get('options', {})))}</p>")
        if not checks:
            checks = [x for x in s.get("checks", []) if not x.get("goal")]
        h.append(_checks_table(checks))
        goals = s.get("goals") or [x for x in s.get("checks", []) if x.get("goal")]
        if goals:
            h.append("<p class='small'><b>Goals</b> (reported, not deciding the status):</p>" + _checks_table(goals))
        for lay, d in (s.get("layouts") or {}).items():
            h.append(_layout_table(lay, d, glossary))
        for fig in s.get("figures", []):
            fname, caption = (fig[0], fig[1]) if isinstance(fig, (list, tuple)) else (fig.get("file"), fig.get("caption"))
            h.append(_figure(out_dir, fname, caption, single_file))
        mf = s.get("model_file")
        if mf and out_dir.has(mf["file"]):
            h.append(_model_link(out_dir, mf, single_file))
        w = s.get("walls")
        if w:
            h.append(f"<h4>Channel walls against the groove (N = {_fmt(w.get('links'))})</h4>")
            h.append(_figure(out_dir, w.get("figure", ""), w.get("caption", ""), single_file))
            if w.get("table"):
                h.append(_walls_table(w["table"], glossary))
    return "".join(h)


def _walls_table(table, glossary) -> str:
    """{representation: {metric: value}} as rows of metrics, a column per representation."""
    reps = list(table)
    names = list(dict.fromkeys(k for r in reps for k in table[r]))
    h = ["<table><tr><th>metric</th>" + "".join(f"<th>{html.escape(r)}</th>" for r in reps) + "</tr>"]
    for n in names:
        h.append(f"<tr><td>{html.escape(_label(n, glossary))}</td>" +
                 "".join(f"<td class='num'>{_fmt(table[r].get(n))}</td>" for r in reps) + "</tr>")
    return "".join(h) + "</table>"
