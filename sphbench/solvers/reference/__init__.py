"""The built-in reference solver (weakly compressible SPH after Müller, Charypar & Gross 2003, compiled with numba)."""

from .solver import ReferenceSolver

__all__ = ["ReferenceSolver"]
