"""Numba's on-disk cache, in a folder keyed by the source of every compiled module.

Numba invalidates a cached function when its own file changes, not when a compiled function
it calls from another module does: the reference solver's loops (physics.py) embed
neighbors.py's, kernels.py's and sdf.py's, and after an edit to neighbors.py a warm cache
ran the old machine code (it segfaulted). One folder per digest of all of them turns any
such edit into a clean recompile. ``NUMBA_CACHE_DIR``, when set, is left to the user.
The setting is process-wide: a plugin's own cached numba functions land in the same folder.
"""

from __future__ import annotations

import os
from pathlib import Path

from .identity import source_digest

COMPILED = ("kernels.py", "sdf.py", "scene.py", "solvers/reference/neighbors.py", "solvers/reference/physics.py")


def cache_dir(compiled=COMPILED) -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "sphbench" / "numba" / source_digest(compiled)


def configure() -> None:
    """Point numba at ``cache_dir()``; must run before the compiled modules are imported."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    from numba.core import config

    config.CACHE_DIR = str(cache_dir())
