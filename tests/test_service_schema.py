"""The service's schema, its thresholds file, and ``sphbench server`` as a program: the
Alembic revisions build exactly the tables the ORM describes (SQLite and PostgreSQL); the
threshold tables resolve per project and measure and refuse what they cannot mean; the
installed program upgrades an empty database at start, serves on 127.0.0.1, manages
tokens, and stops on SIGTERM."""

import json
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from service_support import db_url, free_port, postgres  # noqa: F401  (fixtures)
from sphbench.service import schema
from sphbench.service.thresholds import ThresholdError, Thresholds

PROGRAM = Path(sys.executable).parent / "sphbench"


def test_the_migrations_build_the_schema_the_model_describes(db_url):
    from alembic.autogenerate import compare_metadata
    from alembic.runtime.migration import MigrationContext

    from sphbench.service.model import Base

    eng = schema.engine(db_url)
    assert schema.current(eng) is None
    schema.upgrade(eng)
    schema.upgrade(eng)  # at every start: a second time changes nothing
    assert schema.current(eng) == "0004"
    with eng.connect() as conn:
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []
    eng.dispose()


def _row(conn, table: str, **values) -> None:
    from sqlalchemy import text

    names = ", ".join(f'"{k}"' for k in values)  # the test's own column names; the values are bound
    conn.execute(text(f"INSERT INTO {table} ({names}) VALUES ({', '.join(':' + k for k in values)})"), values)


def test_a_database_at_0001_upgrades_keeping_its_runs_and_then_takes_reruns_of_a_run_key(db_url):
    from sqlalchemy import text
    from sqlalchemy.exc import IntegrityError

    eng = schema.engine(db_url)
    schema.upgrade(eng, "0001")
    when = "2026-12-25 00:00:00+00:00"
    run = dict(project_id=1, case="hydrostatic", solver_id=1, machine_id=1, branch_id=1, commit_id=1,
               blob_sha256="a" * 64, run_key="abcd1234", parameters_digest="ef01", overrides="", label="hydrostatic",
               status="completed", run_created="", created=when)
    with eng.begin() as conn:
        _row(conn, "project", id=1, name="p", private=False)
        _row(conn, "solver", id=1, name="reference", version="1", identity="1")
        _row(conn, "machine", id=1, name="m", description="")
        _row(conn, "branch", id=1, project_id=1, name="main")
        _row(conn, "git_commit", id=1, project_id=1, hash="abcdef12", date="")
        for sha in ("a" * 64, "b" * 64):
            _row(conn, "blob", sha256=sha, size=3, data=b"abc")
        _row(conn, "run", id=1, **run)
        _row(conn, "metric", run_id=1, name="pressure_rel_l2", value=0.02)
    with pytest.raises(IntegrityError), eng.begin() as conn:  # 0001: one run per run key
        _row(conn, "run", **{**run, "blob_sha256": "b" * 64})
    schema.upgrade(eng)
    assert schema.current(eng) == "0004"
    with eng.begin() as conn:
        assert conn.execute(text("SELECT id, run_key, blob_sha256 FROM run")).all() == [(1, "abcd1234", "a" * 64)]
        assert conn.execute(text("SELECT value FROM metric WHERE run_id = 1")).scalar_one() == 0.02
        _row(conn, "run", **{**run, "blob_sha256": "b" * 64})  # a rerun of the same inputs: another sample
    with pytest.raises(IntegrityError), eng.begin() as conn:  # the same file twice: refused
        _row(conn, "run", **{**run, "run_key": "ffff0000"})
    with eng.connect() as conn:
        assert conn.execute(text("SELECT count(*) FROM run")).scalar_one() == 2
    eng.dispose()


def test_thresholds_resolve_per_project_and_measure(tmp_path):
    f = tmp_path / "t.toml"
    f.write_text("[accuracy]\nlimit = 4\n[speed]\nwindow = 20\n[measure.max_speed]\nfloor = 0.1\n"
                 "[project.a.measure.max_speed]\nlimit = 2\n[project.a.speed]\nmin_samples = 8\n")
    t = Thresholds.load(f)
    assert (t.rule("b", "pressure_rel_l2").limit, t.rule("b", "pressure_rel_l2").window) == (4.0, 10)
    assert (t.rule("b", "max_speed").limit, t.rule("b", "max_speed").floor) == (4.0, 0.1)
    assert (t.rule("a", "max_speed").limit, t.rule("a", "max_speed").floor) == (2.0, 0.1)
    assert (t.rule("a", "particle_steps_per_s").min_samples, t.rule("b", "particle_steps_per_s").min_samples) == (8, 5)
    assert t.rule("b", "stepping_s").window == 20
    for bad, message in (("[accuracy]\nlimt = 3\n", "unknown key 'limt'"), ("[speed]\nmin_samples = 1\n", "min_samples >= 2"),
                         ("[measure.x]\nlimit = -1\n", "limit above 0"), ("[accuracy]\nwindow = 'ten'\n", "numbers")):
        f.write_text(bad)
        with pytest.raises(ThresholdError, match=message):
            Thresholds.load(f)


def test_the_server_program_starts_on_an_empty_folder_and_stops_on_sigterm(tmp_path):
    data = tmp_path / "data"
    made = subprocess.run([str(PROGRAM), "server", "--data", str(data), "token", "create", "demo"],
                          capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, made.stderr
    secret = made.stdout.splitlines()[0]
    assert secret.startswith("sbt_") and len(secret) > 40 and (data / "sphbench.db").is_file()
    assert secret not in (data / "sphbench.db").read_bytes().decode(errors="replace")  # only its hash is kept
    listed = subprocess.run([str(PROGRAM), "server", "token", "list", "--data", str(data)], capture_output=True,
                            text=True, timeout=120)
    assert listed.returncode == 0 and "demo" in listed.stdout and " live " in listed.stdout

    port = free_port()
    log = tmp_path / "server.log"  # a file, not a pipe: a pipe nobody reads fills and blocks the server
    with open(log, "w") as sink:
        proc = subprocess.Popen([str(PROGRAM), "server", "--data", str(data), "--port", str(port)],
                                stdout=sink, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                body = urllib.request.urlopen(f"http://127.0.0.1:{port}/api/v1/projects", timeout=5).read()
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    proc.kill()
                    proc.wait(30)
                    raise AssertionError(f"sphbench server did not start: {log.read_text()}") from None
                time.sleep(0.2)
        assert json.loads(body) == {"projects": [{"name": "demo", "runs": 0}]}
        page = urllib.request.urlopen(f"http://127.0.0.1:{port}/projects/demo", timeout=5).read().decode()
        assert "No run stored yet" in page
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(30)
    out = log.read_text()
    assert proc.returncode == 0 and f"on http://127.0.0.1:{port}/" in out and "stopped" in out, out

    taken = subprocess.run([str(PROGRAM), "server", "--data", str(data), "--thresholds", str(tmp_path / "none.toml")],
                           capture_output=True, text=True, timeout=120)
    assert taken.returncode == 2 and "--thresholds" in taken.stderr


def test_the_index_query_reads_the_covering_index_and_sorts_only_its_groups(tmp_path):
    """On SQLite (the default database) the latest run per branch, case, machine and solver is
    found from ``ix_run_latest`` alone: without it every run's row is read and sorted."""
    from sqlalchemy import text
    from sqlalchemy.orm import Session

    from service_bulk import fill
    from sphbench.service import queries

    eng = schema.engine(f"sqlite:///{tmp_path / 's.db'}")
    schema.upgrade(eng)
    fill(eng, 3000)
    sql = str(queries.latest_ids(1).compile(eng, compile_kwargs={"literal_binds": True}))
    with eng.connect() as conn:
        conn.exec_driver_sql("ANALYZE")
        plan = " | ".join(row[3] for row in conn.execute(text("EXPLAIN QUERY PLAN " + sql)))
        newest = {tuple(r) for r in conn.execute(text(
            'SELECT max(run.id) FROM run JOIN solver ON run.solver_id = solver.id '
            'GROUP BY run.branch_id, run."case", run.machine_id, solver.name'))}
    assert "COVERING INDEX ix_run_latest" in plan and plan.count("TEMP B-TREE") == 1, plan
    with Session(eng) as session:
        assert {(r.id,) for r in queries.latest(session, 1)} == newest  # the same runs as the plain grouping
    eng.dispose()


def test_a_server_program_that_cannot_start_fails_its_fixture_with_its_output(tmp_path):
    from service_support import Program

    with pytest.raises(AssertionError, match="did not start") as e:
        Program(f"sqlite:///{tmp_path / 'no' / 'such' / 'folder' / 'x.db'}")
    assert "sqlite" in str(e.value).lower() or "database" in str(e.value).lower(), e.value


def test_every_file_the_wheel_packages_for_the_service_exists():
    import tomllib

    root = Path(__file__).resolve().parents[1]
    package_data = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    patterns = package_data["sphbench.service"]
    missing = [p for p in patterns if not list((root / "sphbench" / "service").glob(p))]
    assert patterns and missing == []
