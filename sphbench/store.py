"""The results store: the one module that knows the layout of a results folder.

    <out>/runs/<case>/<solver>/<run-id>/run.toml      written when the run starts
    <out>/runs/<case>/<solver>/<run-id>/results.nc    written (atomically) when it ends
    <out>/runs/<case>/<solver>/<run-id>/vtk/          frames

``<run-id>`` is ``<UTC time to the millisecond>-<run key prefix>``; it is created with an
exclusive ``mkdir``, so two processes writing into one ``--out`` never share a folder. A
folder with ``run.toml`` and no ``results.nc`` is a run still going (its process is alive
on this machine) or one that was killed without a chance to write (``kill -9``, power loss):
``incomplete``, never silently skipped.

The run key (``run_key``) is a digest of what decides a run's numbers: the resolved case
parameters (not its description, tags or gates), the validation kind's code identity, the
solver's name and identity (``version()``; the reference solver's includes a digest of its
source) and its options (part of the parameters). Reuse matches on the key alone.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import re
import secrets
import socket
import tempfile
import time
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import tomli_w
import xarray as xr

RUNS = "runs"
STARTED = "run.toml"
RESULTS = "results.nc"
# verdicts the same key always gives again; budgets, interrupts and solver crashes are rerun
REUSABLE = ("completed", "unstable")


class StoreError(OSError):
    """The results folder cannot be used; the message is one line."""


def run_key(parameters_digest: str, kind_identity: str, solver: str, solver_identity: str) -> str:
    text = "\n".join((parameters_digest, kind_identity, solver, solver_identity))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def folder_name(solver: str) -> str:
    """A solver name as a folder name (``pkg.mod:Class`` has a colon)."""
    return re.sub(r"[^A-Za-z0-9._+-]", "_", solver)


def prepare(out: Path) -> Path:
    """Create ``out`` if needed and check it is a writable folder (one-line StoreError if not)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise StoreError(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".sphbench-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise StoreError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    return out


def write_toml_atomic(data: dict, path: Path) -> Path:
    return write_text_atomic(tomli_w.dumps(data), path)


# names of temporary files: unique per process (the pid at naming time: a forked child shares
# the counter) and per host (a random token: Dask workers may share a folder), without a file
# created to reserve one
_TEMP_TOKEN = secrets.token_hex(4)
_temp_counter = itertools.count()


@contextmanager
def atomic_path(path: Path):
    """A temporary name beside ``path`` for the block to create and write, renamed over ``path``
    when the block ends without an error (and removed when it does not): a reader never sees
    half a file. The name is not created here: the writer creates the file once (a second open
    of an existing empty file cost more than the write of a 10-across frame)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{_TEMP_TOKEN}.{next(_temp_counter)}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(text: str, path: Path) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def new_run(out: Path, case: str, solver: str, key: str, info: dict) -> Path:
    """A fresh run folder holding ``run.toml`` (``info`` plus pid, host and start time)."""
    base = prepare(out) / RUNS / case / folder_name(solver)
    now = time.time()
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime(now)) + f".{int(now % 1 * 1000):03d}"
    for k in range(1000):
        d = base / f"{stamp}-{key[:12]}{f'-{k}' if k else ''}"
        try:
            d.mkdir(parents=True, exist_ok=False)
        except FileExistsError:
            continue
        write_toml_atomic({**info, "case": case, "solver": solver, "run_key": key, "pid": os.getpid(),
                           "host": socket.gethostname(), "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(now))},
                          d / STARTED)
        return d
    raise StoreError(f"cannot create a run folder under {base}")


@dataclass
class StoredRun:
    """One run folder; ``attrs`` are results.nc's attributes (empty while incomplete)."""

    dir: Path
    attrs: dict = field(default_factory=dict)

    @property
    def results(self) -> Path:
        return self.dir / RESULTS

    @property
    def complete(self) -> bool:
        return bool(self.attrs)

    @property
    def case(self) -> str:
        return self.attrs.get("case") or self.dir.parent.parent.name

    @property
    def solver(self) -> str:
        return self.attrs.get("solver") or self._started().get("solver") or self.dir.parent.name

    @property
    def tags(self) -> list[str]:
        if self.complete:
            return [t for t in self.attrs.get("tags", "").split(",") if t]
        return list(self._started().get("tags", []))

    @property
    def run_key(self) -> str:
        return self.attrs.get("run_key") or self._started().get("run_key", "")

    @property
    def status(self) -> str:
        if self.complete:
            return self.attrs["status"]
        s = self._started()
        if s.get("host") == socket.gethostname() and _alive(s.get("pid")):
            return f"running (pid {s['pid']}, started {s.get('started', '?')})"
        when = f", started {s['started']}" if "started" in s else ""
        return f"incomplete: no {RESULTS} (the process was killed{when})"

    def open(self) -> xr.Dataset:
        with xr.open_dataset(self.results) as ds:
            return ds.load()

    def _started(self) -> dict:
        try:
            return tomllib.loads((self.dir / STARTED).read_text())
        except (OSError, tomllib.TOMLDecodeError):
            return {}


def _alive(pid) -> bool:
    if not isinstance(pid, int):
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def read(run_dir: Path) -> StoredRun:
    run_dir = Path(run_dir)
    path = run_dir / RESULTS
    if not path.is_file():
        return StoredRun(run_dir)
    try:
        with xr.open_dataset(path) as ds:
            return StoredRun(run_dir, dict(ds.attrs))
    except (OSError, ValueError) as e:
        raise StoreError(f"{path}: unreadable ({e})") from None


def runs(out: Path, case: str | None = None, solver: str | None = None) -> list[StoredRun]:
    """Every run folder under ``out`` (optionally of one case and solver), oldest first per
    case and solver; incomplete ones included."""
    root = Path(out) / RUNS
    dirs = sorted(root.glob(f"{case or '*'}/{folder_name(solver) if solver else '*'}/*/"))
    return [read(d) for d in dirs if (d / RESULTS).is_file() or (d / STARTED).is_file()]


def find(out: Path, case: str, solver: str, key: str, statuses=REUSABLE) -> StoredRun | None:
    """The newest complete run of ``case`` on ``solver`` with run key ``key`` whose status
    starts with one of ``statuses``."""
    base = Path(out) / RUNS / case / folder_name(solver)
    for d in sorted(base.glob(f"*-{key[:12]}*/"), reverse=True):
        run = read(d)
        if run.complete and run.run_key == key and run.status.startswith(statuses):
            return run
    return None


def attempts(run_dir: Path) -> list[StoredRun]:
    """The other folders of the same case, solver and run key as ``run_dir``."""
    me = read(run_dir)
    return [r for r in (read(d) for d in sorted(Path(run_dir).parent.glob(f"*-{me.run_key[:12]}*/")) if d != Path(run_dir))
            if r.run_key == me.run_key]


def newest(candidates, where=lambda run: True) -> StoredRun | None:
    """The newest of ``candidates`` (as ``runs`` orders them) that satisfies ``where``."""
    return next((r for r in reversed(list(candidates)) if where(r)), None)
