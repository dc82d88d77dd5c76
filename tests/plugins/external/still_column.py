"""A solver that is a program of its own, as sphbench's external-solver tests run it:
``still_column.py SCENE_JSON OUTDIR [right|crash|blowup|hang]``. It reads the scene, keeps
the fluid at rest with the hydrostatic pressure, and writes a frame at every frame time
(``frame_{k}.vtu`` with field data ``time``, and ``series.pvd``)."""

import json
import sys
import time
from pathlib import Path

import meshio
import numpy as np

scene_path, outdir = Path(sys.argv[1]), Path(sys.argv[2])
mode = sys.argv[3] if len(sys.argv) > 3 else "right"
scene = json.loads(scene_path.read_text())
mesh = meshio.read(scene_path.parent / "initial.vtu")
pts = mesh.points[mesh.point_data["kind"] == 0]
H = pts[:, 1].max() + 0.5 * scene["spacing"]
rho0, g = scene["rho0"], -scene["gravity"][1]
cells = [("vertex", np.arange(len(pts)).reshape(-1, 1))]
rows = []
for k, t in enumerate(scene["frame_times"]):
    if mode == "crash" and k == 1:
        print("still_column: out of luck at the second frame", file=sys.stderr)
        sys.exit(3)
    if mode == "hang" and k == 1:
        time.sleep(3600)
    speed = 1e3 if mode == "blowup" and k >= 1 else 0.0
    data = {"velocity": np.tile([speed, 0.0, 0.0], (len(pts), 1)), "density": np.full(len(pts), rho0),
            "pressure": rho0 * g * (H - pts[:, 1])}
    name = f"frame_{k:04d}.vtu"
    meshio.Mesh(pts, cells, point_data=data, field_data={"time": np.array([t])}).write(outdir / f".{name}")
    (outdir / f".{name}").rename(outdir / name)
    rows.append(f'<DataSet timestep="{t!r}" file="{name}"/>')
    pvd = f'<VTKFile type="Collection"><Collection>{"".join(rows)}</Collection></VTKFile>'
    (outdir / ".series.pvd").write_text(pvd)
    (outdir / ".series.pvd").rename(outdir / "series.pvd")
    time.sleep(0.3 if mode == "blowup" else 0.01)
