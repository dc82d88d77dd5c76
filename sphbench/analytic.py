"""Analytic reference solutions (one definition each)."""

from __future__ import annotations

import numpy as np


def hydrostatic_pressure(y, rho0: float, g: float, height: float) -> np.ndarray:
    """p = rho0 g (H - y) in a fluid at rest with free surface at y = H (Adami et al. 2012, sec. 6)."""
    return rho0 * g * (height - np.asarray(y, dtype=float))


def poiseuille_peak(F: float, nu: float, L: float) -> float:
    """Steady centre-line velocity v0 = F L^2 / (8 nu) of plane Poiseuille flow."""
    return F * L * L / (8.0 * nu)


def poiseuille_velocity(y, t: float, F: float, nu: float, L: float, rtol: float = 1e-12) -> np.ndarray:
    """Start-up plane Poiseuille flow between plates at y = 0 and L driven from rest by a body
    force F (Morris, Fox & Zhu 1997, eq. 21):
    u = F/(2 nu) y (L - y) - sum_n 4 F L^2/(nu pi^3 (2n+1)^3) sin((2n+1) pi y/L) exp(-(2n+1)^2 pi^2 nu t/L^2),
    summed over the terms whose amplitude is at least ``rtol`` of the peak v0 (the amplitudes
    fall with n, so those are the first ones: near t = 0 about 5000 at rtol 1e-12, summed as
    one product per block of points rather than one pass over the points per term). At t = 0
    the flow is at rest: zero, which the series reaches only to its truncation."""
    y = np.asarray(y, dtype=float)
    if t <= 0.0:
        return np.zeros_like(y)
    u = F / (2.0 * nu) * y * (L - y)
    v0 = poiseuille_peak(F, nu, L)
    # the amplitude is below 4 F L^2 / (nu pi^3 k^3), so no term beyond this k counts
    k_max = (4.0 * F * L * L / (nu * np.pi**3 * rtol * v0)) ** (1.0 / 3.0)
    k = np.arange(1.0, k_max + 2.0, 2.0)
    amp = 4.0 * F * L * L / (nu * np.pi**3 * k**3) * np.exp(-(k * np.pi) ** 2 * nu * t / (L * L))
    k, amp = k[amp >= rtol * v0], amp[amp >= rtol * v0]
    flat, out = y.ravel(), u.ravel().copy()
    block = max(1, 2**20 // max(k.size, 1))
    for lo in range(0, flat.size, block):
        out[lo:lo + block] -= np.sin(np.outer(flat[lo:lo + block], k * np.pi / L)) @ amp
    return out.reshape(u.shape)


def taylor_green_decay(nu: float, L: float) -> float:
    """Velocity decay rate b = 2 nu k^2, k = 2 pi / L, of the 2D Taylor-Green vortex (Taylor &
    Green 1937): the velocity falls as e^{-b t}, the kinetic energy as e^{-2 b t}."""
    return 2.0 * nu * (2.0 * np.pi / L) ** 2


def taylor_green_pressure(x, t: float, U: float, nu: float, L: float, rho0: float) -> np.ndarray:
    """p = -(rho0 U^2 / 4) (cos(2 k x) + cos(2 k y)) e^{-2 b t}, the pressure that balances the
    vortex's inertia (Taylor & Green 1937), relative to the mean pressure."""
    x = np.asarray(x, dtype=float)
    k = 2.0 * np.pi / L
    amp = -0.25 * rho0 * U * U * np.exp(-2.0 * taylor_green_decay(nu, L) * t)
    return amp * (np.cos(2 * k * x[:, 0]) + np.cos(2 * k * x[:, 1]))


def taylor_green_velocity(x, t: float, U: float, nu: float, L: float) -> np.ndarray:
    """u = -U cos(k x) sin(k y) e^{-b t}, v = U sin(k x) cos(k y) e^{-b t} in [0, L]^2
    (Taylor & Green 1937; as set up by Adami, Hu & Adams 2013, sec. 4.1)."""
    x = np.asarray(x, dtype=float)
    k = 2.0 * np.pi / L
    decay = U * np.exp(-taylor_green_decay(nu, L) * t)
    kx, ky = k * x[:, 0], k * x[:, 1]
    return np.stack([-decay * np.cos(kx) * np.sin(ky), decay * np.sin(kx) * np.cos(ky)], axis=1)
