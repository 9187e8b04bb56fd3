"""The append-only results table of a study: ``NAME.csv`` and ``NAME.parquet``, with resume.

Each finished trial is one row. The CSV is appended and flushed (and ``fsync``-ed) row by row:
it is the journal an interrupted study resumes from. The Parquet file is rewritten from the
rows in memory, atomically (a temporary file, then ``os.replace``), after every row (at most
every ``parquet_every`` seconds; always when the table closes), so it is always a complete,
readable file. `StudyTable.finish` rewrites both in trial order: the final table of a study
does not depend on the order in which its trials finished.

Columns are typed (``"float"``, ``"int"``, ``"bool"``, ``"str"``); None is an empty CSV cell
and a Parquet null. A last CSV line cut short (the process killed mid-write) is dropped on
resume.
"""

from __future__ import annotations

import csv
import io
import os
import time
from pathlib import Path
from typing import Any

from wbc.exceptions import WbcError

__all__ = ["COLUMN_TYPES", "StudyTable", "TableError", "read_rows"]

COLUMN_TYPES = ("float", "int", "bool", "str")


class TableError(WbcError):
    """A results table that cannot be resumed (other columns, unreadable)."""


def _arrow_type(kind: str) -> Any:
    import pyarrow as pa

    return {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string()}[kind]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parse(text: str, kind: str) -> Any:
    if kind == "str":
        return text
    if text == "":
        return None
    if kind == "float":
        return float(text)
    if kind == "int":
        return int(text)
    if text not in ("True", "False"):
        raise ValueError(f"not a boolean: {text!r}")
    return text == "True"


def read_rows(path: Path, schema: dict[str, str]) -> list[dict[str, Any]]:
    """The rows of a table's CSV, typed by ``schema`` (a cut-off last line is left out)."""
    text = Path(path).read_text()
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None:
        return []
    if header != list(schema):
        raise TableError(f"{path} has the columns {', '.join(header)}, not this study's "
                         f"({', '.join(schema)}): choose another --out folder")
    rows = []
    for n, cells in enumerate(reader, start=2):
        if len(cells) != len(header):
            raise TableError(f"{path}, line {n}: {len(cells)} cells, expected {len(header)}")
        try:
            rows.append({k: _parse(c, schema[k]) for k, c in zip(header, cells, strict=True)})
        except ValueError as exc:
            raise TableError(f"{path}, line {n}: {exc}") from None
    return rows


class StudyTable:
    """``NAME.csv`` + ``NAME.parquet`` in ``folder``: the rows so far, appended one by one.

    ``schema`` maps each column to its type; ``key`` is the column that identifies a trial (the
    resume key). Opening an existing table loads its rows (`done` gives their keys).
    """

    def __init__(self, folder: Path, name: str, schema: dict[str, str], key: str = "trial_id",
                 parquet_every: float = 1.0):
        for col, kind in schema.items():
            if kind not in COLUMN_TYPES:
                raise TableError(f"column {col!r}: unknown type {kind!r}; choose from "
                                 f"{', '.join(COLUMN_TYPES)}")
        if key not in schema:
            raise TableError(f"the key column {key!r} is not in the schema")
        self.folder = Path(folder)
        self.schema = dict(schema)
        self.key = key
        self.csv_path = self.folder / f"{name}.csv"
        self.parquet_path = self.folder / f"{name}.parquet"
        self.parquet_every = parquet_every
        self.folder.mkdir(parents=True, exist_ok=True)
        self.rows: list[dict[str, Any]] = []
        if self.csv_path.exists() and self.csv_path.stat().st_size > 0:
            self.rows = read_rows(self.csv_path, self.schema)
            self._rewrite_csv(self.rows)  # drops a cut-off last line
        else:
            self._rewrite_csv([])
        self._file = open(self.csv_path, "a", newline="")
        self._writer = csv.writer(self._file)
        self._parquet_at = 0.0
        self._parquet_rows = -1

    def done(self) -> set[str]:
        """The keys of the rows already in the table."""
        return {str(r[self.key]) for r in self.rows}

    def append(self, row: dict[str, Any]) -> None:
        """Add one finished trial: the CSV line is on disk when this returns."""
        missing = set(self.schema) - set(row)
        if missing:
            raise TableError(f"a row lacks the column(s) {', '.join(sorted(missing))}")
        clean = {k: row[k] for k in self.schema}
        self._writer.writerow([_cell(clean[k]) for k in self.schema])
        self._file.flush()
        os.fsync(self._file.fileno())
        self.rows.append(clean)
        if time.monotonic() - self._parquet_at >= self.parquet_every:
            self.write_parquet()

    def write_parquet(self, rows: list[dict[str, Any]] | None = None) -> Path:
        """Rewrite ``NAME.parquet`` (atomically) from ``rows`` (default: the rows so far)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows = self.rows if rows is None else rows
        schema = pa.schema([(k, _arrow_type(t)) for k, t in self.schema.items()])
        table = pa.Table.from_pylist(rows, schema=schema)
        tmp = self.parquet_path.with_name(self.parquet_path.name + ".tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, self.parquet_path)
        self._parquet_at = time.monotonic()
        self._parquet_rows = len(rows)
        return self.parquet_path

    def _rewrite_csv(self, rows: list[dict[str, Any]]) -> None:
        tmp = self.csv_path.with_name(self.csv_path.name + ".tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(list(self.schema))
            for r in rows:
                w.writerow([_cell(r[k]) for k in self.schema])
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.csv_path)

    def finish(self, order: str = "trial") -> list[dict[str, Any]]:
        """Sort the rows by ``order`` (one row per key, the first kept) and rewrite both files."""
        self.close()
        seen: set[str] = set()
        unique = []
        for r in sorted(self.rows, key=lambda r: r[order]):
            if str(r[self.key]) not in seen:
                seen.add(str(r[self.key]))
                unique.append(r)
        self.rows = unique
        self._rewrite_csv(unique)
        self.write_parquet(unique)
        return unique

    def close(self) -> None:
        """Close the CSV and bring the Parquet file up to date."""
        if not self._file.closed:
            self._file.close()
        if self._parquet_rows != len(self.rows):
            self.write_parquet()

    def __enter__(self) -> StudyTable:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
