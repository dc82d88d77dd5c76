"""VTK files: the frames a run writes (one .vtu per frame with point data ``velocity`` with 3
components, ``density``, ``pressure``, and a ``series.pvd`` collection, each written
atomically, so ParaView opens them), and the one reader of frames written by anyone
(``read_series``, used by ``sphbench evaluate``)."""

from __future__ import annotations

import functools
import re
import xml.etree.ElementTree as ET
from contextlib import contextmanager
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .store import atomic_path


def _atomic(path: Path, write) -> None:
    with atomic_path(path) as tmp:
        write(str(tmp))


def _pad3(a: np.ndarray) -> np.ndarray:
    return a if a.shape[1] == 3 else np.hstack([a, np.zeros((a.shape[0], 3 - a.shape[1]))])


class VtkSeries:
    """Frames of one run in ``directory``, each written whole under a new name and carrying its
    time; ``close`` writes the ``series.pvd`` that names them, once. Rewriting the collection
    after every frame replaced an existing file each time, which ext4 flushes before the rename
    (0.2 ms a frame, a fifth of a 10-across run's harness); the runner closes the series however
    a run ends, interrupted included, and a process killed outright leaves frames that read as
    a folder (``series_files``)."""

    def __init__(self, directory: Path):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.entries: list[tuple[float, str]] = []

    def write(self, frame) -> Path:
        name = f"frame_{len(self.entries):04d}.vtu"
        fields = {"velocity": _pad3(frame.velocities), "density": frame.density, "pressure": frame.pressure}
        _atomic(self.dir / name, lambda tmp: write_points_vtu(tmp, _pad3(frame.positions), fields, frame.time))
        self.entries.append((frame.time, name))
        return self.dir / name

    def close(self) -> None:
        write_pvd(self.dir / "series.pvd", self.entries)


_VTK_VERTEX = 1


@functools.lru_cache(maxsize=4)
def _vertex_cells(n: int) -> tuple:
    """One vertex cell per point, the same for every frame of a series."""
    return (("connectivity", np.arange(n, dtype="<i8")), ("offsets", np.arange(1, n + 1, dtype="<i8")),
            ("types", np.full(n, _VTK_VERTEX, dtype="u1")))


def write_points_vtu(path, points: np.ndarray, fields: dict[str, np.ndarray], time: float | None = None) -> None:
    """A VTK XML UnstructuredGrid of vertices (``points``, shape (n, 3)) with point data, its
    arrays appended raw (no base64, no compression): a frame is one header and one write of
    its bytes, about 7 times faster than meshio's writer (0.8 against 5.3 ms at 1800 points),
    and as small as the data. ``time`` goes into field data ``TimeValue`` (ParaView's name),
    so a folder of frames keeps its times without the .pvd."""
    n = points.shape[0]
    arrays = [("Points", None, np.ascontiguousarray(points, "<f8"))]
    arrays += [("Cells", name, a) for name, a in _vertex_cells(n)]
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
    blocks = [head.encode()]
    for _, _, a in arrays:
        blocks += [np.uint64(a.nbytes).astype("<u8").tobytes(), a.tobytes()]
    blocks.append(b"\n</AppendedData>\n</VTKFile>\n")
    with open(path, "wb") as f:
        f.write(b"".join(blocks))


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
    times = [t for t, _ in out]
    if len(set(times)) < len(times):  # ParaView's parts: one time split over several files
        t = next(t for t in times if times.count(t) > 1)
        raise FrameError(f"{path}: several DataSets at timestep {t:g} (parts?); sphbench reads one file per time")
    return out


def series_files(path: Path) -> list[tuple[float | None, Path]]:
    """(time from the .pvd or None, file) of every frame of the series at ``path``: the files a
    .pvd names, or every .vtu / .vtp / .vtk file of a folder in name order."""
    path = Path(path)
    if path.is_file() and path.suffix == ".pvd":
        entries = _pvd_entries(path)
    elif path.is_dir():
        entries = [(None, f) for f in sorted(path.iterdir()) if f.suffix in SUFFIXES and f.is_file()]
    else:
        raise FrameError(f"{path}: expected a .pvd file or a folder of .vtu / .vtp / .vtk files")
    if not entries:
        raise FrameError(f"{path}: no frames")
    return entries


@contextmanager
def _vtk_messages():
    """VTK's errors and warnings into a string (yielded) instead of the terminal."""
    from vtkmodules.vtkCommonCore import vtkLogger, vtkOutputWindow, vtkStringOutputWindow

    window, log = vtkOutputWindow.GetInstance(), vtkStringOutputWindow()
    verbosity = vtkLogger.GetCurrentVerbosityCutoff()
    vtkOutputWindow.SetInstance(log)
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    try:
        yield log
    finally:
        vtkOutputWindow.SetInstance(window)
        vtkLogger.SetStderrVerbosity(verbosity)


_VTK_MESSAGE = re.compile(r"(ERROR|Warning|Generic Warning): In [^\n]*\n\s*(?:vtk\w+ \(0x[0-9a-fA-F]+\): )?([^\n]+)")


def _vtk_error(text: str) -> str | None:
    """VTK's first error, without its 'ERROR: In file, line' header and object address. A
    legacy reader reports a short binary section only as a warning ('Error reading binary
    data!'), so a warning that says error counts."""
    for header, message in _VTK_MESSAGE.findall(text):
        if header == "ERROR" or "error" in message.lower():
            return message.strip()
    return None


def read_points(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Points (n, 3), point data and field data of one .vtu, .vtp or legacy .vtk file (POLYDATA
    or UNSTRUCTURED_GRID, ASCII or binary), read by VTK's own readers: meshio reads neither
    .vtp nor legacy POLYDATA, and ends the process (SystemExit) on what it cannot read."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonDataModel import vtkPointSet
    from vtkmodules.vtkIOLegacy import vtkDataSetReader
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLUnstructuredGridReader

    path = Path(path)
    if path.suffix not in SUFFIXES:
        raise FrameError(f"{path}: not a .vtu, .vtp or .vtk file")
    if not path.is_file():
        raise FrameError(f"{path}: no such file")
    with _vtk_messages() as log:
        if path.suffix == ".vtk":
            reader = vtkDataSetReader()
            for read_all in ("Scalars", "Vectors", "Normals", "Tensors", "ColorScalars", "TCoords", "Fields"):
                getattr(reader, f"ReadAll{read_all}On")()  # else only the first array of each kind is read
        else:
            reader = vtkXMLUnstructuredGridReader() if path.suffix == ".vtu" else vtkXMLPolyDataReader()
        reader.SetFileName(str(path))
        reader.Update()
        data, error = reader.GetOutput(), _vtk_error(log.GetOutput())
    if error or data is None:
        raise FrameError(f"{path}: unreadable ({error or 'VTK read no data'})")
    if not isinstance(data, vtkPointSet):
        raise FrameError(f"{path}: a {data.GetClassName()[3:]} has no particles (expected POLYDATA or "
                         "UNSTRUCTURED_GRID points)")

    def arrays(group) -> dict[str, np.ndarray]:
        named = (group.GetAbstractArray(i) for i in range(group.GetNumberOfArrays()))
        return {a.GetName(): np.array(vtk_to_numpy(a)) for a in named if a is not None and a.GetName()
                and a.IsNumeric()}

    points = np.array(vtk_to_numpy(data.GetPoints().GetData()), float) if data.GetPoints() else np.empty((0, 3))
    return points, arrays(data.GetPointData()), arrays(data.GetFieldData())


def _time_of(field_data: dict, path: Path, dt: float | None) -> float:
    for key in ("time", "TimeValue", "TIME"):
        if key in field_data and np.size(field_data[key]):
            return float(np.ravel(field_data[key])[0])
    number = re.findall(r"\d+", path.stem)
    if dt is not None and number:
        return int(number[-1]) * dt
    raise FrameError(f"{path}: no time (no .pvd, no field data 'time' or 'TimeValue'); give --dt to take it "
                     "from the number in the file name")


def read_series(path: Path, dt: float | None = None, renames: dict[str, str] | None = None, start: int = 0):
    """(time, points, fields) of every frame, in time order. ``path`` is a .pvd or a folder of
    .vtu / .vtp / legacy .vtk files; ``renames`` maps our names (velocity, density,
    pressure, kind) to the file's; ``start`` skips the series' first entries (already read)."""
    entries = series_files(path)[start:]
    names = {"velocity": "velocity", "density": "density", "pressure": "pressure", "kind": "kind", **(renames or {})}
    frames = []
    for t, f in entries:
        points, point_data, field_data = read_points(f)
        fields = {ours: point_data[theirs] for ours, theirs in names.items() if theirs in point_data}
        for need in ("velocity", "density", "pressure"):
            if need not in fields:
                raise FrameError(f"{f}: no point data {names[need]!r} (fields: {', '.join(point_data) or 'none'}; "
                                 f"rename with --field {need}=NAME)")
        frames.append((t if t is not None else _time_of(field_data, f, dt), points, fields))
    return sorted(frames, key=lambda x: x[0])
