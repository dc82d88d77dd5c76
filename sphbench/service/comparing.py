"""Compare in the service: two branches or two commits of a project judged as ``sphbench
compare`` judges two results folders, by ``sphbench.history``'s own functions (the newest run
of each case, solver and parameter set on both sides, accuracy by its gate's side and the
tolerance, speed by medians of repeated runs against their spread).

A side is a commit (a hash prefix: every run made at it, on any branch) or a branch: for each
case, solver and parameter set, the runs at the newest commit that ran it on the branch
(several runs at one commit are the repeats a speed judgement needs). At most ``MAX_RUNS``
of a side's newest runs are read."""

from __future__ import annotations

import math
from dataclasses import dataclass

from sqlalchemy import select
from sqlalchemy.orm import Session

from .model import Branch, Commit, Run
from .series import gate_spec, when

MAX_RUNS = 5000
SPEED = "particle_steps_per_s"


@dataclass
class _Stored:
    """What ``history.Point`` reads of a run (``attrs``), and the label the service stored."""

    attrs: dict
    label: str


def _point(run: Run):
    from .. import history

    class Point(history.Point):
        @property
        def label(self) -> str:  # the stored label: the server reads no case file
            return self.run.label

    metrics = {m.name: m.value for m in run.metrics}
    if run.particle_steps_per_s is not None:
        metrics[SPEED] = run.particle_steps_per_s
    gates = {v.metric: spec for v in run.verdicts if (spec := gate_spec(v.bound)) is not None}
    attrs = {"case": run.case, "solver": run.solver.name, "parameters_digest": run.parameters_digest,
             "created": f"{when(run).isoformat()} {run.id:012d}", "machine_id": run.machine.name,
             "threads": run.threads}
    return Point(_Stored(attrs, run.label), metrics, gates)


def side(session: Session, project_id: int, by: str, name: str, loads=()) -> list[Run]:
    q = select(Run).where(Run.project_id == project_id, Run.status == "completed")
    if by == "commit":
        q = q.join(Commit, Run.commit_id == Commit.id).where(Commit.hash.startswith(name, autoescape=True))
    else:
        q = q.join(Branch, Run.branch_id == Branch.id).where(Branch.name == name)
    runs = session.scalars(q.options(*loads).order_by(Run.id.desc()).limit(MAX_RUNS)).all()
    if by == "commit":
        return list(runs)
    newest: dict[tuple, tuple] = {}
    for r in runs:
        key = (r.case, r.solver.name, r.parameters_digest)
        at = (when(r), r.commit_id)
        newest[key] = max(newest.get(key, at), at)
    return [r for r in runs if (when(r), r.commit_id) == newest[(r.case, r.solver.name, r.parameters_digest)]]


def compare(a_runs: list[Run], b_runs: list[Run], tolerance: float, max_slowdown: float):
    from .. import history

    return history.compare([_point(r) for r in a_runs], [_point(r) for r in b_runs], tolerance, max_slowdown)


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None  # JSON has no NaN


def comparison_json(c) -> dict:
    return {"case": c.case, "solver": c.solver, "parameters_digest": c.digest, "label": c.label,
            "rows": [{"metric": r.metric, "a": _finite(r.a), "b": _finite(r.b), "ratio": _finite(r.ratio),
                      "verdict": r.verdict, "detail": r.detail} for r in c.rows]}
