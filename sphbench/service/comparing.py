"""Compare in the service: two branches or two commits of a project judged as ``sphbench
compare`` judges two results folders, by ``sphbench.history``'s own functions (the newest run
of each case, solver and parameter set on both sides, accuracy by its gate's side and the
tolerance, speed by medians of repeated runs against their spread).

A side is a commit (a hash prefix: every run made at it, on any branch; at most ``MAX_RUNS``
of them, the newest) or a branch: for each case, solver and parameter set, the runs on the
branch at the commit of its newest stored run (several runs at one commit are the repeats a
speed judgement needs). A branch's side is found in two queries that read only those runs:
loading a side's newest 5000 runs to pick them took 1.9 s at 10^5 runs."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from sqlalchemy import func, select
from sqlalchemy.orm import Session, joinedload

from .model import Branch, Commit, Run, Solver
from .series import gate_spec, when

MAX_RUNS = 5000
SPEED = "particle_steps_per_s"


@dataclass
class _Stored:
    """What ``history.Point`` reads of a run (``attrs``), and the label the service stored."""

    attrs: dict
    label: str


@functools.cache
def _point_class():
    from .. import history

    class Point(history.Point):
        @property
        def label(self) -> str:  # the stored label: the server reads no case file
            return self.run.label

    return Point


def _point(run: Run):
    metrics = {m.name: m.value for m in run.metrics}
    if run.particle_steps_per_s is not None:
        metrics[SPEED] = run.particle_steps_per_s
    gates = {v.metric: spec for v in run.verdicts if (spec := gate_spec(v.bound)) is not None}
    attrs = {"case": run.case, "solver": run.solver.name, "parameters_digest": run.parameters_digest,
             "created": f"{when(run).isoformat()} {run.id:012d}", "machine_id": run.machine.name,
             "threads": run.threads}
    return _point_class()(_Stored(attrs, run.label), metrics, gates)


def side(session: Session, project_id: int, by: str, name: str, loads=()) -> list[Run]:
    q = select(Run).where(Run.project_id == project_id, Run.status == "completed")
    if by == "commit":
        q = q.join(Commit, Run.commit_id == Commit.id).where(Commit.hash.startswith(name, autoescape=True))
        return list(session.scalars(q.options(*loads).order_by(Run.id.desc()).limit(MAX_RUNS)))
    on_branch = (Run.project_id == project_id, Run.status == "completed", Branch.name == name)
    newest = (select(func.max(Run.id)).join(Branch, Run.branch_id == Branch.id).join(Solver, Run.solver_id == Solver.id)
              .where(*on_branch).group_by(Run.case, Run.parameters_digest, Solver.name))
    heads = {(r.case, r.parameters_digest, r.solver.name): r.commit_id
             for r in session.scalars(select(Run).where(Run.id.in_(newest)).options(joinedload(Run.solver)))}
    if not heads:
        return []
    runs = session.scalars(select(Run).join(Branch, Run.branch_id == Branch.id)
                           .where(*on_branch, Run.commit_id.in_(set(heads.values())),
                                  Run.case.in_({case for case, _, _ in heads}))
                           .options(*loads).order_by(Run.id))
    return [r for r in runs if heads.get((r.case, r.parameters_digest, r.solver.name)) == r.commit_id]


def compare(a_runs: list[Run], b_runs: list[Run], tolerance: float, max_slowdown: float):
    from .. import history

    return history.compare([_point(r) for r in a_runs], [_point(r) for r in b_runs], tolerance, max_slowdown)


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None  # JSON has no NaN


def comparison_json(c) -> dict:
    return {"case": c.case, "solver": c.solver, "parameters_digest": c.digest, "label": c.label,
            "rows": [{"metric": r.metric, "a": _finite(r.a), "b": _finite(r.b), "ratio": _finite(r.ratio),
                      "verdict": r.verdict, "detail": r.detail} for r in c.rows]}
