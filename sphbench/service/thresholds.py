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

from sqlalchemy import Connection, and_, bindparam, select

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


@dataclass(frozen=True)
class RunView:
    """The run being stored, as ``ingest`` inserted it (a row of ``run``, plus its solver's and
    machine's names for the messages)."""

    id: int
    project_id: int
    branch_id: int
    case: str
    machine_id: int
    parameters_digest: str
    status: str
    threads: int | None
    stepping_s: float | None
    particle_steps_per_s: float | None
    solver: str
    machine: str

    @classmethod
    def of(cls, row: dict, **more) -> RunView:
        """From the inserted row's values (a superset of the fields) and ``more``."""
        return cls(**{f.name: row[f.name] for f in fields(cls) if f.name not in more}, **more)


@dataclass(frozen=True)
class AlertRow:
    """A row of ``alert`` as inserted (what ``ingest.alert_json`` reads)."""

    id: int
    project_id: int
    run_id: int
    kind: str
    measure: str
    value: float | None
    mean: float | None
    std: float | None
    samples: int
    limit: float | None
    message: str
    created: object


# The statements of a series, built once with bound parameters: a series is one project, branch,
# case, machine, parameters digest and solver name; its runs before this one, newest first
_SERIES_WHERE = (Run.project_id == bindparam("project_id"), Run.branch_id == bindparam("branch_id"),
                 Run.case == bindparam("case"), Run.machine_id == bindparam("machine_id"),
                 Run.parameters_digest == bindparam("parameters_digest"), Solver.name == bindparam("solver"),
                 Run.id != bindparam("id"), Run.status == "completed")
_ORDER = (Run.created.desc(), Run.id.desc())
_NEWEST = (select(Run.id, Run.created).join(Solver, Run.solver_id == Solver.id).where(*_SERIES_WHERE)
           .order_by(*_ORDER).limit(bindparam("n")).subquery("newest"))
# the series' newest runs with their values of the accuracy measures, in one trip: a run with
# none of them still gives one row (its id), so the order of the series is known
SERIES = (select(_NEWEST.c.id, Metric.name, Metric.value)
          .select_from(_NEWEST.outerjoin(Metric, and_(Metric.run_id == _NEWEST.c.id,
                                                      Metric.name.in_(bindparam("names", expanding=True)))))
          .order_by(_NEWEST.c.created.desc(), _NEWEST.c.id.desc()))
SERIES_SPEED = (select(*(getattr(Run, m) for m in SPEED)).join(Solver, Run.solver_id == Solver.id)
                .where(*_SERIES_WHERE, Run.threads == bindparam("threads")).order_by(*_ORDER).limit(bindparam("n")))
VERDICTS_OF = select(Verdict.metric, Verdict.passed).where(Verdict.run_id == bindparam("run"))


def _params(run: RunView, n: int) -> dict:
    return {"project_id": run.project_id, "branch_id": run.branch_id, "case": run.case, "machine_id": run.machine_id,
            "parameters_digest": run.parameters_digest, "solver": run.solver, "id": run.id, "n": n}


MESSAGE_CHARS = Alert.__table__.c.message.type.length


def _alert(run: RunView, kind: str, measure: str, value, message: str, **numbers) -> dict:
    # cut to the column: PostgreSQL refuses a longer string (SQLite kept it), and the names in
    # a message (case, solver, machine, measure) may together pass 500 characters
    row = {"project_id": run.project_id, "run_id": run.id, "kind": kind, "measure": measure, "value": value,
           "mean": None, "std": None, "samples": 1, "limit": None, "message": message[:MESSAGE_CHARS]}
    return {**row, **numbers}


def _z_alert(run: RunView, kind: str, measure: str, value: float, window: list[float], direction: int,
             rule: Rule) -> dict | None:
    if len(window) < rule.min_samples or not window:
        return None
    mean = statistics.fmean(window)
    std = statistics.stdev(window) if len(window) > 1 else 0.0
    scale = max(std, rule.floor * abs(mean))
    if scale == 0:
        # a window that never moved off 0 (or a floor of 0 on a constant window) has no scale to
        # measure a distance in; any change is then a real one, not noise, so any change on the
        # worse side alerts (a floor taken from the gate's bound would miss the speed measures,
        # which have none, and a metric that is exactly 0 has every value on the worse side)
        change = (value - mean) * (direction or 1)
        if value == mean or (direction and not change > 0):
            return None
        side = "above" if value > mean else "below"
        return _alert(run, kind, measure, value,
                      f"{run.case} / {run.solver} on {run.machine}: {measure} = {value:.4g}, {side} the "
                      f"value {mean:.4g} of each of the last {len(window)} runs", mean=mean, std=std,
                      samples=len(window), limit=rule.limit)
    z = (value - mean) / scale
    worse = z * direction if direction else abs(z)
    if not worse > rule.limit:
        return None
    side = "above" if z > 0 else "below"
    return _alert(run, kind, measure, value,
                  f"{run.case} / {run.solver} on {run.machine}: {measure} = {value:.4g}, "
                  f"{abs(z):.1f} standard deviations {side} the mean {mean:.4g} of the last {len(window)} "
                  f"runs (limit {rule.limit:g})", mean=mean, std=std, samples=len(window), limit=rule.limit)


def _series(conn: Connection, run: RunView, sizes: dict[str, int]) -> tuple[list[int], dict[str, list[float]]]:
    """The ids of the series' runs before this one, newest first (as many as the largest window),
    and each accuracy measure's values in the newest ``sizes[measure]`` of them, in one query
    (a query per measure, then one for the order and one for the values, were most of an
    upload's time in the database)."""
    rows = conn.execute(SERIES, {**_params(run, max([1, *sizes.values()])), "names": sorted(sizes)}).all()
    order = list(dict.fromkeys(run_id for run_id, _, _ in rows))
    rank = {run_id: k for k, run_id in enumerate(order)}
    windows: dict[str, list[float]] = {m: [] for m in sizes}
    for run_id, name, value in rows:  # newest first already
        if name is not None and rank[run_id] < sizes[name]:
            windows[name].append(value)
    return order, windows


def evaluate(conn: Connection, run: RunView, sample: Sample, thresholds: Thresholds, project: str) -> list[dict]:
    """The alerts (rows of ``alert``) that ``run``, inserted in this transaction, raises."""
    alerts = []
    directions = {v.metric: v.direction for v in sample.verdicts}
    rules = {m: thresholds.rule(project, m) for m in [*sorted(m for m in sample.metrics if m in directions), *SPEED]}
    sizes = {m: r.window for m, r in rules.items() if m not in SPEED}
    order, windows = _series(conn, run, sizes)
    if run.status == "completed":
        for measure in sizes:
            alerts.append(_z_alert(run, "accuracy", measure, sample.metrics[measure], windows[measure],
                                   directions[measure], rules[measure]))
        # speed: the newest runs of the series at the same thread count, one query for both measures
        rows = conn.execute(SERIES_SPEED, {**_params(run, max(rules[m].window for m in SPEED)),
                                           "threads": run.threads}).all()
        for k, (measure, direction) in enumerate(SPEED.items()):
            value = getattr(run, measure)
            if value is not None:
                window = [row[k] for row in rows[:rules[measure].window] if row[k] is not None]
                alerts.append(_z_alert(run, "speed", measure, value, window, direction, rules[measure]))
    if order:  # a gate that passed on the series' previous run and fails on this one
        before = dict(conn.execute(VERDICTS_OF, {"run": order[0]}).all())
        for v in sample.verdicts:
            if not v.passed and not v.reported and before.get(v.metric):
                alerts.append(_alert(run, "gate", v.metric, v.value,
                                     f"{run.case} / {run.solver} on {run.machine}: gate {v.metric} "
                                     f"({v.bound}) passed on the previous run and fails on this one"
                                     + (f" ({v.value:.4g})" if v.value is not None else "")))
    return [a for a in alerts if a is not None]
