"""Error norms and reductions shared by the validations."""

from __future__ import annotations

import numpy as np


def rel_l2(value, reference) -> float:
    """Relative L2 error ||value - reference|| / ||reference|| (nan if there is nothing to compare)."""
    value, reference = np.asarray(value, float), np.asarray(reference, float)
    norm = np.sqrt(np.sum(reference**2))
    if value.size == 0 or norm == 0:
        return float("nan")
    return float(np.sqrt(np.sum((value - reference) ** 2)) / norm)


EMPTY_BIN = "NaN marks a bin that holds no particle"  # the comment attribute of binned profiles


def binned_mean(coord, values, edges) -> np.ndarray:
    """Mean of ``values`` in each bin of ``coord`` (nan for empty bins)."""
    coord, values = np.asarray(coord, float), np.asarray(values, float)
    idx = np.digitize(coord, edges) - 1
    ok = (idx >= 0) & (idx < len(edges) - 1)
    sums = np.bincount(idx[ok], weights=values[ok], minlength=len(edges) - 1)
    counts = np.bincount(idx[ok], minlength=len(edges) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def squared_norms(u) -> np.ndarray:
    """|u_i|^2 for rows u_i of an (n, d) array: the same sums, bit for bit, as np.sum(u**2,
    axis=1), column by column, 8x faster for d = 2 or 3 (a reduction over an axis of 2 or 3
    elements costs numpy more than the arithmetic; runs check every frame)."""
    u = np.asarray(u, float)
    out = u[:, 0] * u[:, 0]
    for k in range(1, u.shape[1]):
        out += u[:, k] * u[:, k]
    return out


def speeds(velocities) -> np.ndarray:
    return np.sqrt(squared_norms(velocities))
