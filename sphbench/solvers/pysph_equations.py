"""Equations sphbench adds to PySPH schemes (imported only in the PySPH worker process).

PySPH translates an equation's methods from their source text, so they live at module level.
"""

from pysph.sph.equation import Equation


class RampedGravity(Equation):
    """Gravity switched on over ``ramp`` s with the sine ramp of Adami, Hu & Adams (2012)."""

    def __init__(self, dest, sources, gx=0.0, gy=0.0, gz=0.0, ramp=0.0):
        self.gx, self.gy, self.gz, self.ramp = gx, gy, gz, ramp
        super().__init__(dest, sources)

    def post_loop(self, d_idx, d_au, d_av, d_aw, t):
        f = 1.0
        if t < self.ramp:
            f = 0.5 * (sin((-0.5 + t / self.ramp) * M_PI) + 1.0)  # noqa: F821 (names of PySPH's generated code)
        d_au[d_idx] += f * self.gx
        d_av[d_idx] += f * self.gy
        d_aw[d_idx] += f * self.gz
