"""The dashboard's HTML, rendered on the server from rows already queried: the projects,
a project's index (the latest verdict of each case for each solver and machine, per
branch, each case linking to its page), a case's history (``series``: every gated metric and
the stepping time over commit dates, inline SVG), a comparison of two branches or commits
(``comparing``), and the alerts. Self-contained pages: inline style, no script, nothing fetched
from elsewhere. Every verdict is written in words as well as coloured."""

from __future__ import annotations

from html import escape
from urllib.parse import quote

from . import svg
from .board import SPACING_KEY
from .model import Alert, Run

STYLE = """body{font:14px/1.4 system-ui,sans-serif;margin:1.5em;color:#222}table{border-collapse:collapse;margin:.5em 0 1.5em}
td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left}th{background:#f3f3f3}
.pass{background:#d8f0d8;color:#0a4d0a}.fail{background:#f6d0d0;color:#7a0000}.status{background:#fbe6c4;color:#6b4200}
.none{background:#eee;color:#555}nav a{margin-right:1em}small{color:#666}"""


def page(title: str, body: str, nav: str = "") -> str:
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{escape(title)}</title>'
            f"<style>{STYLE}</style></head><body><nav>{nav}</nav><h1>{escape(title)}</h1>{body}</body></html>")


def _nav(project: str) -> str:
    p = quote(project, safe="")
    return (f'<a href="/">projects</a><a href="/projects/{p}">{escape(project)}</a>'
            f'<a href="/projects/{p}/compare">compare</a><a href="/projects/{p}/scoreboard">scoreboard</a>'
            f'<a href="/projects/{p}/alerts">alerts</a>')


def _case_href(project: str, case: str) -> str:
    return f"/projects/{quote(project, safe='')}/cases/{quote(case, safe='')}"


def error(status: int, message: str) -> str:
    """A browser's error page: one line of HTML, the status and the message."""
    line = escape(f"{status}: {message}")
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{line}</title></head>'
            f'<body><p>{line} (<a href="/">the projects</a>)</p></body></html>')


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def verdict(run: Run) -> tuple[str, str]:
    """(css class, words) of a run's verdict."""
    if run.status != "completed":
        return "status", run.status
    judged = [v for v in run.verdicts if not v.reported]
    if not judged:
        return "none", "no gates"
    failed = [v.metric for v in judged if not v.passed]
    if failed:
        return "fail", f"FAIL {len(failed)} of {len(judged)}: {', '.join(failed)}"
    return "pass", f"PASS {len(judged)} gates"


def projects(rows: list[tuple[str, int]]) -> str:
    items = "".join(f'<tr><td><a href="/projects/{quote(name, safe="")}">{escape(name)}</a></td><td>{n}</td></tr>'
                    for name, n in rows)
    body = f"<table><tr><th>project</th><th>runs</th></tr>{items}</table>" if rows else "<p>No project yet.</p>"
    return page("sphbench results", body)


def index(project: str, latest: list[Run], alerts_count: int) -> str:
    """One table per branch: a row per case and parameter set (its label), a column per solver and machine."""
    by_branch: dict[str, list[Run]] = {}
    for run in latest:
        by_branch.setdefault(run.branch.name, []).append(run)
    parts = [f'<p>{_count(len(latest), "latest run")}; <a href="/projects/{quote(project, safe="")}/alerts">'
             f"{_count(alerts_count, 'alert')}</a>.</p>"]
    for branch in sorted(by_branch):
        runs = by_branch[branch]
        columns = sorted({(r.solver.name, r.machine.name) for r in runs})
        cells = {(r.case, r.label, r.solver.name, r.machine.name): r for r in runs}
        head = "".join(f"<th>{escape(s)}<br><small>on {escape(m)}</small></th>" for s, m in columns)
        rows = []
        for case, label in sorted({(r.case, r.label) for r in runs}):
            tds = []
            for s, m in columns:
                r = cells.get((case, label, s, m))
                if r is None:
                    tds.append('<td class="none">not run</td>')
                    continue
                css, words = verdict(r)
                tds.append(f'<td class="{css}" title="{escape(r.label)}, run {escape(r.run_key)}">{escape(words)}<br>'
                           f"<small>{escape(r.commit.hash[:10])} {escape(r.commit.date[:10])}</small></td>")
            rows.append(f'<tr><th><a href="{_case_href(project, case)}">{escape(case)}</a><br>'
                        f'<small>{escape(label)}</small></th>{"".join(tds)}</tr>')
        p, b = quote(project, safe=""), quote(branch, safe="")
        versus = "" if branch == "main" or "main" not in by_branch else (
            f' <small><a href="/projects/{p}/compare?a=main&amp;b={b}">compare with main</a></small>')
        versus += f' <small><a href="/projects/{p}/scoreboard?branch={b}">scoreboard</a></small>'
        parts.append(f"<h2>branch {escape(branch)}{versus}</h2><table><tr><th>case</th>{head}</tr>{''.join(rows)}"
                     "</table>")
    if not latest:
        parts.append("<p>No run stored yet.</p>")
    return page(f"{project}: latest verdicts", "".join(parts), _nav(project))


def alerts(project: str, rows: list[Alert], page_no: int, more: bool) -> str:
    items = "".join(f'<tr><td>{escape(a.created.isoformat(timespec="seconds"))}</td><td class="fail">{escape(a.kind)} '
                    f"alert</td><td>{escape(a.measure)}</td><td>{escape(a.run.branch.name)}</td>"
                    f"<td>{escape(a.run.commit.hash[:10])}</td><td>{escape(a.message)}</td></tr>" for a in rows)
    body = (f"<table><tr><th>when</th><th>kind</th><th>measure</th><th>branch</th><th>commit</th><th>what</th></tr>"
            f"{items}</table>" if rows else "<p>No alert.</p>")
    p = quote(project, safe="")
    pager = "".join([f'<a href="/projects/{p}/alerts?page={page_no - 1}">newer</a> ' if page_no > 1 else "",
                     f'<a href="/projects/{p}/alerts?page={page_no + 1}">older</a>' if more else ""])
    return page(f"{project}: alerts", body + f"<p>{pager}</p>", _nav(project))


def _pager(base: str, page_no: int, more: bool) -> str:
    sep = "&amp;" if "?" in base else "?"
    return "<p>" + "".join([f'<a href="{base}{sep}page={page_no - 1}">newer</a> ' if page_no > 1 else "",
                            f'<a href="{base}{sep}page={page_no + 1}">older</a>' if more else ""]) + "</p>"


def case(project: str, name: str, sets, figures, total: int, page_no: int, more: bool) -> str:
    """``sets``: ``series.ParameterSet`` newest first; ``figures(set)``: its SVGs."""
    p = quote(project, safe="")
    parts = [f"<p>{_count(total, 'completed run')} of {escape(name)}; each point links to its run "
             f'(<a href="/api/v1/projects/{p}/cases/{quote(name, safe="")}">this page as JSON</a>). '
             "Dashed red: the gate's bound on the newest run.</p>"]
    for ps in sets:
        parts.append(f"<h2>{escape(ps.label)} <small>parameters {escape(ps.digest[:10])}</small></h2>")
        parts.extend(f"<figure>{svg}</figure>" for svg in figures(ps))
    if not sets:
        parts.append("<p>No completed run of this case.</p>")
    parts.append(_pager(_case_href(project, name), page_no, more))
    return page(f"{project}: {name}", "".join(parts), _nav(project))


def compare(project: str, a: str, b: str, by: str, comparisons, tolerance: float, max_slowdown: float) -> str:
    p = quote(project, safe="")
    picked = lambda v: " selected" if by == v else ""  # noqa: E731
    form = (f'<form method="get" action="/projects/{p}/compare">A <input name="a" value="{escape(a)}"> '
            f'B <input name="b" value="{escape(b)}"> <select name="by"><option value="branch"{picked("branch")}>'
            f'branches</option><option value="commit"{picked("commit")}>commits</option></select> '
            f'tolerance <input name="tolerance" value="{tolerance:g}" size="5"> max slowdown '
            f'<input name="max_slowdown" value="{max_slowdown:g}" size="5"> <button>compare</button></form>')
    if not (a and b):
        return page(f"{project}: compare", form, _nav(project))
    parts = [form]
    css = {"worse": "fail", "better": "pass"}
    for c in comparisons:
        rows = "".join(f'<tr><td>{escape(r.metric)}</td><td>{r.a:.4g}</td><td>{r.b:.4g}</td><td>{r.ratio:.4g}</td>'
                       f'<td class="{css.get(r.verdict, "none")}">{escape(r.verdict)}</td><td>{escape(r.detail)}</td></tr>'
                       for r in c.rows)
        parts.append(f'<h2><a href="{_case_href(project, c.case)}">{escape(c.label)}</a> / {escape(c.solver)} '
                     f"<small>parameters {escape(c.digest[:10])}</small></h2><table><tr><th>metric</th><th>A</th>"
                     f"<th>B</th><th>B / A</th><th>verdict</th><th>note</th></tr>{rows}</table>"
                     f"<figure>{svg.ratios(f'{c.label} / {c.solver}: B / A', [(r.metric, r.ratio, r.verdict) for r in c.rows])}"
                     "</figure>")
    worse = sum(r.worse for c in comparisons for r in c.rows)
    parts.insert(1, f"<p>compared {_count(len(comparisons), 'case/solver pair')}: {worse} worse</p>" if comparisons
                 else "<p>Nothing to compare: no case, solver and parameters on both sides.</p>")
    title = f"{project}: {by} {a} against {b}"
    return page(title, "".join(parts), _nav(project))


def scoreboard(project: str, bd, figures) -> str:
    """``bd``: a ``board.Board``; ``figures(bd, case)``: its SVGs of the case. The matrix (a row
    per contender, a column per case: the time to pass, or why there is none), then per case
    the times to each bound and the error-cost figures."""
    p = quote(project, safe="")
    query = f"branch={quote(bd.branch, safe='')}&amp;machine={quote(bd.machine, safe='')}&amp;commit={bd.commit}"
    form = (f'<form method="get" action="/projects/{p}/scoreboard">branch <input name="branch" value="{escape(bd.branch)}"> '
            f'machine <input name="machine" value="{escape(bd.machine)}"> commit <input name="commit" '
            f'value="{escape(bd.commit[:12])}"> <button>show</button></form>')
    parts = [form, f"<p>The runs of branch {escape(bd.branch)} on {escape(bd.machine)} at commit "
                   f"{escape(bd.commit[:10])} {escape(bd.commit_date[:10])}: the run time (wall time less compiling) "
                   "each solver takes to pass every gated metric of each case, interpolated along its runs at "
                   "different resolutions as "
                   "<code>sphbench scoreboard</code> does (the bounds as the runs stored them); 'not reached' when "
                   f'its finest run fails a gate (<a href="/api/v1/projects/{p}/scoreboard?{query}">as JSON</a>).</p>']
    if bd.unplaced:
        parts.append(f"<p>{_count(bd.unplaced, 'run')} left out: no resolution stored.</p>")
    by = {(e.contender, e.case): e for e in bd.entries}
    css = {"pass": "pass", "fail": "fail", "refused": "none", "no gate": "none"}
    head = "".join(f'<th><a href="#{escape(c)}">{escape(c)}</a></th>' for c in bd.cases)
    rows = []
    for s in bd.contenders():
        cells = []
        for c in bd.cases:
            e = by.get((s, c))
            if e is not None:
                kind, text = e.headline()  # a pass says its time; the others say why in words
                words = "pass: " + text if kind == "pass" else text
                cells.append(f'<td class="{css.get(kind, "status")}">{escape(words)}</td>')
            elif (c, s) in bd.single:
                cells.append(f'<td class="none">one resolution ({bd.single[c, s]} across): no curve</td>')
            else:
                cells.append('<td class="none">not run</td>')
        rows.append(f"<tr><th>{escape(s)}</th>{''.join(cells)}</tr>")
    parts.append(f"<table><tr><th>solver</th>{head}</tr>{''.join(rows)}</table>" if rows else "<p>No run here.</p>")
    for c in bd.cases:
        parts.append(f'<h2 id="{escape(c)}"><a href="{_case_href(project, c)}">{escape(c)}</a></h2>')
        entries = [e for e in bd.entries if e.case == c]
        if not entries:
            parts.append("<p>No solver has runs of this case at two or more resolutions here: no error-cost "
                         "curve.</p>")
            continue
        gates = sorted({m for e in entries for m in e.reach})
        head = "".join(f"<th>{escape(m)}{' (reported)' if any(m in e.reported for e in entries) else ''}</th>"
                       for m in gates)
        body = []
        for e in entries:
            across = ", ".join(str(r.overrides[SPACING_KEY]) for r in e.runs)
            reach = "".join(f"<td>{escape(e.reach[m].text()) if m in e.reach else '-'}</td>" for m in gates)
            body.append(f"<tr><td>{escape(e.contender)}</td><td>{across}</td>{reach}"
                        f"<td><b>{escape(e.time_to_pass.text())}</b></td></tr>")
        parts.append(f"<table><tr><th>solver</th><th>particles across</th>{head}<th>time to pass</th></tr>"
                     f"{''.join(body)}</table><p><small>Run time to reach each bound. Dashed red: the bound.</small></p>")
        parts.extend(f"<figure>{figure}</figure>" for figure in figures(bd, c))
    return page(f"{project}: scoreboard", "".join(parts), _nav(project))
