"""Adapter for SPlisHSPlasH (Bender et al.; PyPI ``pysplishsplash`` 2.19.0), the optional
extra ``pip install -e '.[splishsplash]'``, registered through our own ``sphbench.solvers``
entry point as a third party would.

The scene mapping (walls, fluid block, EOS, viscosity, time step) is ``splishsplash_scene``'s,
shared with the ``splishsplash-cli`` program driver. Here in addition: the gravity ramp is
set each step, and pressure comes back in Pa (DFSPH stores p / rho^2 with the warm-start
factor: p = value rho^2 / (rho0 dt^2); IISPH p / rho0).
Options (``[solver]``): ``method`` = "wcsph" | "iisph" | "dfsph", ``viscosity``.
"""

from __future__ import annotations

import contextlib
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
from .splishsplash_scene import METHODS, shear_viscosity, splash_scene  # noqa: E402

@contextlib.contextmanager
def _library_output_to_stderr():
    """SPlisHSPlasH's C++ logger writes to file descriptor 1; standard output belongs to
    sphbench (``--json`` prints one document there), so its lines go to stderr."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


CHECK_PARTICLE_STEPS = 200_000  # work between monitor calls, fixed by step counts (never wall time)
_LIVE: list = []  # SPlisHSPlasH keeps one simulation per process: the previous one is cleaned up at start


class SplishSplashSolver:
    name = "splishsplash"
    capabilities = Capabilities(
        dimension=frozenset({3}), eos=frozenset({"tait"}), boundary=frozenset({"wall_particles"}),
        viscosity=frozenset({"artificial", "mueller2003", "morris"}), pressure_gradient=frozenset({"symmetric"}),
        periodic=False, gravity_ramp=True, body_force=False)
    options = {
        "method": Option(str, "wcsph", "WCSPH (explicit, weakly compressible), IISPH (implicit incompressible) or DFSPH "
                         "(divergence-free)",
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

    def splash_json(self, scene: Scene) -> dict:
        from .. import scenefile

        return splash_scene(scenefile.scene_dict(scene), scene.positions.min(axis=0), scene.positions.max(axis=0),
                            Path(sys.prefix) / "bin" / "data", self.method, self.viscosity)

    def shear_viscosity(self, scene: Scene) -> float:
        """m^2/s for its Standard viscosity: the option, the scene's nu, or alpha's equivalent."""
        from .. import scenefile

        return shear_viscosity(scenefile.scene_dict(scene), self.viscosity)

    def start(self, scene: Scene) -> None:
        self.scene = scene
        self.work = Path(tempfile.mkdtemp(prefix="sphbench-splishsplash-"))
        (self.work / "scene.json").write_text(json.dumps(self.splash_json(scene)))
        with _library_output_to_stderr():
            self._start()
        if self.fm.numActiveParticles() == 0:
            raise SolverError("splishsplash created no fluid particles (scene mapping failed)")

    def _start(self) -> None:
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
                with _library_output_to_stderr():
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
        if self.method == "iisph":  # its pressure over rho0: a 3D column at rest reads 0.955e-3 rho0 g (H - y)
            p = field("pressure").ravel()[order] * self.scene.physics.eos.rho0
        elif "pressure" in names:
            p = field("pressure").ravel()[order]
        else:  # DFSPH: p / rho^2 with the warm-start factor (module doc)
            dt = self.tm.getTimeStepSize()
            p = field("p / rho^2").ravel()[order] * rho**2 / (self.scene.physics.eos.rho0 * dt * dt)
        return Frame(float(self.tm.getTime()), field("position")[order], field("velocity")[order], rho, p)

    def stats(self) -> Stats:
        return self._stats
