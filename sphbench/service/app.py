"""The HTTP application (Starlette): the upload endpoint, the JSON read API and the
dashboard pages.

    POST /api/v1/projects/{project}/runs        one results.nc as the raw body
        Authorization: Bearer <token of the project>
        Content-Type: application/x-netcdf
        X-Sphbench-Branch, X-Sphbench-Commit, X-Sphbench-Commit-Date (optional)
      -> 201 {"status": "stored", "run_id", "run_key", "alerts": [...]}
         200 {"status": "already stored", ...}; 400/401/413 {"error": "one line"}
    GET /api/v1/projects
    GET /api/v1/projects/{project}/runs?case=&solver=&branch=&page=&per_page=
    GET /api/v1/projects/{project}/runs/{run_id}   /runs/{run_id}/results.nc
    GET /api/v1/projects/{project}/alerts?page=&per_page=
    GET /api/v1/projects/{project}/latest?page=&per_page=          the index's runs
    GET /api/v1/projects/{project}/cases/{case}?page=&per_page=    a case's points over commits
    GET /api/v1/projects/{project}/compare?a=&b=&by=branch|commit&tolerance=&max_slowdown=&page=
    GET /api/v1/projects/{project}/scoreboard?branch=&machine=&commit=&page=&per_page=
    GET /api/v1/openapi.json
    GET /  /projects/{project}  /projects/{project}/cases/{case}  /projects/{project}/compare
        /projects/{project}/scoreboard  /projects/{project}/alerts     HTML

An error is one line: {"error": ...} under /api/, a one-line HTML page elsewhere.

Reads are public unless the project is private; then they need a token of the project.
The database work runs in Starlette's thread pool (SQLAlchemy's sessions are synchronous).
"""

from __future__ import annotations

import re
from urllib.parse import quote

from sqlalchemy import Engine, func, select
from sqlalchemy.orm import Session, joinedload, selectinload
from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Route

from . import ingest, openapi, pages, queries, tokens, validate, views
from .model import Alert, Blob, Branch, Project, Run, Solver
from .thresholds import Thresholds

PER_PAGE, MAX_PER_PAGE = 50, 500
BEARER = re.compile(r"Bearer\s+(\S+)", re.IGNORECASE)


def error(status: int, message: str, request: Request | None = None) -> Response:
    """JSON for the API (and uploads); an HTML page for a browser's path."""
    if request is not None and not request.url.path.startswith("/api/"):
        return HTMLResponse(pages.error(status, message), status_code=status)
    return JSONResponse({"error": message}, status_code=status)


async def _http_error(request: Request, exc: HTTPException) -> Response:
    """Starlette's own errors (no such route, a method not allowed) in the same two forms."""
    return error(exc.status_code, exc.detail if isinstance(exc.detail, str) else "error", request)


async def _server_error(request: Request, exc: Exception) -> Response:
    """Any other error, a bug: one line in the same two forms, naming nothing of the code (the
    traceback goes to the server's log)."""
    return error(500, "internal error of the server", request)


def _secret(request: Request) -> str | None:
    m = BEARER.fullmatch(request.headers.get("authorization", "").strip())
    return m.group(1) if m else None


def _paging(request: Request) -> tuple[int, int]:
    return views.paging(request, PER_PAGE, MAX_PER_PAGE)


def run_json(run: Run, project: str) -> dict:
    return {"id": run.id, "run_key": run.run_key, "sha256": run.blob_sha256, "case": run.case, "label": run.label, "solver": run.solver.name,
            "solver_identity": run.solver.identity,
            "machine": run.machine.name, "branch": run.branch.name, "commit": run.commit.hash,
            "commit_date": run.commit.date, "parameters_digest": run.parameters_digest, "overrides": run.overrides,
            "status": run.status, "ran": run.run_created, "stored": run.created.isoformat(timespec="seconds"),
            "cost": {c: getattr(run, c) for c in validate.COST},
            "metrics": {m.name: m.value for m in run.metrics},
            "verdicts": [{"metric": v.metric, "value": v.value, "passed": v.passed, "bound": v.bound,
                          "source": v.source, "reported": v.reported, "overridden": v.overridden} for v in run.verdicts],
            "url": f"/api/v1/projects/{quote(project, safe='')}/runs/{run.id}",
            "results": f"/api/v1/projects/{quote(project, safe='')}/runs/{run.id}/results.nc"}


NAMES = (joinedload(Run.solver), joinedload(Run.machine), joinedload(Run.branch), joinedload(Run.commit))
RUN_LOADS = (*NAMES, selectinload(Run.metrics), selectinload(Run.verdicts))
INDEX_LOADS = (*NAMES, selectinload(Run.verdicts))  # the index shows verdicts, not metrics


def create_app(engine: Engine, thresholds: Thresholds | None = None, max_bytes: int = validate.MAX_BYTES) -> Starlette:
    thresholds = thresholds or Thresholds({})
    # the token check before an upload is one read: on PostgreSQL outside a transaction, which
    # spares the BEGIN and ROLLBACK trips around it
    checker = engine.execution_options(isolation_level="AUTOCOMMIT") if engine.dialect.name == "postgresql" else engine

    def readable(session: Session, request: Request) -> Project | None:
        """The project of the path, when it exists and the request may read it."""
        name = request.path_params["project"]
        project = tokens.project(session, name)
        if project is None or (project.private and not tokens.check(session, name, _secret(request))):
            return None
        return project

    def reading(view):
        """A read endpoint: a session, the project checked, refusals as 400, an unknown (or
        private) project as 404."""
        def endpoint(request: Request):
            with Session(engine) as session:
                project = readable(session, request) if "project" in request.path_params else None
                if "project" in request.path_params and project is None:
                    return error(404, f"no project {request.path_params['project']!r}", request)
                try:
                    return view(session, request, project)
                except validate.Refused as e:
                    return error(400, str(e), request)
                except queries.NotFound as e:  # a view's "no such ..."
                    return error(404, str(e), request)
        return endpoint

    async def upload(request: Request) -> Response:
        name = request.path_params["project"]
        secret = _secret(request)

        def authorised() -> int | None:
            with checker.connect() as conn:
                return tokens.writable(conn, name, secret)

        project_id = await run_in_threadpool(authorised)
        if project_id is None:
            return error(401, f"no valid token for project {name!r} (Authorization: Bearer <token>)")
        declared = request.headers.get("content-length", "")
        if declared.isdigit() and int(declared) > max_bytes:
            return error(413, f"{declared} bytes: at most {max_bytes}")
        body = bytearray()
        async for chunk in request.stream():
            body += chunk
            if len(body) > max_bytes:
                return error(413, f"more than {max_bytes} bytes")
        h = request.headers

        def ingested():  # validation and storing in one trip to the thread pool
            sample = validate.parse(bytes(body), h.get("x-sphbench-branch", ""), h.get("x-sphbench-commit", ""),
                                    h.get("x-sphbench-commit-date", ""))
            return sample, ingest.store(engine, project_id, name, sample, thresholds)

        try:
            sample, stored = await run_in_threadpool(ingested)
        except validate.Refused as e:
            return error(400, str(e))
        return JSONResponse({"status": stored.status, "run_id": stored.run_id, "run_key": sample.attrs["run_key"],
                             "case": sample.attrs["case"], "solver": sample.attrs["solver"], "alerts": stored.alerts},
                            status_code=201 if stored.status == "stored" else 200)

    def _public_projects(session: Session) -> list[tuple[str, int]]:
        counts = (select(Project.name, func.count(Run.id)).outerjoin(Run, Run.project_id == Project.id)
                  .where(Project.private.is_(False)).group_by(Project.name).order_by(Project.name))
        return [(n, c) for n, c in session.execute(counts)]

    def api_projects(session, request, _):
        return JSONResponse({"projects": [{"name": n, "runs": c} for n, c in _public_projects(session)]})

    def api_runs(session, request, project):
        page, per_page = _paging(request)
        q = select(Run).where(Run.project_id == project.id)
        qp = request.query_params
        if qp.get("case"):
            q = q.where(Run.case == qp["case"])
        if qp.get("solver"):
            q = q.join(Solver, Run.solver_id == Solver.id).where(Solver.name == qp["solver"])
        if qp.get("branch"):
            q = q.join(Branch, Run.branch_id == Branch.id).where(Branch.name == qp["branch"])
        total = session.scalar(select(func.count()).select_from(q.subquery()))
        runs = session.scalars(q.options(*RUN_LOADS).order_by(Run.created.desc(), Run.id.desc())
                               .offset((page - 1) * per_page).limit(per_page))
        return JSONResponse({"page": page, "per_page": per_page, "total": total,
                             "runs": [run_json(r, project.name) for r in runs]})

    def _run(session, request, project) -> Run | None:
        run_id = request.path_params["run_id"]
        if run_id >= validate.MAX_INT:  # beyond the id column: the database would overflow, not miss
            raise validate.Refused(f"run id from 1 to {validate.MAX_INT - 1}")
        return session.scalar(select(Run).where(Run.project_id == project.id, Run.id == run_id).options(*RUN_LOADS))

    def api_run(session, request, project):
        run = _run(session, request, project)
        if run is None:
            raise queries.NotFound("no such run")
        return JSONResponse(run_json(run, project.name))

    def api_results(session, request, project):
        run = _run(session, request, project)
        if run is None:
            raise queries.NotFound("no such run")
        blob = session.get(Blob, run.blob_sha256)
        return Response(blob.data, media_type="application/x-netcdf",
                        headers={"Content-Disposition": f'attachment; filename="{run.run_key}.nc"'})

    def _alerts(session, project, page, per_page):
        q = (select(Alert).where(Alert.project_id == project.id)
             .options(joinedload(Alert.run).joinedload(Run.branch), joinedload(Alert.run).joinedload(Run.commit))
             .order_by(Alert.created.desc(), Alert.id.desc()))
        total = session.scalar(select(func.count(Alert.id)).where(Alert.project_id == project.id))
        return total, list(session.scalars(q.offset((page - 1) * per_page).limit(per_page)))

    def api_alerts(session, request, project):
        page, per_page = _paging(request)
        total, rows = _alerts(session, project, page, per_page)
        return JSONResponse({"page": page, "per_page": per_page, "total": total,
                             "alerts": [{**ingest.alert_json(a), "run_key": a.run.run_key, "case": a.run.case,
                                         "branch": a.run.branch.name, "commit": a.run.commit.hash} for a in rows]})

    def page_projects(session, request, _):
        return HTMLResponse(pages.projects(_public_projects(session)))

    def page_index(session, request, project):
        runs = queries.latest(session, project.id, INDEX_LOADS)
        n_alerts = session.scalar(select(func.count(Alert.id)).where(Alert.project_id == project.id))
        return HTMLResponse(pages.index(project.name, runs, n_alerts))

    def page_alerts(session, request, project):
        page, per_page = _paging(request)
        total, rows = _alerts(session, project, page, per_page)
        return HTMLResponse(pages.alerts(project.name, rows, page, page * per_page < total))

    routes = [
        Route("/api/v1/projects/{project}/runs", upload, methods=["POST"]),
        Route("/api/v1/projects", reading(api_projects)),
        Route("/api/v1/projects/{project}/runs", reading(api_runs), methods=["GET"]),
        Route("/api/v1/projects/{project}/runs/{run_id:int}", reading(api_run)),
        Route("/api/v1/projects/{project}/runs/{run_id:int}/results.nc", reading(api_results)),
        Route("/api/v1/projects/{project}/alerts", reading(api_alerts)),
        Route("/", reading(page_projects)),
        Route("/projects/{project}", reading(page_index)),
        Route("/projects/{project}/alerts", reading(page_alerts)),
        Route("/api/v1/projects/{project}/latest", reading(views.api_latest(INDEX_LOADS, run_json, PER_PAGE,
                                                                             MAX_PER_PAGE))),
        Route("/api/v1/projects/{project}/cases/{case}", reading(views.api_case(RUN_LOADS))),
        Route("/projects/{project}/cases/{case}", reading(views.page_case(RUN_LOADS))),
        Route("/api/v1/projects/{project}/compare", reading(views.api_compare(RUN_LOADS, PER_PAGE, MAX_PER_PAGE))),
        Route("/projects/{project}/compare", reading(views.page_compare(RUN_LOADS))),
        Route("/api/v1/projects/{project}/scoreboard",
              reading(views.api_scoreboard(RUN_LOADS, PER_PAGE, MAX_PER_PAGE))),
        Route("/projects/{project}/scoreboard", reading(views.page_scoreboard(RUN_LOADS))),
    ]
    schema = openapi.schema(routes)
    routes.append(Route("/api/v1/openapi.json", lambda request: JSONResponse(schema)))
    return Starlette(routes=routes, exception_handlers={HTTPException: _http_error, Exception: _server_error})
