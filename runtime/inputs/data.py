"""Measured data: CSV time series and steady-state tables, validated on reading.

A measured time series is a CSV file with a header row: a column ``t`` (s) and any
columns of the output vocabulary (v, n_d, y_c, ...). A steady-state table has the named
columns a map fit needs (e.g. q, omega_d, M for eq 15). Every problem is an error that
names the file, the column and the row (rows counted as in a text editor, the header
being row 1).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.errors import DataError
from vehicle_eom.runtime.files import read_text

#: the measurements shipped with the package, each NAME.csv with NAME.md or README.md beside it
MEASUREMENTS_DIR = Path(__file__).resolve().parent / "measurements"


def measurement_names() -> list[str]:
    """The names of the shipped measurements (`MEASUREMENTS_DIR`)."""
    return sorted(p.stem for p in MEASUREMENTS_DIR.glob("*.csv"))


def measurement_path(name_or_path) -> Path:
    """The CSV file of a shipped measurement's name (e.g. ``paper_a2_synthetic_noisy``), or the path given."""
    path = Path(name_or_path)
    if not path.suffix and not path.exists() and (MEASUREMENTS_DIR / f"{path.name}.csv").is_file():
        return MEASUREMENTS_DIR / f"{path.name}.csv"
    return path


@dataclass(frozen=True)
class Table:
    """Columns of a CSV file, by name."""

    path: Path
    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0


def _check_header(path, header: list[str], required, allowed) -> None:
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise DataError(f"data file {path}: duplicate column(s) {dup}")
    missing = [c for c in required if c not in header]
    if missing:
        raise DataError(f"data file {path}: missing column(s) {missing} (columns: {', '.join(header)})")
    if allowed is not None:
        unknown = [c for c in header if c not in allowed]
        if unknown:
            raise DataError(
                f"data file {path}: column(s) {unknown} are not in the output vocabulary; "
                f"rename them to vocabulary names (e.g. v, n_d, y_c, yaw_rate) or drop them"
            )


def in_memory_columns(data) -> dict | None:
    """The columns of a table held in memory: a pandas DataFrame, a dict of arrays, or a NumPy
    structured array; None for anything else (a file name, a list of tables)."""
    if hasattr(data, "columns") and hasattr(data, "to_numpy"):  # a DataFrame, without importing pandas
        return {str(c): data[c].to_numpy() for c in data.columns}
    if isinstance(data, dict):
        return {str(k): v for k, v in data.items()}
    if isinstance(data, np.ndarray) and data.dtype.names:
        return {n: data[n] for n in data.dtype.names}
    return None


def table_from_columns(columns: dict, name: str, required=(), allowed=None) -> Table:
    """A `Table` of columns held in memory, checked as `read_table` checks a file (``name`` in the messages)."""
    _check_header(name, list(columns), required, allowed)
    out = {}
    for c, values in columns.items():
        try:
            arr = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise DataError(f"data {name}, column {c!r}: the values are not numbers") from None
        if arr.ndim != 1:
            raise DataError(f"data {name}, column {c!r}: a column is one-dimensional, not of shape {arr.shape}")
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise DataError(f"data {name}, column {c!r}, index {bad[0]}: value is {arr[bad[0]]}; remove it or fill it")
        out[c] = arr
    lengths = {len(a) for a in out.values()}
    if len(lengths) > 1:
        raise DataError(
            f"data {name}: columns of different lengths ({', '.join(f'{c} {len(a)}' for c, a in out.items())})"
        )
    if not out or not lengths.pop():
        raise DataError(f"data {name} has no rows")
    return Table(Path(name), out)


def read_table(path: Path, required=(), allowed=None) -> Table:
    """Read a numeric CSV; check required columns, allowed names and every value."""
    path = Path(path)
    rows = list(csv.reader(io.StringIO(read_text(path, "data file", DataError), newline="")))
    if not rows:
        raise DataError(f"data file {path} is empty; it needs a header row with column names")
    header = [h.strip() for h in rows[0]]
    _check_header(path, header, required, allowed)
    data = np.empty((len(rows) - 1, len(header)))
    for r, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise DataError(f"data file {path}, row {r}: {len(row)} values for {len(header)} columns")
        for c, cell in enumerate(row):
            try:
                value = float(cell)
            except ValueError:
                raise DataError(f"data file {path}, column {header[c]!r}, row {r}: {cell!r} is not a number") from None
            if not math.isfinite(value):
                raise DataError(
                    f"data file {path}, column {header[c]!r}, row {r}: value is {cell!r}; "
                    "remove the row or fill the gap"
                )
            data[r - 2, c] = value
    if len(data) == 0:
        raise DataError(f"data file {path} has a header but no data rows")
    return Table(path, {h: data[:, k] for k, h in enumerate(header)})


@dataclass(frozen=True)
class Measurement:
    """One measured time series: times and signals, with optional noise levels."""

    path: Path
    t: np.ndarray
    signals: dict[str, np.ndarray]
    sigma: dict[str, float]


def read_measurement(
    path, vocabulary, duration: float | None = None, sigma: dict | None = None, signals=None, name: str | None = None
) -> Measurement:
    """Read a measured time series and validate it against the vocabulary and scenario.

    ``path``: a CSV file, or a table in memory (a DataFrame with a ``t`` column, a dict of
    arrays, a structured array; see `in_memory_columns`), called ``name`` in the messages.
    """
    columns = in_memory_columns(path)
    if columns is not None:
        table = table_from_columns(columns, name or "in memory", required=("t",), allowed=set(vocabulary))
        path = table.path
    else:
        path = measurement_path(path)
        table = read_table(path, required=("t",), allowed=set(vocabulary))
    t = table["t"]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        r = int(bad[0]) + 3
        raise DataError(
            f"data file {path}, column 't', row {r}: times must be strictly increasing "
            f"({t[bad[0] + 1]} after {t[bad[0]]})"
        )
    if t[0] < 0:
        raise DataError(f"data file {path}, column 't', row 2: negative time {t[0]}")
    if duration is not None and t[-1] > duration + 1e-9:
        raise DataError(
            f"data file {path}, column 't', row {len(t) + 1}: time {t[-1]} s is beyond the "
            f"scenario's duration {duration} s; lengthen the scenario or trim the data"
        )
    names = [c for c in table.columns if c != "t"] if signals is None else list(signals)
    for n in names:
        if n not in table.columns:
            raise DataError(f"data file {path}: no column {n!r} to fit (columns: {', '.join(table.columns)})")
    if not names:
        raise DataError(f"data file {path}: no signal columns besides 't'")
    sig = {}
    for n, s in (sigma or {}).items():
        if not (isinstance(s, (int, float)) and np.isfinite(s) and s > 0):
            raise DataError(f"--sigma {n}={s!r}: a noise level must be a positive number (in {n}'s unit)")
    for n in names:
        s = (sigma or {}).get(n)
        sig[n] = float(s) if s is not None else float("nan")  # nan: estimate from the residuals
    return Measurement(Path(path), t, {n: table[n] for n in names}, sig)
