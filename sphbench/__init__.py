"""sphbench: validation and benchmark suite for SPH fluid solvers."""

from .compiled_cache import configure as _configure_numba_cache

__version__ = "0.1.0"

_configure_numba_cache()
