"""The built-in reference solver (seed note WCSPH, compiled with numba)."""

from .solver import ReferenceSolver

__all__ = ["ReferenceSolver"]
