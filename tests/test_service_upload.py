"""The results service end to end: a real run uploaded with ``sphbench upload`` to a real
uvicorn server over SQLite and over PostgreSQL; the same file stored once, a rerun of the same
run key stored as another sample of its series; a worse metric, a
gate turned failing and a slower run alert (exit 1) and show in the API and on the alerts
page; bad tokens, bad files and unsafe names are refused (exit 2, HTTP 400) with nothing
stored; a failure mid-upload leaves no row."""

import hashlib
import json
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest
import xarray as xr

from service_support import clone, db_url, free_port, postgres, real_run, server  # noqa: F401  (fixtures)
from sphbench import cli
from sphbench.service import client

TABLES = ("run", "metric", "verdict", "blob", "solver", "machine", "branch", "git_commit", "alert")


def get(url: str, token: str | None = None):
    request = urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"} if token else {})
    with urllib.request.urlopen(request, timeout=30) as r:
        body = r.read()
        return json.loads(body) if r.headers.get_content_type() == "application/json" else body.decode()


def upload(server_or_url, folder, token, *extra) -> tuple[int, str]:
    """``sphbench upload`` in this process (the server's thread answers it); exit status, output."""
    import io

    from rich.console import Console

    out = io.StringIO()
    mp = pytest.MonkeyPatch()
    mp.setenv("SPHBENCH_TOKEN", token)
    mp.setattr(cli, "Console", lambda **kw: Console(**{**kw, "file": out, "width": 250, "soft_wrap": True}))
    try:
        url = getattr(server_or_url, "url", server_or_url)
        code = cli.main(["upload", str(folder), "--to", url, "--project", "p", "--branch", "main",
                         "--backoff", "0.01", *extra])
    finally:
        mp.undo()
    return code, out.getvalue()


def counts(server) -> dict[str, int]:
    return {t: server.count(t) for t in TABLES}


def test_a_run_is_stored_once_and_its_file_kept_whole(server, real_run, tmp_path):
    token = server.token("p")
    sent = clone(real_run, tmp_path / "r", run_key=xr.open_dataset(real_run).attrs["run_key"])
    started = time.perf_counter()
    code, out = upload(server, tmp_path / "r", token)
    first_s = time.perf_counter() - started
    assert code == 0 and out.strip().endswith(": stored"), out
    after = counts(server)
    with xr.open_dataset(real_run) as ds:
        n_metrics, n_gates, key = sum(v.attrs.get("role") == "metric" for v in ds.data_vars.values()), ds.sizes["gate"], ds.attrs["run_key"]
    assert after == {"run": 1, "metric": n_metrics, "verdict": n_gates, "blob": 1, "solver": 1, "machine": 1,
                     "branch": 1, "git_commit": 1, "alert": 0}

    code, out = upload(server, tmp_path / "r", token)
    assert code == 0 and out.strip().endswith(": already stored"), out
    assert counts(server) == after

    listed = get(f"{server.url}/api/v1/projects/p/runs?case=hydrostatic&solver=reference")
    assert listed["total"] == 1 and listed["runs"][0]["run_key"] == key and listed["runs"][0]["branch"] == "main"
    run = listed["runs"][0]
    assert run["sha256"] == hashlib.sha256(sent.read_bytes()).hexdigest() and get(server.url + run["url"]) == run
    assert run["label"].startswith("hydrostatic 2D 10 across") and "time.end=0.2" in run["label"]
    assert run["cost"]["steps"] > 0 and run["cost"]["particle_steps_per_s"] > 0 and run["cost"]["threads"] >= 1
    assert {v["metric"]: v["source"] for v in run["verdicts"]}["pressure_rel_l2"].startswith("analytic")
    blob = urllib.request.urlopen(server.url + run["results"], timeout=30).read()
    assert hashlib.sha256(blob).digest() == hashlib.sha256(sent.read_bytes()).digest()
    assert get(f"{server.url}/api/v1/projects/p/runs?case=dam_break")["total"] == 0
    page = get(f"{server.url}/projects/p")
    failed = [v["metric"] for v in run["verdicts"] if not v["passed"] and not v["reported"]]
    assert "branch main" in page and "hydrostatic" in page and f"FAIL {len(failed)} of {n_gates}" in page
    assert 'class="fail"' in page and "http" not in page.split("<body>")[1]  # nothing fetched from elsewhere
    print(f"first upload of a {real_run.stat().st_size} B results.nc: {first_s * 1000:.0f} ms")


def test_a_rerun_of_a_run_key_is_another_sample_of_its_series(server, real_run, tmp_path):
    token = server.token("p")
    key = "0123abcd" * 2
    wall = float(xr.open_dataset(real_run).attrs["wall_time_s"])
    for k in range(3):  # the same inputs run again: other wall times, a later commit
        path = clone(real_run, tmp_path / f"r{k}", run_key=key, attrs={"wall_time_s": wall * (1 + k / 10)})
        assert _post(server, token, path.read_bytes(), commit=f"abcdef1{k}").kind == "stored"
    assert _post(server, token, path.read_bytes(), commit="abcdef12").kind == "already stored"  # the same file
    worse = clone(real_run, tmp_path / "worse", run_key=key, scale={"pressure_rel_l2": 10.0})
    reply = _post(server, token, worse.read_bytes(), commit="abcdef19")
    assert reply.kind == "stored" and [(a["measure"], a["samples"]) for a in reply.alerts] == [("pressure_rel_l2", 3)]
    runs = get(f"{server.url}/api/v1/projects/p/runs")["runs"]
    assert len(runs) == 4 and {r["run_key"] for r in runs} == {key} and len({r["sha256"] for r in runs}) == 4
    assert server.count("git_commit") == 4


def test_a_worse_metric_or_a_gate_turned_failing_alerts_and_exits_1(server, real_run, tmp_path):
    token = server.token("p")
    assert upload(server, clone(real_run, tmp_path / "base").parents[4], token)[0] == 0
    code, out = upload(server, clone(real_run, tmp_path / "same", scale={"pressure_rel_l2": 1.001}).parents[4], token)
    assert code == 0 and "alert" not in out, out  # within the floor of 1 % of the mean
    code, out = upload(server, clone(real_run, tmp_path / "better", scale={"pressure_rel_l2": 0.5}).parents[4], token)
    assert code == 0 and "alert" not in out, out  # smaller is better under a max bound
    code, out = upload(server, clone(real_run, tmp_path / "ungated", scale={"column_height_error": 10.0}).parents[4],
                       token)
    assert code == 0 and "alert" not in out, out  # an ungated metric is stored, never judged
    code, out = upload(server, clone(real_run, tmp_path / "worse", scale={"pressure_rel_l2": 10.0}).parents[4], token)
    assert code == 1 and "stored; alert: hydrostatic / reference" in out and "pressure_rel_l2" in out, out

    code, out = upload(server, clone(real_run, tmp_path / "gate", fail_gate="max_speed_ratio").parents[4], token)
    assert code == 1 and "gate max_speed_ratio" in out and "passed on the previous run" in out, out

    alerts = get(f"{server.url}/api/v1/projects/p/alerts")["alerts"]
    assert {(a["kind"], a["measure"]) for a in alerts} == {("accuracy", "pressure_rel_l2"), ("gate", "max_speed_ratio")}
    z = next(a for a in alerts if a["kind"] == "accuracy")
    assert z["value"] > 5 * z["mean"] and z["samples"] == 4 and z["limit"] == 3.0
    page = get(f"{server.url}/projects/p/alerts")
    assert "accuracy alert" in page and "gate alert" in page and "pressure_rel_l2" in page

    # the same worse run again: nothing new stored, and its alert still fails the CI job that retries
    code, out = upload(server, tmp_path / "worse", token)
    assert code == 1 and "already stored; alert:" in out, out
    assert get(f"{server.url}/api/v1/projects/p/alerts")["total"] == 2


def test_speed_alerts_only_once_the_window_holds_five_runs(server, real_run, tmp_path):
    token = server.token("p")
    speed = float(xr.open_dataset(real_run).attrs["particle_steps_per_s"])
    for machine, factors in (("m4", (1.0, 1.01, 0.99, 1.02)), ("m5", (1.0, 1.01, 0.99, 1.02, 1.0))):
        for k, factor in enumerate(factors):  # a series per machine
            attrs = {"particle_steps_per_s": speed * factor, "machine_id": machine}
            assert upload(server, clone(real_run, tmp_path / f"{machine}-{k}", attrs=attrs).parents[4], token)[0] == 0
    slow = {"particle_steps_per_s": speed * 0.5}
    code, out = upload(server, clone(real_run, tmp_path / "slow4", attrs={**slow, "machine_id": "m4"}).parents[4], token)
    assert code == 0 and "alert" not in out, out  # four runs do not measure the spread
    code, out = upload(server, clone(real_run, tmp_path / "slow5", attrs={**slow, "machine_id": "m5"}).parents[4], token)
    assert code == 1 and "particle_steps_per_s" in out and "below the mean" in out and "on m5" in out, out
    (alert,) = get(f"{server.url}/api/v1/projects/p/alerts")["alerts"]
    assert alert["kind"] == "speed" and alert["samples"] == 5


def test_a_bad_or_revoked_token_is_refused_by_the_installed_program(server, real_run, tmp_path):
    folder = clone(real_run, tmp_path / "r").parents[4]
    token = server.token("p")
    server.token("other")
    program = Path(sys.executable).parent / "sphbench"

    def run(secret):
        return subprocess.run([str(program), "upload", str(folder), "--to", server.url, "--project", "p"],
                              capture_output=True, text=True, env={"SPHBENCH_TOKEN": secret, "PATH": "/usr/bin:/bin"},
                              timeout=120)

    done = run("sbt_not-a-token")
    assert done.returncode == 2 and "refused: no valid token for project 'p'" in done.stdout, done.stdout + done.stderr
    from sqlalchemy.orm import Session

    from sphbench.service import tokens

    with Session(server.engine) as session, session.begin():
        (mine,) = [t for t in tokens.listing(session) if t.project == "p"]
        tokens.revoke(session, mine.id)
    assert run(token).returncode == 2
    assert server.count("run") == 0


def test_an_unreachable_server_exits_2_after_its_tries(real_run, tmp_path):
    folder = clone(real_run, tmp_path / "r").parents[4]
    started = time.perf_counter()
    code, out = upload(f"http://127.0.0.1:{free_port()}", folder, "sbt_x", "--tries", "3")
    assert code == 2 and "unreachable" in out and "after 3 tries" in out, out
    assert time.perf_counter() - started < 10


def _post(server, token, data: bytes, branch="main", commit="abcdef12") -> client.Reply:
    return client.post(server.url, "p", token, data, branch, commit, tries=1)


def test_bad_files_and_unsafe_names_are_refused_with_one_line_and_nothing_stored(server, real_run, tmp_path):
    token = server.token("p")
    reply = _post(server, token, b"CDF\x01 this is not a netCDF file" * 100)
    assert (reply.kind, reply.http_status) == ("refused", 400) and "not a netCDF results file" in reply.detail
    assert "\n" not in reply.detail
    cases = {"case name": {"case": "../../etc/passwd"}, "solver name": {"solver": "a/b"},
             "run key": {"run_key": "x" * 20}, "characters, at most": {"description": "x" * 300_000}}
    for expected, attrs in cases.items():
        path = clone(real_run, tmp_path / expected.replace(" ", "_"), attrs=attrs)
        reply = _post(server, token, path.read_bytes())
        assert (reply.kind, reply.http_status) == ("refused", 400) and expected in reply.detail, (attrs, reply)
    nan = clone(real_run, tmp_path / "nan", scale={"max_speed": float("nan")})
    reply = _post(server, token, nan.read_bytes())
    assert reply.http_status == 400 and "max_speed = nan: metrics must be finite" in reply.detail
    good = real_run.read_bytes()
    assert _post(server, token, good, branch="-rf").http_status == 400
    assert _post(server, token, good, branch="a/../b").http_status == 400
    assert _post(server, token, good, commit="not a commit").http_status == 400
    with xr.open_dataset(real_run) as ds:
        bare = ds.load()
    bare.attrs.pop("run_key")
    bare.to_netcdf(tmp_path / "bare.nc")
    reply = _post(server, token, (tmp_path / "bare.nc").read_bytes())
    assert reply.http_status == 400 and "no attribute run_key" in reply.detail
    with xr.open_dataset(real_run) as ds:
        odd = ds.load()
    odd["max_speed"] = ("gate", [1.0] * odd.sizes["gate"], {"role": "metric"})  # a "metric" that is not a scalar
    odd.to_netcdf(tmp_path / "odd.nc")
    reply = _post(server, token, (tmp_path / "odd.nc").read_bytes())
    assert reply.http_status == 400 and "not a sphbench results file (ValueError" in reply.detail, reply
    assert counts(server) == dict.fromkeys(TABLES, 0)

    clone(real_run, tmp_path / "cli", attrs={"case": "a/b"})  # the uploader reads it; the server refuses it
    code, out = upload(server, tmp_path / "cli", token)
    assert code == 2 and "refused: case name 'a/b' is not allowed" in out, out
    garbage = clone(real_run, tmp_path / "local")
    garbage.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 500)
    code, out = upload(server, tmp_path / "local", token)
    assert code == 2 and "unreadable" in out, out  # sphbench.store refuses it before anything is sent
    assert counts(server) == dict.fromkeys(TABLES, 0)


def test_an_error_mid_upload_leaves_no_row_and_the_next_upload_succeeds(server, real_run, tmp_path, monkeypatch):
    from sphbench.service import thresholds

    token = server.token("p")
    folder = clone(real_run, tmp_path / "r").parents[4]

    def broken(*args, **kwargs):  # after the run, its metrics and verdicts were flushed
        raise RuntimeError("injected")

    monkeypatch.setattr(thresholds, "evaluate", broken)
    code, out = upload(server, folder, token)
    assert code == 2 and "refused: HTTP 500" in out, out
    assert counts(server) == dict.fromkeys(TABLES, 0)
    monkeypatch.undo()
    code, out = upload(server, folder, token)
    assert code == 0 and out.strip().endswith(": stored"), out
    assert server.count("run") == 1


def test_a_private_project_is_read_only_with_its_token(server, real_run, tmp_path):
    token = server.token("secret", private=True)
    assert client.post(server.url, "secret", token, real_run.read_bytes(), "main", "abcdef12").kind == "stored"
    for path in ("/api/v1/projects/secret/runs", "/projects/secret", "/api/v1/projects/secret/alerts"):
        with pytest.raises(urllib.error.HTTPError) as e:
            get(server.url + path)
        assert e.value.code == 404
        assert get(server.url + path, token)
    assert get(f"{server.url}/api/v1/projects") == {"projects": []}
    assert get(f"{server.url}/api/v1/projects/secret/runs", token)["total"] == 1


def test_pages_of_runs_and_the_index_per_branch(server, real_run, tmp_path):
    token = server.token("p")
    for k in range(5):
        data = clone(real_run, tmp_path / f"r{k}").read_bytes()
        assert _post(server, token, data, branch="main" if k < 3 else "feature/x").kind == "stored"
    first = get(f"{server.url}/api/v1/projects/p/runs?per_page=2")
    second = get(f"{server.url}/api/v1/projects/p/runs?per_page=2&page=3")
    assert first["total"] == 5 and len(first["runs"]) == 2 and len(second["runs"]) == 1
    assert len(get(f"{server.url}/api/v1/projects/p/runs?branch=feature/x")["runs"]) == 2
    with pytest.raises(urllib.error.HTTPError) as e:
        get(f"{server.url}/api/v1/projects/p/runs?page=0")
    assert e.value.code == 400
    page = get(f"{server.url}/projects/p")
    assert "branch main" in page and "branch feature/x" in page and "2 latest runs" in page
    assert get(f"{server.url}/api/v1/projects") == {"projects": [{"name": "p", "runs": 5}]}


def test_every_read_route_of_a_private_project_is_a_404_without_its_live_token(server, real_run):
    from sqlalchemy import select
    from sqlalchemy.orm import Session
    from starlette.routing import Route

    from sphbench.service import tokens
    from sphbench.service.app import create_app
    from sphbench.service.model import Token

    token = server.token("secret", private=True)
    revoked = server.token("secret")
    other = server.token("other")
    with Session(server.engine) as session, session.begin():
        tokens.revoke(session, session.scalar(select(Token.id).where(Token.sha256 == tokens.digest(revoked))))
    reply = client.post(server.url, "secret", token, real_run.read_bytes(), "main", "abcdef12")
    assert reply.kind == "stored"
    run_id = get(f"{server.url}/api/v1/projects/secret/runs", token)["runs"][0]["id"]
    values = {"project": "secret", "run_id": str(run_id), "case": "hydrostatic"}
    query = {"compare": "?a=main&b=main"}
    reads = [r for r in create_app(server.engine).routes
             if isinstance(r, Route) and "{project}" in r.path and "GET" in (r.methods or ())]
    assert len(reads) == 13
    for route in reads:
        path = route.path
        for name, value in values.items():
            path = path.replace("{" + name + "}", value).replace("{" + name + ":int}", value)
        url = server.url + path + query.get(path.rsplit("/", 1)[-1], "")
        for wrong in (None, other, revoked, "sbt_" + "x" * 43):
            assert _status(url, wrong) == 404, (url, wrong)
        assert _status(url, token) == 200, url


def _status(url: str, token: str | None) -> int:
    request = urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"} if token else {})
    try:
        with urllib.request.urlopen(request, timeout=30) as r:
            return r.status if r.read() else 0  # a 200 with a body
    except urllib.error.HTTPError as e:
        return e.code
