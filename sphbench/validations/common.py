"""What every validation kind shares: the Evaluation record and Physics/time from a case."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from ..case import Case
from ..scene import EOS, Boundary, Physics, Viscosity, as_vector


@dataclass
class Evaluation:
    """What a validation concluded: scalar metrics, per-output series, reference profiles."""

    metrics: dict[str, float]
    times: np.ndarray                                   # output times of the series, s
    series: dict[str, np.ndarray] = field(default_factory=dict)
    profiles: xr.Dataset = field(default_factory=xr.Dataset)
    units: dict[str, str] = field(default_factory=dict)    # of metrics and series


def check_physics(case: Case) -> None:
    """Cross-key checks every kind needs."""
    visc = case["physics.viscosity"]
    if visc["kind"] == "artificial" and visc["alpha"] is None:
        raise case.error("physics.viscosity.alpha", "required when kind = 'artificial'")
    if visc["kind"] == "seed" and visc["nu"] is None:
        raise case.error("physics.viscosity.nu", "required when kind = 'seed'")
    for key in ("gravity",):
        v = case[f"physics.{key}"]
        if v is not None and len(v) == 3 and case["dimension"] == 2:
            raise case.error(f"physics.{key}", "has 3 components for a 2D case")


def physics(case: Case) -> Physics:
    d = case["dimension"]
    p = case["physics"]
    visc = p["viscosity"]
    return Physics(
        eos=EOS(**p["eos"]),
        boundary=Boundary(**p["boundary"]),
        gravity=None if p["gravity"] is None else as_vector(p["gravity"], d, "physics.gravity"),
        gravity_ramp=p["gravity_ramp"],
        viscosity=None if visc["kind"] == "none" else Viscosity(**visc),
        pressure_gradient=p["pressure_gradient"],
        kernels=dict(p["kernels"]),
    )


def output_times(case: Case) -> np.ndarray:
    """Output times after t = 0: evenly spaced up to time.end, or the listed ones (<= end)."""
    end, outs = case["time.end"], case["time.outputs"]
    if isinstance(outs, int):
        return np.linspace(0.0, end, outs + 1)[1:]
    times = np.array([t for t in outs if t <= end])
    return times if times.size and times[-1] == end else np.append(times, end)
