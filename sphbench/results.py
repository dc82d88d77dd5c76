"""results.nc: one xarray Dataset per run, with its provenance.

The Dataset holds scalar metrics (0-d variables, ``attrs["role"] = "metric"``), the metric
series over ``time`` (role "series"), the validation's reference profiles, the time step of
every step (``dt`` over ``step``), the gate verdicts (over ``gate``) and, as attributes, the
case and its resolved parameters (TOML), the ``--set`` overrides, solver, identity and
options, run key, status, cost and provenance (sphbench version, git commit and whether the
tree was dirty, machine). Where the file lives is ``sphbench.store``'s business.
"""

from __future__ import annotations

import os
import platform
import socket
import subprocess
import time
from functools import lru_cache
from pathlib import Path

import numpy as np
import tomli_w
import xarray as xr

from . import __version__
from .case import Case
from .gates import GateResult
from .identity import PACKAGE
from .store import atomic_path


@lru_cache(maxsize=None)
def git_commit() -> tuple[str, bool | None, str]:
    """(commit, dirty, commit date ISO 8601) of the sphbench checkout this code runs from;
    ("none", None, "") when it runs from an installed package (a parent repository is not
    sphbench's)."""
    top = PACKAGE.parent
    if not (top / ".git").exists():
        return "none", None, ""
    try:
        head = subprocess.run(["git", "-C", str(top), "show", "-s", "--format=%H %cI", "HEAD"], capture_output=True,
                              text=True, timeout=5)
        diff = subprocess.run(["git", "-C", str(top), "diff", "--quiet", "HEAD", "--"], capture_output=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return "unknown", None, ""
    commit, _, date = head.stdout.strip().partition(" ")
    return (commit or "unknown"), diff.returncode != 0, date


def machine_id() -> str:
    """The name baselines are matched by: ``$SPHBENCH_MACHINE``, else the host name."""
    return os.environ.get("SPHBENCH_MACHINE") or socket.gethostname()


def cpu_model() -> str:
    """The processor's name as Linux reports it (``/proc/cpuinfo``), else the platform's."""
    try:
        with open("/proc/cpuinfo") as f:
            return next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")),
                        platform.processor() or "processor unknown")
    except OSError:
        return platform.processor() or "processor unknown"


def machine() -> str:
    return f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cpus, {platform.python_implementation()} {platform.python_version()})"


def _attr(v):
    """netCDF attribute value: integers stay integers, numbers floats, the rest text."""
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v)
    return str(v)


def dataset(case: Case, run: dict, status: str, evaluation, gates: list[GateResult], cost: dict,
            dt: np.ndarray) -> xr.Dataset:
    """``run``: solver, solver_identity, solver_options (dict), run_key, kind_identity."""
    ds = evaluation.profiles.copy() if evaluation is not None else xr.Dataset()
    if evaluation is not None:
        units = evaluation.units
        for name, value in evaluation.metrics.items():
            ds[name] = xr.DataArray(float(value), attrs={"role": "metric", "units": units.get(name, "")})
        ds = ds.assign_coords(time=("time", np.asarray(evaluation.times, float), {"units": "s"}))
        for name, values in evaluation.series.items():
            ds[f"{name}_series"] = xr.DataArray(np.asarray(values, float), dims="time",
                                                attrs={"role": "series", "units": units.get(name, "")})
    ds["dt"] = xr.DataArray(np.asarray(dt, float), dims="step", attrs={"units": "s", "long_name": "time step"})
    if gates:
        ds = ds.assign_coords(gate=("gate", [g.metric for g in gates], {"long_name": "gated metric"}))
        ds["gate_value"] = ("gate", [g.value for g in gates], {"long_name": "metric value judged"})
        ds["gate_bound"] = ("gate", [g.bound for g in gates], {"long_name": "bound, as written"})
        ds["gate_passed"] = ("gate", np.array([int(g.passed) for g in gates], dtype=np.int8),
                             {"long_name": "1 the bound holds, 0 it is breached"})
        ds["gate_margin"] = ("gate", [g.margin for g in gates],
                             {"long_name": "relative distance to the bound, negative when breached"})
        ds["gate_overridden"] = ("gate", np.array([int(g.overridden) for g in gates], dtype=np.int8),
                                 {"long_name": "1 the bound was rewritten by --set, 0 it is the case file's"})
        ds["gate_reported"] = ("gate", np.array([int(g.reported) for g in gates], dtype=np.int8),
                               {"long_name": "1 reported only (never fails a gate run), 0 gated"})
    commit, dirty, commit_date = git_commit()
    ds.attrs.update({
        "case": case.name, "case_file": str(case.path), "kind": case.kind, "description": case.params["description"],
        "tags": ",".join(case.tags), "parameters": case.toml(), "parameters_digest": case.digest(),
        "overrides": case.overrides_toml(), "gate_overrides": ",".join(case.gate_overrides),
        "solver": run["solver"], "solver_version": run["solver_identity"],
        "solver_options": tomli_w.dumps({k: v for k, v in run["solver_options"].items() if v is not None}), "kind_identity": run["kind_identity"],
        "run_key": run["run_key"], "status": status,
        "sphbench_version": __version__, "git_commit": commit, "git_commit_date": commit_date,
        "git_dirty": "unknown" if dirty is None else ("yes" if dirty else "no"),
        "machine": machine(), "machine_id": machine_id(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    })
    ds.attrs.update({k: _attr(v) for k, v in cost.items()})
    return ds


def metrics(ds: xr.Dataset) -> dict[str, float]:
    """The scalar metrics of a results Dataset, by name (the variables ``dataset`` marks
    ``role = "metric"``)."""
    return {k: float(v.item()) for k, v in ds.data_vars.items() if v.attrs.get("role") == "metric"}


@lru_cache(maxsize=1)
def load_backends() -> None:
    """Make xarray load what it loads once per process: where dask is installed, its first
    Dataset imports dask.array and its first netCDF write dask's schedulers (0.5 and 0.35 s
    measured), which inside a run's clock made up most of the 0.6-1.1 s of harness of a
    standard case. Runs call it before they start their clock."""
    xr.Dataset({"x": ("n", np.zeros(1))}).to_netcdf()


def write_atomic(ds: xr.Dataset, path: Path) -> Path:
    """netCDF to a temporary file in the same folder, then renamed over ``path``."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")
    return Path(path)
