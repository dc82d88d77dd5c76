"""The API's OpenAPI 3.1 schema, at /api/v1/openapi.json: built from the app's routes, so a
route cannot be served without being listed (``schema`` fails on a route under /api/ that
``OPERATIONS`` does not describe), with each operation's summary and parameters from here."""

from __future__ import annotations

import re

from .. import __version__

PAGE = [{"name": "page", "in": "query", "schema": {"type": "integer", "minimum": 1, "default": 1}},
        {"name": "per_page", "in": "query", "schema": {"type": "integer", "minimum": 1}}]


def _query(*names: str) -> list[dict]:
    return [{"name": n, "in": "query", "schema": {"type": "string"}} for n in names]


ERROR = {"description": "one line", "content": {"application/json": {"schema": {
    "type": "object", "properties": {"error": {"type": "string"}}, "required": ["error"]}}}}
JSON = {"description": "JSON", "content": {"application/json": {"schema": {"type": "object"}}}}

# (method, path) -> (summary, extra parameters, responses besides 200)
OPERATIONS = {
    ("post", "/api/v1/projects/{project}/runs"): (
        "Upload one results.nc (the raw body; Authorization: Bearer <write token>; headers X-Sphbench-Branch, "
        "X-Sphbench-Commit, X-Sphbench-Commit-Date). 201 stored, 200 already stored (the same file).",
        [{"name": h, "in": "header", "schema": {"type": "string"}}
         for h in ("X-Sphbench-Branch", "X-Sphbench-Commit", "X-Sphbench-Commit-Date")],
        {"201": JSON, "400": ERROR, "401": ERROR, "413": ERROR}),
    ("get", "/api/v1/projects"): ("The public projects and their run counts.", [], {}),
    ("get", "/api/v1/projects/{project}/runs"): (
        "The project's runs, newest first: every metric, verdict and cost.", [*_query("case", "solver", "branch"), *PAGE],
        {"400": ERROR, "404": ERROR}),
    ("get", "/api/v1/projects/{project}/runs/{run_id}"): ("One run.", [], {"404": ERROR}),
    ("get", "/api/v1/projects/{project}/runs/{run_id}/results.nc"): (
        "The run's results.nc, as uploaded.", [], {"404": ERROR}),
    ("get", "/api/v1/projects/{project}/alerts"): ("The alerts, newest first.", PAGE, {"400": ERROR, "404": ERROR}),
    ("get", "/api/v1/projects/{project}/latest"): (
        "The newest run of each branch, case, machine and solver (the index page).", PAGE, {"404": ERROR}),
    ("get", "/api/v1/projects/{project}/cases/{case}"): (
        "A case's points over commits per parameter set: each gated metric and the stepping time, per branch, "
        "machine and solver, with the gate bounds.", PAGE, {"400": ERROR, "404": ERROR}),
    ("get", "/api/v1/projects/{project}/compare"): (
        "Two branches (by=branch) or two commit prefixes (by=commit) judged as `sphbench compare` does.",
        [*_query("a", "b", "by", "tolerance", "max_slowdown"), *PAGE], {"400": ERROR, "404": ERROR}),
    ("get", "/api/v1/projects/{project}/scoreboard"): (
        "The scoreboard of one branch and machine at one commit (default: main, the machine of its newest run, the "
        "newest commit with runs there): per case and solver with runs at two or more resolutions, the wall time to "
        "each gated metric's bound and to pass, as `sphbench scoreboard --json` gives them.",
        [*_query("branch", "machine", "commit"), *PAGE], {"400": ERROR, "404": ERROR}),
    ("get", "/api/v1/openapi.json"): ("This schema.", [], {}),
}
CONVERTER = re.compile(r"\{(\w+):\w+\}")   # Starlette's {run_id:int} is OpenAPI's {run_id}


def api_operations(routes) -> set[tuple[str, str]]:
    out = set()
    for route in routes:
        path = CONVERTER.sub(r"{\1}", route.path)
        if path.startswith("/api/"):
            out |= {(m.lower(), path) for m in route.methods or () if m != "HEAD"}
    return out


def schema(routes) -> dict:
    """The schema of the API routes among ``routes`` (plus this schema's own route)."""
    operations = api_operations(routes) | {("get", "/api/v1/openapi.json")}
    missing = operations - set(OPERATIONS)
    if missing:
        raise KeyError(f"API routes without an OpenAPI description: {sorted(missing)}")
    paths: dict[str, dict] = {}
    for method, path in sorted(operations):
        summary, params, responses = OPERATIONS[method, path]
        in_path = [{"name": n, "in": "path", "required": True,
                    "schema": {"type": "integer" if n == "run_id" else "string"}} for n in re.findall(r"\{(\w+)\}", path)]
        paths.setdefault(path, {})[method] = {"summary": summary, "parameters": in_path + params,
                                              "responses": {"200": JSON, **responses}}
    return {"openapi": "3.1.0", "info": {"title": "sphbench results service", "version": __version__},
            "components": {"securitySchemes": {"token": {"type": "http", "scheme": "bearer"}}}, "paths": paths}
