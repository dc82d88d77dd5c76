"""VTK files: the frames a run writes (one .vtu per frame with point data ``velocity`` with 3
components, ``density``, ``pressure``, and a ``series.pvd`` collection, each written
atomically, so ParaView opens them), and the one reader of frames written by anyone
(``read_series``, used by ``sphbench evaluate``)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np

from .store import atomic_path


def _atomic(path: Path, write) -> None:
    with atomic_path(path) as tmp:
        write(str(tmp))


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
        fields = {"velocity": _pad3(frame.velocities), "density": frame.density, "pressure": frame.pressure}
        _atomic(self.dir / name, lambda tmp: write_points_vtu(tmp, _pad3(frame.positions), fields, frame.time))
        self.entries.append((frame.time, name))
        write_pvd(self.dir / "series.pvd", self.entries)
        return self.dir / name


_VTK_VERTEX = 1


def write_points_vtu(path, points: np.ndarray, fields: dict[str, np.ndarray], time: float | None = None) -> None:
    """A VTK XML UnstructuredGrid of vertices (``points``, shape (n, 3)) with point data, its
    arrays appended raw (no base64, no compression): a frame is one header and one write of
    its bytes, about 7 times faster than meshio's writer (0.8 against 5.3 ms at 1800 points),
    and as small as the data. ``time`` goes into field data ``TimeValue`` (ParaView's name),
    so a folder of frames keeps its times without the .pvd."""
    n = points.shape[0]
    arrays = [("Points", None, np.ascontiguousarray(points, "<f8"))]
    cells = [("connectivity", np.arange(n, dtype="<i8")), ("offsets", np.arange(1, n + 1, dtype="<i8")),
             ("types", np.full(n, _VTK_VERTEX, dtype="u1"))]
    arrays += [("Cells", name, a) for name, a in cells]
    arrays += [("PointData", name, np.ascontiguousarray(a, "<f8")) for name, a in fields.items()]
    xml, offset = {"Points": [], "Cells": [], "PointData": []}, 0
    for group, name, a in arrays:
        vtk_type = {"f8": "Float64", "i8": "Int64", "u1": "UInt8"}[a.dtype.str[1:]]
        comps = f' NumberOfComponents="{a.shape[1]}"' if a.ndim == 2 else ""
        label = f' Name="{name}"' if name else ""
        xml[group].append(f'<DataArray type="{vtk_type}"{label}{comps} format="appended" offset="{offset}"/>')
        offset += 8 + a.nbytes
    field = ("" if time is None else '<FieldData><DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" '
             f'format="ascii">{float(time)!r}</DataArray></FieldData>\n')
    head = ('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
            f'header_type="UInt64">\n<UnstructuredGrid>\n{field}<Piece NumberOfPoints="{n}" NumberOfCells="{n}">\n'
            f'<Points>{"".join(xml["Points"])}</Points>\n<Cells>{"".join(xml["Cells"])}</Cells>\n'
            f'<PointData>{"".join(xml["PointData"])}</PointData>\n</Piece>\n</UnstructuredGrid>\n'
            '<AppendedData encoding="raw">\n_')
    with open(path, "wb") as f:
        f.write(head.encode())
        for _, _, a in arrays:
            f.write(np.uint64(a.nbytes).astype("<u8").tobytes())
            f.write(a.tobytes())
        f.write(b"\n</AppendedData>\n</VTKFile>\n")


def write_pvd(path: Path, entries) -> None:
    """A ParaView collection of (time, file relative to ``path``'s folder), written atomically."""
    rows = "\n".join(f'    <DataSet timestep="{t:.9g}" part="0" file={quoteattr(str(f))}/>' for t, f in entries)
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
            f"{rows}\n  </Collection>\n</VTKFile>\n")
    _atomic(Path(path), lambda tmp: Path(tmp).write_text(text))


class FrameError(ValueError):
    """Frames that cannot be read or used; the message is one line."""


SUFFIXES = (".vtu", ".vtp", ".vtk")


def _pvd_entries(path: Path) -> list[tuple[float, Path]]:
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        raise FrameError(f"{path}: not a readable .pvd collection ({e})") from None
    out = []
    for ds in root.iter("DataSet"):
        try:
            out.append((float(ds.get("timestep")), path.parent / ds.get("file")))
        except (TypeError, ValueError):
            raise FrameError(f"{path}: a DataSet without a numeric timestep and a file") from None
    return out


def _time_of(mesh, path: Path, dt: float | None) -> float:
    for key in ("time", "TimeValue", "TIME"):
        if key in mesh.field_data:
            return float(np.ravel(mesh.field_data[key])[0])
    number = re.findall(r"\d+", path.stem)
    if dt is not None and number:
        return int(number[-1]) * dt
    raise FrameError(f"{path}: no time (no .pvd, no field data 'time' or 'TimeValue'); give --dt to take it "
                     "from the number in the file name")


def read_series(path: Path, dt: float | None = None, renames: dict[str, str] | None = None, start: int = 0):
    """(time, mesh, fields) of every frame, in time order. ``path`` is a .pvd or a folder of
    .vtu / .vtp / legacy .vtk files; ``renames`` maps our names (velocity, density,
    pressure, kind) to the file's; ``start`` skips the series' first entries (already read)."""
    path = Path(path)
    if path.is_file() and path.suffix == ".pvd":
        entries = _pvd_entries(path)
    elif path.is_dir():
        files = sorted(f for f in path.iterdir() if f.suffix in SUFFIXES)
        entries = [(None, f) for f in files]
    else:
        raise FrameError(f"{path}: expected a .pvd file or a folder of .vtu / .vtp / .vtk files")
    if not entries:
        raise FrameError(f"{path}: no frames")
    entries = entries[start:]
    names = {"velocity": "velocity", "density": "density", "pressure": "pressure", "kind": "kind", **(renames or {})}
    frames = []
    for t, f in entries:
        try:
            mesh = meshio.read(f)
        except Exception as e:  # meshio raises many kinds for a broken file
            raise FrameError(f"{f}: unreadable ({type(e).__name__}: {e})".splitlines()[0]) from None
        fields = {ours: np.asarray(mesh.point_data[theirs]) for ours, theirs in names.items()
                  if theirs in mesh.point_data}
        for need in ("velocity", "density", "pressure"):
            if need not in fields:
                raise FrameError(f"{f}: no point data {names[need]!r} (fields: {', '.join(mesh.point_data) or 'none'}; "
                                 f"rename with --field {need}=NAME)")
        frames.append((t if t is not None else _time_of(mesh, f, dt), mesh, fields))
    return sorted(frames, key=lambda x: x[0])
