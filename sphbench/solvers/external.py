"""A solver that is a program, in any language, described by a TOML file the user names
(``--solver path/to/solver.toml``): sphbench exports the scene (``scene.json``,
``initial.vtu``), starts the program, and reads its VTK frames as they appear.

Description (every key but ``command`` optional)::

    name = "mysolver"                      # default: the file's stem
    version = "1.4.2"                      # its code identity: part of the run key
    command = ["mysolver", "{scene}", "--out", "{outdir}", "--until", "{end_time}"]
    frames = "series.pvd"                  # in {outdir}: a .pvd, or "" for every .vtu/.vtp/.vtk
    timeout = 3600                         # s of wall time for the whole run
    env = { OMP_NUM_THREADS = "2" }
    threads_env = "OMP_NUM_THREADS"        # the variable that sets its thread count (recorded, keyed)
    needs = { mysolver = "how to install it" }  # programs it runs: the solver is unavailable without
    fields = { pressure = "p" }            # our name = the name in its files
    scales = { pressure = 1000.0 }         # multiply its values into SI units (kPa -> Pa)
    [capabilities]                         # what it can model, as for Python solvers
    dimension = [2, 3]
    eos = ["tait"]
    boundary = ["wall_particles"]
    viscosity = ["artificial"]
    pressure_gradient = ["symmetric"]
    periodic = false
    gravity_ramp = false
    body_force = false
    shifting = []                          # ["sun2019", "adami2013"]: particle shifting a case may ask for
    moving_lid = false                     # a sliding wall above the box (lid-driven cavity)
    uneven_frame_times = true              # false: it writes frames at a fixed rate only

Placeholders: ``{scene}`` (scene.json), ``{initial}`` (initial.vtu), ``{outdir}`` (where it
writes frames), ``{end_time}`` (s), ``{python}`` (the Python running sphbench, for drivers
written in Python). Its identity (part of the run key) is ``version`` plus a digest of
the description and of sphbench's scene export: a changed description is a new computation.
The program must write a frame at every time of
``frame_times`` in scene.json (t = 0, then the observation times). A missing program, a non-zero exit, the timeout or a
run that ends without the frames asked for is ``failed: …``; a blow-up the watchdog sees
stops the process and is ``unstable: …``. Its stderr is kept in the run folder
(``solver-stderr.txt``) and its last lines are quoted in a failure.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

from ..scene import Scene
from .base import Capabilities, Frame, SolverError, Stats

POLL = 0.1  # s between looks for new frames
SHIPPED = Path(__file__).resolve().parent / "described"
SHIPPED_SOURCE = ["solvers/described", "solvers/splishsplash_cli.py", "solvers/splishsplash_scene.py", "vtk.py"]


def _load_description(path: Path) -> dict:
    try:
        desc = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise SolverError(f"{path}: not a readable solver description ({e})") from None
    command = desc.get("command")
    if not (isinstance(command, list) and command and all(isinstance(c, str) for c in command)):
        raise SolverError(f"{path}: command must be a non-empty array of strings")
    unknown = set(desc) - {"name", "version", "command", "frames", "timeout", "env", "threads_env", "needs", "fields",
                           "scales", "capabilities"}
    if unknown:
        raise SolverError(f"{path}: unknown keys {', '.join(sorted(unknown))}")
    return desc


def _capabilities(table: dict, path: Path) -> Capabilities:
    sets = {k: frozenset(table.get(k, [])) for k in ("eos", "boundary", "viscosity", "pressure_gradient", "shifting")}
    sets["density"] = frozenset(table.get("density", ["summation"]))
    try:
        return Capabilities(dimension=frozenset(table.get("dimension", [2, 3])), **sets,
                            periodic=bool(table.get("periodic", False)), gravity_ramp=bool(table.get("gravity_ramp", False)),
                            body_force=bool(table.get("body_force", False)),
                            moving_lid=bool(table.get("moving_lid", False)),
                            uneven_frame_times=bool(table.get("uneven_frame_times", True)))
    except TypeError as e:
        raise SolverError(f"{path}: [capabilities]: {e}") from None


def solver_class(path: Path) -> type:
    """A solver class for the description at ``path``."""
    path = Path(path).resolve()
    desc = _load_description(path)
    for program, hint in desc.get("needs", {}).items():
        if shutil.which(program) is None and not (Path(sys.executable).parent / program).is_file():
            raise SolverError(f"needs program {program!r}, not found ({hint})")

    class Described(ExternalSolver):
        pass

    Described.name = str(desc.get("name", path.stem))
    Described.capabilities = _capabilities(desc.get("capabilities", {}), path)
    Described.description = desc
    Described.description_path = path
    return Described


class ExternalSolver:
    """Runs a described program through the solver contract (see the module doc)."""

    name = "external"
    capabilities = Capabilities()
    options: dict = {}
    description: dict = {}
    description_path: Path | None = None

    def __init__(self, options: dict | None = None):
        self.env = {**os.environ, **{str(k): str(v) for k, v in self.description.get("env", {}).items()}}
        var = self.description.get("threads_env")
        self._stats = Stats(threads=int(self.env.get(var, os.cpu_count() or 1)) if var else 0)
        self.proc = None
        self.frames: list[Frame] = []

    def version(self) -> str:
        from ..identity import source_digest

        own = [self.description_path, "scenefile.py"]
        if self.description_path.parent == SHIPPED:  # its driver is sphbench's own code
            own += SHIPPED_SOURCE
        threads = f" threads={self._stats.threads}" if self._stats.threads else ""
        return f"{self.description.get('version', 'unversioned')}{threads}+desc.{source_digest(own)}"

    def start(self, scene: Scene) -> None:
        from .. import scenefile  # the scene files are sphbench's, not a solver's: imported when needed

        self.scene = scene
        self.work = Path(tempfile.mkdtemp(prefix=f"sphbench-{self.name}-"))
        self.outdir = self.work / "frames"
        self.outdir.mkdir()
        scene_json, initial = scenefile.write_scene(scene, self.work)
        d = self.description
        fill = {"scene": str(scene_json), "initial": str(initial), "outdir": str(self.outdir),
                "end_time": f"{scene.end_time:.17g}", "python": sys.executable}
        try:
            cmd = [part.format(**fill) for part in d["command"]]
        except (KeyError, IndexError, ValueError) as e:
            raise SolverError(f"{self.description_path}: command placeholder {e} is not one of "
                              "{scene}, {initial}, {outdir}, {end_time}, {python}") from None
        if shutil.which(cmd[0]) is None and not Path(cmd[0]).is_file():
            raise SolverError(f"solver {self.name!r}: program {cmd[0]!r} not found")
        self.stderr_path = self.work / "stderr.txt"
        self.deadline = time.monotonic() + float(d.get("timeout", 3600))
        self.tic = time.perf_counter()
        with open(self.stderr_path, "w") as stderr:  # the child keeps its own descriptor
            self.proc = subprocess.Popen(cmd, cwd=self.work, env=self.env, stdout=subprocess.DEVNULL, stderr=stderr)

    def _read_new(self) -> None:
        from .. import scenefile
        from ..vtk import FrameError

        target = self.outdir / self.description.get("frames", "series.pvd") if self.description.get(
            "frames", "series.pvd") else self.outdir
        if not target.exists():
            return
        try:  # the frames not read yet: a long run is not reread at every look
            frames = scenefile.frames(target, self.scene, renames=self.description.get("fields"), start=len(self.frames))
        except FrameError:
            return  # a frame being written, or none new: look again
        scales = self.description.get("scales", {})
        for f in frames:
            for field, factor in scales.items():
                setattr(f, field, getattr(f, field) * float(factor))
            units = scenefile.units_problem(f, self.scene)
            if units:  # before the watchdog sees the frame, which would call it a blow-up
                raise SolverError(f"solver {self.name!r}: {units}")
            self.frames.append(f)

    def _tail(self) -> str:
        try:
            lines = self.stderr_path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return f" (stderr: {' | '.join(lines[-3:])[:300]})" if lines else ""

    def advance(self, t: float, monitor=None) -> Frame:
        """The program's frame at time ``t``, waiting for it; ``monitor`` sees each new frame."""
        from .. import scenefile

        slack = scenefile.time_tolerance(self.scene)
        seen = len(self.frames)
        while True:
            self._read_new()
            for f in self.frames[seen:]:
                if monitor is not None and f.time < t - slack:
                    monitor(f)
            seen = len(self.frames)
            hit = next((f for f in self.frames if abs(f.time - t) <= slack), None)
            if hit is not None:
                break
            code = self.proc.poll()
            if code is not None:
                self._read_new()
                hit = next((f for f in self.frames if abs(f.time - t) <= slack), None)
                if hit is not None:
                    break
                why = f"exited with status {code}" if code else f"ended without a frame at t = {t:g} s"
                raise SolverError(f"solver {self.name!r} {why}{self._tail()}")
            if time.monotonic() > self.deadline:
                self.close()
                raise SolverError(f"solver {self.name!r} timed out after {self.description.get('timeout', 3600)} s"
                                  f"{self._tail()}")
            time.sleep(POLL)
        self._stats.stepping_s = time.perf_counter() - self.tic  # its steps are its own: not reported
        return hit

    def stats(self) -> Stats:
        return self._stats

    def keep(self, run_dir: Path) -> None:
        """The program's stderr beside the results (``solver-stderr.txt``)."""
        if getattr(self, "stderr_path", None) is not None and self.stderr_path.is_file():
            shutil.copyfile(self.stderr_path, Path(run_dir) / "solver-stderr.txt")

    def close(self) -> None:
        """Stop the program if it still runs (a blow-up, an interrupt, a failure)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
