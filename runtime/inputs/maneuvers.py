"""Inputs as functions of time: steering-wheel angle, pedal angle, brake torque, gear.

Every maneuver is piecewise smooth. On each piece, starting at time t_s, its value is

    u(t) = c0 + c1 (t - t_s) + A sin(w (t - t_s) + phase)

so one integrator serves every maneuver: the five coefficients of the current piece are
parameters of the integration segment, and the piece boundaries are breakpoints where
the integrator stops and restarts. A step is therefore exact in time and never smeared,
and IDAS never steps across a discontinuity (Approach 1's pedal staircase).
"""

from __future__ import annotations

import dataclasses
import difflib
import io
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.errors import ScenarioError
from vehicle_eom.runtime.files import read_text


@dataclass(frozen=True)
class Piece:
    """One smooth piece, valid from ``start`` (s) to the next piece's start."""

    start: float
    c0: float
    c1: float = 0.0
    A: float = 0.0
    w: float = 0.0
    phase: float = 0.0

    def rebased(self, t: float) -> tuple[float, float, float, float, float]:
        """Coefficients of the same piece written with the origin moved to time t."""
        d = t - self.start
        return (self.c0 + self.c1 * d, self.c1, self.A, self.w, self.phase + self.w * d)

    def value(self, t):
        d = np.asarray(t, dtype=float) - self.start
        return self.c0 + self.c1 * d + self.A * np.sin(self.w * d + self.phase)


class Maneuver:
    """Base class: a list of pieces from t = 0 on.

    Subclasses return their raw pieces from ``_pieces`` (the first one holding from
    the beginning); `pieces` moves the origin of the piece in force at t = 0 to 0 and
    drops any that ended before.
    """

    kind = "maneuver"

    def _pieces(self) -> list[Piece]:  # pragma: no cover - abstract
        raise NotImplementedError

    def pieces(self) -> list[Piece]:
        return list(self._normalised)

    def n_pieces(self) -> int:
        """How many pieces the maneuver has (without building them)."""
        return len(self._normalised)

    @cached_property
    def _normalised(self) -> tuple[Piece, ...]:
        raw = sorted(self._pieces(), key=lambda p: p.start)
        before = [p for p in raw if p.start <= 0.0]
        first = before[-1] if before else raw[0]
        c = first.rebased(0.0) if before else (first.c0, first.c1, first.A, first.w, first.phase)
        return (Piece(0.0, *c), *(p for p in raw if p.start > 0.0))

    @cached_property
    def _starts(self) -> np.ndarray:
        return np.array([p.start for p in self._normalised])

    def piece_at(self, t: float, tol: float = 1e-12) -> Piece:
        """The piece in force at t (right-continuous: at a step, the new value; a piece
        starting within ``tol`` after t counts as started)."""
        k = int(np.searchsorted(self._starts, t + tol, side="right")) - 1
        return self._normalised[max(k, 0)]

    def breakpoints(self) -> list[float]:
        return [p.start for p in self._normalised[1:]]

    @cached_property
    def _coefficients(self) -> np.ndarray:
        """(c0, c1, A, w, phase) of every piece, shape (5, n_pieces)."""
        return np.array([(p.c0, p.c1, p.A, p.w, p.phase) for p in self._normalised]).T

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = np.maximum(np.searchsorted(self._starts, t + 1e-12, side="right") - 1, 0)
        c0, c1, A, w, ph = self._coefficients[:, idx]
        d = t - self._starts[idx]
        return c0 + c1 * d + A * np.sin(w * d + ph)


@dataclass(frozen=True)
class Constant(Maneuver):
    value: float
    kind = "constant"

    def _pieces(self):
        return [Piece(0.0, float(self.value))]


@dataclass(frozen=True)
class Ramp(Maneuver):
    """Linear change from ``start_value`` at ``t_start`` to ``end_value`` at ``t_end``."""

    t_start: float
    t_end: float
    start_value: float
    end_value: float
    kind = "ramp"

    def __post_init__(self):
        if not self.t_end > self.t_start:
            raise ScenarioError(f"ramp: t_end ({self.t_end}) must be after t_start ({self.t_start})")

    def _pieces(self):
        slope = (self.end_value - self.start_value) / (self.t_end - self.t_start)
        return [
            Piece(min(self.t_start, 0.0) - 1.0, self.start_value),
            Piece(self.t_start, self.start_value, slope),
            Piece(self.t_end, self.end_value),
        ]


@dataclass(frozen=True)
class Step(Maneuver):
    t_step: float
    before: float
    after: float
    kind = "step"

    def _pieces(self):
        return [Piece(min(self.t_step, 0.0) - 1.0, self.before), Piece(self.t_step, self.after)]


@dataclass(frozen=True)
class Pulse(Maneuver):
    """``base`` before t_on and from t_off on, ``value`` in between (two steps)."""

    t_on: float
    t_off: float
    base: float
    value: float
    kind = "pulse"

    def __post_init__(self):
        if not self.t_off > self.t_on:
            raise ScenarioError(f"pulse: t_off ({self.t_off}) must be after t_on ({self.t_on})")

    def _pieces(self):
        return [
            Piece(min(self.t_on, 0.0) - 1.0, self.base),
            Piece(self.t_on, self.value),
            Piece(self.t_off, self.base),
        ]


@dataclass(frozen=True)
class Staircase(Maneuver):
    """Approach 1's pedal: ``steps`` equal steps from ``start_value`` to ``end_value``.

    The k-th step (k = 1..steps) happens at t_start + (k - 1) * duration / steps and
    raises the value to start_value + k * (end_value - start_value) / steps, so the
    transition starts at t_start and the final value holds from
    t_start + duration * (steps - 1) / steps on.
    """

    t_start: float
    duration: float
    start_value: float
    end_value: float
    steps: int
    kind = "staircase"

    def __post_init__(self):
        if int(self.steps) != self.steps or self.steps < 1:
            raise ScenarioError(f"staircase: steps must be a whole number >= 1, got {self.steps!r}")
        if not self.duration > 0:
            raise ScenarioError(f"staircase: duration must be > 0 s, got {self.duration!r}")

    def n_pieces(self) -> int:
        return int(self.steps) + 1

    def _pieces(self):
        n = int(self.steps)
        dv = (self.end_value - self.start_value) / n
        ps = [Piece(min(self.t_start, 0.0) - 1.0, self.start_value)]
        for k in range(1, n + 1):
            ps.append(Piece(self.t_start + (k - 1) * self.duration / n, self.start_value + k * dv))
        return ps


@dataclass(frozen=True)
class Sine(Maneuver):
    """offset + amplitude * sin(2 pi f (t - t_start)) from t_start, for ``cycles`` periods."""

    amplitude: float
    frequency: float
    t_start: float = 0.0
    offset: float = 0.0
    cycles: float = math.inf
    kind = "sine"

    def __post_init__(self):
        if not self.frequency > 0:
            raise ScenarioError(f"sine: frequency must be > 0 Hz, got {self.frequency!r}")
        if not self.cycles > 0:
            raise ScenarioError(f"sine: cycles must be > 0, got {self.cycles!r}")

    def _pieces(self):
        w = 2 * math.pi * self.frequency
        ps = [
            Piece(min(self.t_start, 0.0) - 1.0, self.offset),
            Piece(self.t_start, self.offset, 0.0, self.amplitude, w, 0.0),
        ]
        if math.isfinite(self.cycles):
            ps.append(Piece(self.t_start + self.cycles / self.frequency, self.offset))
        return ps


@dataclass(frozen=True)
class SineWithDwell(Maneuver):
    """The NHTSA sine-with-dwell: a sine of ``frequency`` that holds its second peak.

    From t_start: 3/4 of a period of amplitude * sin, a dwell of ``dwell`` s at the
    negative peak, then the last quarter period back to zero.
    """

    amplitude: float
    frequency: float = 0.7
    t_start: float = 0.0
    dwell: float = 0.5
    kind = "sine_with_dwell"

    def __post_init__(self):
        if not self.frequency > 0:
            raise ScenarioError(f"sine_with_dwell: frequency must be > 0 Hz, got {self.frequency!r}")
        if not self.dwell >= 0:
            raise ScenarioError(f"sine_with_dwell: dwell must be >= 0 s, got {self.dwell!r}")

    def _pieces(self):
        w = 2 * math.pi * self.frequency
        T = 1 / self.frequency
        t0 = self.t_start
        return [
            Piece(min(t0, 0.0) - 1.0, 0.0),
            Piece(t0, 0.0, 0.0, self.amplitude, w, 0.0),
            Piece(t0 + 0.75 * T, -self.amplitude),
            Piece(t0 + 0.75 * T + self.dwell, 0.0, 0.0, self.amplitude, w, 1.5 * math.pi),
            Piece(t0 + T + self.dwell, 0.0),
        ]


@dataclass(frozen=True)
class Table(Maneuver):
    """Linear interpolation in a table of (time, value); constant outside it."""

    times: tuple
    values: tuple
    kind = "table"

    def __post_init__(self):
        t = np.asarray(self.times, dtype=float)
        if len(t) < 1 or len(t) != len(self.values):
            raise ScenarioError("table: times and values must be non-empty and of equal length")
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0)) + 1
            raise ScenarioError(f"table: times must be strictly increasing (row {k + 1}: {t[k]} after {t[k - 1]})")

    def _pieces(self):
        t = [float(x) for x in self.times]
        v = [float(x) for x in self.values]
        ps = [Piece(min(t[0], 0.0) - 1.0, v[0])]
        for k in range(len(t) - 1):
            ps.append(Piece(t[k], v[k], (v[k + 1] - v[k]) / (t[k + 1] - t[k])))
        ps.append(Piece(t[-1], v[-1]))
        return ps

    @classmethod
    def from_csv(cls, path: Path, column: str, time_column: str = "t") -> Table:
        path = Path(path)
        try:
            text = read_text(path, "table file", ScenarioError)
            data = np.genfromtxt(io.StringIO(text), delimiter=",", names=True, dtype=float)
        except (OSError, ValueError) as err:
            raise ScenarioError(f"table file {path} cannot be read as CSV with a header row: {err}") from err
        names = data.dtype.names or ()
        for c in (time_column, column):
            if c not in names:
                raise ScenarioError(f"table file {path} has no column {c!r} (columns: {', '.join(names)})")
        t, v = np.atleast_1d(data[time_column]), np.atleast_1d(data[column])
        bad = np.flatnonzero(~np.isfinite(t) | ~np.isfinite(v))
        if bad.size:
            raise ScenarioError(f"table file {path}: non-numeric or missing value in row {bad[0] + 2}")
        return cls(tuple(t), tuple(v))


@dataclass(frozen=True)
class Held(Maneuver):
    """Values held from each time to the next (a zero-order hold)."""

    times: tuple
    values: tuple
    kind = "held"

    def _pieces(self):
        return [Piece(float(t), float(v)) for t, v in zip(self.times, self.values)]


KINDS = {c.kind: c for c in (Constant, Ramp, Step, Pulse, Staircase, Sine, SineWithDwell, Table)}


def maneuver_from_dict(d, where: str = "", base_dir: Path | None = None) -> Maneuver:
    """Build a maneuver from a scenario entry (a number means a constant)."""
    if isinstance(d, (int, float)) and not isinstance(d, bool):
        if not math.isfinite(d):
            raise ScenarioError(f"{where}: a constant input must be finite, got {d!r}")
        return Constant(float(d))
    if not isinstance(d, dict) or "kind" not in d:
        raise ScenarioError(
            f"{where}: expected a number or a table with a 'kind' key (one of {', '.join(KINDS)}), got {d!r}"
        )
    d = dict(d)
    kind = d.pop("kind")
    if kind not in KINDS:
        raise ScenarioError(f"{where}: unknown maneuver kind {kind!r}; choose one of {', '.join(KINDS)}")
    if kind == "table" and "file" in d:
        fields = {"file", "column", "time_column"}
        unknown = sorted(set(d) - fields)
        if unknown or "column" not in d:
            problem = f"unknown field(s) {unknown}" if unknown else "no 'column'"
            raise ScenarioError(
                f"{where}: a table from a file has {problem}; its fields are file (a CSV path), column (the input's "
                "column) and time_column (default 't')"
            )
        path = Path(d.pop("file"))
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        return Table.from_csv(path, str(d.pop("column")), str(d.pop("time_column", "t")))
    cls = KINDS[kind]
    fields = [f.name for f in dataclasses.fields(cls)]
    required = [f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING]
    unknown = sorted(set(d) - set(fields))
    missing = [f for f in required if f not in d]
    if unknown or missing:
        hints = []
        for key in unknown:
            close = difflib.get_close_matches(key, fields, n=1)
            hints.append(f"{key!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        problem = (f"unknown field(s) {', '.join(hints)}" if unknown else "") + (
            ("; " if unknown else "") + f"missing {', '.join(missing)}" if missing else ""
        )
        raise ScenarioError(f"{where}: bad fields for a {kind} maneuver: {problem}. Its fields are {_field_list(cls)}")
    if kind == "table":
        for key in ("times", "values"):
            v = d[key]
            if not (isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
                raise ScenarioError(f"{where}: field {key!r} of a table must be a list of numbers, got {v!r}")
            if not all(math.isfinite(x) for x in v):
                raise ScenarioError(f"{where}: field {key!r} of a table must hold finite numbers")
        try:
            return Table(tuple(float(x) for x in d["times"]), tuple(float(x) for x in d["values"]))
        except ScenarioError as err:
            raise ScenarioError(f"{where}: {err}") from None
    for key, value in d.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{where}: field {key!r} must be a number, got {value!r}")
        if not math.isfinite(value) and not (key == "cycles" and value == math.inf):
            raise ScenarioError(f"{where}: field {key!r} must be finite, got {value!r}")
    try:
        return cls(**d)
    except ScenarioError as err:
        raise ScenarioError(f"{where}: {err}") from None


def _field_list(cls) -> str:
    """'a, b (default 0), ...' of a maneuver class's fields."""
    parts = []
    for f in dataclasses.fields(cls):
        parts.append(f.name if f.default is dataclasses.MISSING else f"{f.name} (default {f.default})")
    return ", ".join(parts)
