"""The result of a run: the time grid and every column of the output vocabulary."""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    A file already at ``path`` is never half-written: it is replaced whole or left alone.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)


@dataclass
class Solution:
    """Time series of one run.

    Attributes
    ----------
    t : ndarray
        Output times (s).
    columns : dict[str, ndarray]
        Every output column by name (MODEL.md's vocabulary; units in ``units``).
    x : ndarray
        Raw states, shape (n_states, n_times), in ``state_names`` order.
    status : int
        0 success, -1 integrator failure (the solution ends at the failure).
    message : str
    """

    t: np.ndarray
    columns: dict[str, np.ndarray]
    x: np.ndarray
    state_names: list[str]
    units: dict[str, str] = field(default_factory=dict)
    status: int = 0
    message: str = "completed"
    meta: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status == 0

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns are {', '.join(self.columns)}") from None

    def state(self, name: str) -> np.ndarray:
        return self.x[self.state_names.index(name)]

    def final(self) -> dict[str, float]:
        return {k: float(v[-1]) for k, v in self.columns.items()}

    def to_csv(self, path: Path) -> Path:
        """Write every column to CSV (header row of names), atomically."""
        names = list(self.columns)
        data = np.column_stack([self.columns[n] for n in names]) if len(self.t) else np.zeros((0, len(names)))
        lines = [",".join(names)]
        lines += [",".join(f"{v:.10g}" for v in row) for row in data]
        atomic_write_text(Path(path), "\n".join(lines) + "\n")
        return Path(path)

    def to_dataframe(self):
        """A pandas DataFrame of the columns (requires pandas)."""
        try:
            import pandas as pd
        except ImportError as err:
            raise ImportError("to_dataframe needs pandas: pip install pandas") from err
        return pd.DataFrame({k: np.asarray(v) for k, v in self.columns.items()})

    def summary(self) -> dict:
        """Headline numbers of the run."""
        c = self.columns
        out = {
            "status": self.status,
            "message": self.message,
            "t_end": float(self.t[-1]) if len(self.t) else None,
        }
        if len(self.t):
            out.update(
                {
                    "v_initial": float(c["v"][0]),
                    "v_final": float(c["v"][-1]),
                    "x_final": float(c["x_c"][-1]),
                    "y_final": float(c["y_c"][-1]),
                    "lateral_displacement": float(np.max(np.abs(c["y_c"] - c["y_c"][0]))),
                    "peak_abs_sideslip": float(np.max(np.abs(c["beta"]))),
                    "peak_abs_yaw_rate": float(np.max(np.abs(c["yaw_rate"]))),
                    "min_normal_load": float(min(np.min(c[f"N{i}"]) for i in (1, 2, 3, 4))),
                    "peak_M_e": float(np.max(c["M_e"])),
                }
            )
            if "n_dof" in c:
                out["min_n_dof"] = int(np.min(c["n_dof"]))
                out["n_switches"] = sum(1 for e in self.meta.get("events", []) if e["kind"] != "engage refused")
        out.update(self.meta)
        return out

    def write_summary(self, path: Path) -> None:
        atomic_write_text(Path(path), json.dumps(self.summary(), indent=2) + "\n")
