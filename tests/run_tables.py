"""Reading a run's CSV tables and comparing them, for the tests that set engines side by side."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def read_table(path: Path) -> tuple[list[str], np.ndarray]:
    """(column names, rows (k, c)) of a run's records.csv or timeseries.csv (one row is a (1, c) array)."""
    with open(path) as f:
        columns = f.readline().strip().split(",")
    return columns, np.atleast_2d(np.genfromtxt(path, delimiter=",", skip_header=1))


def relative_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|b - a| / |a|, and |b - a| where a is 0."""
    d = np.abs(b - a)
    return np.where(a != 0, d / np.where(a != 0, np.abs(a), 1.0), d)
