"""results.nc: one xarray Dataset per run, its on-disk layout, and provenance.

Layout: ``<out>/runs/<case>/<solver>/<run-id>/results.nc`` beside ``vtk/``. The Dataset
holds scalar metrics (0-d variables, ``attrs["role"] = "metric"``), the metric series over
``time`` (role "series"), the validation's reference profiles, the time step of every step
(``dt`` over ``step``), the gate verdicts (over ``gate``) and, as attributes, the case and its
resolved parameters (TOML), solver and version, status, cost and provenance.
"""

from __future__ import annotations

import os
import platform
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from . import __version__
from .case import ROOT, Case
from .gates import GateResult


def new_run_dir(out: Path, case: Case, solver: str) -> Path:
    """A fresh run folder: ``<UTC timestamp>-<parameter digest>``, never an existing one."""
    base = Path(out) / "runs" / case.name / solver
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime())
    for k in range(1000):
        d = base / f"{stamp}-{case.digest()}{f'-{k}' if k else ''}"
        try:
            d.mkdir(parents=True, exist_ok=False)
            return d
        except FileExistsError:
            continue
    raise RuntimeError(f"cannot create a run folder under {base}")


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty", "--abbrev=12"],
                             capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def machine() -> str:
    return f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cpus, {platform.python_implementation()} {platform.python_version()})"


def dataset(case: Case, solver: str, solver_version: str, status: str, evaluation, gates: list[GateResult],
            cost: dict, dt: np.ndarray) -> xr.Dataset:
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
        ds = ds.assign_coords(gate=("gate", [g.metric for g in gates]))
        ds["gate_value"] = ("gate", [g.value for g in gates])
        ds["gate_bound"] = ("gate", [g.bound for g in gates])
        ds["gate_passed"] = ("gate", np.array([int(g.passed) for g in gates], dtype=np.int8))
        ds["gate_margin"] = ("gate", [g.margin for g in gates])
    ds.attrs.update({
        "case": case.name, "kind": case.kind, "description": case.params["description"],
        "tags": ",".join(case.tags), "parameters": case.toml(), "parameters_digest": case.digest(),
        "solver": solver, "solver_version": solver_version, "status": status,
        "sphbench_version": __version__, "git_commit": git_commit(), "machine": machine(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    })
    ds.attrs.update({k: (float(v) if isinstance(v, (int, float, np.floating)) else str(v)) for k, v in cost.items()})
    return ds


def write_atomic(ds: xr.Dataset, path: Path) -> Path:
    """Write to a temporary file in the same folder, then rename over ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".results.", suffix=".nc")
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are for everyone to read
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path

