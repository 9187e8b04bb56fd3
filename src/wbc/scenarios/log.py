"""The time-series log of a run: named columns, preallocated, written as CSV."""

from __future__ import annotations

from pathlib import Path

import numpy as np


class RunLog:
    """A table of ``rows`` × named float columns, filled row by row without allocation."""

    def __init__(self, columns: list[str], rows: int):
        self.columns = list(columns)
        self.index = {c: i for i, c in enumerate(self.columns)}
        self.data = np.full((rows, len(self.columns)), np.nan)
        self.n = 0

    def row(self) -> np.ndarray:
        """The next row to fill (a view); NaN where nothing is written."""
        r = self.data[self.n]
        self.n += 1
        return r

    def col(self, name: str) -> np.ndarray:
        """A column over the rows written so far."""
        return self.data[: self.n, self.index[name]]

    def as_dict(self) -> dict[str, np.ndarray]:
        """``{column: array}`` over the rows written so far."""
        return {c: self.data[: self.n, i] for i, c in enumerate(self.columns)}

    def write_csv(self, path: Path) -> Path:
        """Write the table with a header row (``pandas.read_csv(path)`` loads it)."""
        np.savetxt(path, self.data[: self.n], delimiter=",", header=",".join(self.columns),
                   comments="", fmt="%.9g")
        return path


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Load a log written by ``RunLog.write_csv`` back as ``{column: array}``."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {c: data[:, i] for i, c in enumerate(header)}
