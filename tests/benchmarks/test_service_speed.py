"""Speed of the results service (``make bench``; not part of ``make test``), on SQLite and on a
PostgreSQL 15 started for the run (``service_support.postgres``):

- uploads per second: ``UPLOADERS`` threads send ``UPLOADS`` copies of a real run's results.nc
  (each its own run key) to the installed ``sphbench server`` in a process of its own, which
  validates and stores each; goal 100 a second;
- the project index page with ``SPHBENCH_BENCH_RUNS`` runs stored (10^5 by default; synthetic
  rows inserted in bulk through the model, ``service_bulk``); goal under 200 ms.

``extra_info`` records the rate, the run count and the query plan of the index's grouping
(on SQLite it must read the covering index ``ix_run_latest`` and sort only the few groups;
PostgreSQL's planner may prefer a sequential scan where one project holds every run).
The machine may be shared: record its load beside the numbers (docs/performance.md).
"""

import os
import threading
import time
import urllib.request


from service_bulk import fill
from service_support import Program, Server, db_url, file_variants, postgres, real_run  # noqa: F401  (fixtures)
from sphbench.service import client

UPLOADERS, UPLOADS = 4, int(os.environ.get("SPHBENCH_BENCH_UPLOADS", 400))
RUNS = int(os.environ.get("SPHBENCH_BENCH_RUNS", 100_000))


def test_uploads_per_second(benchmark, db_url, real_run):
    server = Program(db_url)
    try:
        token = server.token("p")
        files = file_variants(real_run, UPLOADS + 10)
        for _, data in files[:10]:  # the first uploads of a process import and connect
            assert client.post(server.url, "p", token, data, "main", "abcdef12").kind == "stored"
        batches = iter([files[10:]])

        def upload_all():
            todo = next(batches)
            replies = []

            def uploader(k):
                replies.extend(client.post(server.url, "p", token, data, "main", "abcdef12").kind
                               for _, data in todo[k::UPLOADERS])

            threads = [threading.Thread(target=uploader, args=(k,)) for k in range(UPLOADERS)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            return replies

        began = time.perf_counter()
        replies = benchmark.pedantic(upload_all, rounds=1, iterations=1)
        rate = UPLOADS / (time.perf_counter() - began)
        assert replies == ["stored"] * UPLOADS
        benchmark.extra_info.update(uploads_per_s=round(rate, 1), uploaders=UPLOADERS, uploads=UPLOADS,
                                    load=os.getloadavg()[0])
        print(f"{db_url.split(':')[0]}: {rate:.1f} uploads/s ({UPLOADERS} uploaders, load {os.getloadavg()[0]:.1f})")
    finally:
        server.stop()


def _plan(server) -> str:
    from sqlalchemy import text

    from sphbench.service import queries

    with server.engine.connect() as conn:
        sql = str(queries.latest_ids(1).compile(server.engine, compile_kwargs={"literal_binds": True}))
        explain = "EXPLAIN QUERY PLAN " if server.engine.dialect.name == "sqlite" else "EXPLAIN "
        return "\n".join(" ".join(map(str, row)) for row in conn.execute(text(explain + sql)))


def test_index_page_with_many_runs(benchmark, db_url):
    server = Server(db_url)
    try:
        began = time.perf_counter()
        fill(server.engine, RUNS)
        filled = time.perf_counter() - began
        if server.engine.dialect.name == "postgresql":
            with server.engine.connect().execution_options(isolation_level="AUTOCOMMIT") as conn:
                conn.exec_driver_sql("VACUUM ANALYZE run")  # what autovacuum does after a bulk load
        page = urllib.request.urlopen(f"{server.url}/projects/p", timeout=60).read().decode()  # warm
        assert "branch main" in page and "latest runs" in page
        result = benchmark.pedantic(lambda: urllib.request.urlopen(f"{server.url}/projects/p", timeout=60).read(),
                                    rounds=10, iterations=1)
        assert b"branch main" in result
        plan = _plan(server)
        if server.engine.dialect.name == "sqlite":  # PostgreSQL may rightly scan a table that is one project's
            assert "COVERING INDEX ix_run_latest" in plan and plan.count("TEMP B-TREE") == 1, plan
        benchmark.extra_info.update(runs=RUNS, fill_s=round(filled, 1), plan=plan, load=os.getloadavg()[0])
        print(f"{server.engine.dialect.name}: {RUNS} runs filled in {filled:.1f} s; plan:\n{plan}")
    finally:
        server.stop()
