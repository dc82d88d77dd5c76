"""The read queries that must stay fast as runs accumulate (the index page at 10^5 runs)."""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from .model import Run, Solver


class NotFound(Exception):
    """No such project, run, case, branch or machine: a 404 whose message is this one line
    (any other error of a view, a KeyError or IndexError among them, is a bug and a 500)."""


def latest_ids(project_id: int):
    """The ids of the newest run of each branch, case, machine, parameter set and solver name of
    a project (a convergence study's coarse runs beside the case's own are rows of their own).

    In two steps: the newest per solver *identity* (``solver_id``) from the covering index
    ``ix_run_latest`` alone, read in its own order (no sort of the runs), then per solver name
    over those few groups. Joining ``solver`` first to group by its name made the database
    visit every run's row and sort them all: 367 against 21 ms on SQLite at 10^5 runs."""
    per_identity = (select(Run.branch_id, Run.case, Run.machine_id, Run.parameters_digest, Run.solver_id,
                           func.max(Run.id).label("newest"))
                    .where(Run.project_id == project_id)
                    .group_by(Run.branch_id, Run.case, Run.machine_id, Run.parameters_digest, Run.solver_id).subquery())
    return (select(func.max(per_identity.c.newest)).join(Solver, per_identity.c.solver_id == Solver.id)
            .group_by(per_identity.c.branch_id, per_identity.c.case, per_identity.c.machine_id,
                      per_identity.c.parameters_digest, Solver.name))


def latest(session: Session, project_id: int, loads=()) -> list[Run]:
    """The newest run of each branch, case, machine, parameter set and solver name of a project (``latest_ids``)."""
    return list(session.scalars(select(Run).where(Run.id.in_(latest_ids(project_id))).options(*loads)))
