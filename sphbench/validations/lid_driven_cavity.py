"""2D lid-driven cavity at Re = 100 or 1000 against the centreline profiles of Ghia, Ghia & Shin (1982).

The box [0, L]^2 (``geometry.length``) is closed by no-slip wall particles; the wall above it
(y > L) slides at U (``geometry.speed``) along +x, which ``physics.boundary.lid_velocity =
[U, 0]`` tells the solver. The fluid starts at rest on the lattice filling the box and is
driven to the steady primary vortex; Re = U L / nu must be that of a Ghia column
(``reference/ghia_1982_{u,v}_centreline.csv``, ``u_re100`` and ``v_re100``, ``u_re1000`` and
``v_re1000``), the one judged. ``particles_across`` counts particles over L.

At each observation (the outputs and ``time.samples``) the SPH velocity is sampled at Ghia's
stations, u on x = L/2 and v on y = L/2 (``sample``). The flow is judged steady over the last
fifth of the run (``WINDOW``), and the samples are averaged over the observations in it: a
weakly compressible cavity rings with sound waves (c0 = 10 U) and its particles jitter, which
puts one frame's profile 0.003-0.004 U RMS off the average, up to 0.014 U at a station (50
across, t = 8-10 L/U), against bounds of 0.0101-0.0193 U. Metrics, every one divided by U:
- ``u_rms``, ``u_max``: RMS and largest |u_sph - u_Ghia| over the stations of x = L/2, u_sph
  the window's average; ``v_rms``, ``v_max`` the same for v on y = L/2. The end stations of
  both lines (y = 0 and y = L, x = 0 and x = L) lie on the walls, where the boundary imposes
  the velocity (u = 0 and U, v = 0) rather than the flow, so they are left out: 15 per line.
- ``u_rms_converged``, ``v_rms_converged``: the same RMS errors against the converged
  incompressible solution (``reference/cavity_fd_{u,v}_centreline.csv``: second-order finite
  differences on three grids, Richardson-extrapolated, its error under 0.0001 U at Re = 100),
  which Ghia's own error (up to 0.0049 U in u, 0.0093 U in v at Re = 100) does not blur.
- ``profile_change``: the largest change of an averaged u or v between the window's first and
  second halves: a run that has not reached its steady state shows here, whatever its distance
  from Ghia's profiles.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .. import case as case_mod, kernels, refdata
from ..case import Case, Field
from ..scene import LAMINAR_VISCOSITY, Scene, lattice
from ..sdf import BoxContainer
from . import common

REYNOLDS = (100.0, 1000.0)  # Ghia's columns
U_LINE, V_LINE = "ghia_1982_u_centreline", "ghia_1982_v_centreline"
U_CONVERGED, V_CONVERGED = "cavity_fd_u_centreline", "cavity_fd_v_centreline"
WINDOW = 0.2  # the share of time.end at the end of the run over which the flow is averaged and judged steady
MIN_HALF_OBSERVATIONS = 2  # per half of the window, so that profile_change compares averages, not frames

GEOMETRY_SCHEMA = {
    "length": Field(case_mod.positive(), doc="side L of the square cavity, m"),
    "speed": Field(case_mod.positive(), doc="lid speed U, m/s (physics.boundary.lid_velocity must be [U, 0])"),
}
METRICS = {
    "u_rms": ("1", "RMS error of u / U against Ghia et al. (1982) on x = L/2, wall stations excluded"),
    "u_max": ("1", "largest |error| of u / U against Ghia et al. (1982) on x = L/2, wall stations excluded"),
    "v_rms": ("1", "RMS error of v / U against Ghia et al. (1982) on y = L/2, wall stations excluded"),
    "v_max": ("1", "largest |error| of v / U against Ghia et al. (1982) on y = L/2, wall stations excluded"),
    "u_rms_converged": ("1", "RMS error of u / U against the converged incompressible solution on x = L/2 (reference/"
                             "cavity_fd_u_centreline.csv), wall stations excluded"),
    "v_rms_converged": ("1", "RMS error of v / U against the converged incompressible solution on y = L/2 (reference/"
                             "cavity_fd_v_centreline.csv), wall stations excluded"),
    "profile_change": ("1", "largest change of an averaged u or v / U between the halves of the last fifth of the run"),
}


def check_case(case: Case) -> None:
    common.check_physics(case)
    if case["dimension"] != 2:
        raise case.error("dimension", "the lid-driven cavity here is 2D (Ghia et al.'s profiles are)")
    if case["physics.viscosity.kind"] not in LAMINAR_VISCOSITY:
        raise case.error("physics.viscosity.kind", "the cavity needs a laminar viscosity ('morris' or 'mueller2003')")
    for key in ("gravity", "body_force"):
        if case[f"physics.{key}"] is not None:
            raise case.error(f"physics.{key}", "the lid alone drives the cavity: no external force")
    if case["physics.boundary.kind"] != "wall_particles" or case["physics.boundary.slip"] != "no_slip":
        raise case.error("physics.boundary", "the cavity needs no-slip wall particles")
    U, L = case["geometry.speed"], case["geometry.length"]
    lid = case["physics.boundary.lid_velocity"]
    if lid is None or list(lid) != [U, 0.0]:
        raise case.error("physics.boundary.lid_velocity", f"the lid slides at geometry.speed along +x: [{U:g}, 0.0]")
    re = U * L / case["physics.viscosity.nu"]
    if reynolds(case) is None:
        choices = " or ".join(f"{U * L / r:g} (Re = {r:g})" for r in REYNOLDS)
        raise case.error("physics.viscosity.nu", f"gives Re = U L / nu = {re:g}; Ghia et al.'s profiles are at "
                                                 f"Re = {', '.join(f'{r:g}' for r in REYNOLDS)}: nu = {choices} m^2/s")
    end = case["time.end"]
    seen = np.union1d(common.output_times(case), common.sample_times(case))
    start, mid = (1 - WINDOW) * end, (1 - WINDOW / 2) * end
    if min(np.sum((seen >= start) & (seen < mid)), np.sum(seen >= mid)) < MIN_HALF_OBSERVATIONS:
        raise case.error("time.samples", f"observe the flow at least {MIN_HALF_OBSERVATIONS} times in each half of "
                                         f"the last fifth of the run (t = {start:g}..{mid:g}..{end:g} s), over "
                                         "which it is averaged")


def reynolds(case: Case) -> float | None:
    """The Ghia Reynolds number the case's U L / nu is, or None."""
    re = case["geometry.speed"] * case["geometry.length"] / case["physics.viscosity.nu"]
    return next((r for r in REYNOLDS if abs(re / r - 1) <= 1e-9), None)


def build_scene(case: Case) -> Scene:
    L, U = case["geometry.length"], case["geometry.speed"]
    dx = L / case["resolution.particles_across"]
    hi = np.full(2, L)
    pos = common.perturbed(case, lattice(np.zeros(2), hi, dx), dx)
    phys = common.physics(case)
    return Scene(
        dimension=2, spacing=dx, support_radius=case["resolution.support_ratio"] * dx,
        positions=pos, velocities=np.zeros_like(pos), mass=phys.eos.rho0 * dx**2,
        container=BoxContainer(np.zeros(2), hi, np.ones(2, bool)), period=np.zeros(2),
        physics=phys, end_time=case["time.end"], **common.time_step_limits(case),
        output_times=common.output_times(case), sample_times=common.sample_times(case),
        velocity_scale=U, max_speed_factor=case["stability.max_speed_factor"],
        at_rest_after=case["stability.at_rest_after"], ke_growth=case["stability.ke_growth"],
    )


def sample(points: np.ndarray, positions: np.ndarray, values: np.ndarray, support: float) -> np.ndarray:
    """``values`` (one per particle, or a row of them) at ``points``: the kernel-weighted least-squares fit of a
    linear field f(x) = a + b . (x - s) about each point s, its value a, the weights the Wendland
    C2 kernel W(|x_j - s|) on the scene's support radius R (Wendland 1995).

    Within one support radius because that is the reach of the solver's own sums: the velocity a
    particle carries is already an average over R, and a wider reach would flatten the profile's
    extrema further (a curvature error growing as R^2), a narrower one leave a few particles whose
    noise does not average out. Linear, not a plain Shepard average sum_j f_j W_j / sum_j W_j: that
    reads a field at the W-weighted centroid of its neighbours, which a wall pulls off the station
    (0.0021 L at Ghia's station 0.0234 L below the lid at 50 across, where du/dy is about 7 U/L:
    0.015 U); the linear fit is exact for a linear field wherever the neighbours are not collinear,
    and is Shepard's average where they lie symmetrically about the station. NaN where fewer than
    three particles lie within R (no plane through them). Every station and every column of
    ``values`` at once: it runs at each of a run's observations."""
    k = kernels.get("wendland_c2", points.shape[1])
    r = np.sqrt(np.sum((positions[None, :, :] - points[:, None, :]) ** 2, axis=2))
    station, j = np.nonzero(r < support)
    columns = values[:, None] if values.ndim == 1 else values
    out = np.full((len(points), columns.shape[1]), np.nan)
    if j.size == 0:
        return out.reshape((len(points),) + values.shape[1:])
    w = k.w(r[station, j], support)
    basis = np.column_stack([np.ones(j.size), positions[j] - points[station]])
    # np.nonzero lists the pairs station by station: each station's sums are one reduceat span
    seen, first, count = np.unique(station, return_index=True, return_counts=True)
    gram = np.add.reduceat(np.einsum("pk,p,pl->pkl", basis, w, basis), first)
    rhs = np.add.reduceat(np.einsum("pk,p,pm->pkm", basis, w, columns[j]), first)
    fit = count >= 3
    out[seen[fit]] = np.linalg.solve(gram[fit], rhs[fit])[:, 0, :]
    return out.reshape((len(points),) + values.shape[1:])


class Observer:
    def __init__(self, case: Case, scene: Scene):
        self.L, self.U = case["geometry.length"], case["geometry.speed"]
        self.support = scene.support_radius
        self.nu = scene.physics.viscosity.nu
        self.mass = scene.mass
        u_line, v_line = refdata.load(U_LINE), refdata.load(V_LINE)
        # the stations strictly inside the cavity (module doc: the wall stations are imposed)
        inner_u = (u_line["y"] > 0) & (u_line["y"] < 1)
        inner_v = (v_line["x"] > 0) & (v_line["x"] < 1)
        self.re = reynolds(case)
        column = f"re{self.re:g}"
        self.y_st, self.u_ref = u_line["y"][inner_u] * self.L, u_line[f"u_{column}"][inner_u] * self.U
        self.x_st, self.v_ref = v_line["x"][inner_v] * self.L, v_line[f"v_{column}"][inner_v] * self.U
        u_conv, v_conv = refdata.load(U_CONVERGED), refdata.load(V_CONVERGED)
        self.u_conv = u_conv[f"u_{column}"][inner_u] * self.U
        self.v_conv = v_conv[f"v_{column}"][inner_v] * self.U
        self.u_points = np.stack([np.full_like(self.y_st, 0.5 * self.L), self.y_st], axis=1)
        self.v_points = np.stack([self.x_st, np.full_like(self.x_st, 0.5 * self.L)], axis=1)
        self.points = np.concatenate([self.u_points, self.v_points])
        self.times, self.u, self.v, self.ke = [], [], [], []

    def observe(self, frame) -> None:
        self.times.append(frame.time)
        both = sample(self.points, frame.positions, frame.velocities, self.support)
        self.u.append(both[: len(self.u_points), 0])
        self.v.append(both[len(self.u_points):, 1])
        m = frame.particle_mass(self.mass)
        self.ke.append(float(0.5 * np.sum(m * np.sum(frame.velocities**2, axis=1))))

    def result(self) -> common.Evaluation:
        t, u, v = np.array(self.times), np.array(self.u), np.array(self.v)
        start = (1 - WINDOW) * t[-1]
        window, late = t >= start, t >= (1 - WINDOW / 2) * t[-1]
        u_avg, v_avg = u[window].mean(axis=0), v[window].mean(axis=0)
        du, dv = (u_avg - self.u_ref) / self.U, (v_avg - self.v_ref) / self.U
        du_conv, dv_conv = (u_avg - self.u_conv) / self.U, (v_avg - self.v_conv) / self.U
        early = window & ~late
        change = np.concatenate([u[late].mean(axis=0) - u[early].mean(axis=0),
                                 v[late].mean(axis=0) - v[early].mean(axis=0)]) / self.U
        u_err = np.sqrt(np.mean(((u - self.u_ref) / self.U) ** 2, axis=1))
        v_err = np.sqrt(np.mean(((v - self.v_ref) / self.U) ** 2, axis=1))
        span = f"averaged over t = {t[window][0]:g}..{t[-1]:g} s"
        prof = xr.Dataset(
            {"u_sim": ("y", u_avg, {"units": "m/s", "long_name": f"u sampled on x = L/2, {span}"}),
             "u_ref": ("y", self.u_ref, {"units": "m/s", "long_name": f"Ghia, Ghia & Shin (1982) Table I, Re = {self.re:g}"}),
             "v_sim": ("x", v_avg, {"units": "m/s", "long_name": f"v sampled on y = L/2, {span}"}),
             "v_ref": ("x", self.v_ref, {"units": "m/s", "long_name": f"Ghia, Ghia & Shin (1982) Table II, Re = {self.re:g}"}),
             "u_converged": ("y", self.u_conv, {"units": "m/s", "long_name": "converged incompressible solution "
                                                "(reference/cavity_fd_u_centreline.csv)"}),
             "v_converged": ("x", self.v_conv, {"units": "m/s", "long_name": "converged incompressible solution "
                                                "(reference/cavity_fd_v_centreline.csv)"}),
             "u_sim_profiles": (("time", "y"), u, {"units": "m/s", "long_name": "u sampled on x = L/2 at each observation"}),
             "v_sim_profiles": (("time", "x"), v, {"units": "m/s", "long_name": "v sampled on y = L/2 at each observation"})},
            coords={"y": ("y", self.y_st, {"units": "m"}), "x": ("x", self.x_st, {"units": "m"})},
            attrs={"reynolds": self.U * self.L / self.nu, "cavity_length": self.L, "lid_speed": self.U,
                   "window_start_time": float(t[window][0])})
        return common.Evaluation(
            metrics={"u_rms": float(np.sqrt(np.mean(du**2))), "u_max": float(np.max(np.abs(du))),
                     "v_rms": float(np.sqrt(np.mean(dv**2))), "v_max": float(np.max(np.abs(dv))),
                     "u_rms_converged": float(np.sqrt(np.mean(du_conv**2))),
                     "v_rms_converged": float(np.sqrt(np.mean(dv_conv**2))),
                     "profile_change": float(np.max(np.abs(change)))},
            times=t, series={"u_rms": u_err, "v_rms": v_err, "kinetic_energy": np.array(self.ke)},
            profiles=prof, units={**{k: "1" for k in METRICS}, "kinetic_energy": "J/m"},
        )
