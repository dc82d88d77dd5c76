"""What the service refuses or answers on the edges of its input: files too large to read,
numbers beyond the database's columns, ids and pages beyond any row, and the uploader's view
of a server that answers something other than the service (a redirect, a page that is not
JSON). Every refusal is one line; none is a 500 of the server."""

import pytest
import xarray as xr

from service_support import db_url, postgres, real_run, server  # noqa: F401  (fixtures)
from sphbench.service import client, validate


def _post(server, token, data: bytes) -> client.Reply:
    return client.post(server.url, "p", token, data, "main", "abcdef12", tries=1)


def test_a_long_gate_dimension_or_too_many_variables_is_refused_before_any_value_is_read(server, real_run, tmp_path,
                                                                                         monkeypatch):
    token = server.token("p")
    with xr.open_dataset(real_run) as ds:
        base = ds.load()
    n = validate.MAX_METRICS + 1
    long = base.drop_dims("gate")
    long["gate"] = ("gate", [f"m{k}" for k in range(n)])
    long["gate_passed"] = ("gate", [1] * n)
    long.to_netcdf(tmp_path / "long.nc")
    many = base.copy()
    for k in range(validate.MAX_VARIABLES):
        many[f"extra{k}"] = 0.0
    many.to_netcdf(tmp_path / "many.nc")
    read = []
    real_values = validate._values
    monkeypatch.setattr(validate, "_values", lambda var: read.append(var.name) or real_values(var))
    reply = _post(server, token, (tmp_path / "long.nc").read_bytes())
    assert (reply.kind, reply.http_status) == ("refused", 400) and f"{n} gates: at most" in reply.detail, reply
    assert read == []  # refused from the dimension's length alone
    reply = _post(server, token, (tmp_path / "many.nc").read_bytes())
    assert reply.http_status == 400 and "variables: at most" in reply.detail and "\n" not in reply.detail, reply
    assert read == [] and server.count("run") == 0


class _Canned:
    """A tiny HTTP server answering every request with one canned reply, recording what it got."""

    def __init__(self, status: int, body: bytes, headers: dict[str, str] | None = None):
        import http.server
        import threading

        self.got: list[tuple[str, str, str | None]] = []  # method, path, Authorization
        outer = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def _answer(self):
                n = int(self.headers.get("content-length") or 0)
                self.rfile.read(n)
                outer.got.append((self.command, self.path, self.headers.get("authorization")))
                self.send_response(status)
                for k, v in {"Content-Length": str(len(body)), **(headers or {})}.items():
                    self.send_header(k, v)
                self.end_headers()
                self.wfile.write(body)

            do_GET = do_POST = _answer

            def log_message(self, *args):
                pass

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.mark.parametrize("code", [301, 302, 303, 307])
def test_the_uploader_follows_no_redirect_and_sends_its_token_nowhere_else(code, real_run, tmp_path):
    from test_service_upload import upload
    from service_support import clone

    elsewhere = _Canned(200, b'[{"id": 1}]', {"Content-Type": "application/json"})
    redirecting = _Canned(code, b"moved", {"Location": elsewhere.url + "/api/v1/projects/p/runs"})
    try:
        reply = client.post(redirecting.url, "p", "sbt_secret", b"x", "main", "abcdef12", tries=1)
        assert reply.kind == "refused" and client.UNEXPECTED in reply.detail and f"HTTP {code}" in reply.detail, reply
        folder = clone(real_run, tmp_path / "r").parents[4]
        status, out = upload(redirecting, folder, "sbt_secret")
        assert status == 2 and f"refused: {client.UNEXPECTED}" in out, out
        assert [m for m, _, _ in redirecting.got] == ["POST", "POST"] and elsewhere.got == []
    finally:
        redirecting.close()
        elsewhere.close()


@pytest.mark.parametrize("body", [b'[{"id": 1}]', b"<html>a proxy's page</html>", b"{}", b'{"status": "x"}',
                                  b'{"status": "stored", "alerts": [1]}', b"\xff\xfe"])
def test_an_answer_that_is_not_the_services_is_refused(body):
    other = _Canned(200, body, {"Content-Type": "application/json"})
    try:
        reply = client.post(other.url, "p", "sbt_x", b"x", "main", "abcdef12", tries=1)
    finally:
        other.close()
    assert (reply.kind, reply.detail, reply.http_status) == ("refused", client.UNEXPECTED, 200)


def _view(**more):
    from sphbench.service.thresholds import RunView

    return RunView(id=1, project_id=1, branch_id=1, case="c", machine_id=1, parameters_digest="d", status="completed",
                   threads=1, stepping_s=None, particle_steps_per_s=None, solver="s", machine="m", **more)


@pytest.mark.parametrize("window, value, direction, alerts", [
    ([0.0, 0.0, 0.0], 1.0, +1, True), ([0.0, 0.0, 0.0], -1.0, +1, False),    # a max bound: up is worse
    ([0.0, 0.0, 0.0], -1.0, -1, True), ([0.0, 0.0, 0.0], 1.0, -1, False),    # a min bound: down is worse
    ([0.0, 0.0, 0.0], 1e-12, 0, True), ([0.0, 0.0, 0.0], 0.0, 0, False),     # a band: either way
    ([0.0], 0.0, +1, False)])
def test_a_window_that_never_moved_off_zero_alerts_on_any_change_on_the_worse_side(window, value, direction, alerts):
    from sphbench.service.thresholds import Rule, _z_alert

    alert = _z_alert(_view(), "accuracy", "mass_error", value, window, direction, Rule())
    assert (alert is not None) == alerts, alert
    if alerts:
        assert alert["mean"] == 0.0 and alert["samples"] == len(window) and "mass_error" in alert["message"]


def test_long_names_make_an_alert_cut_to_its_column_and_huge_counts_are_refused(server, real_run, tmp_path):
    """What PostgreSQL refuses and SQLite took: an alert message over 500 characters, a step or
    thread count beyond 32 bits. Each was a 500 on PostgreSQL for every later upload of the series."""
    from service_support import clone

    token = server.token("p")
    long = {"machine_id": "m" * 200, "case": "c" * 100, "solver": "s" * 100}
    assert _post(server, token, clone(real_run, tmp_path / "a", attrs=long).read_bytes()).kind == "stored"
    worse = clone(real_run, tmp_path / "b", attrs=long, scale={"pressure_rel_l2": 10.0})
    reply = _post(server, token, worse.read_bytes())
    assert reply.kind == "stored" and len(reply.alerts) == 1, reply
    assert len(reply.alerts[0]["message"]) == 500 and reply.alerts[0]["message"].startswith("c" * 100)
    for attr in ("steps", "threads"):
        for value in (2**31, -1):
            reply = _post(server, token, clone(real_run, tmp_path / f"{attr}{value}", attrs={attr: value}).read_bytes())
            assert reply.http_status == 400 and f"attribute {attr} = " in reply.detail, (attr, value, reply)
    assert server.count("run") == 2


def _fetch(url: str) -> tuple[int, str, str]:
    import urllib.error
    import urllib.request

    try:
        with urllib.request.urlopen(url, timeout=30) as r:
            return r.status, r.headers.get_content_type(), r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.headers.get_content_type(), e.read().decode()


def test_a_bug_in_a_view_is_a_500_in_one_line_naming_nothing_of_the_code_and_no_such_case_a_404(server, real_run,
                                                                                                 monkeypatch):
    import json

    from sphbench.service import queries

    token = server.token("p")
    assert _post(server, token, real_run.read_bytes()).kind == "stored"
    code, kind, body = _fetch(server.url + "/projects/p/cases/nope")
    assert (code, kind) == (404, "text/html") and "no completed run of case" in body

    def broken(*args, **kwargs):
        raise IndexError("list index out of range")

    monkeypatch.setattr(queries, "latest", broken)
    monkeypatch.setattr(queries, "latest_ids", broken)
    code, kind, body = _fetch(server.url + "/projects/p")
    assert (code, kind) == (500, "text/html") and body.startswith("<!DOCTYPE html>") and "\n" not in body, body
    assert "internal error" in body and "list index" not in body and "IndexError" not in body
    code, kind, body = _fetch(server.url + "/api/v1/projects/p/latest")
    assert (code, kind) == (500, "application/json") and json.loads(body) == {"error": "internal error of the server"}


@pytest.mark.parametrize("path", ["/api/v1/projects/p/runs?page=99999999999999999999",
                                  "/api/v1/projects/p/runs?per_page=99999999999999999999",
                                  "/api/v1/projects/p/alerts?page=1000001", "/projects/p/alerts?page=99999999999999999999",
                                  "/api/v1/projects/p/runs/99999999999999999999",
                                  "/api/v1/projects/p/runs/2147483648/results.nc",
                                  "/api/v1/projects/p/cases/hydrostatic?page=99999999999999999999",
                                  "/api/v1/projects/p/scoreboard?page=99999999999999999999"])
def test_pages_and_ids_beyond_any_row_are_refused_with_400(server, path):
    server.token("p")
    code, kind, body = _fetch(server.url + path)
    assert code == 400 and "\n" not in body, (code, body)
    assert kind == ("application/json" if path.startswith("/api/") else "text/html")
    assert _fetch(server.url + "/api/v1/projects/p/runs/2147483647")[0] == 404
