"""Adapter for SPlisHSPlasH (Bender et al.; PyPI ``pysplishsplash`` 2.19.0), the optional
extra ``pip install -e '.[splishsplash]'``, registered through our own ``sphbench.solvers``
entry point as a third party would.

Scene mapping (measured choices; where they differ from common practice, the numbers say why):
- tank: the shipped ``models/UnitBox.obj`` scaled to the container plus WALL_GAP r on every
  side (r = dx/2), ``isWall``, inverted, with Akinci 2012 boundary particles
  (``boundaryHandlingMethod`` 0; the default volume maps made fluid next to walls ~2x
  over-dense and blew up). Akinci particles sit on the mesh surface, (1 + WALL_GAP) r from
  the first fluid layer. At a gap of r (our first wall layer's place) the single boundary
  layer over-counts at edges and corners: rho 1.13 rho0 at the start of the 3D dam break,
  which kicked it to 3.7 m/s in the first step; at 1.15 r (the peers' 2.15 radii) 1.024 and
  0.07 m/s; at 1.2 r 1.000 and 0.002 m/s. The tank is then 0.2 dx wider per axis;
- fluid: one block that reproduces the scene's lattice particle for particle (radius dx/2);
  the peers' notes place a block 2.15 radii from the walls, which leaves ~20 % less fluid
  than the scene (measured here: 3249 against 4000 particles, the column then 19 % lower);
- EOS: WCSPH's Tait form with stiffness rho0 c0^2 / gamma and exponent gamma; DFSPH is
  divergence-free and ignores c0;
- viscosity: its "Standard" (explicit) viscosity with the scene's nu, or for artificial
  viscosity its shear equivalent nu = alpha c0 h / (2 (d + 2)) (Monaghan 2005, Rep. Prog.
  Phys. 68:1703, sec. 5.4, with the h our artificial viscosity uses: the support radius);
  ``solver.viscosity`` overrides. The peers' fixed 0.01 m^2/s is 8x the 3D dam break's
  equivalent and explicit-unstable at DFSPH's steps: that dam break expanded to 0.66 rho0;
- time step: WCSPH a fixed acoustic step cfl dx / c0 (its own CFL ignores the sound speed);
  DFSPH its CFL (factor 0.5); both at most the explicit viscous limit 0.125 dx^2 / nu
  (Morris et al. 1997, sec. 4, with their smoothing length ~ our dx);
- gravity ramp: set each step; pressure in Pa (DFSPH stores p / rho^2 with the warm-start
  factor: p = value rho^2 / (rho0 dt^2)).
Options (``[solver]``): ``method`` = "wcsph" | "dfsph", ``viscosity``.
"""

from __future__ import annotations

import ctypes
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # spin-waiting OpenMP threads on a busy 2-core machine ran 10-40x slower
ctypes.CDLL("libGLdispatch.so.0", mode=ctypes.RTLD_GLOBAL)  # before the import, or it segfaults in __glDispatchInit
import pysplishsplash as sps  # noqa: E402

from ..scene import Scene  # noqa: E402
from .base import Capabilities, Frame, Option, SolverError, Stats, resolve_options  # noqa: E402

METHODS = {"wcsph": 0, "dfsph": 4}
WALL_GAP = 1.2  # boundary-particle surface this many radii outside the wall (module doc)
DFSPH_MAX_DT = 0.005  # s, SPlisHSPlasH's own default cflMaxTimeStepSize
CHECK_PARTICLE_STEPS = 200_000  # work between monitor calls, fixed by step counts (never wall time)
_LIVE: list = []  # SPlisHSPlasH keeps one simulation per process: the previous one is cleaned up at start


class SplishSplashSolver:
    name = "splishsplash"
    capabilities = Capabilities(
        dimension=frozenset({3}), eos=frozenset({"tait"}), boundary=frozenset({"wall_particles"}),
        viscosity=frozenset({"artificial", "seed", "morris"}), pressure_gradient=frozenset({"symmetric"}),
        periodic=False, gravity_ramp=True, body_force=False)
    options = {
        "method": Option(str, "wcsph", "WCSPH (explicit, weakly compressible) or DFSPH (divergence-free)",
                         choices=tuple(METHODS)),
        "viscosity": Option(float, None, "Standard viscosity nu, m^2/s (default: the scene's nu, or alpha's "
                                         "shear equivalent)", minimum=0.0),
    }

    def __init__(self, options: dict | None = None):
        options = resolve_options(self.name, self.options, options or {})
        self.method, self.viscosity = options["method"], options["viscosity"]
        self._stats = Stats(threads=int(os.environ.get("OMP_NUM_THREADS", os.cpu_count() or 1)))
        self.base = None

    def version(self) -> str:
        """Its identity includes the OpenMP thread count: SPlisHSPlasH is bitwise reproducible on
        one thread, not on two, so runs on other thread counts are not the same computation."""
        return f"pysplishsplash 2.19.0 {self.method} threads={self._stats.threads}"

    def _scene_json(self, scene: Scene) -> dict:
        r = 0.5 * scene.spacing
        box = scene.container
        eos = scene.physics.eos
        g = scene.physics.gravity if scene.physics.gravity is not None else np.zeros(3)
        # a block [start, end] is filled from start + 2r to end - 2r at spacing 2r: this one
        # reproduces the scene's own lattice, particle for particle
        lo = scene.positions.min(axis=0) - 2 * r
        hi = scene.positions.max(axis=0) + 2 * r
        data = Path(sys.prefix) / "bin" / "data"
        conf = {"particleRadius": r, "simulationMethod": METHODS[self.method], "gravitation": list(map(float, g)),
                "boundaryHandlingMethod": 0, "enableVTKExport": False, "enableZSort": False,
                "particleAttributes": "density;velocity"}
        nu = self.shear_viscosity(scene)
        viscous_dt = 0.125 * scene.spacing**2 / nu if nu > 0 else np.inf  # Morris et al. 1997 sec. 4
        acoustic_dt = scene.cfl * scene.spacing / eos.sound_speed
        if self.method == "wcsph":
            conf.update(timeStepSize=min(acoustic_dt, viscous_dt), cflMethod=0,
                        WCSPH={"stiffness": eos.rho0 * eos.sound_speed**2 / eos.exponent, "exponent": eos.exponent})
        else:
            conf.update(timeStepSize=min(acoustic_dt, viscous_dt), cflMethod=1, cflFactor=0.5,
                        cflMaxTimeStepSize=min(DFSPH_MAX_DT, viscous_dt))
        return {
            "Configuration": conf,
            "Materials": [{"id": "Fluid", "density0": eos.rho0, "viscosityMethod": 1,
                           "Standard viscosity": {"viscosity": nu}}],
            "RigidBodies": [{"geometryFile": str(data / "models" / "UnitBox.obj"),
                             "translation": list(map(float, 0.5 * (box.lo + box.hi))),
                             "scale": list(map(float, box.hi - box.lo + 2 * WALL_GAP * r)), "isDynamic": False, "isWall": True,
                             "mapInvert": True, "mapThickness": 0.0, "mapResolution": [20, 20, 20]}],
            "FluidBlocks": [{"denseMode": 0, "start": list(map(float, lo)), "end": list(map(float, hi))}],
        }

    def shear_viscosity(self, scene: Scene) -> float:
        """m^2/s for its Standard viscosity: the option, the scene's nu, or alpha's equivalent."""
        if self.viscosity is not None:
            return float(self.viscosity)
        v = scene.physics.viscosity
        if v is None or v.kind == "none":
            return 0.0
        if v.kind == "artificial":  # Monaghan 2005 sec. 5.4: nu = alpha c h / (2 (d + 2))
            return v.alpha * scene.physics.eos.sound_speed * scene.support_radius / (2 * (scene.dimension + 2))
        return float(v.nu)

    def start(self, scene: Scene) -> None:
        self.scene = scene
        self.work = Path(tempfile.mkdtemp(prefix="sphbench-splishsplash-"))
        (self.work / "scene.json").write_text(json.dumps(self._scene_json(scene)))
        tic = time.perf_counter()
        while _LIVE:
            _LIVE.pop().cleanup()
        self.base = sps.Exec.SimulatorBase()
        _LIVE.append(self.base)
        self.base.init(sceneFile=str(self.work / "scene.json"), useGui=False, initialPause=False,
                       outputDir=str(self.work / "out"), useCache=True, stopAt=1e-7, programName="sphbench")
        self.base.initSimulation()
        self.base.setValueFloat(self.base.STOP_AT, 1e-7)
        self.base.runSimulation()  # boundary set-up (deferredInit) and one step; stepping before it segfaults
        self.base.setValueFloat(self.base.STOP_AT, -1.0)
        self.sim = sps.Simulation.getCurrent()
        self.fm = self.sim.getFluidModel(0)
        self.tm = sps.TimeManager.getCurrent()
        self.tm.setTime(0.0)  # the time manager is a singleton: it still holds the last run's time
        self._stats.compile_s = time.perf_counter() - tic
        if self.fm.numActiveParticles() == 0:
            raise SolverError("splishsplash created no fluid particles (scene mapping failed)")

    def advance(self, t: float, monitor=None) -> Frame:
        """Step until ``t`` (the last step may pass it: SPlisHSPlasH does not shorten steps);
        ``monitor(frame)`` every CHECK_PARTICLE_STEPS / n steps on the way."""
        tic = time.perf_counter()
        g = self.scene.physics.gravity
        every = max(1, CHECK_PARTICLE_STEPS // max(self.fm.numActiveParticles(), 1))
        try:
            while self.tm.getTime() < t - 1e-12:
                if g is not None and self.scene.physics.gravity_ramp > 0:
                    f = self.scene.gravity_factor(self.tm.getTime())
                    self.sim.setVec3ValueReal(self.sim.GRAVITATION, [float(c * f) for c in g])
                self.base.timeStepNoGUI()
                self._stats.steps += 1
                if monitor is not None and self._stats.steps % every == 0 and self.tm.getTime() < t - 1e-12:
                    monitor(self.frame())
        finally:
            self._stats.stepping_s += time.perf_counter() - tic
        return self.frame()

    def frame(self) -> Frame:
        n = self.fm.numActiveParticles()

        def field(name):
            # slice the zero-copy view first: storage past n holds uninitialised values
            return np.asarray(self.fm.getFieldBuffer(name))[:n].astype(np.float64)

        order = np.argsort(field("id").astype(np.int64).ravel(), kind="stable")  # Z-sort may reorder storage
        rho = field("density").ravel()[order]
        names = {self.fm.getField(i).name for i in range(self.fm.numberOfFields())}
        if "pressure" in names:
            p = field("pressure").ravel()[order]
        else:  # DFSPH: p / rho^2 with the warm-start factor (peers/splishsplash.md)
            dt = self.tm.getTimeStepSize()
            p = field("p / rho^2").ravel()[order] * rho**2 / (self.scene.physics.eos.rho0 * dt * dt)
        return Frame(float(self.tm.getTime()), field("position")[order], field("velocity")[order], rho, p)

    def stats(self) -> Stats:
        return self._stats
