"""A case's history in the service, for its page and its JSON: the runs of one project and case,
per parameter set (another resolution is another history), and per measure (each gated
metric, and the stepping time) one line per branch, machine and solver over commit dates,
with the gate's bound of the newest run. The lines are those ``thresholds`` judges (less the
thread count, which a point's title shows)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from datetime import datetime, timezone
from urllib.parse import quote

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from . import svg
from .model import Run

STEPPING = "stepping_s"
NUMBER = r"[-+0-9.eE]+|[-+]?inf|nan"
BOUND = re.compile(rf"(<=|>=)\s*({NUMBER})|in \[({NUMBER}),\s*({NUMBER})\]")


def gate_spec(bound: str) -> dict | None:
    """A verdict's bound as written (``gates.bound_text``: ``<= b``, ``>= b``, ``in [lo, hi]``)
    as a gate's table (``{"max": b}``, ``{"min": b}``, ``{"within": [lo, hi]}``), None when it
    reads as none of them. The numbers are as printed (six significant digits)."""
    m = BOUND.fullmatch(bound.strip())
    if not m:
        return None
    if m.group(1):
        return {"max" if m.group(1) == "<=" else "min": float(m.group(2))}
    return {"within": [float(m.group(3)), float(m.group(4))]}


def bound_lines(bound: str) -> list[tuple[str, float]]:
    spec = gate_spec(bound) or {}
    if "within" in spec:
        lo, hi = spec["within"]
        return [(f">= {lo:g}", lo), (f"<= {hi:g}", hi)]
    return [(bound, v) for v in spec.values()]


def when(run: Run) -> datetime:
    """The x of a run: its commit's date, else when it was stored."""
    try:
        d = datetime.fromisoformat(run.commit.date) if run.commit.date else None
    except ValueError:
        d = None
    d = d or run.created
    return d if d.tzinfo else d.replace(tzinfo=timezone.utc)


@dataclass
class ParameterSet:
    digest: str
    label: str
    lines: dict[str, dict[str, list[svg.Point]]] = field(default_factory=dict)   # measure -> line -> points
    bounds: dict[str, str] = field(default_factory=dict)                        # measure -> bound as written
    rows: list[dict] = field(default_factory=list)                              # JSON points per measure


def run_url(project: str, run: Run) -> str:
    return f"/api/v1/projects/{quote(project, safe='')}/runs/{run.id}"


def history(session: Session, project_id: int, project: str, case: str, page: int, per_page: int,
            loads=()) -> tuple[int, list[ParameterSet]]:
    """The case's runs, newest first, ``per_page`` of them on page ``page``, as parameter sets;
    and how many runs the case has."""
    where = (Run.project_id == project_id, Run.case == case, Run.status == "completed")
    total = session.scalar(select(func.count(Run.id)).where(*where))
    runs = session.scalars(select(Run).where(*where).options(*loads).order_by(Run.id.desc())
                           .offset((page - 1) * per_page).limit(per_page)).all()
    sets: dict[str, ParameterSet] = {}
    for run in runs:  # newest first: a set's label and bounds are its newest run's
        ps = sets.setdefault(run.parameters_digest, ParameterSet(run.parameters_digest, run.label))
        line = f"{run.branch.name} · {run.machine.name} · {run.solver.name}"
        values = {m.name: m.value for m in run.metrics}
        measures = {v.metric: v.bound for v in run.verdicts if v.metric in values}
        if run.stepping_s is not None:
            values[STEPPING], measures[STEPPING] = run.stepping_s, ""
        at = when(run)
        for measure, bound in measures.items():
            ps.bounds.setdefault(measure, bound)
            title = (f"{line}: {measure} = {values[measure]:.4g} at {run.commit.hash[:10]} "
                     f"({at:%Y-%m-%d %H:%M}), {run.threads or '?'} threads")
            ps.lines.setdefault(measure, {}).setdefault(line, []).append(
                svg.Point(at, values[measure], run_url(project, run), title))
            ps.rows.append({"measure": measure, "line": line, "branch": run.branch.name, "machine": run.machine.name,
                            "solver": run.solver.name, "commit": run.commit.hash, "date": at.isoformat(),
                            "value": values[measure], "run": run_url(project, run)})
    return total, list(sets.values())


def figures(ps: ParameterSet) -> list[str]:
    """One SVG per measure: gated metrics by name, then the stepping time."""
    order = sorted(ps.lines, key=lambda m: (m == STEPPING, m))
    return [svg.chart(m, ps.lines[m], bound_lines(ps.bounds.get(m, "")), "s" if m == STEPPING else "") for m in order]
