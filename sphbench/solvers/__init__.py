"""Solver registry: built-ins by name, plugins from the ``sphbench.solvers`` entry-point group,
and ``pkg.module:Class`` for development. A plugin that fails to load is listed with its
error, never dropped silently.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from importlib.metadata import entry_points

from .base import Capabilities, Frame, Solver, SolverBlewUp, SolverError, Stats

BUILTINS = {"reference": "sphbench.solvers.reference:ReferenceSolver"}
GROUP = "sphbench.solvers"

__all__ = ["Capabilities", "Frame", "Solver", "SolverBlewUp", "SolverError", "Stats", "SolverEntry", "available", "get"]


@dataclass
class SolverEntry:
    name: str
    target: str
    cls: type | None = None
    error: str | None = None  # why it cannot be loaded


def _load(target: str) -> type:
    module, _, attr = target.partition(":")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    for need in ("name", "capabilities", "start", "advance", "stats", "version"):
        if not hasattr(obj, need):
            raise TypeError(f"{target} does not implement the solver contract (no {need!r})")
    return obj


def _entry(name: str, target: str, hint: str | None = None) -> SolverEntry:
    try:
        return SolverEntry(name, target, cls=_load(target))
    except Exception as e:  # a broken plugin must be reported, whatever it raised
        msg = f"{type(e).__name__}: {e}".splitlines()[0]
        return SolverEntry(name, target, error=f"{msg}{'; ' + hint if hint else ''}")


def available() -> list[SolverEntry]:
    """Every known solver, loadable or not."""
    found = {n: _entry(n, t) for n, t in BUILTINS.items()}
    for ep in entry_points(group=GROUP):
        if ep.name not in found:
            found[ep.name] = _entry(ep.name, ep.value, hint=_install_hint(ep))
    return list(found.values())


def _install_hint(ep) -> str | None:
    dist = getattr(ep, "dist", None)
    extras = getattr(ep, "extras", None)
    if dist is not None and dist.name == "sphbench":
        return f"install it with: pip install -e '.[{ep.name}]'"
    return None if not extras else f"install the extra {extras}"


def get(name: str) -> type:
    """The solver class for ``name`` (registry name or ``pkg.module:Class``)."""
    if ":" in name:
        entry = _entry(name, name)
    else:
        entries = {e.name: e for e in available()}
        if name not in entries:
            raise SolverError(f"unknown solver {name!r} (known: {', '.join(sorted(entries))})")
        entry = entries[name]
    if entry.error:
        raise SolverError(f"solver {name!r} cannot be loaded: {entry.error}")
    return entry.cls
