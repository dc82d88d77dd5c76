"""Storing one uploaded run: its solver, machine, branch, commit and file found or created,
the run with its metrics, verdicts and cost, and the alerts it raises, all in one
transaction, so a failure anywhere (or a server killed mid-upload) leaves nothing of it.

Idempotent by file: a results.nc whose bytes (SHA-256) are already stored in the project
stores nothing and answers ``already stored`` with the alerts the run raised when it was
stored (a retried CI job fails again). A rerun under the same run key is another file (its
times, machine or date differ) and is stored as one more sample of its series. Two uploads racing to create the same row (a solver, a branch, or the run
itself) make one of them fail on a unique constraint; that one is rolled back whole and
tried again, and then finds what the other created.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from sqlalchemy import Engine, select
from sqlalchemy.exc import IntegrityError, OperationalError
from sqlalchemy.orm import Session

from . import thresholds as thresholds_mod
from .model import Alert, Blob, Branch, Commit, Machine, Metric, Project, Run, Solver, Verdict
from .schema import WRITE
from .validate import Sample, label

TRIES = 8


@dataclass
class Stored:
    status: str               # "stored" or "already stored"
    run_id: int
    alerts: list[dict] = field(default_factory=list)


def alert_json(a: Alert) -> dict:
    return {"id": a.id, "run_id": a.run_id, "kind": a.kind, "measure": a.measure, "value": a.value, "mean": a.mean,
            "std": a.std, "samples": a.samples, "limit": a.limit, "message": a.message,
            "created": a.created.isoformat(timespec="seconds") if a.created else None}


def _one(session: Session, model, **key):
    """The row of ``model`` with ``key``, created when there is none (flushed, so a racing
    insert fails here, inside the transaction)."""
    found = session.scalar(select(model).filter_by(**key))
    if found is None:
        found = model(**key)
        session.add(found)
        session.flush()
    return found


def _store(session: Session, project: Project, s: Sample, thresholds) -> Stored:
    a = s.attrs
    existing = session.scalar(select(Run.id).where(Run.project_id == project.id, Run.blob_sha256 == s.sha256))
    if existing is not None:
        alerts = session.scalars(select(Alert).where(Alert.run_id == existing).order_by(Alert.id))
        return Stored("already stored", existing, [alert_json(x) for x in alerts])
    identity = a["solver_version"]
    solver = session.scalar(select(Solver).filter_by(name=a["solver"], identity=identity))
    if solver is None:
        solver = Solver(name=a["solver"], identity=identity, version=identity.partition("+")[0])
        session.add(solver)
        session.flush()
    machine = _one(session, Machine, name=a["machine_id"])
    machine.description = str(a.get("machine", ""))[:500]
    branch = _one(session, Branch, project_id=project.id, name=s.branch)
    commit = _one(session, Commit, project_id=project.id, hash=s.commit)
    if s.commit_date and not commit.date:
        commit.date = s.commit_date
    if session.get(Blob, s.sha256) is None:
        session.add(Blob(sha256=s.sha256, size=len(s.data), data=s.data))
    run = Run(project_id=project.id, case=a["case"], solver=solver, machine=machine, branch=branch, commit=commit,
              blob_sha256=s.sha256, run_key=a["run_key"], parameters_digest=a["parameters_digest"],
              overrides=str(a.get("overrides", "")), label=label(a), status=a["status"],
              run_created=str(a.get("created", ""))[:40],
              **s.cost)
    run.metrics = [Metric(name=k, value=v) for k, v in s.metrics.items()]
    run.verdicts = [Verdict(metric=v.metric, value=v.value, passed=v.passed, bound=v.bound, source=v.source,
                            reported=v.reported, overridden=v.overridden) for v in s.verdicts]
    session.add(run)
    session.flush()
    alerts = thresholds_mod.evaluate(session, run, s, thresholds, project.name)
    session.add_all(alerts)
    session.flush()
    return Stored("stored", run.id, [alert_json(x) for x in alerts])


def store(engine: Engine, project_id: int, sample: Sample, thresholds) -> Stored:
    """Store ``sample`` in project ``project_id`` in one transaction (retried whole when a
    concurrent upload won a race for a row, or SQLite stayed locked)."""
    writer = engine.execution_options(**{WRITE: True})
    for attempt in range(TRIES):
        try:
            with Session(writer, expire_on_commit=False) as session, session.begin():
                return _store(session, session.get(Project, project_id), sample, thresholds)
        except (IntegrityError, OperationalError):
            if attempt == TRIES - 1:
                raise
            time.sleep(0.01 * 2**attempt)
