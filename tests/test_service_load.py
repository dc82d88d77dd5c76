"""The load test: 20 concurrent uploaders x 50 runs each against the installed ``sphbench
server`` (uvicorn, a process of its own), on SQLite and PostgreSQL. Each uploader also sends
the last 5 runs of its neighbour, so 100 files are raced for by two uploaders at about the same
time. Every run is stored exactly once: one "stored" answer per file, the other "already
stored", and the database holds each file's run once with all its metrics."""

import threading
import time

import pytest
from sqlalchemy import text

from service_support import Program, db_url, file_variants, postgres, real_run  # noqa: F401  (fixtures)
from sphbench.service import client, schema

UPLOADERS, RUNS, SHARED = 20, 50, 5


@pytest.mark.slow  # about 27 s a database on 2 shared cores, 1000 of them the uploads
def test_twenty_uploaders_of_fifty_runs_lose_and_duplicate_nothing(db_url, real_run):
    server = Program(db_url)
    try:
        token = server.token("p")
        files = file_variants(real_run, UPLOADERS * RUNS)
        own = [files[k * RUNS:(k + 1) * RUNS] for k in range(UPLOADERS)]
        answers: list[tuple[str, str]] = []
        failures = []
        start = threading.Barrier(UPLOADERS)

        def uploader(k: int):
            mine = own[k] + own[(k + 1) % UPLOADERS][-SHARED:]
            start.wait()
            for key, data in mine:
                reply = client.post(server.url, "p", token, data, f"b{k % 3}", "abcdef12", tries=3, backoff=0.2)
                (answers if reply.kind in ("stored", "already stored") else failures).append((key, reply.kind))

        threads = [threading.Thread(target=uploader, args=(k,)) for k in range(UPLOADERS)]
        began = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join(600)
        elapsed = time.perf_counter() - began
        assert not failures, failures[:5]
        assert len(answers) == UPLOADERS * (RUNS + SHARED)
        stored = sorted(key for key, kind in answers if kind == "stored")
        assert stored == sorted(key for key, _ in files)  # each file stored by exactly one uploader
        assert sum(kind == "already stored" for _, kind in answers) == UPLOADERS * SHARED
    finally:
        server.stop()
    eng = schema.engine(db_url)
    with eng.connect() as conn:
        keys = conn.execute(text("SELECT run_key FROM run")).scalars().all()
        per_run = set(conn.execute(text("SELECT count(*) FROM metric GROUP BY run_id")).scalars())
        blobs = conn.execute(text("SELECT count(*) FROM blob")).scalar_one()
        branches = conn.execute(text("SELECT count(*) FROM branch")).scalar_one()
    eng.dispose()
    assert sorted(keys) == sorted(key for key, _ in files) and blobs == len(files) and branches == 3
    assert len(per_run) == 1  # every run with all its metrics
    n = UPLOADERS * (RUNS + SHARED)
    print(f"{db_url.split(':')[0]}: {n} uploads by {UPLOADERS} uploaders in {elapsed:.1f} s ({n / elapsed:.0f}/s)")
