"""``sphbench gate``: run (or collect) cases, evaluate absolute and baseline gates, report
one line per gate, write JUnit XML.

Exit status: 0 every gate holds; 1 a gate is breached; 2 a run failed or went unstable
(or bad input); 3 nothing to evaluate (no matching cases or results).

Gates are read from the resolved parameters stored in each results.nc, so ``--from`` judges
a run by the gates it was made with. A baseline gate compares with the newest completed run
of the same case and solver in the baseline folder; a missing baseline run is reported as
skipped, not failed.
"""

from __future__ import annotations

import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import xarray as xr

from . import case as case_mod
from . import gates as gates_mod
from .case import COST_METRICS, CaseError
from .gates import GateResult

EXIT_OK, EXIT_BREACH, EXIT_FAILED, EXIT_NOTHING = 0, 1, 2, 3


@dataclass
class CaseVerdict:
    case: str
    solver: str
    status: str
    path: Path
    gates: list[GateResult] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)   # e.g. a missing baseline

    @property
    def completed(self) -> bool:
        return self.status == "completed"


def select_cases(names: list[str], tag: str | None) -> list[str]:
    """The named cases, or every case carrying ``tag`` (default "ci" when none is named)."""
    if names:
        return names
    tag = tag or "ci"
    return [n for n in case_mod.case_names() if tag in case_mod.load(n).tags]


def _values(ds: xr.Dataset) -> dict[str, float]:
    vals = {k: float(v.item()) for k, v in ds.data_vars.items() if v.attrs.get("role") == "metric"}
    vals.update({k: float(ds.attrs[k]) for k in COST_METRICS if k in ds.attrs})
    return vals


def newest_completed(folder: Path, case: str, solver: str) -> Path | None:
    for path in sorted((Path(folder) / "runs" / case / solver).glob("*/results.nc"), reverse=True):
        with xr.open_dataset(path) as ds:
            if ds.attrs.get("status") == "completed":
                return path
    return None


def verdict(path: Path, baseline: Path | None = None) -> CaseVerdict:
    """Gate verdicts of one results.nc (and against ``baseline`` when given)."""
    with xr.open_dataset(path) as ds:
        attrs, values = dict(ds.attrs), _values(ds)
    v = CaseVerdict(attrs["case"], attrs["solver"], attrs["status"], Path(path))
    if not v.completed:
        return v
    spec = tomllib.loads(attrs["parameters"]).get("gates", {})
    v.gates = gates_mod.evaluate(spec, values)
    if baseline is not None and spec.get("baseline"):
        base = newest_completed(baseline, v.case, v.solver)
        if base is None:
            v.notes.append(f"no completed baseline run of {v.case} / {v.solver} in {baseline}: baseline gates skipped")
        else:
            with xr.open_dataset(base) as bds:
                v.gates += gates_mod.evaluate_relative(spec["baseline"], values, _values(bds))
    return v


def collect(folder: Path, names: list[str], tag: str | None) -> list[Path]:
    """The newest results.nc of every case (and solver) in ``folder``, filtered by name or tag."""
    found = {}
    for path in sorted(Path(folder).glob("runs/*/*/*/results.nc")):
        case, solver = path.parts[-4], path.parts[-3]
        found[(case, solver)] = path  # sorted by run id: the last one is the newest
    out = []
    for (case, solver), path in sorted(found.items()):
        if names and case not in names:
            continue
        if not names and tag:
            with xr.open_dataset(path) as ds:
                if tag not in ds.attrs.get("tags", "").split(","):
                    continue
        out.append(path)
    return out


def exit_status(verdicts: list[CaseVerdict]) -> int:
    if not verdicts:
        return EXIT_NOTHING
    if any(not v.completed for v in verdicts):
        return EXIT_FAILED
    if any(not g.passed for v in verdicts for g in v.gates):
        return EXIT_BREACH
    return EXIT_OK if any(v.gates for v in verdicts) else EXIT_NOTHING


def junit(verdicts: list[CaseVerdict], path: Path) -> None:
    """JUnit XML: one testsuite per case x solver, one testcase per gate (a failed run is an error)."""
    root = ET.Element("testsuites", name="sphbench")
    for v in verdicts:
        suite = ET.SubElement(root, "testsuite", name=f"{v.case}.{v.solver}")
        cases = v.gates or [None]
        fails = errors = 0
        for g in cases:
            if g is None:
                tc = ET.SubElement(suite, "testcase", classname=f"{v.case}.{v.solver}", name="run")
                if not v.completed:
                    errors += 1
                    ET.SubElement(tc, "error", message=v.status).text = f"{v.path}: {v.status}"
                continue
            tc = ET.SubElement(suite, "testcase", classname=f"{v.case}.{v.solver}", name=g.metric)
            if not g.passed:
                fails += 1
                ET.SubElement(tc, "failure", message=f"{v.case}: {g.line()}").text = g.line()
        for note in v.notes:
            tc = ET.SubElement(suite, "testcase", classname=f"{v.case}.{v.solver}", name="baseline")
            ET.SubElement(tc, "skipped", message=note)
        suite.set("tests", str(len(suite)))
        suite.set("failures", str(fails))
        suite.set("errors", str(errors))
        suite.set("skipped", str(len(v.notes)))
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)


def check_names(names: list[str]) -> None:
    for n in names:
        case_mod.case_path(n)  # raises CaseError naming the unknown case


__all__ = ["CaseError", "CaseVerdict", "collect", "exit_status", "junit", "select_cases", "verdict"]
