"""The solver-neutral Scene: what a validation asks a solver to simulate.

Everything is SI. y (axis 1) is vertical in 2D and 3D. A term that is None is absent from the
scene and a solver must not build it ("model only what a scene needs").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .sdf import BoxContainer


@dataclass(frozen=True)
class EOS:
    kind: str  # "tait" (Monaghan 1994) or "linear" (Müller, Charypar & Gross 2003)
    rho0: float
    sound_speed: float
    exponent: float = 7.0
    clamp_negative: bool = True

    def density(self, p):
        """The density at pressure ``p`` (Pa, a number or an array): ``tait_density`` or
        ``linear_density``."""
        p = np.asarray(p, dtype=float)
        if self.kind == "tait":
            return tait_density(p, self.rho0, self.sound_speed, self.exponent)
        return linear_density(p, self.rho0, self.sound_speed)

    def pressure(self, rho):
        """The pressure at density ``rho`` (``tait_pressure`` or ``linear_pressure``), negative
        pressures clamped where the scene says so."""
        rho = np.asarray(rho, dtype=float)
        if self.kind == "tait":
            p = tait_pressure(rho, self.rho0, self.sound_speed, self.exponent)
        else:
            p = linear_pressure(rho, self.rho0, self.sound_speed)
        return np.maximum(p, 0.0) if self.clamp_negative else p


# The equations of state, plain Python on numbers or arrays, which the reference solver also
# compiles with numba (``solvers.reference.terms``): one definition of each.
def tait_pressure(rho, rho0, c0, gamma):
    """p = B ((rho/rho0)^gamma - 1), B = rho0 c0^2 / gamma (Monaghan 1994, after Batchelor 1967);
    water's gamma = 7 by products: pow was the density pass's costliest call, and the products
    differ from it at round-off only."""
    u = rho / rho0
    if gamma == 7.0:
        u3 = u * u * u
        pw = u3 * u3 * u
    else:
        pw = u ** gamma
    return rho0 * c0 * c0 / gamma * (pw - 1.0)


def tait_density(p, rho0, c0, gamma):
    """The inverse of ``tait_pressure``: rho = rho0 (p gamma / (rho0 c0^2) + 1)^(1/gamma)."""
    return rho0 * (p * gamma / (rho0 * c0 * c0) + 1.0) ** (1.0 / gamma)


def linear_pressure(rho, rho0, c0):
    """p = k (rho - rho0) with k = c0^2 (Müller, Charypar & Gross 2003)."""
    return c0 * c0 * (rho - rho0)


def linear_density(p, rho0, c0):
    """The inverse of ``linear_pressure``."""
    return rho0 + p / (c0 * c0)


LAMINAR_VISCOSITY = ("mueller2003", "morris")  # the kinds that model a kinematic viscosity nu
# values renamed for the method they name, old -> new, per physics term (refused with the new name)
RENAMED = {"viscosity": {"seed": "mueller2003"}, "pressure_gradient": {"seed": "one_sided"}}


@dataclass(frozen=True)
class Viscosity:
    # "mueller2003" (Müller, Charypar & Gross 2003), "artificial" (Monaghan 1992) or "morris" (Morris et al. 1997)
    kind: str
    nu: float | None = None
    alpha: float | None = None
    eta2: float = 0.01  # morris: eta^2 / h_s^2 in r^2 + eta^2 (Morris et al. 1997: 0.01)


@dataclass(frozen=True)
class Density:
    kind: str = "summation"  # or "continuity" (Monaghan 1992)
    delta: float = 0.0       # continuity: Molteni & Colagrossi 2009 density diffusion


@dataclass(frozen=True)
class Boundary:
    kind: str  # "penalty" (a spring force on the wall SDF) or "wall_particles" (Adami et al. 2012)
    stiffness: float | None = None
    slip: str = "no_slip"  # wall_particles: "no_slip" or "free_slip"
    # wall_particles: the velocity (m/s, tangential) of the wall above the box (y > hi), which
    # slides in its own plane (a lid-driven cavity); None: every wall at rest
    lid_velocity: np.ndarray | None = None


@dataclass(frozen=True)
class Shifting:
    """Particles moved off the flow to keep them regular. ``sun2019``: with the transport terms
    that keep it consistent (Sun, Colagrossi, Marrone, Antuono & Zhang 2019), particles move at
    v + dv, dv from the kernel gradient's sum, scaled by ``speed`` (the flow's largest speed,
    m/s). ``adami2013``: the transport-velocity formulation (Adami, Hu & Adams 2013), whose
    shift is the momentum equation's with a background pressure rho0 c0^2; no speed."""

    kind: str  # "sun2019" or "adami2013"
    speed: float | None = None


@dataclass(frozen=True)
class Physics:
    eos: EOS
    boundary: Boundary
    gravity: np.ndarray | None = None
    gravity_ramp: float = 0.0
    body_force: np.ndarray | None = None
    viscosity: Viscosity | None = None
    pressure_gradient: str = "symmetric"  # or "one_sided"
    kernels: dict = field(default_factory=lambda: {"density": "wendland_c2", "pressure": "wendland_c2",
                                                   "viscosity": "viscosity"})  # the case schema's defaults
    density: Density = Density()
    shifting: Shifting | None = None


OBSERVATION_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Scene:
    dimension: int
    spacing: float            # initial particle spacing dx, m
    support_radius: float     # kernel support radius R (W = 0 for r >= R; the smoothing length h_s = R/2), m
    positions: np.ndarray     # (n, d) initial fluid particle positions
    velocities: np.ndarray    # (n, d)
    mass: float               # per particle, kg (per m^(3-d) in 2D)
    container: BoxContainer
    period: np.ndarray        # (d,) periodic length per axis, 0 = not periodic
    physics: Physics
    end_time: float
    cfl: float                # acoustic Courant number on h_s (``time_step_limits``)
    output_times: np.ndarray  # frames written (VTK); also observed
    sample_times: np.ndarray = field(default_factory=lambda: np.empty(0))  # observed only
    velocity_scale: float = 0.0  # m/s; the watchdog's speed reference (0: sqrt(g H) from the fluid)
    max_speed_factor: float = 10.0
    at_rest_after: float | None = None  # s; kinetic energy may not grow after this (None: not checked)
    ke_growth: float = 10.0
    force_cfl: float = 0.25
    viscous_cfl: float = 0.125
    densities: np.ndarray | None = None  # (n,) initial fluid densities, kg/m^3 (None: rho0 everywhere)

    @property
    def smoothing_length(self) -> float:
        """h_s = R / 2, the length the papers' time-step limits are written on."""
        return 0.5 * self.support_radius

    def acoustic_step(self, speed: float = 0.0) -> float:
        """cfl h_s / (c0 + speed), s: the acoustic limit (Morris, Fox & Zhu 1997 eq. 10)."""
        return self.cfl * self.smoothing_length / (self.physics.eos.sound_speed + speed)

    def initial_densities(self) -> np.ndarray:
        """The fluid's density at t = 0."""
        return np.full(self.n_particles, self.physics.eos.rho0) if self.densities is None else self.densities

    def gravity_factor(self, t: float) -> float:
        """The share of gravity acting at time ``t`` (``gravity_factor``)."""
        return gravity_factor(t, self.physics.gravity_ramp)

    def observation_times(self) -> tuple[np.ndarray, np.ndarray]:
        """All times a validation observes, and which of them are outputs. A sample time within
        OBSERVATION_TOLERANCE x the run's length of an output time is that output: two evenly
        spaced series over one run meet only to rounding, and a second observation 1e-17 s
        after the first cost a step of that length (the run's dt_min) and a filter's sample
        counted twice."""
        samples, outputs = self.sample_times, self.output_times  # both increasing (the case checks outputs)
        if samples.size and outputs.size:  # the nearest output on either side, not a samples x outputs table
            k = np.searchsorted(outputs, samples)
            gap = np.minimum(np.abs(samples - outputs[np.maximum(k - 1, 0)]),
                             np.abs(samples - outputs[np.minimum(k, outputs.size - 1)]))
            samples = samples[gap > OBSERVATION_TOLERANCE * self.end_time]
        times = np.union1d(self.output_times, samples)
        return times, np.isin(times, self.output_times)

    def frame_times(self) -> np.ndarray:
        """The times a series must hold a frame at: t = 0, then every observation time (what a
        run observes; ``frame_times`` in scene.json)."""
        return np.union1d([0.0], self.observation_times()[0])

    @property
    def n_particles(self) -> int:
        return self.positions.shape[0]

    def requirements(self) -> dict[str, object]:
        """What a solver must be able to model for this scene (checked against capabilities)."""
        p = self.physics
        req: dict[str, object] = {
            "dimension": self.dimension,
            "eos": p.eos.kind,
            "boundary": p.boundary.kind,
            "pressure_gradient": p.pressure_gradient,
        }
        if p.viscosity is not None:
            req["viscosity"] = p.viscosity.kind
        if np.any(self.period > 0):
            req["periodic"] = True
        if p.gravity_ramp > 0:
            req["gravity_ramp"] = True
        if p.body_force is not None:
            req["body_force"] = True
        if p.density.kind != "summation":  # solvers that declare nothing sum density
            req["density"] = p.density.kind
        if p.shifting is not None:
            req["shifting"] = p.shifting.kind
        if p.boundary.lid_velocity is not None:
            req["moving_lid"] = True
        if not evenly_spaced(self.frame_times()):  # which a program exporting at a fixed rate cannot write
            req["uneven_frame_times"] = True
        pair = (p.kernels["density"], p.kernels["pressure"])
        req["kernels"] = pair[0] if pair[0] == pair[1] else f"{pair[0]} (density) with {pair[1]} (pressure)"
        return req


def evenly_spaced(times) -> bool:
    """Whether ``times`` are t0, t0 + dt, t0 + 2 dt, ... (to 1e-9 of the last, or of 1 s)."""
    t = np.asarray(times, float)
    if t.size < 3:
        return True
    return bool(np.max(np.abs(t - t[0] - (t[1] - t[0]) * np.arange(t.size))) <= 1e-9 * max(abs(t[-1]), 1.0))


def gravity_factor(t: float, ramp: float) -> float:
    """Gravity ramp g(t) = g (sin((t/ramp - 1/2) pi) + 1) / 2 for t < ramp (Adami et al. 2012);
    plain Python that the reference solver also compiles with numba."""
    if ramp <= 0.0 or t >= ramp:
        return 1.0
    return 0.5 * (math.sin((t / ramp - 0.5) * math.pi) + 1.0)


def lattice(lo, hi, dx: float) -> np.ndarray:
    """Particles at cell centres of a regular lattice of spacing dx filling the box [lo, hi]."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    counts = np.maximum(np.rint((hi - lo) / dx).astype(int), 1)
    axes = [lo[k] + (np.arange(counts[k]) + 0.5) * dx for k in range(lo.size)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def wall_lattice(lo, hi, walled, dx: float, layers: int) -> np.ndarray:
    """Wall particles: ``layers`` lattice layers outside the box [lo, hi] on walled axes,
    aligned with ``lattice(lo, hi, dx)`` so fluid and wall particles keep spacing dx."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    walled = np.asarray(walled, bool)
    ext = np.where(walled, layers * dx, 0.0)
    counts = np.rint((hi - lo + 2 * ext) / dx).astype(int)
    pts = lattice(lo - ext, lo - ext + counts * dx, dx)
    outside = np.any(walled & ((pts < lo) | (pts > hi)), axis=1)
    return pts[outside]


def wall_velocities(walls: np.ndarray, container: BoxContainer, boundary: Boundary) -> np.ndarray:
    """The velocity of each wall particle: the lid's above the box (y > its top), the corner blocks
    above the side walls included (the lid spans the whole top), 0 elsewhere."""
    out = np.zeros_like(walls)
    if boundary.lid_velocity is not None and len(walls):
        out[walls[:, 1] > container.hi[1]] = boundary.lid_velocity
    return out


def as_vector(v, dim: int, what: str) -> np.ndarray:
    """A 2-vector extends to 3D with z = 0; anything else must have ``dim`` entries."""
    v = np.asarray(v, dtype=np.float64)
    if v.size == dim:
        return v
    if v.size == 2 and dim == 3:
        return np.append(v, 0.0)
    raise ValueError(f"{what} has {v.size} components for a {dim}D case")
