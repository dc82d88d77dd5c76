"""Analytic reference solutions (one definition each)."""

from __future__ import annotations

import numpy as np


def hydrostatic_pressure(y, rho0: float, g: float, height: float) -> np.ndarray:
    """p = rho0 g (H - y) in a fluid at rest with free surface at y = H (Adami et al. 2012, sec. 6)."""
    return rho0 * g * (height - np.asarray(y, dtype=float))
