"""The dashboard's views beyond the index: a case's history, a comparison and the scoreboard, each as an HTML
page and as JSON under /api/v1/ (the same query, paginated), and the index's latest runs as
JSON. Each takes (session, request, project) as ``app.reading`` hands them over."""

from __future__ import annotations

import math

from sqlalchemy import func, select
from starlette.responses import HTMLResponse, JSONResponse

from . import board, comparing, pages, queries, series
from .model import Run
from .validate import NAME, Refused

CASE_PER_PAGE, CASE_MAX_PER_PAGE = 500, 5000   # runs of a case on one page: its points over commits
MAX_PAGE = 10**6   # the offset (page - 1) * per_page must fit the database's 64-bit integers


def paging(request, per_page: int, most: int) -> tuple[int, int]:
    try:
        page = int(request.query_params.get("page", 1))
        per_page = int(request.query_params.get("per_page", per_page))
    except ValueError:
        raise Refused("page and per_page must be whole numbers") from None
    if not 1 <= page <= MAX_PAGE or not 1 <= per_page <= most:
        raise Refused(f"page from 1 to {MAX_PAGE}, per_page from 1 to {most}")
    return page, per_page


def _case(session, request, project, loads):
    name = request.path_params["case"]
    if not NAME.fullmatch(name):
        raise Refused(f"case {name[:80]!r} is not a case name")
    page, per_page = paging(request, CASE_PER_PAGE, CASE_MAX_PER_PAGE)
    total, sets = series.history(session, project.id, project.name, name, page, per_page, loads)
    return name, page, per_page, total, sets


def page_case(loads):
    def view(session, request, project):
        name, page, per_page, total, sets = _case(session, request, project, loads)
        if total == 0:
            raise queries.NotFound(f"no completed run of case {name!r} in project {project.name!r}")
        return HTMLResponse(pages.case(project.name, name, sets, series.figures, total, page, page * per_page < total))
    return view


def api_case(loads):
    def view(session, request, project):
        name, page, per_page, total, sets = _case(session, request, project, loads)
        return JSONResponse({"case": name, "page": page, "per_page": per_page, "total": total,
                             "parameter_sets": [{"parameters_digest": ps.digest, "label": ps.label,
                                                 "bounds": ps.bounds, "points": ps.rows} for ps in sets]})
    return view


def _fraction(request, key: str, default: float) -> float:
    text = request.query_params.get(key, "")
    try:
        value = float(text) if text else default
    except ValueError:
        raise Refused(f"{key} {text[:40]!r}: a fraction such as 0.1") from None
    if not (math.isfinite(value) and 0 <= value < 10):
        raise Refused(f"{key} {text[:40]!r}: a fraction from 0 to 10")
    return value


def _compare(session, request, project, loads):
    qp = request.query_params
    a, b, by = qp.get("a", ""), qp.get("b", ""), qp.get("by", "branch")
    if by not in ("branch", "commit"):
        raise Refused("by: branch or commit")
    tolerance, slowdown = _fraction(request, "tolerance", 0.01), _fraction(request, "max_slowdown", 0.10)
    comparisons = []
    if a and b:
        comparisons = comparing.compare(comparing.side(session, project.id, by, a, loads),
                                        comparing.side(session, project.id, by, b, loads), tolerance, slowdown)
    return a, b, by, tolerance, slowdown, comparisons


def page_compare(loads):
    def view(session, request, project):
        a, b, by, tolerance, slowdown, comparisons = _compare(session, request, project, loads)
        return HTMLResponse(pages.compare(project.name, a, b, by, comparisons, tolerance, slowdown))
    return view


def api_compare(loads, per_page_default: int, most: int):
    def view(session, request, project):
        page, per_page = paging(request, per_page_default, most)
        a, b, by, tolerance, slowdown, comparisons = _compare(session, request, project, loads)
        if not (a and b):
            raise Refused("give a and b (branch names, or commit prefixes with by=commit)")
        shown = comparisons[(page - 1) * per_page:page * per_page]
        return JSONResponse({"a": a, "b": b, "by": by, "tolerance": tolerance, "max_slowdown": slowdown,
                             "page": page, "per_page": per_page, "total": len(comparisons),
                             "worse": sum(r.worse for c in comparisons for r in c.rows),
                             "comparisons": [comparing.comparison_json(c) for c in shown]})
    return view


def api_latest(loads, run_json, per_page_default: int, most: int):
    def view(session, request, project):
        page, per_page = paging(request, per_page_default, most)
        total = session.scalar(select(func.count(Run.id)).where(Run.id.in_(queries.latest_ids(project.id))))
        runs = session.scalars(select(Run).where(Run.id.in_(queries.latest_ids(project.id))).options(*loads)
                               .order_by(Run.id).offset((page - 1) * per_page).limit(per_page))
        return JSONResponse({"page": page, "per_page": per_page, "total": total,
                             "runs": [run_json(r, project.name) for r in runs]})
    return view


def _board(session, request, project, loads):
    qp = request.query_params
    return board.board(session, project.id, project.name, qp.get("branch", ""), qp.get("machine", ""),
                       qp.get("commit", ""), loads)


def page_scoreboard(loads):
    def view(session, request, project):
        return HTMLResponse(pages.scoreboard(project.name, _board(session, request, project, loads), board.figures))
    return view


def api_scoreboard(loads, per_page_default: int, most: int):
    def view(session, request, project):
        page, per_page = paging(request, per_page_default, most)
        bd = _board(session, request, project, loads)
        shown = bd.entries[(page - 1) * per_page:page * per_page]
        return JSONResponse({"branch": bd.branch, "machine": bd.machine, "commit": bd.commit,
                             "commit_date": bd.commit_date, "cases": bd.cases,
                             "one_resolution": [{"case": c, "solver": s, "particles_across": n}
                                                for (c, s), n in sorted(bd.single.items())],
                             "unplaced_runs": bd.unplaced, "page": page, "per_page": per_page,
                             "total": len(bd.entries), "entries": [board.entry_json(e, bd.links) for e in shown]})
    return view
