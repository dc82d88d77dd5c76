"""Thresholds: each new sample tested against the recent history of its series, as
continuous-benchmarking services do (Bencher's z-score threshold: the sample's distance
from the window's mean in units of the window's standard deviation).

A series is one project, branch, case, solver (by name, across code identities), machine
and parameter set (the parameters digest: a run at another resolution is another series),
and one measure: each gated metric (accuracy; as ``sphbench compare`` does, an ungated metric
is stored and shown but never judged, since no way of moving it is known to be worse), and
the stepping time and particle-steps per second (speed; the thread count must match too). Its window is the last ``window``
stored samples before this one. A sample alerts when it lies more than ``limit`` standard
deviations from the window's mean on the worse side: up for a metric with a ``max`` bound
and for the stepping time, down for a ``min`` bound and for particle-steps per second,
either way for a band. The standard deviation is floored at
``floor`` times the mean, since a deterministic solver repeats an accuracy metric to the
last digit (a spread of zero would make any change an alert). Speed is tested only once
the window holds ``min_samples`` (5 by default) to measure its spread. Besides, a gate
that passed on the series' previous run and fails on this one alerts.

Limits come from a TOML file given to the server (``sphbench server --thresholds F``)::

    [accuracy]                       # every accuracy metric
    window = 10
    limit = 3.0
    [speed]
    min_samples = 5
    [measure.pressure_rel_l2]        # one measure
    limit = 5.0
    [project.myproj.measure.particle_steps_per_s]   # one measure of one project
    limit = 2.0

each table overriding the ones before it (``[project.P.accuracy]`` and
``[project.P.speed]`` also exist).
"""

from __future__ import annotations

import statistics
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.orm import Session

from .model import Alert, Metric, Run, Solver, Verdict
from .validate import Sample

SPEED = {"stepping_s": +1, "particle_steps_per_s": -1}   # measure -> which way is worse


@dataclass(frozen=True)
class Rule:
    window: int = 10
    limit: float = 3.0
    min_samples: int = 1
    floor: float = 0.01


DEFAULTS = {"accuracy": Rule(), "speed": Rule(min_samples=5, floor=0.02)}


class ThresholdError(ValueError):
    pass


def _apply(rule: Rule, table: dict, where: str) -> Rule:
    names = {f.name for f in fields(Rule)}
    unknown = set(table) - names
    if unknown:
        raise ThresholdError(f"{where}: unknown key {sorted(unknown)[0]!r} (expected {', '.join(sorted(names))})")
    try:
        rule = replace(rule, **{k: type(getattr(rule, k))(v) for k, v in table.items()})
    except (TypeError, ValueError):
        raise ThresholdError(f"{where}: values must be numbers") from None
    if rule.window < 1 or rule.limit <= 0 or rule.min_samples < 1 or rule.floor < 0:
        raise ThresholdError(f"{where}: window and min_samples at least 1, limit above 0, floor 0 or more")
    return rule


@dataclass
class Thresholds:
    table: dict

    @classmethod
    def load(cls, path: Path | None) -> Thresholds:
        if path is None:
            return cls({})
        try:
            table = tomllib.loads(Path(path).read_text())
        except tomllib.TOMLDecodeError as e:
            raise ThresholdError(f"{path}: {e}") from None
        out = cls(table)
        for project in [None, *table.get("project", {})]:  # every table checked at start, not at the first upload
            for measure in ["", "particle_steps_per_s", *table.get("measure", {}),
                            *table.get("project", {}).get(project or "", {}).get("measure", {})]:
                out.rule(project or "", measure)
        return out

    def rule(self, project: str, measure: str) -> Rule:
        kind = "speed" if measure in SPEED else "accuracy"
        mine = self.table.get("project", {}).get(project, {})
        rule = DEFAULTS[kind]
        for where, table in ((f"[{kind}]", self.table.get(kind)),
                             (f"[project.{project}.{kind}]", mine.get(kind)),
                             (f"[measure.{measure}]", self.table.get("measure", {}).get(measure)),
                             (f"[project.{project}.measure.{measure}]", mine.get("measure", {}).get(measure))):
            if table:
                rule = _apply(rule, table, where)
        if kind == "speed" and rule.min_samples < 2:
            raise ThresholdError(f"{measure}: a speed window needs min_samples >= 2 to measure its spread")
        return rule


def _series(run: Run, solver_name: str):
    """The stored runs of ``run``'s series before it, newest first."""
    return (select(Run.id).join(Solver, Run.solver_id == Solver.id)
            .where(Run.project_id == run.project_id, Run.branch_id == run.branch_id, Run.case == run.case,
                   Run.machine_id == run.machine_id, Run.parameters_digest == run.parameters_digest,
                   Solver.name == solver_name, Run.id != run.id, Run.status == "completed")
            .order_by(Run.created.desc(), Run.id.desc()))


def _z_alert(run: Run, kind: str, measure: str, value: float, window: list[float], direction: int,
             rule: Rule) -> Alert | None:
    if len(window) < rule.min_samples or not window:
        return None
    mean = statistics.fmean(window)
    std = statistics.stdev(window) if len(window) > 1 else 0.0
    scale = max(std, rule.floor * abs(mean))
    if scale == 0:
        return None
    z = (value - mean) / scale
    worse = z * direction if direction else abs(z)
    if not worse > rule.limit:
        return None
    side = "above" if z > 0 else "below"
    return Alert(project_id=run.project_id, run_id=run.id, kind=kind, measure=measure, value=value, mean=mean,
                 std=std, samples=len(window), limit=rule.limit,
                 message=f"{run.case} / {run.solver.name} on {run.machine.name}: {measure} = {value:.4g}, "
                         f"{abs(z):.1f} standard deviations {side} the mean {mean:.4g} of the last {len(window)} "
                         f"runs (limit {rule.limit:g})")


def evaluate(session: Session, run: Run, sample: Sample, thresholds: Thresholds, project: str) -> list[Alert]:
    """The alerts that ``run`` (stored and flushed, not yet committed) raises."""
    alerts = []
    solver_name = run.solver.name
    directions = {v.metric: v.direction for v in sample.verdicts}
    if run.status == "completed":
        for measure, value in sorted(sample.metrics.items()):
            if measure not in directions:
                continue
            rule = thresholds.rule(project, measure)
            ids = _series(run, solver_name).limit(rule.window).subquery()
            window = list(session.scalars(select(Metric.value).where(Metric.run_id.in_(select(ids.c.id)),
                                                                     Metric.name == measure)))
            alerts.append(_z_alert(run, "accuracy", measure, value, window, directions[measure], rule))
        for measure, direction in SPEED.items():
            value = getattr(run, measure)
            if value is None:
                continue
            rule = thresholds.rule(project, measure)
            column = getattr(Run, measure)
            window = [v for v in session.scalars(_series(run, solver_name).with_only_columns(column)
                                                 .where(Run.threads == run.threads, column.is_not(None))
                                                 .limit(rule.window))]
            alerts.append(_z_alert(run, "speed", measure, value, window, direction, rule))
    previous = session.scalar(_series(run, solver_name).limit(1))
    if previous is not None:
        before = {v.metric: v.passed for v in session.scalars(select(Verdict).where(Verdict.run_id == previous))}
        for v in sample.verdicts:
            if not v.passed and not v.reported and before.get(v.metric):
                alerts.append(Alert(project_id=run.project_id, run_id=run.id, kind="gate", measure=v.metric,
                                    value=v.value, samples=1,
                                    message=f"{run.case} / {solver_name} on {run.machine.name}: gate {v.metric} "
                                            f"({v.bound}) passed on the previous run and fails on this one"
                                            + (f" ({v.value:.4g})" if v.value is not None else "")))
    return [a for a in alerts if a is not None]
