"""Walls as signed distance fields (SDF).

Sign convention: phi > 0 in the fluid region, phi < 0 inside the solid, and grad(phi)
points from the solid into the fluid, so a wall penalty force k_s (r_i - phi) grad(phi)
pushes a particle that comes closer than r_i back into the fluid. Only a box container exists so far; its
periodic axes have no walls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def box_container_sdf(x, lo, hi, walled):
    """(phi, axis, sign) for the inside of the box [lo, hi], walls on axes where ``walled``.

    grad(phi) is ``sign`` along ``axis`` (axis -1: no wall, phi = inf).
    """
    phi = np.inf
    axis = -1
    sign = 0.0
    for k in range(x.size):
        if not walled[k]:
            continue
        d_lo = x[k] - lo[k]
        d_hi = hi[k] - x[k]
        if d_lo < phi:
            phi, axis, sign = d_lo, k, 1.0
        if d_hi < phi:
            phi, axis, sign = d_hi, k, -1.0
    return phi, axis, sign


@njit(cache=True)
def _box_phi_many(x, lo, hi, walled):
    """phi and the nearest wall's axis of each point."""
    phi = np.empty(x.shape[0])
    axis = np.empty(x.shape[0], dtype=np.int64)
    for i in range(x.shape[0]):
        phi[i], axis[i], _ = box_container_sdf(x[i], lo, hi, walled)
    return phi, axis


@dataclass(frozen=True)
class BoxContainer:
    """The fluid is inside the axis-aligned box [lo, hi]; ``walled[k]`` is False on periodic axes."""

    lo: np.ndarray
    hi: np.ndarray
    walled: np.ndarray

    def phi(self, x: np.ndarray) -> np.ndarray:
        """Signed distance to the nearest wall for points x (n, d)."""
        return _box_phi_many(np.ascontiguousarray(x, dtype=np.float64), self.lo, self.hi, self.walled)[0]

    def wall_axis(self, x: np.ndarray) -> np.ndarray:
        """For points x (n, d), the axis along which the nearest wall's normal points."""
        return _box_phi_many(np.ascontiguousarray(x, dtype=np.float64), self.lo, self.hi, self.walled)[1]
