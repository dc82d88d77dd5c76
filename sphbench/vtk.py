"""VTK output ParaView opens: one .vtu per frame (point data ``velocity`` with 3 components,
``density``, ``pressure``) and a ``series.pvd`` collection, each written atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np


def _atomic(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _pad3(a: np.ndarray) -> np.ndarray:
    return a if a.shape[1] == 3 else np.hstack([a, np.zeros((a.shape[0], 3 - a.shape[1]))])


class VtkSeries:
    """Frames of one run in ``directory``; the .pvd is rewritten after every frame, so an
    interrupted run still leaves a readable series."""

    def __init__(self, directory: Path):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.entries: list[tuple[float, str]] = []

    def write(self, frame) -> Path:
        name = f"frame_{len(self.entries):04d}.vtu"
        n = frame.positions.shape[0]
        mesh = meshio.Mesh(
            _pad3(frame.positions), [("vertex", np.arange(n).reshape(-1, 1))],
            point_data={"velocity": _pad3(frame.velocities), "density": frame.density,
                        "pressure": frame.pressure},
        )
        _atomic(self.dir / name, lambda tmp: mesh.write(tmp, file_format="vtu"))
        self.entries.append((frame.time, name))
        self._write_pvd()
        return self.dir / name

    def _write_pvd(self) -> None:
        rows = "\n".join(f'    <DataSet timestep="{t:.9g}" part="0" file={quoteattr(f)}/>' for t, f in self.entries)
        text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                f"{rows}\n  </Collection>\n</VTKFile>\n")
        _atomic(self.dir / "series.pvd", lambda tmp: Path(tmp).write_text(text))
