"""Published reference data in ``reference/``: CSV files described by ``sources.toml``."""

from __future__ import annotations

import csv
import tomllib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .case import ROOT

REFERENCE_DIR = ROOT / "reference"


@dataclass(frozen=True)
class DataSet:
    name: str
    columns: dict[str, np.ndarray]   # column name -> values, in file order
    meta: dict                       # citation, doi, digitized_from, setup, column meanings

    def __getitem__(self, column: str) -> np.ndarray:
        return self.columns[column]


@lru_cache(maxsize=None)
def sources() -> dict:
    return tomllib.loads((REFERENCE_DIR / "sources.toml").read_text())


def load(name: str) -> DataSet:
    """The data set ``name`` (a table of sources.toml) with its metadata."""
    meta = sources().get(name)
    if meta is None:
        raise KeyError(f"no reference data set {name!r} (known: {', '.join(sources())})")
    with open(REFERENCE_DIR / meta["file"], newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    if list(meta["columns"]) != header:
        raise ValueError(f"{meta['file']}: header {header} does not match sources.toml columns {list(meta['columns'])}")
    return DataSet(name, {h: body[:, k] for k, h in enumerate(header)}, meta)
