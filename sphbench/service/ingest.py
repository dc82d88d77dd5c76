"""Storing one uploaded run: its solver, machine, branch, commit and file found or created,
the run with its metrics, verdicts and cost, and the alerts it raises, all in one
transaction, so a failure anywhere (or a server killed mid-upload) leaves nothing of it.

Idempotent by file: a results.nc whose bytes (SHA-256) are already stored in the project
stores nothing and answers ``already stored`` with the alerts the run raised when it was
stored (a retried CI job fails again). A rerun under the same run key is another file (its
times, machine or date differ) and is stored as one more sample of its series. Two uploads
racing to create the same row (a solver, a branch, or the run itself) make one of them fail
on a unique constraint; that one is rolled back whole and tried again, and then finds what
the other created.

The statements are SQLAlchemy Core, built once, on a Connection: building ORM statements and
flushing a unit of work took about 12 of the 15 ms an upload spent in the database. The ids
of solvers, machines, branches and commits are remembered once their transaction committed
(such rows are never deleted), so a repeated upload looks none of them up. On PostgreSQL
each statement is a round trip: the run, its metrics and its verdicts go in one
(``INSERT_ALL``), and the run and file lookups are one (``FIND``).
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path
from dataclasses import dataclass, field
from datetime import datetime

from sqlalchemy import (ARRAY, Connection, Engine, String, Text, bindparam, cast, func, insert, select, true,
                        update)
from sqlalchemy.exc import IntegrityError, OperationalError

from . import thresholds as thresholds_mod
from .model import Alert, Blob, Branch, Commit, Machine, Metric, Run, Solver, Verdict, now
from .schema import WRITE
from .validate import Sample

TRIES = 8
RUN, METRIC, VERDICT, ALERT, BLOB = (m.__table__ for m in (Run, Metric, Verdict, Alert, Blob))
# the run of this file in the project, and whether the file is stored (by any project), in one trip
FIND = select(select(Run.id).where(Run.project_id == bindparam("project"), Run.blob_sha256 == bindparam("sha"))
              .scalar_subquery(), select(Blob.sha256).where(Blob.sha256 == bindparam("sha")).scalar_subquery())
ALERTS_OF = select(ALERT).where(ALERT.c.run_id == bindparam("run")).order_by(ALERT.c.id)
INSERT_RUN = insert(RUN).returning(RUN.c.id)
RUN_COLUMNS = [c.name for c in RUN.c if c.name != "id"]
METRIC_COLUMNS = ("name", "value")
VERDICT_COLUMNS = ("metric", "value", "passed", "bound", "source", "reported", "overridden")


def _insert_all():
    """PostgreSQL: the run, its metrics and its verdicts in one statement (data-modifying CTEs
    over ``unnest`` of one array per column), for one trip instead of three."""
    r = insert(RUN).values({c: bindparam(c) for c in RUN_COLUMNS}).returning(RUN.c.id).cte("r")

    def rows(table, names, prefix):
        # text[] for the strings: a cast to varchar(n)[] would cut a longer value silently
        types = [Text() if isinstance(table.c[n].type, String) else table.c[n].type for n in names]
        arrays = [cast(bindparam(f"{prefix}{n}"), ARRAY(t)) for n, t in zip(names, types)]
        src = func.unnest(*arrays).table_valued(*names).render_derived(name=f"{prefix}src")
        return (insert(table).from_select(["run_id", *names], select(r.c.id, *(src.c[n] for n in names))
                                          .select_from(r).join(src, true())).cte(f"{prefix}ins"))

    return select(r.c.id).add_cte(rows(METRIC, METRIC_COLUMNS, "m_"), rows(VERDICT, VERDICT_COLUMNS, "v_"))


INSERT_ALL = _insert_all()


@dataclass
class Stored:
    status: str               # "stored" or "already stored"
    run_id: int
    alerts: list[dict] = field(default_factory=list)


def alert_json(a) -> dict:
    """An alert (an ORM ``Alert`` or a row of its table) as the API shows it."""
    created = a.created
    return {"id": a.id, "run_id": a.run_id, "kind": a.kind, "measure": a.measure, "value": a.value, "mean": a.mean,
            "std": a.std, "samples": a.samples, "limit": a.limit, "message": a.message,
            "created": created.isoformat(timespec="seconds") if isinstance(created, datetime) else created}


class _Ids:
    """Ids of rows that are only ever added, by (table, key), as committed."""

    def __init__(self):
        self.known: dict[tuple, tuple] = {}
        self.lock = threading.Lock()

    def get(self, key):
        return self.known.get(key)

    def update(self, found: dict) -> None:
        with self.lock:
            self.known.update(found)


_IDS: dict[str, _Ids] = {}  # per database URL
_SQLITE_WRITER = threading.Lock()


def _row(conn: Connection, table, key: dict, extra: dict, cache: _Ids, found: dict) -> tuple:
    """(id, row) of the row of ``table`` with ``key``, created (with ``extra``) when there is
    none: inside the transaction, so a racing insert fails here on the unique constraint."""
    k = (table.name, *sorted(key.items()))
    hit = cache.get(k)
    if hit is None:
        where = [table.c[c] == v for c, v in key.items()]
        hit = conn.execute(select(table).where(*where)).first()
        if hit is None:
            new_id = conn.execute(insert(table).returning(table.c.id), {**key, **extra}).scalar_one()
            hit = conn.execute(select(table).where(table.c.id == new_id)).first()
        hit = tuple(hit)
        found[k] = hit
    return hit


def _store(conn: Connection, project_id: int, project: str, s: Sample, thresholds, cache: _Ids) -> tuple[Stored, dict]:
    a = s.attrs
    found: dict = {}
    existing, blob = conn.execute(FIND, {"project": project_id, "sha": s.sha256}).one()
    if existing is not None:
        alerts = conn.execute(ALERTS_OF, {"run": existing}).all()
        return Stored("already stored", existing, [alert_json(x) for x in alerts]), found
    identity = a["solver_version"]
    solver = _row(conn, Solver.__table__, {"name": a["solver"], "identity": identity},
                  {"version": identity.partition("+")[0]}, cache, found)
    description = str(a.get("machine", ""))[:500]
    machine = _row(conn, Machine.__table__, {"name": a["machine_id"]}, {"description": description}, cache, found)
    if machine[2] != description:  # the newest upload describes the machine
        conn.execute(update(Machine.__table__).where(Machine.id == machine[0]).values(description=description))
        found[("machine", ("name", a["machine_id"]))] = machine = (machine[0], machine[1], description)
    branch = _row(conn, Branch.__table__, {"project_id": project_id, "name": s.branch}, {}, cache, found)
    commit = _row(conn, Commit.__table__, {"project_id": project_id, "hash": s.commit}, {"date": s.commit_date},
                  cache, found)
    if s.commit_date and not commit[3]:
        conn.execute(update(Commit.__table__).where(Commit.id == commit[0]).values(date=s.commit_date))
        found[("git_commit", ("hash", s.commit), ("project_id", project_id))] = (*commit[:3], s.commit_date)
    if blob is None:
        conn.execute(insert(BLOB), {"sha256": s.sha256, "size": len(s.data), "data": s.data})
    run = dict(project_id=project_id, case=a["case"], solver_id=solver[0], machine_id=machine[0], branch_id=branch[0],
               commit_id=commit[0], blob_sha256=s.sha256, run_key=a["run_key"],
               parameters_digest=a["parameters_digest"], overrides=str(a.get("overrides", "")), label=s.label,
               status=a["status"], run_created=str(a.get("created", ""))[:40], created=now(), **s.cost)
    verdicts = [{"metric": v.metric, "value": v.value, "passed": v.passed, "bound": v.bound, "source": v.source,
                 "reported": v.reported, "overridden": v.overridden} for v in s.verdicts]
    if conn.dialect.name == "postgresql":
        arrays = {"m_name": list(s.metrics), "m_value": list(s.metrics.values()),
                  **{f"v_{c}": [v[c] for v in verdicts] for c in VERDICT_COLUMNS}}
        run_id = conn.execute(INSERT_ALL, {**run, **arrays}).scalar_one()
    else:  # SQLite: in-process, a statement costs no trip
        run_id = conn.execute(INSERT_RUN, run).scalar_one()
        if s.metrics:
            conn.execute(insert(METRIC), [{"run_id": run_id, "name": k, "value": v} for k, v in s.metrics.items()])
        if verdicts:
            conn.execute(insert(VERDICT), [{"run_id": run_id, **v} for v in verdicts])
    if PAUSE_FILE:
        _pause()
    stored = thresholds_mod.RunView.of(run, id=run_id, solver=solver[1], machine=machine[1])
    alerts = []
    for row in thresholds_mod.evaluate(conn, stored, s, thresholds, project):
        row = {**row, "created": now()}
        alerts.append(alert_json(thresholds_mod.AlertRow(id=conn.execute(insert(ALERT).returning(ALERT.c.id), row)
                                                    .scalar_one(), **row)))
    return Stored("stored", run_id, alerts), found


# for a test only: with this set to a path, each upload, once its run, metrics and verdicts are
# inserted and before its transaction commits, creates that file and sleeps a minute, so the
# test can kill the server in the middle of the database write; unset, nothing happens
PAUSE_FILE = os.environ.get("SPHBENCH_TEST_PAUSE_FILE", "")


def _pause() -> None:
    Path(PAUSE_FILE).touch()
    time.sleep(60)


def store(engine: Engine, project_id: int, project: str, sample: Sample, thresholds) -> Stored:
    """Store ``sample`` in project ``project_id`` (named ``project``) in one transaction
    (retried whole when a concurrent upload won a race for a row, or SQLite stayed locked).

    On SQLite the writers of this process take turns on a lock of their own: SQLite's busy
    handler polls a held lock by sleeping up to 100 ms, which halved the rate of four
    concurrent uploaders against one."""
    writer = engine.execution_options(**{WRITE: True})
    cache = _IDS.setdefault(engine.url.render_as_string(), _Ids())
    turn = _SQLITE_WRITER if engine.dialect.name == "sqlite" else None
    for attempt in range(TRIES):
        try:
            if turn:
                turn.acquire()
            try:
                with writer.begin() as conn:
                    stored, found = _store(conn, project_id, project, sample, thresholds, cache)
            finally:
                if turn:
                    turn.release()
            cache.update(found)  # committed: from now on these rows exist
            return stored
        except (IntegrityError, OperationalError):
            if attempt == TRIES - 1:
                raise
            time.sleep(0.01 * 2**attempt)
