"""The dashboard's HTML, rendered on the server from rows already queried: the projects,
a project's index (the latest verdict of each case for each solver and machine, per
branch) and its alerts. Self-contained pages: inline style, no script, nothing fetched
from elsewhere. Every verdict is written in words as well as coloured."""

from __future__ import annotations

from html import escape
from urllib.parse import quote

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
            f'<a href="/projects/{p}/alerts">alerts</a>')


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
    """One table per branch: a row per case, a column per solver and machine."""
    by_branch: dict[str, list[Run]] = {}
    for run in latest:
        by_branch.setdefault(run.branch.name, []).append(run)
    parts = [f'<p>{_count(len(latest), "latest run")}; <a href="/projects/{quote(project, safe="")}/alerts">'
             f"{_count(alerts_count, 'alert')}</a>.</p>"]
    for branch in sorted(by_branch):
        runs = by_branch[branch]
        columns = sorted({(r.solver.name, r.machine.name) for r in runs})
        cells = {(r.case, r.solver.name, r.machine.name): r for r in runs}
        head = "".join(f"<th>{escape(s)}<br><small>on {escape(m)}</small></th>" for s, m in columns)
        rows = []
        for case in sorted({r.case for r in runs}):
            tds = []
            for s, m in columns:
                r = cells.get((case, s, m))
                if r is None:
                    tds.append('<td class="none">not run</td>')
                    continue
                css, words = verdict(r)
                tds.append(f'<td class="{css}" title="{escape(r.label)}, run {escape(r.run_key)}">{escape(words)}<br>'
                           f"<small>{escape(r.commit.hash[:10])} {escape(r.commit.date[:10])}</small></td>")
            rows.append(f"<tr><th>{escape(case)}</th>{''.join(tds)}</tr>")
        parts.append(f"<h2>branch {escape(branch)}</h2><table><tr><th>case</th>{head}</tr>{''.join(rows)}</table>")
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
