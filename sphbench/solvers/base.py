"""The solver contract (docs/solvers.md, "The contract").

A solver receives a solver-neutral Scene, integrates it, and hands back Frames in SI units.
It never computes errors or plots; validations never know which solver ran.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Protocol, runtime_checkable

from ..frame import Frame  # vocabulary (sphbench.frame), part of the contract plugins import from here
from ..scene import RENAMED, Scene

__all__ = ["Capabilities", "Frame", "Option", "Solver", "SolverBlewUp", "SolverError", "Stats", "resolve_options"]


class SolverError(RuntimeError):
    """A solver cannot run a scene (refused, bad option, or failed); message is one line."""


class SolverBlewUp(SolverError):
    """The state became unusable (non-finite, ...) at simulated ``time``: an unstable verdict."""

    def __init__(self, reason: str, time: float):
        super().__init__(f"{reason} at t = {time:.6g} s")
        self.reason, self.time = reason, time


@dataclass(frozen=True)
class Capabilities:
    """What a solver can model; each field lists the accepted values of a scene requirement."""

    dimension: frozenset = frozenset({2, 3})
    eos: frozenset = frozenset()
    boundary: frozenset = frozenset()
    viscosity: frozenset = frozenset()
    pressure_gradient: frozenset = frozenset()
    density: frozenset = frozenset({"summation"})
    kernels: frozenset | None = None  # None: any (the solver takes the scene's, or uses its own)
    periodic: bool = False
    gravity_ramp: bool = False
    body_force: bool = False
    shifting: frozenset = frozenset()
    moving_lid: bool = False
    uneven_frame_times: bool = True  # frames at any times; a program exporting at a fixed rate declares false

    def missing(self, requirements: dict[str, object]) -> list[str]:
        """Sentences naming each requirement this solver cannot meet (empty: it can run)."""
        out = []
        for key, value in requirements.items():
            have = getattr(self, key, None)
            if key == "kernels" and have is None:
                continue
            if isinstance(have, bool):
                if value and not have:
                    out.append(f"{key.replace('_', ' ')} is not supported")
            elif have is None or value not in have:
                offered = ", ".join(sorted(map(str, have))) if have else "none"
                old = [o for o, new in RENAMED.get(key, {}).items() if new == value and o in (have or ())]
                hint = f"; {old[0]!r} is now {value!r}: rename it in the solver's capabilities" if old else ""
                out.append(f"{key.replace('_', ' ')} {value!r} is not supported (supported: {offered}){hint}")
        return out

    def describe(self) -> str:
        parts = [f"{'/'.join(map(str, sorted(self.dimension)))}D"]
        for key in ("eos", "boundary", "viscosity", "pressure_gradient", "density", "shifting", "kernels"):
            vals = getattr(self, key)
            if vals:
                parts.append(f"{key.replace('_', ' ')}: {', '.join(sorted(vals))}")
        flags = [k.replace("_", " ") for k in ("periodic", "gravity_ramp", "body_force", "moving_lid")
                 if getattr(self, k)]
        if flags:
            parts.append(", ".join(flags))
        if not self.uneven_frame_times:
            parts.append("frames at a fixed rate only")
        return "; ".join(parts)


@dataclass(frozen=True)
class Option:
    """One option a solver takes (a key of the case's ``[solver]`` table): its type
    (``float``, ``int``, ``str`` or ``bool``), default (None: unset), one-line doc, and
    optionally the allowed values or a minimum."""

    type: type
    default: object = None
    doc: str = ""
    choices: tuple = ()
    minimum: float | None = None

    def check(self, value):
        """The value, normalised (an int where a float is asked for becomes a float), or
        ValueError with the reason."""
        ok = isinstance(value, self.type) and not (self.type is not bool and isinstance(value, bool))
        if self.type is float and isinstance(value, int) and not isinstance(value, bool):
            value, ok = float(value), True
        if not ok:
            raise ValueError(f"expected {self.type.__name__}, got {type(value).__name__} {value!r}")
        if self.choices and value not in self.choices:
            raise ValueError(f"expected one of {', '.join(map(repr, self.choices))}, got {value!r}")
        if self.minimum is not None and not value >= self.minimum:
            raise ValueError(f"must be >= {self.minimum:g}, got {value!r}")
        return value

    def describe(self) -> str:
        allowed = f" ({' | '.join(map(str, self.choices))})" if self.choices else ""
        return f"{self.type.__name__}{allowed}"


def resolve_options(solver: str, declared: dict[str, Option], given: dict) -> dict:
    """``given`` checked against ``declared``, defaults filled in; SolverError (one line)
    for an unknown or ill-typed option."""
    for key in given:
        if key not in declared:
            known = ", ".join(sorted(declared)) or "none"
            raise SolverError(f"solver {solver!r} has no option {key!r} (its options: {known}; "
                              f"see sphbench list options {solver})")
    out = {}
    for key, opt in declared.items():
        if given.get(key) is None:  # unset (TOML has no null: None only comes from resolved options)
            out[key] = opt.default
            continue
        try:
            out[key] = opt.check(given[key])
        except ValueError as e:
            raise SolverError(f"solver {solver!r} option {key!r}: {e}") from None
    return out


@dataclass
class Stats:
    """Cost of a run so far."""

    steps: int = 0
    dt_min: float = float("nan")
    dt_max: float = float("nan")
    compile_s: float = 0.0       # one-off JIT/cache-load time, excluded from stepping
    stepping_s: float = 0.0      # wall time inside advance()
    threads: int = 1
    dt_limiter_counts: dict[str, int] = field(default_factory=dict)


@runtime_checkable
class Solver(Protocol):
    name: ClassVar[str]
    capabilities: ClassVar[Capabilities]
    options: ClassVar[dict[str, Option]]  # what [solver] may hold; the constructor gets them resolved

    def __init__(self, options: dict | None = None) -> None: ...
    def version(self) -> str: ...
    def start(self, scene: Scene) -> None: ...
    def advance(self, t: float) -> Frame: ...
    def stats(self) -> Stats: ...
    # optional: ``time_steps() -> np.ndarray``, every step's dt, stored in results.nc
