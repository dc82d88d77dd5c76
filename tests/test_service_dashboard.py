"""The dashboard's case and compare views, their JSON, the OpenAPI schema and the error pages,
against the real server on SQLite and PostgreSQL: a case page draws every gated metric and the
stepping time over commits with the gate's bound and a link per point to a run of that case;
compare judges two branches exactly as ``sphbench compare`` judges the same runs as folders."""

import json
import re
import urllib.error
import urllib.request

import pytest
import xarray as xr

from service_support import clone, db_url, postgres, real_run, server  # noqa: F401  (fixtures)
from sphbench import history
from sphbench.service import client, openapi


def fetch(url: str) -> tuple[int, str, str]:
    try:
        with urllib.request.urlopen(url, timeout=30) as r:
            return r.status, r.headers.get_content_type(), r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.headers.get_content_type(), e.read().decode()


def _history(server, real_run, tmp_path, token) -> dict[str, list]:
    """Three commits on main, two on feature (the last with pressure_rel_l2 ten times worse);
    the folders uploaded, by branch."""
    folders = {"main": [], "feature": []}
    plan = [("main", 1.0), ("main", 1.0), ("main", 1.0), ("feature", 1.0), ("feature", 10.0)]
    for k, (branch, factor) in enumerate(plan):
        commit, date = f"{k + 1:02d}abcdef", f"2026-12-{10 + k:02d}T12:00:00+00:00"
        path = clone(real_run, tmp_path / f"{branch}{k}", scale={"pressure_rel_l2": factor},
                     attrs={"git_commit": commit, "git_commit_date": date})
        assert client.post(server.url, "p", token, path.read_bytes(), branch, commit, date).kind == "stored"
        folders[branch].append(path.parents[4])
    return folders


def test_a_case_page_draws_each_gated_metric_and_the_stepping_time_over_commits(server, real_run, tmp_path):
    token = server.token("p")
    _history(server, real_run, tmp_path, token)
    with xr.open_dataset(real_run) as ds:
        gated = sorted(str(g) for g in ds["gate"].values)
    status, kind, page = fetch(f"{server.url}/projects/p/cases/hydrostatic")
    assert (status, kind) == (200, "text/html")
    titles = re.findall(r"<svg[^>]*><title>([^<]+)</title>", page)
    assert titles == [*gated, "stepping_s"]
    assert page.count('class="bound"') >= len(gated)  # each gate's bound drawn (a band would draw two)
    links = set(re.findall(r'<a href="(/api/v1/projects/p/runs/\d+)">', page))
    assert len(links) == 5
    for link in links:
        status, _, body = fetch(server.url + link)
        assert status == 200 and json.loads(body)["case"] == "hydrostatic"
    index = fetch(f"{server.url}/projects/p")[2]
    assert 'href="/projects/p/cases/hydrostatic"' in index and 'href="/projects/p/compare?a=main&amp;b=feature"' in index

    listed = json.loads(fetch(f"{server.url}/api/v1/projects/p/cases/hydrostatic?per_page=2")[2])
    assert listed["total"] == 5 and listed["per_page"] == 2
    points = listed["parameter_sets"][0]["points"]
    assert {p["measure"] for p in points} == {*gated, "stepping_s"} and len({p["run"] for p in points}) == 2
    assert {p["date"][:10] for p in points} == {"2026-12-14", "2026-12-13"}  # the newest two commits
    assert fetch(f"{server.url}/projects/p/cases/nothing")[0] == 404


def test_the_index_shows_each_parameter_set_of_a_case_on_its_own_row(server, real_run, tmp_path):
    """``gate`` runs a convergence study's coarse resolutions beside the case's own: the newest
    of them, a coarse run failing the gate meant for the finest, is not the case's verdict."""
    token = server.token("p")
    own = clone(real_run, tmp_path / "own")
    with xr.open_dataset(real_run) as ds:
        coarse_params = ds.attrs["parameters"].replace("particles_across = 10", "particles_across = 6")
    assert coarse_params != ds.attrs["parameters"]
    coarse = clone(real_run, tmp_path / "coarse", fail_gate="max_speed_ratio",  # the one gate the short run passes
                   attrs={"parameters_digest": "0123456789abcdef", "parameters": coarse_params,
                          "overrides": '[set]\n"resolution.particles_across" = 6\n'})
    for path in (own, coarse):  # the coarse run last: the newest
        assert client.post(server.url, "p", token, path.read_bytes(), "main", "abcdef12").kind == "stored"
    index = fetch(f"{server.url}/projects/p")[2]
    rows = re.findall(r"<tr><th><a [^>]*>hydrostatic</a><br><small>hydrostatic 2D (\d+) across[^<]*</small></th>"
                      r"<td [^>]*>FAIL (\d) of 4", index)
    assert sorted(rows) == [("10", "3"), ("6", "4")], index  # the case's own run keeps its row and verdict


def test_compare_judges_two_branches_as_sphbench_compare_judges_their_folders(server, real_run, tmp_path):
    token = server.token("p")
    folders = _history(server, real_run, tmp_path, token)
    status, _, body = fetch(f"{server.url}/api/v1/projects/p/compare?a=main&b=feature")
    assert status == 200
    answer = json.loads(body)
    (served,) = answer["comparisons"]
    # the same runs as folders: each branch's newest commit, as the service picks a branch's side
    (local,) = history.compare(history.points([folders["main"][-1]]), history.points([folders["feature"][-1]]))
    assert [(r["metric"], r["verdict"]) for r in served["rows"]] == [(r.metric, r.verdict) for r in local.rows]
    verdicts = {r["metric"]: r["verdict"] for r in served["rows"]}
    assert verdicts["pressure_rel_l2"] == "worse" and answer["worse"] >= 1
    assert verdicts["particle_steps_per_s"].startswith("not comparable")  # one run a side
    page = fetch(f"{server.url}/projects/p/compare?a=main&b=feature")[2]
    assert 'class="fail">worse' in page and "1 case/solver pair" in page
    by_commit = json.loads(fetch(f"{server.url}/api/v1/projects/p/compare?a=01ab&b=05ab&by=commit")[2])
    assert {r["metric"]: r["verdict"] for r in by_commit["comparisons"][0]["rows"]}["pressure_rel_l2"] == "worse"
    assert fetch(f"{server.url}/api/v1/projects/p/compare?a=main&b=feature&by=tag")[0] == 400


def test_the_openapi_schema_lists_every_api_route(server):
    from sphbench.service.app import create_app

    app = create_app(server.engine)
    served = json.loads(fetch(f"{server.url}/api/v1/openapi.json")[2])
    listed = {(m, p) for p, ops in served["paths"].items() for m in ops}
    assert listed == openapi.api_operations(app.routes) and len(listed) == 11
    assert served["openapi"].startswith("3.1") and all(op["summary"] for ops in served["paths"].values()
                                                       for op in ops.values())


@pytest.mark.parametrize("path, status", [("/projects/nope", 404), ("/no/such/page", 404),
                                          ("/projects/p/alerts?page=0", 400)])
def test_errors_are_one_line_of_html_for_a_browser_and_json_for_the_api(server, path, status):
    server.token("p")
    code, kind, body = fetch(server.url + path)
    assert (code, kind) == (status, "text/html") and body.startswith("<!DOCTYPE html>") and "\n" not in body
    assert f"<p>{status}: " in body
    code, kind, body = fetch(server.url + "/api/v1" + path)
    assert (code, kind) == (status, "application/json") and set(json.loads(body)) == {"error"}
