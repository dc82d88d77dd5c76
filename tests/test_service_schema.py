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
    assert schema.current(eng) == "0001"
    with eng.connect() as conn:
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []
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
    proc = subprocess.Popen([str(PROGRAM), "server", "--data", str(data), "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                body = urllib.request.urlopen(f"http://127.0.0.1:{port}/api/v1/projects", timeout=5).read()
                break
            except OSError:
                assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
                time.sleep(0.2)
        assert json.loads(body) == {"projects": [{"name": "demo", "runs": 0}]}
        page = urllib.request.urlopen(f"http://127.0.0.1:{port}/projects/demo", timeout=5).read().decode()
        assert "No run stored yet" in page
    finally:
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0 and f"on http://127.0.0.1:{port}/" in out and "stopped" in out, out + err

    taken = subprocess.run([str(PROGRAM), "server", "--data", str(data), "--thresholds", str(tmp_path / "none.toml")],
                           capture_output=True, text=True, timeout=120)
    assert taken.returncode == 2 and "--thresholds" in taken.stderr
