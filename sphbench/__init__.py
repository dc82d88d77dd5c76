"""sphbench: validation and benchmark suite for SPH fluid solvers."""

__version__ = "0.1.0"
