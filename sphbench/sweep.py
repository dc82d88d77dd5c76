"""``sphbench sweep``: the product of listed override values, each run stored as usual,
then every metric against particle spacing with the fitted order of convergence.

A run already in the results folder with the same run key (``sphbench.store``) and a
deterministic verdict (completed or unstable) is reused instead of rerun (``force`` reruns).
The runs go one after another, or on Dask (``sphbench.executor``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import case as case_mod, executor, store
from .case import CaseError, parse_override

SPACING_KEY = "resolution.particles_across"


def split_values(text: str) -> tuple[str, list]:
    """``key=v1,v2,...`` -> (key, [values]); commas inside [] or quotes do not split."""
    key, sep, rest = text.partition("=")
    if not sep:
        raise CaseError(f"--set {text!r}: expected dotted.key=value[,value...]")
    parts, depth, quote, cur = [], 0, None, ""
    for ch in rest:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        cur += ch
    parts.append(cur)
    return key.strip(), [parse_override(f"{key}={p}")[1] for p in parts]


@dataclass
class SweepRun:
    overrides: dict
    spacing: float
    status: str
    metrics: dict[str, float]
    wall_time_s: float
    reused: bool
    path: Path | None
    notes: tuple = ()  # e.g. rerun after a worker died


def _from_done(done: executor.Done, overrides: dict) -> SweepRun:
    if done.run_dir is None:  # the task itself failed on Dask
        return SweepRun(overrides, np.nan, done.status, {}, np.nan, False, None, tuple(done.notes))
    run = store.read(done.run_dir)
    ds = run.open()
    metrics = {k: float(v.item()) for k, v in ds.data_vars.items() if v.attrs.get("role") == "metric"}
    return SweepRun(overrides, float(ds.attrs.get("spacing_m", np.nan)), ds.attrs["status"], metrics,
                    float(ds.attrs["wall_time_s"]), done.reused, run.results, tuple(done.notes))


def run_sweep(name: str, sets: list[str], solver: str = "reference", out: Path = Path("reports"),
              force: bool = False, console=None, progress: bool = True, workers: int | None = None,
              scheduler: str | None = None, threads: int | None = None, **budget) -> list[SweepRun]:
    """Run (or reuse, by run key) every combination, serially or on Dask (``executor``);
    ``budget`` is passed to ``run_case``. Every case is loaded (validated) before any runs."""
    axes = [split_values(s) for s in sets]
    combos = [{k: v for (k, _), v in zip(axes, combo)} for combo in itertools.product(*[vals for _, vals in axes])]
    for overrides in combos:
        case_mod.load(name, overrides)
    out = store.prepare(out).resolve()  # workers may run elsewhere: an absolute, shared folder
    tasks = [executor.Task(name, tuple(o.items()), solver, str(out), force, tuple(budget.items()), threads,
                           case_mod.added_folders()) for o in combos]
    done = executor.execute(tasks, workers, scheduler, console, progress)
    return [_from_done(d, o) for d, o in zip(done, combos)]


def fitted_order(spacing, error) -> float:
    """Least-squares slope of log(error) against log(spacing); nan with fewer than two points."""
    s, e = np.asarray(spacing, float), np.asarray(error, float)
    ok = np.isfinite(s) & np.isfinite(e) & (s > 0) & (e > 0)
    if ok.sum() < 2 or np.unique(s[ok]).size < 2:
        return float("nan")
    return float(np.polyfit(np.log(s[ok]), np.log(e[ok]), 1)[0])


def orders(runs: list[SweepRun]) -> list[tuple[dict, str, float]]:
    """(other settings, metric, order) for every group of runs that differ only in resolution."""
    groups: dict[tuple, list[SweepRun]] = {}
    for r in (r for r in runs if r.status == "completed"):
        key = tuple((k, str(v)) for k, v in r.overrides.items() if k != SPACING_KEY)
        groups.setdefault(key, []).append(r)
    out = []
    for key, members in groups.items():
        names = sorted({m for r in members for m in r.metrics})
        for metric in names:
            out.append((dict(key), metric, fitted_order([r.spacing for r in members],
                                                        [r.metrics.get(metric, np.nan) for r in members])))
    return out
