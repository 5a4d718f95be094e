"""The validation report as one HTML page (report.html), from the metrics.json document."""
from __future__ import annotations

import base64
import html
import json
import math
from pathlib import Path


CSS = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #ccc;padding:3px 7px;font-size:13px}
th{background:#f3f3f3}.pass{color:#176e17;font-weight:bold}.fail{color:#b00;font-weight:bold}
.finding{color:#8a5a00;font-weight:bold}img{max-width:100%;border:1px solid #eee;margin:.4em 0}
code{background:#f6f6f6;padding:1px 3px}.small{font-size:12px;color:#555}"""


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img src="data:image/png;base64,{data}" alt="{html.escape(path.name)}">'


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, float):
        return "nan" if not math.isfinite(v) else f"{v:.4g}"
    return html.escape(str(v))


def _status(passed, finding=False, goal=False):
    if goal:
        return '<span class="pass">GOAL MET</span>' if passed else '<span class="finding">GOAL MISSED</span>'
    if finding:
        return '<span class="finding">FINDING HOLDS</span>' if passed else '<span class="fail">FINDING NOT REPRODUCED</span>'
    return '<span class="pass">PASS</span>' if passed else '<span class="fail">FAIL</span>'


def write_html(doc: dict, out_dir: Path) -> Path:
    h = [f"<!doctype html><html><head><meta charset='utf-8'><title>activerod validation report</title>"
         f"<style>{CSS}</style></head><body>"]
    h.append("<h1>activerod validation report</h1>")
    h.append(f"<p>Tier <b>{doc['tier']}</b>, generated {doc['generated']}, wall time {doc['wall_time']:.1f} s. "
             f"Overall: {_status(doc['passed'])}.</p>")
    h.append("<p class='small'>The continuum model is that of Cicconofri &amp; DeSimone, Proc. R. Soc. A 2015, with "
             "the printed closed forms corrected where they are wrong (see README). Chains are compared with the "
             "continuum <i>direct</i> solution driven by the same alpha(s,t) and initial state.</p>")
    h.append("<h2>Summary</h2><table><tr><th>case</th><th>model / engine</th><th>requirement</th><th>result</th></tr>")
    for name, c in doc["cases"].items():
        if c.get("continuum"):
            h.append(f"<tr><td><a href='#{name}'>{name}</a></td><td>continuum</td><td>{html.escape(c['requirement'])}"
                     f"</td><td>{_status(c['continuum']['passed'])}</td></tr>")
        for eng, s in c.get("studies", {}).items():
            h.append(f"<tr><td><a href='#{name}'>{name}</a></td><td>{eng} chain</td>"
                     f"<td>{html.escape(s['requirement'])}</td><td>{_status(s['passed'], s['finding'])}</td></tr>")
    h.append("</table>")
    if doc["findings"]:
        h.append("<h3>Findings (departures from the paper, measured and held by requirements)</h3><ul>")
        h += [f"<li>{html.escape(t)}</li>" for t in doc["findings"]]
        h.append("</ul>")
    if doc.get("goals"):
        h.append("<h3>Goals (aspirations beyond the requirements)</h3><ul>")
        h += [f"<li>{html.escape(t)}</li>" for t in doc["goals"]]
        h.append("</ul>")
    if doc["failures"]:
        h.append("<h3>Failures</h3><ul>")
        h += [f"<li>{html.escape(t)}</li>" for t in doc["failures"]]
        h.append("</ul>")
    for name, c in doc["cases"].items():
        h.append(f"<h2 id='{name}'>{name}: {html.escape(c['title'])}</h2>")
        h.append(f"<p>{html.escape(c['requirement'])} <span class='small'>({html.escape(c['figure'])})</span></p>")
        h.append("<details><summary>parameters (SI)</summary><table>" + "".join(
            f"<tr><td>{html.escape(k)}</td><td>{_fmt(v)}</td></tr>" for k, v in c["params"].items()) +
            "</table></details>")
        cc = c.get("continuum")
        if cc:
            h.append("<h3>Continuum model</h3><table><tr><th>check</th><th>value</th><th>result</th></tr>")
            for chk in cc["checks"]:
                h.append(f"<tr><td>{html.escape(chk['text'])}</td><td>{html.escape(chk['detail'])}</td>"
                         f"<td>{_status(chk['passed'])}</td></tr>")
            h.append("</table>")
            if cc.get("figure") and (out_dir / cc["figure"]).exists():
                h.append(_img(out_dir / cc["figure"]))
        for eng, s in c.get("studies", {}).items():
            h.append(f"<h3>{eng} chain: {_status(s['passed'], s['finding'])}</h3>")
            h.append(f"<p>{html.escape(s['requirement'])}</p><p class='small'>horizon {s['horizon']:.3g} s; "
                     f"options {html.escape(json.dumps(s['options']))}</p>")
            for lay, d in s["layouts"].items():
                names = list(d["errors"])
                h.append(f"<p><b>layout {lay}</b></p><table><tr><th>N</th>" +
                         "".join(f"<th>{html.escape(n)}</th>" for n in names) + "<th>status</th><th>cpu [s]</th></tr>")
                for i, N in enumerate(d["links"]):
                    cpu = d["runs"][i].get("cpu")
                    h.append(f"<tr><td>{N}</td>" + "".join(f"<td>{_fmt(d['errors'][n][i])}</td>" for n in names) +
                             f"<td>{html.escape(d['status'][i])}</td><td>{_fmt(cpu)}</td></tr>")
                h.append("<tr><td>order</td>" + "".join(
                    f"<td>{_fmt(d['order'].get(n, {}).get('order'))}</td>" for n in names) + "<td></td><td></td></tr>")
                h.append("<tr><td>local orders</td>" + "".join(
                    "<td>" + ", ".join(_fmt(x) for x in d['order'].get(n, {}).get('local', [])) + "</td>"
                    for n in names) + "<td></td><td></td></tr></table>")
                for name, fl in d.get("floor", {}).items():
                    if name in ("s0", "exit_speed", "force_weak", "head_path") or fl["at_floor"]:
                        sens = (f"; the change when c_lat is raised tenfold is {fl['c_lat_sensitivity']:.2g}"
                                if "c_lat_sensitivity" in fl else "")
                        h.append(f"<p class='small'>floor of {html.escape(name)}: {fl['value']:.2g}, "
                                 f"{html.escape(fl['explain'])}{html.escape(sens)}"
                                 + (" <b>: the finest N is at this floor</b>" if fl["at_floor"] else "") + "</p>")
                for q, r in d["richardson"].items():
                    if r:
                        h.append(f"<p class='small'>Richardson ({q}, N = {r['from']}): limit {_fmt(r.get('limit'))}, "
                                 f"order {_fmt(r.get('order'))} {html.escape(r.get('note', ''))}</p>")
                for N, st, msg in zip(d["links"], d["status"], d["messages"]):
                    if st != "completed" and msg:
                        h.append(f"<p class='small'>N = {N}: {html.escape(msg)}</p>")
            h.append("<table><tr><th>check</th><th>layout</th><th>detail</th><th>result</th></tr>")
            for chk in s["checks"]:
                h.append(f"<tr><td>{html.escape(chk['text'])}</td><td>{html.escape(str(chk['layout']))}</td>"
                         f"<td>{html.escape(chk['detail'])}</td>"
                         f"<td>{_status(chk['passed'], chk.get('finding', False), chk.get('goal', False))}</td></tr>")
            h.append("</table>")
            for fig, caption in s.get("figures", []):
                if (out_dir / fig).exists():
                    h.append(f"<figure>{_img(out_dir / fig)}<figcaption class='small'>{html.escape(caption)}"
                             f"</figcaption></figure>")
    v = doc["versions"]
    h.append("<h2>Versions and machine</h2><table>" + "".join(
        f"<tr><td>{html.escape(k)}</td><td>{_fmt(x)}</td></tr>" for k, x in {**v, **doc['machine']}.items()) + "</table>")
    h.append("<p class='small'>CPU time by engine [s]: " + html.escape(json.dumps(
        {k: round(x, 2) for k, x in doc["cpu_by_engine"].items()})) + "</p>")
    h.append("</body></html>")
    path = out_dir / "report.html"
    path.write_text("\n".join(h))
    return path


