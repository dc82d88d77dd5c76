"""3D particle snapshots rendered off-screen with pyvista (VTK), for the report.

Whether this machine can render off-screen is found out once per process in a child
process (a VTK without a usable OpenGL can abort the process that tries); without it the
report shows the x-y projection and says why.
"""

from __future__ import annotations

import base64
import io
import subprocess
import sys
from functools import lru_cache

import numpy as np

_QUIET = "from vtkmodules.vtkCommonCore import vtkLogger; vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)"
_PROBE = (f"{_QUIET}; import numpy as np, pyvista as pv; p = pv.Plotter(off_screen=True, window_size=(64, 48)); "
          "p.add_points(np.random.rand(10, 3)); img = p.screenshot(return_img=True); "
          "assert img.shape[0] == 48 and img.std() > 0; print('ok')")


@lru_cache(maxsize=None)
def unavailable() -> str | None:
    """Why 3D pictures cannot be rendered here, or None when they can."""
    try:
        import pyvista  # noqa: F401
    except ImportError:
        return "pyvista is not installed"
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError) as e:
        return f"the off-screen rendering check did not run ({e})"
    if out.returncode != 0 or "ok" not in out.stdout:
        last = (out.stderr.strip().splitlines() or ["no usable OpenGL"])[-1]
        return f"no usable off-screen OpenGL ({last[:120]})"
    return None


def snapshot_3d(points: np.ndarray, pressure: np.ndarray, t: float) -> str:
    """A PNG of the particles seen from above a corner, coloured by pressure, as a figure."""
    import matplotlib.pyplot as plt
    import pyvista as pv
    from vtkmodules.vtkCommonCore import vtkLogger

    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)  # VTK tries an X display first and logs that it has none
    plotter = pv.Plotter(off_screen=True, window_size=(640, 460))
    try:
        cloud = pv.PolyData(np.asarray(points, float))
        cloud["pressure (Pa)"] = np.asarray(pressure, float)
        plotter.add_points(cloud, scalars="pressure (Pa)", cmap="viridis", point_size=4,
                           scalar_bar_args={"title": "pressure (Pa)", "vertical": False, "fmt": "%.3g",
                                            "position_x": 0.2, "width": 0.6})
        plotter.add_text(f"particles at t = {t:.4g} s", font_size=10)
        plotter.view_vector((1.0, 0.9, 1.6), viewup=(0.0, 1.0, 0.0))  # y is vertical in every scene
        image = plotter.screenshot(return_img=True)
    finally:
        plotter.close()
    buf = io.BytesIO()
    plt.imsave(buf, image, format="png")
    return ('<figure class="fig"><img alt="3D particle snapshot" src="data:image/png;base64,'
            + base64.b64encode(buf.getvalue()).decode() + '"></figure>')
