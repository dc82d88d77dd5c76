"""Published reference data in ``reference/``: CSV files described by ``sources.toml``."""

from __future__ import annotations

import csv
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

REFERENCE_DIR = Path(__file__).resolve().parent / "data" / "reference"  # top-level reference/ in the repository


@dataclass(frozen=True)
class DataSet:
    name: str
    columns: dict[str, np.ndarray]   # column name -> values, in file order
    meta: dict                       # citation, doi, digitized_from, setup, column meanings

    def __getitem__(self, column: str) -> np.ndarray:
        return self.columns[column]


class ReferenceDataError(OSError):
    """Reference data missing or unreadable; the message is one line."""


def _read(path) -> str:
    try:
        return path.read_text()
    except OSError as e:
        raise ReferenceDataError(f"reference data {path} cannot be read ({e.strerror or e}): "
                                 "the installation is incomplete") from None


@lru_cache(maxsize=None)
def sources() -> dict:
    return tomllib.loads(_read(REFERENCE_DIR / "sources.toml"))


def load(name: str) -> DataSet:
    """The data set ``name`` (a table of sources.toml) with its metadata."""
    meta = sources().get(name)
    if meta is None:
        raise KeyError(f"no reference data set {name!r} (known: {', '.join(sources())})")
    rows = list(csv.reader(_read(REFERENCE_DIR / meta["file"]).splitlines()))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    if list(meta["columns"]) != header:
        raise ValueError(f"{meta['file']}: header {header} does not match sources.toml columns {list(meta['columns'])}")
    return DataSet(name, {h: body[:, k] for k, h in enumerate(header)}, meta)
