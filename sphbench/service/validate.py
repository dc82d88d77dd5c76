"""An uploaded results.nc, checked before anything is stored: it must open as netCDF with
the attributes ``sphbench.results.dataset`` writes, within size limits, with names of a
safe pattern and finite metrics. ``parse`` returns a ``Sample`` or raises ``Refused``
with one line.

The bytes are opened in memory with netCDF4 (nothing of an upload reaches the file system),
and only what is kept is read: the global attributes, the scalar metrics and the gate
columns (opening the file through xarray and a temporary file cost 19 of the 26 ms of an
upload's validation); any failure to read is a refusal.
"""

from __future__ import annotations

import hashlib
import math
import re
import threading
import tomllib
from dataclasses import dataclass

from .. import labels

MAX_BYTES = 64 * 2**20
MAX_INT = 2**31   # an Integer column on PostgreSQL
MAX_ATTR_CHARS = 256 * 1024   # a resolved case's parameters are a few kB
MAX_METRICS = 1000
# a results.nc holds its metrics, the gate columns and a few series: far fewer variables than this
MAX_VARIABLES = 4 * MAX_METRICS
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+:-]{0,99}")    # case, solver, metric: no path separators
HEX = re.compile(r"[0-9a-f]{4,64}")
BRANCH = re.compile(r"[A-Za-z0-9][A-Za-z0-9._/+-]{0,199}")  # a git branch name (it names no file here)
COMMIT = re.compile(r"[0-9a-f]{4,64}|unknown")
DATE = re.compile(r"[0-9T:+.Z-]{0,40}")
REQUIRED = ("case", "solver", "solver_version", "run_key", "parameters_digest", "status", "machine_id")
COST = {"wall_s": "wall_time_s", "compile_s": "compile_s", "stepping_s": "stepping_s", "harness_s": "harness_s",
        "steps": "steps", "particle_steps_per_s": "particle_steps_per_s", "threads": "threads"}


# the HDF5 library under netCDF4 is not thread-safe, and xarray locks only reads of data, not
# opening a file: two uploads read at once in the server's thread pool crashed the process
NETCDF_LOCK = threading.Lock()


class Refused(ValueError):
    """The upload is not stored; the message is the one line the uploader sees."""


@dataclass
class GateVerdict:
    metric: str
    value: float | None
    passed: bool
    bound: str
    source: str
    reported: bool
    overridden: bool

    @property
    def direction(self) -> int:
        """+1 a larger value is worse (a ``max`` bound), -1 a smaller one (``min``), 0 both."""
        return 1 if self.bound.startswith("<=") else -1 if self.bound.startswith(">=") else 0


@dataclass
class Sample:
    """What the service keeps of one run, besides the file itself."""

    sha256: str
    data: bytes
    attrs: dict
    metrics: dict[str, float]
    verdicts: list[GateVerdict]
    cost: dict[str, float | int | None]
    branch: str
    commit: str
    commit_date: str
    label: str


def _check(pattern: re.Pattern, value: str, what: str) -> str:
    if not isinstance(value, str) or not pattern.fullmatch(value):
        raise Refused(f"{what} {str(value)[:80]!r} is not allowed (pattern {pattern.pattern})")
    return value


@dataclass
class Read:
    """What ``_read`` takes out of a file: numbers decoded as xarray would (masked = NaN)."""

    attrs: dict
    metrics: dict[str, float]
    gates: dict[str, list] | None   # the gate_* columns by variable name, None when no gate dimension


def _values(var) -> list:
    """A variable's values as a list, its ``_FillValue`` read as NaN (as xarray decodes it;
    netCDF4's own masking, off here, cost a third of the reading)."""
    import numpy as np

    v = np.atleast_1d(var[...])
    fill = var.__dict__.get("_FillValue")
    if fill is not None and v.dtype.kind == "f":
        v = np.where(v == fill, np.nan, v)
    return v.tolist()


def _scalar(name: str, var) -> float:
    if var.ndim != 0:
        raise ValueError(f"metric {name} is not a scalar")
    return float(_values(var)[0])


def _sizes(nc) -> None:
    """Refuse a file with too many variables or a gate dimension too long, before any value is
    read: a 322 kB compressed upload with a 2e7-long ``gate`` took 1.8 GB and 7 s to read."""
    if len(nc.variables) > MAX_VARIABLES:
        raise Refused(f"{len(nc.variables)} variables: at most {MAX_VARIABLES}")
    if "gate" in nc.dimensions and len(nc.dimensions["gate"]) > MAX_METRICS:
        raise Refused(f"{len(nc.dimensions['gate'])} gates: at most {MAX_METRICS}")


def _read(data: bytes) -> Read:
    import netCDF4

    try:
        with NETCDF_LOCK, netCDF4.Dataset("upload", mode="r", memory=data) as nc:
            nc.set_auto_maskandscale(False)
            attrs = nc.__dict__
            _sizes(nc)
            dims = set(nc.dimensions)
            # a variable named after its dimension is a coordinate, not a metric (as xarray reads it)
            chosen = [(k, v) for k, v in nc.variables.items() if k not in dims and v.__dict__.get("role") == "metric"]
            if len(chosen) > MAX_METRICS:
                raise Refused(f"{len(chosen)} metrics: at most {MAX_METRICS}")
            metrics = {k: _scalar(k, v) for k, v in chosen}
            gates = None
            if "gate" in dims and "gate" in nc.variables:
                gates = {k: _values(v) for k, v in nc.variables.items()
                         if (k == "gate" or k.startswith("gate_")) and v.dimensions == ("gate",)}
    except (ValueError, TypeError, KeyError, IndexError, AttributeError):
        raise  # a file that opens but whose variables are not sphbench's: parse says so
    except Exception as e:  # whatever the netCDF library makes of bytes that are not a results.nc
        raise Refused(f"not a netCDF results file ({type(e).__name__})") from None
    return Read(attrs, metrics, gates)


def _number(v) -> float | None:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _toml(text) -> dict | None:
    """A TOML attribute as a table, None when it is not TOML (parsed once per upload: three
    parses of the resolved parameters were a tenth of an upload's time)."""
    try:
        return tomllib.loads(text or "")
    except tomllib.TOMLDecodeError:
        return None


def _sources(params: dict | None) -> dict[str, str]:
    """Where each gate's bound comes from: its ``basis`` and ``refs`` in the resolved case."""
    gates = (params or {}).get("gates", {})
    out = {}
    for metric, spec in gates.items():
        if isinstance(spec, dict) and "basis" in spec:
            refs = spec.get("refs", [])
            out[metric] = str(spec["basis"]) + (f" ({', '.join(map(str, refs))})" if isinstance(refs, list) and refs else "")
    return out


def _verdicts(gates: dict[str, list] | None, sources: dict[str, str]) -> list[GateVerdict]:
    if gates is None or "gate" not in gates:
        return []
    n = len(gates["gate"])
    if n > MAX_METRICS:
        raise Refused(f"{n} gates: at most {MAX_METRICS}")
    names = [_check(NAME, str(m), "gate metric") for m in gates["gate"]]
    if len(set(names)) < n:
        raise Refused("a gate is judged twice in the file")

    def column(name: str, default) -> list:
        return gates[name] if name in gates else [default] * n

    return [GateVerdict(metric, _number(value), bool(int(passed)), str(bound)[:200], sources.get(metric, "")[:500],
                        bool(int(reported)), bool(int(overridden)))
            for metric, value, passed, bound, reported, overridden in
            zip(names, column("gate_value", math.nan), column("gate_passed", 0), column("gate_bound", ""),
                column("gate_reported", 0), column("gate_overridden", 0), strict=True)]


def label(attrs: dict, params: dict | None) -> str:
    """``hydrostatic 2D 10 across, time.end=0.2``: the case, its dimension and resolution
    (from ``params``, the parsed ``parameters``), and the stored ``--set`` overrides (read from
    the file alone: the server opens no case file named by an upload)."""
    overrides = _toml(attrs.get("overrides"))
    if params is None or overrides is None or not isinstance(overrides.get("set", {}), dict):
        return attrs["case"]
    return labels.label_from_file(attrs, params)[:500]


def parse(data: bytes, branch: str, commit: str, commit_date: str = "") -> Sample:
    """The upload as a ``Sample``, or ``Refused``: a netCDF file whose variables are not of
    the shapes and types sphbench writes is refused too, never an error of the server."""
    try:
        return _parse(data, branch, commit, commit_date)
    except (ValueError, TypeError, KeyError, IndexError, AttributeError) as e:
        if isinstance(e, Refused):
            raise
        raise Refused(f"not a sphbench results file ({type(e).__name__} reading its variables)") from None


def _parse(data: bytes, branch: str, commit: str, commit_date: str) -> Sample:
    if len(data) > MAX_BYTES:
        raise Refused(f"{len(data)} bytes: at most {MAX_BYTES}")
    if not data:
        raise Refused("empty body: send the bytes of one results.nc")
    _check(BRANCH, branch, "branch")
    if ".." in branch or "//" in branch:  # as git check-ref-format refuses them
        raise Refused(f"branch {branch[:80]!r} is not allowed ('..' or '//')")
    _check(COMMIT, commit, "commit")
    _check(DATE, commit_date, "commit date")
    read = _read(data)
    attrs = read.attrs
    for key, value in attrs.items():
        if isinstance(value, str) and len(value) > MAX_ATTR_CHARS:
            raise Refused(f"attribute {key[:60]!r}: {len(value)} characters, at most {MAX_ATTR_CHARS}")
    missing = [k for k in REQUIRED if not isinstance(attrs.get(k), str) or not attrs[k]]
    if missing:
        raise Refused(f"not a sphbench results file: no attribute {', '.join(missing)}")
    _check(NAME, attrs["case"], "case name")
    _check(NAME, attrs["solver"], "solver name")
    _check(HEX, attrs["run_key"], "run key")
    _check(HEX, attrs["parameters_digest"], "parameters digest")
    for key in ("solver_version", "machine_id", "status"):
        if len(attrs[key]) > 200:
            raise Refused(f"attribute {key!r}: {len(attrs[key])} characters, at most 200")
    metrics = read.metrics
    if len(metrics) > MAX_METRICS:
        raise Refused(f"{len(metrics)} metrics: at most {MAX_METRICS}")
    for name, value in metrics.items():
        _check(NAME, name, "metric name")
        if not math.isfinite(value):
            raise Refused(f"metric {name} = {value}: metrics must be finite")
    cost = {column: _number(attrs.get(attr)) for column, attr in COST.items()}
    for column in ("steps", "threads"):  # the columns are 32-bit integers on PostgreSQL
        if cost[column] is not None and not 0 <= cost[column] < MAX_INT:
            raise Refused(f"attribute {COST[column]} = {cost[column]:g}: from 0 to {MAX_INT - 1}")
        cost[column] = None if cost[column] is None else int(cost[column])
    params = _toml(attrs.get("parameters"))
    return Sample(hashlib.sha256(data).hexdigest(), data, attrs, metrics, _verdicts(read.gates, _sources(params)), cost,
                  branch, commit, commit_date, label(attrs, params))
