"""The scene as files, for solvers that are programs (``sphbench export``), and frames from
anywhere read back against it (``sphbench evaluate``, ``runner.evaluate_frames``).

``scene.json`` (``SCHEMA_VERSION``) holds every parameter a solver needs, in SI units (its
fields are documented in docs/any-language.md); ``initial.vtu`` the particles: fluid (``kind`` 0) and,
where the scene's boundary is ``wall_particles``, wall particles (``kind`` 1) in layers
filling one support radius outside each wall, with ``velocity`` (3 components), ``density``,
``pressure`` and ``mass``.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Protocol

import meshio
import numpy as np

from . import store
from .frame import Frame
from .scene import Scene, wall_lattice, wall_velocities
from .vtk import FrameError, _pad3, read_series, series_files

SCHEMA_VERSION = 2  # 2: the step coefficients on smoothing_length (cfl, force_cfl, viscous_cfl), shifting, lid_velocity


class Origin(Protocol):
    """What ``scene.json`` records of the case a scene was built from (a ``case.Case`` is one):
    the scene files depend on the scene, not on the case loader."""

    name: str
    kind: str

    def digest(self) -> str: ...


def _vec(v):
    return None if v is None else [float(x) for x in v]


def scene_dict(scene: Scene, case: Origin | None = None) -> dict:
    p = scene.physics
    times, _ = scene.observation_times()
    return {
        "schema_version": SCHEMA_VERSION,
        "case": case.name if case else None, "kind": case.kind if case else None,
        "parameters_digest": case.digest() if case else None,
        "dimension": scene.dimension, "spacing": scene.spacing, "support_radius": scene.support_radius,
        "smoothing_length": 0.5 * scene.support_radius,  # Monaghan's h: the h of artificial viscosity
        "mass": scene.mass, "n_fluid": scene.n_particles,
        "rho0": p.eos.rho0,
        "eos": {"kind": p.eos.kind, "sound_speed": p.eos.sound_speed, "exponent": p.eos.exponent,
                "clamp_negative": p.eos.clamp_negative},
        "viscosity": None if p.viscosity is None else {"kind": p.viscosity.kind, "nu": p.viscosity.nu,
                                                       "alpha": p.viscosity.alpha, "eta2": p.viscosity.eta2},
        "boundary": {"kind": p.boundary.kind, "slip": p.boundary.slip, "stiffness": p.boundary.stiffness,
                     "lid_velocity": _vec(p.boundary.lid_velocity)},
        "shifting": None if p.shifting is None else {"kind": p.shifting.kind, "speed": p.shifting.speed},
        "kernels": dict(p.kernels), "pressure_gradient": p.pressure_gradient,
        "density": {"kind": p.density.kind, "delta": p.density.delta},
        "gravity": _vec(p.gravity), "gravity_ramp": p.gravity_ramp, "body_force": _vec(p.body_force),
        "periodic": _vec(scene.period),
        "container": {"lo": _vec(scene.container.lo), "hi": _vec(scene.container.hi),
                      "walled": [bool(w) for w in scene.container.walled]},
        "end_time": scene.end_time, "cfl": scene.cfl, "force_cfl": scene.force_cfl, "viscous_cfl": scene.viscous_cfl,
        "output_times": _vec(scene.output_times), "observation_times": _vec(times),
        "frame_times": _vec(scene.frame_times()),  # the frames a program run by sphbench must write
    }


def write_scene(scene: Scene, out: Path, case: Origin | None = None) -> tuple[Path, Path]:
    """``out/scene.json`` and ``out/initial.vtu``, each written atomically."""
    out = store.prepare(out)
    walls = np.empty((0, scene.dimension))
    if scene.physics.boundary.kind == "wall_particles":
        layers = int(math.ceil(scene.support_radius / scene.spacing))
        walls = wall_lattice(scene.container.lo, scene.container.hi, scene.container.walled, scene.spacing, layers)
    pos = np.vstack([scene.positions, walls])
    n, nw = scene.n_particles, len(walls)
    eos = scene.physics.eos
    rho = np.r_[scene.initial_densities(), np.full(nw, eos.rho0)]
    mesh = meshio.Mesh(_pad3(pos), [("vertex", np.arange(n + nw).reshape(-1, 1))], point_data={
        "kind": np.r_[np.zeros(n, np.int32), np.ones(nw, np.int32)],
        "velocity": _pad3(np.vstack([scene.velocities,
                                     wall_velocities(walls, scene.container, scene.physics.boundary)])),
        "density": rho, "pressure": eos.pressure(rho), "mass": np.full(n + nw, scene.mass)})
    initial = out / "initial.vtu"
    with store.atomic_path(initial) as tmp:
        mesh.write(str(tmp), file_format="vtu")
    return store.write_text_atomic(json.dumps(scene_dict(scene, case), indent=1) + "\n", out / "scene.json"), initial


def frames(path: Path, scene: Scene, dt: float | None = None, renames: dict | None = None,
           start: int = 0) -> list[Frame]:
    """The fluid frames in ``path`` (from entry ``start`` of the series on), checked against
    the scene: particle count and velocity components."""
    d = scene.dimension
    out = []
    for t, points, f in read_series(path, dt, renames, start):
        n = len(points)
        fluid = np.ones(n, bool) if "kind" not in f else np.asarray(f["kind"]).ravel() == 0
        if fluid.sum() != scene.n_particles:
            raise FrameError(f"frame at t = {t:g} s has {int(fluid.sum())} fluid particles; the scene has "
                             f"{scene.n_particles} (wall particles need point data 'kind' = 1)")
        vel = np.asarray(f["velocity"], float)
        vel = vel.reshape(n, -1)[:, :d] if vel.ndim > 1 else vel.reshape(-1, 1)
        frame = Frame(float(t), np.asarray(points, float)[fluid, :d], vel[fluid],
                      np.asarray(f["density"], float).ravel()[fluid], np.asarray(f["pressure"], float).ravel()[fluid])
        if frame.velocities.shape[1] != d:
            raise FrameError(f"frame at t = {t:g} s: velocity has {frame.velocities.shape[1]} components, want {d}")
        out.append(frame)
    return out


TIME_TOLERANCE = 0.01  # a frame within this fraction of the smallest gap between frame times is at that time


def time_tolerance(scene: Scene) -> float:
    """How far from a frame time a frame may be and still stand for it: TIME_TOLERANCE x the
    smallest gap between frame times. Rounding in a file and a frame written at the first step
    past its time fall inside it, and no frame can be taken for a neighbouring time (that would
    take half the gap)."""
    gaps = np.diff(scene.frame_times())
    return TIME_TOLERANCE * float(gaps.min() if gaps.size else max(scene.end_time, 1.0))


def match_times(frames: list[Frame], scene: Scene) -> tuple[list[bool], np.ndarray, float]:
    """Which of ``frames`` (in time order) stand for a frame time, the frame times none stands
    for, and the tolerance (``time_tolerance``). Of several frames that close, the nearest
    stands for the time."""
    want = scene.frame_times()
    tol = time_tolerance(scene)
    have = np.array([f.time for f in frames])
    used = [False] * len(frames)
    missing = []
    for t in want:
        k = int(np.argmin(np.abs(have - t))) if have.size else -1
        if k >= 0 and abs(have[k] - t) <= tol:
            used[k] = True
        else:
            missing.append(t)
    return used, np.array(missing), tol


def missing_note(missing: np.ndarray, frames: list[Frame], scene: Scene, tol: float) -> str:
    """One line on the frame times a series lacks: how many, the first few, where it ends."""
    shown = ", ".join(f"{t:.6g}" for t in missing[:3]) + (", ..." if missing.size > 3 else "")
    last = f"the frames end at t = {frames[-1].time:.6g} s" if frames else "no frames"
    return (f"{missing.size} of {scene.frame_times().size} frame times have no frame within {tol:.3g} s "
            f"(t = {shown} s; {last}, the case ends at {scene.end_time:.6g} s)")


UNITS_RATIO = (0.1, 10.0)  # a median density this far from rho0 is a unit, not a flow
UNIFORM_SPREAD = 2.0       # ... when the frame's density is this uniform (p95/p5): a blow-up scatters it


def units_problem(frame: Frame, scene: Scene) -> str | None:
    """A frame whose density is not in kg/m^3: its median off rho0 by an order of magnitude
    while uniform across the particles, as a weakly compressible fluid's is (a blown-up
    frame is far from uniform; the watchdog judges it)."""
    rho0 = scene.physics.eos.rho0
    ratio = frame.density / rho0
    if not np.all(np.isfinite(ratio)) or ratio.size == 0:
        return None
    median = float(np.median(ratio))
    lo, hi = np.percentile(ratio, [5, 95])
    if UNITS_RATIO[0] <= median <= UNITS_RATIO[1] or not (lo > 0 and hi / lo < UNIFORM_SPREAD):
        return None
    return (f"frames' density is {median:.3g} x rho0 = {rho0:g} kg/m^3 (median at t = {frame.time:.6g} s): "
            "wrong units? sphbench expects SI units (kg/m^3, Pa, m/s)")


def frame_files(path: Path) -> list[Path]:
    """The files a series is read from: the .pvd and every file it names, or every frame
    file of a folder."""
    path = Path(path)
    entries = series_files(path)
    return ([path] if path.is_file() else []) + [f for _, f in entries]


def frames_digest(path: Path) -> str:
    """A digest of exactly the frame files read (their names and bytes): the identity of a
    solver seen only through its output. A series that cannot be listed is digested as it
    is (the .pvd's bytes, or nothing)."""
    digest = hashlib.sha256()
    path = Path(path)
    try:
        files = frame_files(path)
    except FrameError:
        files = [path] if path.is_file() else []
    root = path.parent if path.is_file() else path
    for f in files:
        data = f.read_bytes() if f.is_file() else b""
        for part in (str(f.relative_to(root) if f.is_relative_to(root) else f).encode(), data):
            digest.update(len(part).to_bytes(8, "little") + part)
    return digest.hexdigest()[:16]
