"""Concurrent uploaders against the real server, on SQLite and PostgreSQL: 8 threads of 10
runs each all stored, each exactly once, while all 8 also race to upload one shared run
(stored by one of them, ``already stored`` for the other seven)."""

import threading
import time
import uuid

import xarray as xr

from service_support import db_url, postgres, real_run, server  # noqa: F401  (fixtures)
from sphbench.service import client

THREADS, RUNS = 8, 10


def _variants(real_run, n: int) -> list[tuple[str, bytes]]:
    """``n`` copies of the run's file under new run keys, in memory (run key, bytes)."""
    with xr.open_dataset(real_run) as ds:
        ds = ds.load()
    out = []
    for _ in range(n):
        key = uuid.uuid4().hex[:20]
        ds.attrs["run_key"] = key
        out.append((key, _bytes(ds)))
    return out


def _bytes(ds) -> bytes:
    import os
    import tempfile

    fd, path = tempfile.mkstemp(suffix=".nc")
    os.close(fd)
    try:
        ds.to_netcdf(path, engine="netcdf4")
        with open(path, "rb") as f:
            return f.read()
    finally:
        os.unlink(path)


def test_concurrent_uploaders_store_every_run_exactly_once(server, real_run):
    token = server.token("p")
    variants = _variants(real_run, THREADS * RUNS + 1)
    shared, own = variants[0], variants[1:]
    replies: dict[int, list] = {k: [] for k in range(THREADS)}
    start = threading.Barrier(THREADS)

    def uploader(k: int):
        start.wait()
        mine = own[k * RUNS:(k + 1) * RUNS]
        for i, (key, data) in enumerate(mine):
            if i == RUNS // 2:  # midway, every thread sends the same run at about the same moment
                replies[k].append(("shared", client.post(server.url, "p", token, shared[1], f"b{k % 2}", "abcdef12")))
            replies[k].append((key, client.post(server.url, "p", token, data, f"b{k % 2}", "abcdef12")))

    threads = [threading.Thread(target=uploader, args=(k,)) for k in range(THREADS)]
    began = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join(300)
    elapsed = time.perf_counter() - began
    kinds = [(key, r.kind, r.detail) for k in replies for key, r in replies[k]]
    assert len(kinds) == THREADS * (RUNS + 1)
    assert all(kind == "stored" for key, kind, _ in kinds if key != "shared"), kinds
    shared_kinds = sorted(kind for key, kind, _ in kinds if key == "shared")
    assert shared_kinds == ["already stored"] * (THREADS - 1) + ["stored"], kinds

    from sqlalchemy import text

    with server.engine.connect() as conn:
        keys = [row[0] for row in conn.execute(text("SELECT run_key FROM run"))]
        per_run = set(conn.execute(text("SELECT count(*) FROM metric GROUP BY run_id")).scalars())
    assert sorted(keys) == sorted(key for key, _ in variants)  # every run, none twice
    assert len(per_run) == 1 and server.count("branch") == 2 and server.count("solver") == 1
    n = THREADS * (RUNS + 1)
    print(f"{server.engine.dialect.name}: {n} uploads by {THREADS} threads in {elapsed:.2f} s "
          f"({n / elapsed:.0f} uploads/s)")
