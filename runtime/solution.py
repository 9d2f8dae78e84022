"""The result of a run: the time grid and every column of the output vocabulary."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vehicle_eom.derive.corners import WHEELS
from vehicle_eom.runtime.files import atomic_path, atomic_write_text, output_path

__all__ = ["Solution", "atomic_path", "atomic_write_text"]


_N = ("N1", "N2", "N3", "N4")
#: Below this horizontal speed (m/s) the sideslip angle is not meaningful (atan2 of two small
#: velocities); metrics of it leave that part of a run out.
V_MIN = 1.0
#: Thresholds of `plausibility_warnings`.
IDLE_RPM = 500.0  # a crank slower than this would stall a real engine
SLIP_LIMIT = 0.5  # |kappa| beyond this: a locked or spinning wheel
LIFT_OFF_N = 10.0  # a normal load below this (N): the wheel has left the road
# Reversing: a braked car that comes to rest pitches back on its suspension, which moves the
# centre of mass back by 7-10 mm at up to 0.03 m/s and creeps the wheels back by 1.1-1.6 mm
# at their treads (0.004-0.005 rad on a 0.3 m wheel). A car reverses only when its wheels roll
# back, at a speed and over a distance that pitching cannot give: both thresholds below.
REVERSE_SPEED = 0.1  # m/s, backwards vx_b: three times the pitching body's
REVERSE_TURN = 0.2  # rad of backward wheel turn (6 cm at a 0.3 m wheel): 40 times the pitching body's
REVERSE_DISTANCE = 0.1  # m of the body's travel back (a car sliding back on locked wheels): 10 times pitch's


def _integral(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The running integral of y over t by the trapezoidal rule, 0 at t[0]."""
    return np.concatenate([[0.0], np.cumsum(np.diff(t) * (y[1:] + y[:-1]) / 2)])


def _moving(c) -> np.ndarray:
    return np.abs(c["v"]) >= V_MIN


def _peak_sideslip(c) -> float:
    moving = _moving(c)
    return float(np.max(np.abs(c["beta"][moving]))) if moving.any() else 0.0


#: (key, columns it needs, value) of `Solution.summary`.
SUMMARY = (
    ("v_initial", ("v",), lambda c: float(c["v"][0])),
    ("v_final", ("v",), lambda c: float(c["v"][-1])),
    ("x_final", ("x_c",), lambda c: float(c["x_c"][-1])),
    ("y_final", ("y_c",), lambda c: float(c["y_c"][-1])),
    ("lateral_displacement", ("y_c",), lambda c: float(np.max(np.abs(c["y_c"] - c["y_c"][0])))),
    ("peak_abs_sideslip", ("beta", "v"), _peak_sideslip),
    ("peak_abs_yaw_rate", ("yaw_rate",), lambda c: float(np.max(np.abs(c["yaw_rate"])))),
    ("min_normal_load", _N, lambda c: float(min(np.min(c[n]) for n in _N))),
    ("peak_M_e", ("M_e",), lambda c: float(np.max(c["M_e"]))),
    ("min_n_dof", ("n_dof",), lambda c: int(np.min(c["n_dof"]))),
)


def plausibility_warnings(t: np.ndarray, c: dict) -> list[dict]:
    """Where a run is valid numerically but physically questionable, each with the time it starts.

    A crank slower than idle or turning backwards (a locked clutch at standstill), a vehicle
    that reverses (faster than `REVERSE_SPEED`, with its wheels turned back by more than
    `REVERSE_TURN` or its body by more than `REVERSE_DISTANCE`: more than a body pitching back
    on its suspension at a stop), wheels locked or spinning, a wheel lifting off, and sideslip taken below
    `V_MIN` (left out of the metrics).
    """
    out = []

    def first(mask, kind, text):
        k = np.flatnonzero(mask)
        if len(k):
            out.append({"kind": kind, "t": float(t[k[0]]), "message": f"{text} from t = {t[k[0]]:.3f} s"})

    if "n_d" in c:
        first(c["n_d"] < 0, "crank reversing", "the crank turns backwards (n_d < 0)")
        first((c["n_d"] >= 0) & (c["n_d"] < IDLE_RPM), "crank below idle",
              f"the crank is below {IDLE_RPM:g} rpm, where a real engine would stall")  # fmt: skip
    if "vx_b" in c:
        # distances back from the furthest point reached (trapezoidal rule on the output grid)
        travel = _integral(t, c["vx_b"])
        far = np.maximum.accumulate(travel) - travel > REVERSE_DISTANCE
        spins = [c[f"omega_w{i}"] for i in WHEELS if f"omega_w{i}" in c]
        if len(spins) == 4:
            turn = _integral(t, np.mean(spins, axis=0))
            far |= np.maximum.accumulate(turn) - turn > REVERSE_TURN
        reversing = (np.maximum.accumulate(c["vx_b"]) > V_MIN) & (c["vx_b"] < -REVERSE_SPEED) & far
        text = (
            f"the vehicle moves backwards after moving forwards (vx_b < -{REVERSE_SPEED:g} m/s, its wheels "
            f"turned back by more than {REVERSE_TURN:g} rad or its body by more than {REVERSE_DISTANCE:g} m)"
        )
        first(reversing, "vehicle reversing", text)
    for i in WHEELS:
        if f"kappa{i}" in c:
            first(c[f"kappa{i}"] < -SLIP_LIMIT, f"wheel {i} locked", f"wheel {i} locks (kappa < -{SLIP_LIMIT:g})")
            first(c[f"kappa{i}"] > SLIP_LIMIT, f"wheel {i} spinning", f"wheel {i} spins (kappa > {SLIP_LIMIT:g})")
        if f"N{i}" in c:
            first(c[f"N{i}"] < LIFT_OFF_N, f"wheel {i} lifted", f"wheel {i} leaves the road (N{i} < {LIFT_OFF_N:g} N)")
    if "v" in c and "beta" in c:
        text = f"the speed is below {V_MIN:g} m/s, where the sideslip angle is not meaningful (not in the metrics)"
        first(~_moving(c), "sideslip at low speed", text)
    return sorted(out, key=lambda w: w["t"])


def summary_columns(keys) -> list[str]:
    """The columns `Solution.summary` needs for ``keys``."""
    return sorted({n for key, needs, _ in SUMMARY if key in keys for n in needs})


@dataclass(repr=False)
class Solution:
    """Time series of one run.

    Attributes
    ----------
    t : ndarray
        Output times (s).
    columns : dict[str, ndarray]
        Every output column by name (the README's output vocabulary; units in ``units``).
    x : ndarray
        Raw states, shape (n_states, n_times), in ``state_names`` order.
    units, descriptions : dict[str, str]
        Unit and description of every column.
    status : int
        0 success, -1 integrator failure (the solution ends at the failure).
    message : str
    meta : dict
        Variant, scenario, breakpoints, events and other facts of the run.
    """

    t: np.ndarray
    columns: dict[str, np.ndarray]
    x: np.ndarray
    state_names: list[str]
    units: dict[str, str] = field(default_factory=dict)
    status: int = 0
    message: str = "completed"
    meta: dict = field(default_factory=dict)
    descriptions: dict[str, str] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status == 0

    def __repr__(self) -> str:
        span = f"t = {self.t[0]:g} .. {self.t[-1]:g} s, {len(self.t)} times" if len(self.t) else "no output times"
        status = "completed" if self.success else f"failed: {self.message[:120]}"
        names = list(self.columns)
        shown = ", ".join(names[:12]) + (f", ... ({len(names)} columns)" if len(names) > 12 else "")
        lines = [
            f"Solution of {self.meta.get('variant', '?')}"
            + (f", scenario {self.meta['scenario']!r}" if "scenario" in self.meta else ""),
            f"  {span}; {status}",
            f"  columns: {shown}",
        ]
        if len(self.t) and "v" in self.columns:
            lines.append(f"  speed {self.columns['v'][0]:.4g} -> {self.columns['v'][-1]:.4g} m/s")
        return "\n".join(lines)

    def __getitem__(self, name: str) -> np.ndarray:
        if not isinstance(name, str):
            some = ", ".join(["t", *list(self.columns)[:6]])
            raise TypeError(
                f"a Solution is indexed by column name, e.g. sol['v'], not by {name!r} (columns: {some}, ...; "
                "sol.columns lists them all); for a time use sol.t"
            )
        if name == "t":
            return self.t
        try:
            return self.columns[name]
        except KeyError:
            from vehicle_eom.runtime.suggest import did_you_mean

            hint = did_you_mean(name, list(self.columns), self.descriptions)
            raise KeyError(f"no column {name!r}{hint} (columns: {', '.join(self.columns)})") from None

    def state(self, name: str) -> np.ndarray:
        return self.x[self.state_names.index(name)]

    def final(self) -> dict[str, float]:
        return {k: float(v[-1]) for k, v in self.columns.items()}

    def column_info(self) -> dict[str, dict[str, str]]:
        """Unit and description of every column (what ``columns.json`` holds)."""
        return {n: {"unit": self.units.get(n, ""), "description": self.descriptions.get(n, n)} for n in self.columns}

    def to_csv(self, path: Path) -> Path:
        """Write every column to CSV (one header row of names), atomically."""
        names = list(self.columns)
        data = np.column_stack([self.columns[n] for n in names]) if len(self.t) else np.zeros((0, len(names)))
        lines = [",".join(names)]
        lines += [",".join(f"{v:.10g}" for v in row) for row in data]
        atomic_write_text(Path(path), "\n".join(lines) + "\n")
        return Path(path)

    def to_dataframe(self):
        """A pandas DataFrame of the columns, with ``df.attrs["units"]`` and ``["descriptions"]``."""
        try:
            import pandas as pd
        except ImportError as err:
            raise ImportError("to_dataframe needs pandas: pip install pandas") from err
        df = pd.DataFrame({k: np.asarray(v) for k, v in self.columns.items()})
        df.attrs["units"] = {n: self.units.get(n, "") for n in self.columns}
        df.attrs["descriptions"] = {n: self.descriptions.get(n, n) for n in self.columns}
        return df

    def to_xarray(self):
        """An xarray Dataset over time, with CF ``units`` and ``long_name`` on every variable."""
        import xarray as xr

        info = self.column_info()
        data = {
            n: ("time", np.asarray(v), {"units": info[n]["unit"], "long_name": info[n]["description"]})
            for n, v in self.columns.items()
            if n != "t"
        }
        t_unit = self.units.get("t", "s")
        ds = xr.Dataset(data, coords={"time": ("time", self.t, {"units": t_unit, "long_name": "time"})})
        ds.attrs.update({"status": self.status, "message": self.message, "variant": str(self.meta.get("variant", ""))})
        return ds

    def plot(self, names=None, title: str = ""):
        """A matplotlib Figure: the overview panels, or one panel per named column against time."""
        from vehicle_eom.runtime.reports.plots import columns_figure, overview_figure

        if names is None:
            return overview_figure(self, title)
        return columns_figure(self, [names] if isinstance(names, str) else list(names), title)

    def animate(self, path: Path, **options) -> Path:
        """An animation of the run (GIF or MP4): from above on its path and from behind with roll
        and pitch exaggerated; ``options`` as `vehicle_eom.runtime.reports.animate.animate`."""
        from vehicle_eom.runtime.reports.animate import animate

        return animate(self.columns, path, title=options.pop("title", str(self.meta.get("scenario", ""))), **options)

    def save(self, folder: Path, plots: bool = True) -> list[Path]:
        """Write what ``vehicle-eom simulate`` writes; return the files written.

        timeseries.csv, columns.json, summary.json, and with ``plots`` overview.png (and
        modes.png with a variable number of DOF).
        """
        from vehicle_eom.runtime.reports import plots as figures

        folder = output_path(folder, "folder")
        folder.mkdir(parents=True, exist_ok=True)
        written = [self.to_csv(folder / "timeseries.csv"), folder / "columns.json", folder / "summary.json"]
        atomic_write_text(written[1], json.dumps(self.column_info(), indent=1) + "\n")
        self.write_summary(written[2])
        if plots and len(self.t) > 1:
            title = " ".join(str(self.meta[k]) for k in ("scenario", "variant") if k in self.meta)
            written.append(figures.overview(self, folder / "overview.png", title))
            if "n_dof" in self.columns:
                written.append(figures.modes({self.meta.get("variant", "run"): self}, folder / "modes.png"))
        return written

    def summary(self) -> dict:
        """Headline numbers of the run (those whose columns it has; see `SUMMARY`)."""
        c = self.columns
        out = {
            "status": self.status,
            "message": self.message,
            "t_end": float(self.t[-1]) if len(self.t) else None,
        }
        if len(self.t):
            for key, needs, value in SUMMARY:
                if all(n in c for n in needs):
                    out[key] = value(c)
            if "n_dof" in c:
                out["n_switches"] = sum(1 for e in self.meta.get("events", []) if e["kind"] != "engage refused")
            from vehicle_eom.runtime.tyre_ranges import range_warnings

            warnings = plausibility_warnings(self.t, c) + range_warnings(self.t, c, self.meta.get("tyres"))
            out["warnings"] = sorted(warnings, key=lambda w: w["t"])
        out.update(self.meta)
        return out

    def write_summary(self, path: Path) -> None:
        atomic_write_text(Path(path), json.dumps(self.summary(), indent=2) + "\n")
