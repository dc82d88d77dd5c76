"""Validation kinds: one module per case kind. Each module defines

- ``GEOMETRY_SCHEMA``: the keys of its ``[geometry]`` table (see ``sphbench.case``);
- ``METRICS``: metric name -> (units, one-line meaning); gates may name only these;
- ``check_case(case)``: cross-key checks, raising ``case.error(key, msg)``;
- ``build_scene(case) -> Scene``;
- ``Observer(case, scene)`` with ``observe(frame)`` and ``result() -> Evaluation``.

A kind with ``SIMULATES = False`` (``kernels``) instead has ``SCHEMA`` (its whole case
schema) and ``evaluate(case) -> Evaluation``, and runs no solver. A validation never knows
which solver ran.
"""

from __future__ import annotations

import importlib
from types import ModuleType

KINDS = ("hydrostatic", "dam_break", "dam_break_wall", "kernels", "poiseuille")


def get_kind(kind: str) -> ModuleType:
    if kind not in KINDS:
        raise KeyError(f"unknown kind {kind!r} (known: {', '.join(KINDS)})")
    return importlib.import_module(f"{__name__}.{kind}")
