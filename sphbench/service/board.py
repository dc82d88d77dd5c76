"""The scoreboard in the service: from the stored runs of one branch and machine at one commit
(the newest that has runs there, or a hash prefix), each case on each contender judged as
``sphbench scoreboard`` judges a results folder, by ``sphbench.scoreboard``'s own functions
(the cost: a run's wall time less its compiling, both as stored).

A contender is a solver name with its ``solver.*`` options as the run's ``--set`` overrides
stored them (``pysph[scheme="edac"]``: a scheme is another contender); runs of it whose other
overrides differ (a scheme's own case settings, a shorter end time) are another curve. The
resolution of a run is its ``resolution.particles_across`` override, else the one its label
names (the label is made from the run's resolved parameters on upload). Several runs at one
resolution (repeats, ``--repeat``) count once, with their median wall and stepping times
(``scoreboard.median_runs``).

The gates are those stored with the runs' verdicts (the bound as the run printed it, six
significant digits, and whether it is reported only), not the case file's:
``scoreboard.entry_from_runs`` would load the case by name, and an uploaded case need not exist
where the server runs (nor be the same file if it does). A contender with runs at fewer than two
resolutions has no error-cost curve and gets no entry; its cell says so.

Orders are fitted against 1 / particles_across: the spacing is the case's width over it, and a
log-log slope does not see that constant factor.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field

import tomli_w
from sqlalchemy import select
from sqlalchemy.orm import Session

from ..gates import bound_kind, bound_text
from . import svg
from .model import Branch, Commit, Machine, Run
from .queries import NotFound
from .series import bound_lines, gate_spec, run_url
from .validate import Refused

MAX_RUNS = 5000
SPACING_KEY = "resolution.particles_across"   # sphbench.sweep's, as the runs' overrides name it
ACROSS = re.compile(r"\S+(?: \d+D)? (\d+) across(?:,|$)")   # labels.label's words


@dataclass
class Board:
    branch: str
    machine: str
    commit: str
    commit_date: str
    cases: list[str]
    entries: list = field(default_factory=list)   # scoreboard.Entry, per case and contender with a curve
    single: dict[tuple[str, str], int] = field(default_factory=dict)  # (case, contender) -> its one resolution
    unplaced: int = 0                                # runs whose resolution is known neither way
    links: dict[tuple[str, str, int], str] = field(default_factory=dict)  # (case, contender, across) -> a run

    def contenders(self) -> list[str]:
        return sorted({e.contender for e in self.entries} | {c for _, c in self.single},
                      key=lambda c: (c != "reference", c))

    def curved(self, case: str) -> bool:
        return any(e.case == case for e in self.entries)


def _value(v) -> str:
    return tomli_w.dumps({"v": v}).split("=", 1)[1].strip()


def settings(run: Run) -> tuple[int | None, str, tuple]:
    """(particles across, contender label, the other overrides) of a stored run."""
    try:
        given = dict(tomllib.loads(run.overrides or "").get("set", {}))
    except tomllib.TOMLDecodeError:
        given = {}
    across = given.pop(SPACING_KEY, None)
    if not isinstance(across, int):
        m = ACROSS.match(run.label)
        across = int(m.group(1)) if m else None
    options = [(k.removeprefix("solver."), v) for k, v in sorted(given.items()) if k.startswith("solver.")]
    others = tuple((k, _value(v)) for k, v in sorted(given.items()) if not k.startswith("solver."))
    label = run.solver.name + (f"[{'; '.join(f'{k}={_value(v)}' for k, v in options)}]" if options else "")
    if others:
        label += " (" + ", ".join(f"{k}={v}" for k, v in others) + ")"
    return across, label, others


def _sweep_run(run: Run, across: int, label: str):
    from ..sweep import SweepRun

    number = lambda v: math.nan if v is None else float(v)  # noqa: E731
    cost = {"wall_time_s": number(run.wall_s), "compile_s": number(run.compile_s), "stepping_s": number(run.stepping_s),
            "steps": number(run.steps), "particle_steps_per_s": number(run.particle_steps_per_s),
            "threads": number(run.threads)}
    return SweepRun({SPACING_KEY: across}, 1.0 / across, run.status, {m.name: m.value for m in run.metrics},
                    number(run.wall_s), False, None, solver=label, cost=cost)


def _gates(runs: list[Run]) -> dict[str, dict]:
    """The metric gates of a contender's runs (coarsest first: the finest run's bound wins)."""
    out = {}
    for run in runs:
        for v in run.verdicts:
            spec = gate_spec(v.bound)
            if spec is not None:
                out[v.metric] = {**spec, "reported": True} if v.reported else spec
    return out


def pick(session: Session, project_id: int, branch: str, machine: str, commit: str) -> tuple[Branch, Machine, Commit]:
    """The branch (default ``main``, else that of the newest run), the machine (default that of the
    branch's newest run) and the commit (a hash prefix, default that of their newest run)."""
    in_project = Run.project_id == project_id
    newest = select(Run).where(in_project).order_by(Run.id.desc()).limit(1)
    if not branch:
        b = session.scalar(select(Branch).where(Branch.project_id == project_id, Branch.name == "main"))
        b = b or getattr(session.scalar(newest), "branch", None)
    else:
        b = session.scalar(select(Branch).where(Branch.project_id == project_id, Branch.name == branch))
    if b is None:
        raise NotFound(f"no branch {branch or 'main'!r} with runs")
    on_branch = newest.where(Run.branch_id == b.id)
    m = (session.scalar(select(Machine).where(Machine.name == machine)) if machine
         else getattr(session.scalar(on_branch), "machine", None))
    if m is None:
        raise NotFound(f"no machine {machine!r}")
    on_machine = on_branch.where(Run.machine_id == m.id)
    if commit:
        if not re.fullmatch(r"[0-9a-f]{4,64}|unknown", commit):
            raise Refused(f"commit {commit[:80]!r}: a hash prefix of 4 to 64 hex digits")
        on_machine = on_machine.join(Commit, Run.commit_id == Commit.id).where(Commit.hash.startswith(commit))
    run = session.scalar(on_machine)
    if run is None:
        raise NotFound(f"no run on branch {b.name!r} and machine {m.name!r}" + (f" at {commit!r}" if commit else ""))
    return b, m, run.commit


def board(session: Session, project_id: int, project: str, branch: str = "", machine: str = "", commit: str = "",
          loads=()) -> Board:
    from .. import scoreboard

    b, m, c = pick(session, project_id, branch, machine, commit)
    runs = session.scalars(select(Run).where(Run.project_id == project_id, Run.branch_id == b.id,
                                             Run.machine_id == m.id, Run.commit_id == c.id)
                           .options(*loads).order_by(Run.id).limit(MAX_RUNS)).all()
    out = Board(b.name, m.name, c.hash, c.date, sorted({r.case for r in runs}))
    curves: dict[tuple, dict[int, list[Run]]] = {}
    for run in runs:
        across, label, _ = settings(run)
        if across is None or across <= 0:
            out.unplaced += 1
            continue
        curves.setdefault((run.case, label), {}).setdefault(across, []).append(run)
        out.links.setdefault((run.case, label, across), run_url(project, run))
    for (case, label), by_across in sorted(curves.items()):
        if len(by_across) < 2:
            out.single[case, label] = next(iter(by_across))
            continue
        order = sorted(by_across)
        # repeats at one resolution: their median times (each repetition a "sweep" of one run)
        points = [scoreboard.median_runs([[_sweep_run(r, n, label)] for r in by_across[n]])[0] for n in order]
        gates = _gates([r for n in order for r in by_across[n]])
        out.entries.append(scoreboard.entry_from_runs(case, label, points, gates))
    return out


def _finite(x) -> float | None:
    return x if isinstance(x, (int, float)) and math.isfinite(x) else None  # JSON has no NaN


def _reach(r) -> dict:
    return {"cost": _finite(r.cost), "state": r.state}


def entry_json(e, links: dict) -> dict:
    """As ``sphbench scoreboard --json`` writes an entry, with each run's link in the service."""
    from ..scoreboard import run_time

    kind, text = e.headline()
    return {"case": e.case, "solver": e.contender, "stable": e.stable, "verdict": e.verdict,
            "headline": {"kind": kind, "text": text},
            "time_to_pass_s": _reach(e.time_to_pass), "stepping_to_pass_s": _reach(e.stepping_to_pass),
            "time_to_bound_s": {m: {**_reach(r), "reported": m in e.reported} for m, r in e.reach.items()},
            "stepping_to_bound_s": {m: _reach(r) for m, r in e.reach_stepping.items()},
            "bounds": {m: spec for m, spec in (e.gates or {}).items()},
            "orders": {m: _finite(o) for m, o in e.orders.items()},
            "runs": [{"particles_across": r.overrides[SPACING_KEY], "status": r.status, "metrics": r.metrics,
                      "wall_time_s": _finite(r.wall_time_s), "run_time_s": _finite(run_time(r)),
                      "cost": {k: _finite(v) for k, v in r.cost.items()},
                      "run": links.get((e.case, e.contender, r.overrides[SPACING_KEY]))} for r in e.runs]}


def figures(bd: Board, case: str) -> list[str]:
    """Per gated (not reported) metric of ``case``: its value against run time (wall less compile,
    ``scoreboard.run_time``: the cost the times to a bound are read on), a line per contender,
    with the bound (|value| on log axes; an interval's signed value between its bounds)."""
    from ..scoreboard import run_time

    entries = [e for e in bd.entries if e.case == case]
    metrics: dict[str, dict] = {}
    for e in entries:
        for metric, spec in (e.gates or {}).items():
            if not spec.get("reported"):
                metrics.setdefault(metric, spec)
    out = []
    for metric, spec in sorted(metrics.items()):
        log = bound_kind(spec) != "within"
        lines = {e.contender: [svg.CostPoint(run_time(r), r.metrics.get(metric, math.nan),
                                             bd.links.get((case, e.contender, r.overrides[SPACING_KEY]), ""),
                                             f"{e.contender}, {r.overrides[SPACING_KEY]} across: {metric} = "
                                             f"{r.metrics.get(metric, math.nan):.4g} in {run_time(r):.3g} s "
                                             f"({r.wall_time_s:.3g} s wall)")
                                 for r in e.runs if r.status == "completed"] for e in entries}
        out.append(svg.cost_chart(f"{case}: {'|' + metric + '|' if log else metric} against run time", lines,
                                  bound_lines(bound_text(spec)), log))
    return out
