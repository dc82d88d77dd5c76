"""Run one case on one solver: build the scene, step to every output, observe, write results.

The solver is asked for the observation times the case fixes (outputs and samples) and
nothing else, so wall time and load never change what it computes. A solver whose
``advance(t, monitor)`` takes a monitor calls it between steps at points of its own
choosing that do not depend on wall time (the reference solver: every N steps, N from the
particle count); there, and at every observation, the progress bar moves, budgets are
checked, and a frame the ``watchdog`` or the ``KineticEnergyWatch`` rejects (or a solver
that raises ``SolverBlewUp``) ends the run as ``unstable: <reason> at t = <time>``.
SIGINT and SIGTERM end it as ``interrupted by SIG… at t = <time>``. Whatever ends a run,
``results.nc`` is written with what was observed.
"""

from __future__ import annotations

import inspect
import math
import signal
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from . import gates as gates_mod
from . import identity, results, solvers, store
from .case import Case, CaseError
from .kinds import get as get_kind
from .solvers import SolverBlewUp, SolverError
from .vtk import VtkSeries
from .watchdog import KineticEnergyWatch, velocity_scale, watchdog


@dataclass
class RunOutcome:
    case: Case
    solver: str
    status: str                 # "completed", "unstable: ...", "failed: ...", "incomplete: ..."
    evaluation: object | None
    gates: list
    cost: dict
    run_dir: Path
    results_path: Path
    reused: bool = False

    @property
    def completed(self) -> bool:
        return self.status == "completed"


class Interrupted(BaseException):
    """SIGINT or SIGTERM ended the work; ``outcome`` is the run it ended (results written)."""

    def __init__(self, signum: int, outcome: RunOutcome | None = None):
        super().__init__(signal.Signals(signum).name)
        self.signum, self.outcome = signum, outcome


_PENDING: list[int] = []  # signals received; the monitor acts on one that an exception missed


def handle_signals():
    """Make SIGTERM (a CI timeout, a scheduler) and SIGINT end a run as interrupted, results
    kept; returns the function that puts the previous handlers back. The exception a handler
    raises can land where Python swallows it (a weakref callback, a __del__), so the signal is
    also remembered and the next check of the run raises it (``_Monitor``). A SIGINT that the
    parent ignores (a shell's background job) stays ignored."""
    def handler(signum, frame):
        _PENDING.append(signum)
        raise KeyboardInterrupt if signum == signal.SIGINT else Interrupted(signum)

    _PENDING.clear()
    restore = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        try:
            if sig == signal.SIGINT and signal.getsignal(sig) is not signal.default_int_handler:
                continue
            restore.append((sig, signal.signal(sig, handler)))
        except ValueError:  # not the main thread: signals are not ours to handle
            return lambda: None
    return lambda: [signal.signal(sig, old) for sig, old in restore]


class _Progress:
    """A rich progress bar on a terminal; nothing otherwise."""

    def __init__(self, console: Console, enabled: bool, label: str, end: float):
        self.bar = None
        if enabled and console.is_terminal:
            self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                                TextColumn("t = {task.completed:.4g}/{task.total:.4g} s"),
                                TextColumn("{task.fields[steps]} steps"),
                                TextColumn("{task.fields[rate]} particle-steps/s"),
                                TimeElapsedColumn(), console=console, transient=True)
            self.task = self.bar.add_task(label, total=end, steps=0, rate="-")
            self.bar.start()

    def update(self, t: float, steps: int, rate: float) -> None:
        if self.bar:
            self.bar.update(self.task, completed=t, steps=steps, rate=f"{rate:.3g}")

    def close(self) -> None:
        if self.bar:
            self.bar.stop()


class _Budget(Exception):
    pass


def _guarded(solver_name: str, run_dir: Path, call, *args):
    """A solver's own exception (a plugin's bug) ends the run as ``failed``, not in a traceback:
    it becomes a SolverError naming the solver, and the traceback goes beside the results."""
    try:
        return call(*args)
    except (SolverError, _Budget):
        raise
    except Exception as e:
        signalled = _signal_behind(e)
        if signalled is not None:
            raise signalled from None
        path = run_dir / "solver-traceback.txt"
        path.write_text(traceback.format_exc())
        raise SolverError(f"solver {solver_name!r} raised {type(e).__name__}: {e} (traceback: {path})") from e


def _signal_behind(e: BaseException) -> BaseException | None:
    """The Ctrl-C or SIGTERM that surfaced as another exception: a signal arriving inside
    compiled code comes back as ``SystemError: ... returned a result with an exception set``."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, (KeyboardInterrupt, Interrupted)):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


class _Monitor:
    """Called with each frame the solver shows between steps, and at every observation:
    watchdog, resting-flow watch, budgets, progress. Raises to end the run."""

    def __init__(self, scene, solver, bar, max_wall, max_steps):
        self.scene, self.solver, self.bar = scene, solver, bar
        self.max_wall, self.max_steps = max_wall, max_steps
        self.at_rest = KineticEnergyWatch(scene)
        self.scale = velocity_scale(scene)
        self.wall0 = time.perf_counter()
        self.t = 0.0

    def __call__(self, frame) -> None:
        self.t = frame.time
        if _PENDING:  # a signal whose exception was swallowed on the way
            raise Interrupted(_PENDING[-1])
        reason = watchdog(frame, self.scene, self.scale) or self.at_rest(frame)
        if reason:
            raise SolverBlewUp(reason, frame.time)
        st = self.solver.stats()
        if self.max_wall is not None and time.perf_counter() - self.wall0 > self.max_wall:
            raise _Budget(f"wall time above {self.max_wall:g} s at t = {frame.time:.6g} s")
        if self.max_steps is not None and st.steps > self.max_steps:
            raise _Budget(f"more than {self.max_steps} steps at t = {frame.time:.6g} s")
        self.bar.update(frame.time, st.steps, frame.positions.shape[0] * st.steps / max(st.stepping_s, 1e-9))


def _takes_monitor(solver) -> bool:
    try:
        return "monitor" in inspect.signature(solver.advance).parameters
    except (TypeError, ValueError):
        return False


@contextmanager
def _signals_held():
    """Hold SIGINT and SIGTERM while something is recorded; they arrive right after."""
    held = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    except (AttributeError, OSError, ValueError):
        old = None
    try:
        yield
    finally:
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


def identify(case: Case, solver_name: str) -> tuple[object, dict]:
    """The solver instance for ``case`` and the run's identity (solver, identity, options,
    kind identity, run key); raises CaseError/SolverError before anything runs."""
    kind = get_kind(case.kind)
    if not getattr(kind, "SIMULATES", True):
        return None, _identity(case, kind, NO_SOLVER, "-", {})
    (solver, options), name = solvers.create(solver_name, case["solver"]), solver_name
    if solver_name.endswith(".toml"):  # a described program: stored under the name it declares
        name = solver.name
    return solver, _identity(case, kind, name, solver.version(), options)


def _identity(case: Case, kind, solver: str, solver_identity: str, options: dict) -> dict:
    kind_identity = getattr(kind, "IDENTITY", None) or identity.kind(kind.__file__)
    return {"solver": solver, "solver_identity": solver_identity, "solver_options": options,
            "kind_identity": kind_identity,
            "run_key": store.run_key(case.digest(), kind_identity, solver, solver_identity)}


def run_or_reuse(case: Case, solver_name: str = "reference", out: Path = Path("reports"), force: bool = False,
                 reuse=store.REUSABLE, **kwargs) -> RunOutcome:
    """A stored run with the same run key (and a status in ``reuse``), else a new run."""
    if not force:
        _, ident = identify(case, solver_name)
        found = store.find(out, case.name, ident["solver"], ident["run_key"], reuse)
        if found is not None:
            return RunOutcome(case, ident["solver"], found.status, None, [], {}, found.dir, found.results, reused=True)
    return run_case(case, solver_name, out, **kwargs)


def run_case(case: Case, solver_name: str = "reference", out: Path = Path("reports"),
             console: Console | None = None, progress: bool = True,
             max_wall: float | None = None, max_steps: int | None = None) -> RunOutcome:
    """Run ``case`` on ``solver_name``; raises CaseError/SolverError before anything starts,
    and ``Interrupted`` (after writing results) on SIGINT or SIGTERM.

    ``max_wall`` (s) and ``max_steps`` end a run as ``failed: budget ...`` instead of letting
    it run on.
    """
    console = console or Console()
    kind = get_kind(case.kind)
    solver, ident = identify(case, solver_name)
    if solver is None:
        return _evaluate_only(case, kind, out, ident)
    scene = kind.build_scene(case)
    missing = solver.capabilities.missing(scene.requirements())
    if missing:
        raise SolverError(f"solver {solver_name!r} cannot run case {case.name!r}: {'; '.join(missing)}")
    observer = kind.Observer(case, scene)
    run_dir = store.new_run(out, case.name, ident["solver"], ident["run_key"], {"tags": case.tags})
    series = VtkSeries(run_dir / "vtk")
    status = "completed"
    n = scene.n_particles
    frame = None
    interrupted = None
    results.load_backends()
    wall0 = time.perf_counter()
    bar = _Progress(console, progress, f"{case.name} / {ident['solver']}", scene.end_time)
    monitor = _Monitor(scene, solver, bar, max_wall, max_steps)
    advance_args = (monitor,) if _takes_monitor(solver) else ()
    try:
        _guarded(solver_name, run_dir, solver.start, scene)
        frame = _guarded(solver_name, run_dir, solver.advance, 0.0)
        with _signals_held():  # an observation is recorded whole or not at all
            observer.observe(frame)
            series.write(frame)
        times, is_output = scene.observation_times()
        for t_out, write in zip(times, is_output):
            frame = _guarded(solver_name, run_dir, solver.advance, float(t_out), *advance_args)
            monitor(frame)
            with _signals_held():
                observer.observe(frame)
                if write:
                    series.write(frame)
    except SolverBlewUp as e:
        status = f"unstable: {e}"
    except SolverError as e:
        status = f"failed: {e}"
    except _Budget as e:
        status = f"failed: budget: {e}"
    except (KeyboardInterrupt, Interrupted) as e:
        interrupted = e.signum if isinstance(e, Interrupted) else signal.SIGINT
        status = _interrupted_status(interrupted, monitor.t)
    except Exception as e:
        # a signal arriving inside compiled code outside the solver (the watchdog's distance
        # function loading from numba's cache) surfaces as a SystemError caused by it
        signalled = _signal_behind(e)
        if signalled is None:
            raise
        interrupted = signalled.signum if isinstance(signalled, Interrupted) else signal.SIGINT
        status = _interrupted_status(interrupted, monitor.t)
    finally:
        bar.close()
        if hasattr(solver, "close"):  # a solver that runs a process stops it, whatever ended the run
            solver.close()
        if hasattr(solver, "keep"):  # and may keep its own logs beside the results
            solver.keep(run_dir)
        with _signals_held():  # the collection is written whole, a second Ctrl-C waiting for it
            series.close()
    with _signals_held():
        outcome = _finish(case, solver, ident, status, observer, frame, n, scene, wall0, run_dir)
    if interrupted is not None:
        raise Interrupted(interrupted, outcome)
    return outcome


def _interrupted_status(signum: int, t: float) -> str:
    return f"interrupted by {signal.Signals(signum).name} at t = {t:.6g} s"


def _finish(case, solver, ident, status, observer, frame, n, scene, wall0, run_dir) -> RunOutcome:
    st = solver.stats()
    if frame is not None:
        n = frame.positions.shape[0]  # a solver may seed its own particles (splishsplash does)
    evaluation = observer.result() if observer.times else None
    gate_results = gates_mod.evaluate(case["gates"], evaluation.metrics if evaluation else {}, case.gate_overridden)
    wall = time.perf_counter() - wall0
    cost = {
        "wall_time_s": wall,
        "compile_s": st.compile_s,
        "stepping_s": st.stepping_s,
        "harness_s": wall - st.stepping_s - st.compile_s,  # observing, VTK frames, watchdog, progress
        "steps": int(st.steps),
        "n_particles": int(n),
        "spacing_m": scene.spacing,
        "particle_steps_per_s": n * st.steps / st.stepping_s if st.stepping_s > 0 and st.steps else math.nan,
        "simulated_s": float(observer.times[-1]) if observer.times else 0.0,
        "threads": int(st.threads),
        "dt_min": st.dt_min,
        "dt_max": st.dt_max,
        "dt_limiters": ", ".join(f"{k}={v}" for k, v in st.dt_limiter_counts.items()),
    }
    dt = solver.time_steps() if hasattr(solver, "time_steps") else np.empty(0)
    ds = results.dataset(case, ident, status, evaluation, gate_results, cost, dt)
    path = results.write_atomic(ds, run_dir / store.RESULTS)
    return RunOutcome(case, ident["solver"], status, evaluation, gate_results, cost, run_dir, path)


NO_SOLVER = "none"  # run folder of kinds that run no solver (kernels)


def _evaluate_only(case: Case, kind, out: Path, ident: dict) -> RunOutcome:
    """A kind that measures without simulating: evaluate, gate, write results.nc."""
    wall0 = time.perf_counter()
    run_dir = store.new_run(out, case.name, NO_SOLVER, ident["run_key"], {"tags": case.tags})
    evaluation = kind.evaluate(case)
    gate_results = gates_mod.evaluate(case["gates"], evaluation.metrics, case.gate_overridden)
    cost = {"wall_time_s": time.perf_counter() - wall0}
    ds = results.dataset(case, ident, "completed", evaluation, gate_results, cost, np.empty(0))
    with _signals_held():
        path = results.write_atomic(ds, run_dir / store.RESULTS)
    return RunOutcome(case, NO_SOLVER, "completed", evaluation, gate_results, cost, run_dir, path)


def evaluate_frames(case: Case, path: Path, out: Path = Path("reports"), solver_name: str = "external",
                    dt: float | None = None, renames: dict | None = None) -> RunOutcome:
    """Validate frames written by any program (``sphbench evaluate``) as a run is validated:
    every frame up to the end, in time order, is checked by the watchdog, and the case's
    observer sees the frames at the frame times (t = 0 and the observation times, within
    ``scenefile.TIME_TOLERANCE``); results.nc, gate verdicts and status are written as for a
    run. Frames that cannot be used (or whose density is in other units) end it as
    ``failed: …``, frames the watchdog rejects as ``unstable: …``, a series without a frame
    at some frame time (one that stops short of the end) as ``incomplete: …``."""
    from . import scenefile
    from .vtk import FrameError

    kind = get_kind(case.kind)
    if not getattr(kind, "SIMULATES", True):
        raise CaseError(f"case {case.name!r} runs no solver: there are no frames to evaluate")
    wall0 = time.perf_counter()
    scene = kind.build_scene(case)
    status, observer, frames = "completed", kind.Observer(case, scene), []
    at_rest, scale = KineticEnergyWatch(scene), velocity_scale(scene)
    try:
        frames = scenefile.frames(path, scene, dt, renames)
        used, missing, tol = scenefile.match_times(frames, scene)
        for f, observed in zip(frames, used):  # the verdicts of a run: a blown-up frame is unstable, not observed
            if f.time > scene.end_time + tol:
                break
            units = scenefile.units_problem(f, scene)
            if units:  # before the watchdog, which would call it a blow-up
                raise FrameError(units)
            reason = watchdog(f, scene, scale) or at_rest(f)
            if reason:
                status = f"unstable: {reason} at t = {f.time:.6g} s"
                break
            if observed:
                observer.observe(f)
        if status == "completed" and missing.size:
            status = f"incomplete: {scenefile.missing_note(missing, frames, scene, tol)}"
    except FrameError as e:
        status = f"failed: {e}"
    solver_identity = f"frames {scenefile.frames_digest(path)}" if Path(path).exists() else "frames -"
    ident = _identity(case, kind, solver_name, solver_identity, {})
    run_dir = store.new_run(out, case.name, solver_name, ident["run_key"], {"tags": case.tags, "frames": str(path)})
    evaluation = observer.result() if observer.times else None
    gate_results = gates_mod.evaluate(case["gates"], evaluation.metrics if evaluation else {}, case.gate_overridden)
    cost = {"wall_time_s": time.perf_counter() - wall0, "n_particles": scene.n_particles, "spacing_m": scene.spacing,
            "frames": len(frames), "simulated_s": float(observer.times[-1]) if observer.times else 0.0}
    ds = results.dataset(case, ident, status, evaluation, gate_results, cost, np.empty(0))
    with _signals_held():
        path_nc = results.write_atomic(ds, run_dir / store.RESULTS)
    return RunOutcome(case, solver_name, status, evaluation, gate_results, cost, run_dir, path_nc)
