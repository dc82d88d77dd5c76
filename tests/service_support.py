"""What the results-service tests share: a real uvicorn server in a background thread over a
fresh database (SQLite in a temporary folder, or PostgreSQL 15 started in one as the
unprivileged ``postgres`` account), a real low-resolution run, and copies of its results.nc
rewritten as other runs (another run key, a metric made worse, a gate failing)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
import uuid
from pathlib import Path

import pytest
import xarray as xr

from sphbench import store

INITDB, PG_CTL = Path("/usr/local/bin/initdb"), Path("/usr/local/bin/pg_ctl")
QUICK = ["resolution.particles_across=10", "time.end=0.2", "time.outputs=2"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``sphbench.service.app`` on uvicorn in a thread of this process, so a test can also
    reach into its database and patch its modules."""

    def __init__(self, url: str, thresholds=None):
        import uvicorn

        from sphbench.service import schema
        from sphbench.service.app import create_app

        self.engine = schema.engine(url)
        schema.upgrade(self.engine)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.server = uvicorn.Server(uvicorn.Config(create_app(self.engine, thresholds), host="127.0.0.1",
                                                    port=self.port, log_level="error"))
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 20
        while not self.server.started:
            assert time.monotonic() < deadline and self.thread.is_alive(), "uvicorn did not start"
            time.sleep(0.02)

    def token(self, project: str, private: bool | None = None) -> str:
        from sqlalchemy.orm import Session

        from sphbench.service import tokens

        with Session(self.engine) as session, session.begin():
            return tokens.create(session, project, private)

    def count(self, table: str) -> int:
        from sqlalchemy import text

        with self.engine.connect() as conn:
            return conn.execute(text(f"SELECT count(*) FROM {table}")).scalar_one()  # table names are the tests' own

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(10)
        self.engine.dispose()


@pytest.fixture(scope="session")
def postgres():
    """A PostgreSQL 15 server in a temporary folder, reached through a Unix socket there; yields
    a function giving the URL of a new empty database. PostgreSQL refuses to run as root: as
    root, initdb and pg_ctl run as the ``postgres`` account, which owns the folder (made in
    the system's temporary folder: pytest's own is closed to other accounts)."""
    if not (INITDB.exists() and PG_CTL.exists()):
        pytest.skip(f"PostgreSQL is not installed here ({INITDB} and {PG_CTL} are absent)")
    root = Path(tempfile.mkdtemp(prefix="sphbench-pg-"))
    as_pg = ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []
    # from here on, whatever fails (chown, initdb, pg_ctl, the import) leaves no server running
    try:
        if as_pg:
            shutil.chown(root, "postgres")

        def pg(*args):
            done = subprocess.run([*as_pg, *map(str, args)], capture_output=True, text=True)
            assert done.returncode == 0, f"{args[0]}: {done.stdout}{done.stderr}"

        pg(INITDB, "-D", root / "data", "-A", "trust", "-U", "sphbench", "-E", "UTF8", "--no-sync")
        pg(PG_CTL, "-D", root / "data", "-l", root / "log", "-w", "-o",
           f"-k {root} -c listen_addresses='' -c fsync=off -c max_connections=100", "start")
        import psycopg

        def new_database() -> str:
            name = f"t_{uuid.uuid4().hex[:12]}"
            with psycopg.connect(host=str(root), user="sphbench", dbname="postgres", autocommit=True) as conn:
                conn.execute(f"CREATE DATABASE {name}")  # a name made here, not input
            return f"postgresql+psycopg://sphbench@/{name}?host={root}"

        yield new_database
    finally:
        subprocess.run([*as_pg, str(PG_CTL), "-D", str(root / "data"), "-w", "-m", "fast", "stop"], capture_output=True)
        shutil.rmtree(root, ignore_errors=True)


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request, tmp_path):
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'service.db'}"
    return request.getfixturevalue("postgres")()


@pytest.fixture
def server(db_url):
    s = Server(db_url)
    yield s
    s.stop()


@pytest.fixture(scope="session")
def real_run(tmp_path_factory) -> Path:
    """The results.nc of one real run of the reference solver: the hydrostatic column at 10
    particles across for 0.2 s (about a second once compiled)."""
    from sphbench import case as case_mod
    from sphbench.runner import run_case

    out = tmp_path_factory.mktemp("real-run")
    run_case(case_mod.load("hydrostatic", QUICK), "reference", out, progress=False)
    (run,) = store.runs(out)
    assert run.status == "completed"
    return run.results


def clone(source: Path, out: Path, run_key: str | None = None, scale: dict[str, float] | None = None,
          fail_gate: str | None = None, attrs: dict | None = None) -> Path:
    """A copy of ``source`` stored as a new run under ``out``: another run key (random unless
    given), metrics multiplied by ``scale``, gate ``fail_gate`` marked failing, ``attrs``
    replaced. Returns its results.nc."""
    with xr.open_dataset(source) as ds:
        ds = ds.load()
    folder = (ds.attrs["case"], ds.attrs["solver"])  # the folder is the source's, whatever ``attrs`` says
    ds.attrs["run_key"] = run_key or uuid.uuid4().hex[:20]
    for name, factor in (scale or {}).items():
        ds[name] = ds[name] * factor
        ds[name].attrs["role"] = "metric"
    if fail_gate is not None:
        passed = ds["gate_passed"].values.copy()
        passed[list(ds["gate"].values).index(fail_gate)] = 0
        ds["gate_passed"] = ("gate", passed, ds["gate_passed"].attrs)
    ds.attrs.update(attrs or {})
    d = store.new_run(out, *folder, ds.attrs["run_key"], {})
    ds.to_netcdf(d / store.RESULTS, engine="netcdf4")
    return d / store.RESULTS


PROGRAM = Path(sys.executable).parent / "sphbench"


class Program:
    """The installed ``sphbench server`` as a process of its own over ``url`` (its own
    interpreter: a test's uploaders do not share its lock on Python)."""

    def __init__(self, url: str, *extra: str, env: dict[str, str] | None = None):
        self.db = url
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        # its output to a file, not a pipe: a pipe nobody reads fills and blocks the server
        self.log = tempfile.TemporaryFile("w+")
        self.proc = subprocess.Popen([str(PROGRAM), "server", "--db", url, "--port", str(self.port), *extra],
                                     stdout=self.log, stderr=subprocess.STDOUT, text=True,
                                     env={**os.environ, **(env or {})})
        deadline = time.monotonic() + 60
        while True:
            try:
                urllib.request.urlopen(self.url + "/api/v1/projects", timeout=5).read()
                return
            except OSError:
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    self.kill()  # before reading its output: a live server would never end it
                    raise AssertionError(f"sphbench server did not start: {self.output()}") from None
                time.sleep(0.1)

    def output(self) -> str:
        self.log.seek(0)
        return self.log.read()

    def token(self, project: str) -> str:
        done = subprocess.run([str(PROGRAM), "server", "--db", self.db, "token", "create", project],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        return done.stdout.split()[0]

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=30)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.kill()
        self.log.close()


def file_variants(source: Path, n: int) -> list[tuple[str, bytes]]:
    """``n`` copies of a results.nc under new run keys, in memory: (run key, bytes)."""
    import netCDF4

    with open(source, "rb") as f:
        data = f.read()
    out = []
    folder = Path(tempfile.mkdtemp(prefix="sphbench-variants-"))
    try:
        for k in range(n):  # netCDF4 changes one attribute in place: xarray rewrote the whole file, 10x slower
            path = folder / f"{k}.nc"
            path.write_bytes(data)
            key = uuid.uuid4().hex[:20]
            with netCDF4.Dataset(path, "a") as nc:
                nc.setncattr("run_key", key)
            out.append((key, path.read_bytes()))
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return out
