"""``sphbench scoreboard``: every standard case on every solver and scheme, each at three
resolutions, and from each error–cost curve the time it takes to reach each gate's bound.

A contender is a solver with its options (``pysph[scheme=edac]``), and the case settings its
scheme needs (PySPH's transport-velocity scheme models its own regularisation: the solver
class says so in ``scene_overrides``). Runs go through ``sweep.run_sweep``: stored by run key
and reused, one after the other or on Dask; a case a contender cannot model comes back as a
refusal row saying why.

Cost at equal accuracy (``time_to_bound``): along a contender's resolutions, ordered by cost,
a gate's excess g (how far the metric lies outside its bound; g <= 0 passes) is interpolated
linearly in log(cost) between neighbouring runs, on log|value| for a one-sided bound (the
log-log error-cost curve, on which a power law is straight) and on the value for an interval;
the time to the bound is the cost where g last crosses zero before every finer run passes.
"Not reached" when the finest run fails; "at or below" the coarsest run's cost when every run
passes. A case's time to pass is the largest of its gated (not reported) metrics' times; a
case whose gates are all reported has none ("no gated metric").

The cost is a run's time (``run_time``): its wall time less its compiling. Every solver here
keeps its compiled code between runs (numba's cache, PySPH's generated extensions), so
compiling is a one-off per machine and variant, and a run that happens to find a cold cache
(the reference solver's first cavity or 3D run: 23-26 s of compile before 4 s of stepping)
would otherwise decide a case by the order the runs were made in. Start-up, frames and the
results file stay in; stepping time alone is reported beside.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from . import case as case_mod, kinds, solvers
from .case import CaseError
from .gates import bound_kind, evaluate, metric_gates
from .sweep import SPACING_KEY, SweepRun, fit_order, run_sweep, split_solvers

REACHED, AT_COARSEST, NOT_REACHED = "reached", "at or below the coarsest run", "not reached"
NOT_REPORTED = "not reported"  # a solver that reports no stepping time (0 or none)
NO_GATE = "no gated metric"  # every gate of the case is reported only: nothing to pass
SCHEME_OPTIONS = ("scheme", "method")  # a solver option whose choices are schemes, each a contender
DEFAULT_TAG = "standard"


@dataclass(frozen=True)
class Reach:
    """When a gate's bound is reached along an error-cost curve (module doc)."""

    cost: float
    state: str  # REACHED, AT_COARSEST or NOT_REACHED

    def text(self, unit: str = "s") -> str:
        if self.state in (NOT_REACHED, NO_GATE, NOT_REPORTED):
            return self.state
        return f"{'<= ' if self.state == AT_COARSEST else ''}{self.cost:.3g} {unit}"


def _excess(value: float, spec: dict) -> float:
    """How far ``value`` lies outside the gate's bound (<= 0 passes; +inf for no value)."""
    if not math.isfinite(value):
        return math.inf
    kind = bound_kind(spec)
    b = spec[kind]
    if kind == "max":
        if value <= 0:
            return -math.inf
        return math.log(value) - math.log(b) if b > 0 else value - b
    if kind == "min":
        if b <= 0:
            return b - value
        return math.log(b) - math.log(value) if value > 0 else math.inf
    lo, hi = b
    return max(lo - value, value - hi)


def time_to_bound(costs, values, spec: dict, resolutions=None) -> Reach:
    """The cost at which the metric ``values`` (one per run, at ``costs``) meets the bound of
    gate ``spec`` (module doc). The runs are taken in the order of ``resolutions`` (coarsest
    first; by cost when none are given): a coarse run may cost more than a fine one, its
    compiling included or the machine busy, and it is the finest run that decides whether the
    bound is reached. A run without a cost (a task that died) cannot be placed on the curve:
    left out, unless it is the finest, which then has not passed."""
    costs, values = np.asarray(costs, float), np.asarray(values, float)
    rank = np.asarray(resolutions, float) if resolutions is not None else costs
    order = np.argsort(np.where(np.isfinite(rank), rank, np.inf), kind="stable")
    costs, values = costs[order], values[order]
    if costs.size == 0 or not (np.isfinite(costs[-1]) and costs[-1] > 0):
        return Reach(math.nan, NOT_REACHED)
    keep = np.isfinite(costs) & (costs > 0)
    c, g = costs[keep], np.array([_excess(v, spec) for v in values[keep]])
    if g[-1] > 0:
        return Reach(math.nan, NOT_REACHED)
    failing = np.flatnonzero(g > 0)
    if failing.size == 0:
        return Reach(float(c[0]), AT_COARSEST)
    k = int(failing[-1])  # the last failing run; every run after it passes
    g0, g1 = g[k], g[k + 1]
    if not math.isfinite(g0) or not math.isfinite(g1):  # no curve through a run without a value
        return Reach(float(c[k + 1]), REACHED)
    x0, x1 = math.log(c[k]), math.log(c[k + 1])
    return Reach(float(math.exp(x0 + (x1 - x0) * g0 / (g0 - g1))), REACHED)


@dataclass(frozen=True)
class Contender:
    label: str      # as --solvers names it, e.g. pysph[scheme=edac]
    spec: str       # what run_sweep takes: the label with the scheme's case settings added


def default_contenders() -> list[Contender]:
    """Every loadable solver, one contender per choice of its scheme option (``SCHEME_OPTIONS``)."""
    out = []
    for entry in solvers.available():
        if entry.cls is None:
            continue
        options = getattr(entry.cls, "options", {})
        key = next((k for k in SCHEME_OPTIONS if k in options and options[k].choices), None)
        if key is None:
            out.append(contender(entry.name))
        else:
            out.extend(contender(f"{entry.name}[{key}={_toml(choice)}]") for choice in options[key].choices)
    out.sort(key=lambda c: (c.label != "reference", c.label))
    return out


def contender(label: str) -> Contender:
    """``label`` (one solver spec) with the case settings its scheme needs (``scene_overrides``
    of the solver class: {option value: {case key: value}})."""
    (spec,) = split_solvers(label)
    needs = getattr(solvers.get(spec.name), "scene_overrides", {})
    given = dict(spec.options)
    extra = {}
    for key in SCHEME_OPTIONS:
        if isinstance(given.get(key), str):
            extra.update({k: v for k, v in needs.get(given[key], {}).items() if k not in given})  # the user's win
    if not extra:
        return Contender(label, label)
    inner = "; ".join(f"{k}={_toml(v)}" for k, v in [*spec.options, *extra.items()])
    return Contender(label, f"{spec.name}[{inner}]")


def _toml(v) -> str:
    """``v`` as a TOML value, as a solver spec's brackets take it."""
    return tomli_w.dumps({"v": v}).split("=", 1)[1].strip()


def resolutions_for(name: str, given: list[int] | None = None) -> list[int]:
    """Three resolutions of case ``name``: ``given``, else those of its first convergence study,
    else half, three quarters and all of its default ``particles_across``."""
    if given:
        return sorted(set(given))
    case = case_mod.load(name)
    studies = case["gates"].get("convergence", {})
    for study in studies.values():
        if isinstance(study, dict) and study.get("resolutions"):
            return sorted(study["resolutions"])
    n = case[SPACING_KEY]
    return sorted({max(4, round(n / 2)), max(4, round(3 * n / 4)), n})


@dataclass
class Entry:
    """One case on one contender: its runs (coarsest first) and what follows from them."""

    case: str
    contender: str
    runs: list[SweepRun]
    refused: str = ""
    reach: dict[str, Reach] = field(default_factory=dict)  # gated metric -> run time to its bound (s)
    reach_stepping: dict[str, Reach] = field(default_factory=dict)
    orders: dict[str, float] = field(default_factory=dict)  # observed order of each metric bounded above
    reported: tuple = ()  # metrics whose gates are reported only
    gates: dict | None = None  # the metric gates judged (entry_from_runs); None: the case file's

    @property
    def stable(self) -> bool:
        return all(not r.status.startswith("unstable") for r in self.runs)

    def _to_pass(self, reach: dict[str, Reach]) -> Reach:
        """The largest of ``reach``'s times over the gated metrics: when every gate holds."""
        gated = [r for m, r in reach.items() if m not in self.reported]
        if self.refused:
            return Reach(math.nan, NOT_REACHED)
        if not gated:
            return Reach(math.nan, NO_GATE)
        for state in (NOT_REPORTED, NOT_REACHED):
            if any(r.state == state for r in gated):
                return Reach(math.nan, state)
        state = AT_COARSEST if all(r.state == AT_COARSEST for r in gated) else REACHED
        return Reach(max(r.cost for r in gated), state)

    @property
    def time_to_pass(self) -> Reach:
        """The run time at which every gate holds."""
        return self._to_pass(self.reach)

    @property
    def stepping_to_pass(self) -> Reach:
        """As ``time_to_pass``, in stepping time (compile and start-up excluded)."""
        return self._to_pass(self.reach_stepping)

    @property
    def finest(self) -> SweepRun | None:
        return max(self.runs, key=lambda r: r.overrides.get(SPACING_KEY, 0), default=None)

    @property
    def verdict(self) -> str:
        """The finest run's verdict: refused, its status when it did not complete, else its gates."""
        if self.refused:
            return f"refused: {self.refused}"
        finest = self.finest
        if finest is not None and finest.status != "completed":
            return finest.status.split(":")[0]
        gated = {m: ok for m, ok in self.verdicts().items() if m not in self.reported}
        if not gated:
            return NO_GATE
        return "pass" if all(gated.values()) else "fail: " + ", ".join(m for m, ok in gated.items() if not ok)

    def headline(self) -> tuple[str, str]:
        """(kind, text) of this entry's cell in a matrix of cases and solvers: "refused"; the
        finest run's status word where it did not complete ("unstable", "failed"); "pass" with
        the time to pass; "no gate"; or "fail" with the metrics failing at the finest run."""
        if self.refused:
            return "refused", "refused"
        finest = self.finest
        if finest is not None and finest.status != "completed":
            return self.verdict, self.verdict  # the status word
        t = self.time_to_pass
        if t.state == NO_GATE:
            return "no gate", NO_GATE
        if t.state == NOT_REACHED:
            return "fail", self.verdict
        return "pass", t.text()

    def verdicts(self) -> dict[str, bool]:
        """The metric gates of the finest run, by metric (all failing when it did not complete)."""
        finest = self.finest
        if finest is None:
            return {}
        metrics = finest.metrics if finest.status == "completed" else {}
        gates = self.gates if self.gates is not None else case_mod.load(self.case)["gates"]
        return {g.metric: g.passed for g in evaluate(gates, metrics)}


def run_time(run: SweepRun) -> float:
    """A run's wall time less its compiling (module doc): what it costs once its solver is built."""
    compile_s = run.cost.get("compile_s", math.nan)
    return run.wall_time_s - compile_s if math.isfinite(compile_s) else run.wall_time_s


def _median(values) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return statistics.median(finite) if finite else math.nan


def median_runs(repetitions: list[list[SweepRun]]) -> list[SweepRun]:
    """The first repetition's runs with the median wall, compile and stepping times over all of them,
    and the wall times' spread (largest less smallest) in ``cost["wall_time_spread_s"]``; the
    metrics are the first's (a solver's numbers do not depend on the machine's load)."""
    out = []
    for same in zip(*repetitions, strict=True):
        walls = [r.wall_time_s for r in same]
        finite = [w for w in walls if math.isfinite(w)]
        cost = {**same[0].cost, "stepping_s": _median(r.cost.get("stepping_s", math.nan) for r in same),
                "compile_s": _median(r.cost.get("compile_s", math.nan) for r in same),
                "wall_time_spread_s": max(finite) - min(finite) if finite else math.nan}
        out.append(dataclasses.replace(same[0], wall_time_s=_median(walls), cost=cost))
    return out


def entry_from_runs(case: str, label: str, runs: list[SweepRun], gates: dict | None = None) -> Entry:
    """An Entry from a contender's runs of ``case`` (any order), judged by ``gates`` (a case's
    ``[gates]`` table; by default the case file's: the results service passes the bounds stored
    with the runs' verdicts, since an uploaded case need not exist where the server runs)."""
    runs = sorted(runs, key=lambda r: r.overrides.get(SPACING_KEY, 0))
    refusals = [r.status for r in runs if r.status.startswith("refused")]
    if refusals and len(refusals) == len(runs):
        return Entry(case, label, runs, refused=refusals[0].removeprefix("refused: "))
    gates = metric_gates(case_mod.load(case)["gates"] if gates is None else gates)
    entry = Entry(case, label, runs, reported=tuple(m for m, s in gates.items() if s.get("reported")), gates=gates)
    times = [run_time(r) for r in runs]
    stepping = [r.cost.get("stepping_s", math.nan) for r in runs]
    timed = any(math.isfinite(t) and t > 0 for t in stepping)
    across = [r.overrides.get(SPACING_KEY, math.nan) for r in runs]
    for metric, spec in gates.items():
        # an unstable or failed run has a cost but no value: it fails the gate at that cost
        values = [r.metrics.get(metric, math.nan) if r.status == "completed" else math.nan for r in runs]
        entry.reach[metric] = time_to_bound(times, values, spec, across)
        entry.reach_stepping[metric] = (time_to_bound(stepping, values, spec, across) if timed
                                        else Reach(math.nan, NOT_REPORTED))
        if bound_kind(spec) == "max":  # an error bounded above; an interval or a floor is no error to zero
            entry.orders[metric] = fit_order([r.spacing for r in runs], values)[0]
    return entry


def _simulates(name: str) -> bool:
    return getattr(kinds.get(case_mod.load(name).kind), "SIMULATES", True)


def standard_cases() -> list[str]:
    """The cases tagged ``standard`` that run a solver: a scoreboard's default."""
    return [n for n in case_mod.case_names() if DEFAULT_TAG in case_mod.load(n).tags and _simulates(n)]


def run_scoreboard(cases: list[str] | None = None, contenders: list[Contender] | None = None,
                   resolutions: list[int] | None = None, out: Path = Path("reports"), repeat: int = 1,
                   console=None, progress: bool = True, on_run=None, **execution) -> list[Entry]:
    """Every case (default: those tagged ``standard`` that run a solver) on every contender (default: every
    installed solver and scheme) at three resolutions each; ``repeat`` > 1 reruns each run
    (the first may be reused) and takes the median of its timings. ``on_run(case, run, n,
    total)`` is called as each run of a case ends."""
    names = cases or standard_cases()
    for name in names:
        if not _simulates(name):
            raise CaseError(f"{name} runs no solver (its kind judges kernels alone): it has no place on a scoreboard")
    contenders = default_contenders() if contenders is None else contenders
    if not contenders:
        raise CaseError("no solver to put on the scoreboard")
    label_of = {c.spec: c.label for c in contenders}
    if len(set(label_of.values())) != len(contenders):
        raise CaseError(f"--solvers names a solver twice: {', '.join(c.label for c in contenders)}")
    entries = []
    for name in names:
        across = resolutions_for(name, resolutions)
        sets = [f"{SPACING_KEY}={','.join(map(str, across))}"]
        groups = []
        for k in range(max(1, repeat)):
            each = None if on_run is None else (
                lambda r, n, total, name=name: on_run(name, dataclasses.replace(r, solver=label_of[r.solver]), n, total))
            groups.append(run_sweep(name, sets, ",".join(c.spec for c in contenders), out, force=k > 0,
                                    console=console, progress=progress, on_run=each, **execution))
        runs = median_runs(groups) if repeat > 1 else groups[0]
        for c in contenders:
            mine = [dataclasses.replace(r, solver=c.label) for r in runs if r.solver == c.spec]
            entries.append(entry_from_runs(name, c.label, mine))
    return entries
