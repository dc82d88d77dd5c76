"""Registry of validation kinds: the built-in ones and plugins, all found through the
entry-point group ``sphbench.kinds`` (``name = "package.module"``, the module being the kind).

A kind module defines ``GEOMETRY_SCHEMA`` (its ``[geometry]`` keys), ``METRICS`` (name ->
(units, meaning); gates may name only these), ``check_case(case)``, ``build_scene(case)``
and ``Observer(case, scene)`` with ``observe(frame)`` and ``result() -> Evaluation``. A kind
with ``SIMULATES = False`` instead has ``SCHEMA`` (its whole case schema) and
``evaluate(case)``. Optional: ``CASES_DIR`` (a folder of case files it ships),
``IDENTITY`` (a version string that changes when its code or data do; default: a digest of
its module and of sphbench's shared modules), ``summary_tables(evaluation)``.

Kinds are imported when first asked for; one that fails to import is reported with its
error (``available``) and loses only itself.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from types import ModuleType

GROUP = "sphbench.kinds"  # sphbench's own pyproject registers the built-in kinds here too

_loaded: dict[str, ModuleType] = {}


class KindError(KeyError):
    """Unknown kind, or a kind plugin that cannot be loaded; ``str()`` is one line."""

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass
class KindEntry:
    name: str
    target: str
    module: ModuleType | None = None
    error: str | None = None


def _targets() -> dict[str, str]:
    found: dict[str, str] = {}
    for ep in entry_points(group=GROUP):
        found.setdefault(ep.name, ep.value)
    return found


def names() -> list[str]:
    return sorted(_targets())


def get(name: str) -> ModuleType:
    """The kind module ``name``, imported on first use."""
    if name in _loaded:
        return _loaded[name]
    targets = _targets()
    if name not in targets:
        raise KindError(f"unknown kind {name!r} (known: {', '.join(sorted(targets))})")
    entry = _entry(name, targets[name])
    if entry.error:
        raise KindError(f"kind {name!r} cannot be loaded: {entry.error}")
    return entry.module


def _entry(name: str, target: str) -> KindEntry:
    try:
        module = importlib.import_module(target.partition(":")[0])
        for need in ("METRICS", "check_case"):
            if not hasattr(module, need):
                raise TypeError(f"{target} is not a validation kind (no {need})")
    except Exception as e:  # a broken plugin is reported, whatever it raised
        return KindEntry(name, target, error=f"{type(e).__name__}: {e}".splitlines()[0])
    _loaded[name] = module
    return KindEntry(name, target, module)


def available() -> list[KindEntry]:
    """Every registered kind, loaded or with the error that stopped it."""
    return [_entry(n, t) if n not in _loaded else KindEntry(n, t, _loaded[n]) for n, t in sorted(_targets().items())]


def case_folders() -> list[Path]:
    """The case folders that loadable kinds ship (``CASES_DIR``)."""
    return [Path(e.module.CASES_DIR) for e in available() if e.module is not None and hasattr(e.module, "CASES_DIR")]
