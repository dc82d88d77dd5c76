"""``sphbench sweep``: the product of listed override values, each run stored as usual,
then every metric against particle spacing with the fitted order of convergence.

A run already in the results folder with the same resolved parameters (digest), solver
and solver version, and status ``completed`` is reused instead of rerun (``force`` reruns).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from . import case as case_mod, solvers
from .case import CaseError, parse_override
from .runner import run_case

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
    path: Path


def find_existing(out: Path, case, solver: str, version: str, any_status: bool = False) -> Path | None:
    """The newest stored run of ``case`` with identical parameters and solver version
    (completed only, unless ``any_status``)."""
    for path in sorted((Path(out) / "runs" / case.name / solver).glob("*/results.nc"), reverse=True):
        with xr.open_dataset(path) as ds:
            a = ds.attrs
            if (a.get("parameters_digest") == case.digest() and a.get("solver_version") == version
                    and (any_status or a.get("status") == "completed")):
                return path
    return None


def _from_file(path: Path, overrides: dict, reused: bool) -> SweepRun:
    with xr.open_dataset(path) as ds:
        metrics = {k: float(v.item()) for k, v in ds.data_vars.items() if v.attrs.get("role") == "metric"}
        return SweepRun(overrides, float(ds.attrs.get("spacing_m", np.nan)), ds.attrs["status"], metrics,
                        float(ds.attrs["wall_time_s"]), reused, path)


def run_sweep(name: str, sets: list[str], solver: str = "reference", out: Path = Path("reports"),
              force: bool = False, console=None, progress: bool = True, reuse_any_status: bool = False,
              **budget) -> list[SweepRun]:
    """Run (or reuse) every combination; ``budget`` is passed to ``run_case``."""
    axes = [split_values(s) for s in sets]
    version = solvers.get(solver)().version()
    runs = []
    for combo in itertools.product(*[vals for _, vals in axes]):
        overrides = {k: v for (k, _), v in zip(axes, combo)}
        case = case_mod.load(name, overrides)
        existing = None if force else find_existing(out, case, solver, version, reuse_any_status)
        if existing is not None:
            runs.append(_from_file(existing, overrides, reused=True))
            continue
        outcome = run_case(case, solver, out, console=console, progress=progress, **budget)
        runs.append(_from_file(outcome.results_path, overrides, reused=False))
    return runs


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
