"""The plan of a run: output times, input breakpoints and the inputs' piece coefficients.

Every maneuver is piecewise smooth (runtime/inputs/maneuvers.py): on each piece its value
is c0 + c1 t + A sin(w t + phase), written here in absolute time t. The DAE handed to
IDAS takes these coefficients as its piecewise-constant input ``u`` (see `u_names`):

    u = [t_offset, <input>.c0, <input>.c1, <input>.A, <input>.w, <input>.phase, ...]

and evaluates each input at t_offset + t. A run is integrated in segments between the
breakpoints (piece boundaries), each one IDAS call from a fresh start on a grid relative
to its start a, with t_offset = a and ``u`` constant: steps are exact in time and IDAS
never steps across a discontinuity. ``Plan.U`` holds ``u`` on every interval of the grid
of output times and breakpoints (t_offset 0), the form a failing run's interval-by-interval
retry uses.

A `Plan` is data, built once per run and shared by runs, fits, sensitivities and events.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from vehicle_eom.derive.corners import WHEEL_SUFFIX
from vehicle_eom.runtime.arguments import option, spelled
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Maneuver

#: Coefficients of a maneuver piece, in the order of `Piece.rebased`.
COEFFICIENTS = ("c0", "c1", "A", "w", "phase")
#: Most output times of one run (each costs a column of every output).
MAX_OUTPUTS = 2_000_000
#: Most numbers one result may hold (output times x columns, samples x values): 8 bytes each, 2 GB.
MAX_VALUES = 250_000_000
#: Most input pieces of one run (each is an IDAS restart).
MAX_PIECES = 100_000
_EPS = 1e-12
#: Input breakpoints closer than this (s) to each other or to an output time are one: the
#: pieces starting within it are in force from the first (no restart for a sliver of time).
MERGE = 1e-9


def u_names(input_names) -> list[str]:
    """Names of the entries of the DAE's ``u``: t_offset, then five coefficients per input."""
    return ["t_offset"] + [f"{n}.{c}" for n in input_names for c in COEFFICIENTS]


def default_input(name: str) -> float:
    """Value of an input no maneuver sets: gear 2, clutch closed, every wheel rolling, each wheel's
    friction factor 1, all else 0."""
    if name == "gear":
        return 2.0
    return 1.0 if name.startswith(("mode", "mu_")) or name == "clutch" else 0.0


#: The values each input may take: (low, high, what they mean). Every piece of a maneuver is
#: checked over the run (`check_input_ranges`); the gear, a whole number of the gearbox, is
#: checked against the model's gear ratios (`Simulator.check_plan`).
INPUT_RANGES: dict[str, tuple[float, float, str]] = {
    "delta_sw": (-math.inf, math.inf, "a steering-wheel angle in rad"),
    "phi_p": (0.0, math.inf, "a pedal angle in rad, 0 released"),
    "M_b": (0.0, math.inf, "a brake torque in N*m, 0 released"),
    "clutch": (0.0, 1.0, "0 open .. 1 closed"),
    **{f"M_b_{w}": (0.0, math.inf, "a brake torque in N*m, 0 released") for w in WHEEL_SUFFIX.values()},
    # a factor of 0 would divide by zero in the tyre laws (tanh: K_s sigma / mu; MF: B = K / C D)
    **{f"mu_{w}": (0.01, 10.0, "a friction factor on mu, 1 the road's mu") for w in WHEEL_SUFFIX.values()},
}


def check_size(rows: int, columns: int, what: str, fix: str, max_rows: int | None = None) -> None:
    """Refuse a result of ``rows`` x ``columns`` numbers beyond `MAX_VALUES` (or ``rows`` beyond
    ``max_rows``) before anything is allocated: a ParameterError saying ``what`` and ``fix``.

    Every size a user chooses (output step, output times, samples) is checked here.
    """
    rows, columns = int(rows), max(1, int(columns))
    if max_rows is not None and rows > max_rows:
        raise ParameterError(f"{what} gives {rows} output times (at most {max_rows}); {fix}")
    if rows * columns > MAX_VALUES:
        raise ParameterError(
            f"{what} gives {rows} x {columns} values ({rows * columns * 8 / 2**30:.3g} GiB; at most {MAX_VALUES}, "
            f"{MAX_VALUES * 8 / 2**30:.3g} GiB); {fix}"
        )


def output_grid(t0: float, t_end: float, dt: float, columns: int = 1, max_rows: int = MAX_OUTPUTS,
                name: str | None = None) -> np.ndarray:  # fmt: skip
    """Output times t0, t0 + dt, ..., t_end (the last one exact), checked (`check_size`) to hold
    at most ``max_rows`` times and `MAX_VALUES` numbers in ``columns`` columns.

    ``name``: the setting ``dt`` comes from, as messages name it (default `option`'s output_step:
    ``--output-step`` on the command line)."""
    name = name or option("output_step")
    if isinstance(dt, bool) or not (isinstance(dt, (int, float, np.integer, np.floating)) and dt > 0
                                    and math.isfinite(dt)):  # fmt: skip
        raise ParameterError(f"{name} (the output step) must be a positive number of seconds, got {dt!r}")
    if not t_end > t0:
        raise ParameterError(f"duration must be > 0 s (t_end {t_end} <= t0 {t0})")
    ratio = (t_end - t0) / dt
    n = int(math.floor(ratio + 1e-9)) if ratio < 1e18 else 10**18  # a step of 1e-300 s is "too many" too
    most = min(max_rows, MAX_VALUES // max(1, int(columns)))
    check_size(n + 1, columns, f"{name} {dt:g} s (the output step) over {t_end - t0:g} s",
               f"give {name} of at least {(t_end - t0) / max(1, most - 1):.3g} s", max_rows)  # fmt: skip
    t = t0 + dt * np.arange(n + 1)
    if t_end - t[-1] > 1e-9 * max(1.0, dt):
        t = np.append(t, t_end)
    t[-1] = t_end
    return t


def input_list(input_names, inputs: dict[str, Maneuver]) -> list[Maneuver]:
    """Maneuvers in the model's input order; an input no maneuver sets is constant (`default_input`)."""
    if not isinstance(inputs, dict):
        raise ParameterError(f"inputs must be a dict of input name -> maneuver or number, got {type(inputs).__name__}")
    unknown = sorted(set(inputs) - set(input_names))
    if unknown:
        raise ParameterError(f"unknown input(s) {unknown}; inputs are {', '.join(input_names)}")
    out = []
    for n in input_names:
        mv = inputs.get(n, default_input(n))
        if isinstance(mv, (int, float, np.integer, np.floating)) and not isinstance(mv, bool):
            if not math.isfinite(mv):
                raise ParameterError(f"input {n} must be finite, got {mv!r}")
            mv = Constant(float(mv))  # a number is a constant input
        elif not isinstance(mv, Maneuver):
            raise ParameterError(
                f"input {n} must be a number or a maneuver (e.g. ve.runtime.inputs.maneuvers.Step(1.0, 0.0, 0.1)), "
                f"got {type(mv).__name__}"
            )
        out.append(mv)
    return out


def piece_extremes(piece, a: float, b: float) -> list[tuple[float, float]]:
    """(value, time) of a piece's smallest and largest values on [a, b]: its ends and the
    turning points of c0 + c1 d + A sin(w d + phase), d = t - start, inside (first and last
    of each kind: with a trend c1 the extreme one is at either end of the run of peaks)."""
    out = [(float(piece.value(a)), a), (float(piece.value(b)), b)]
    A, w, c1 = piece.A, piece.w, piece.c1
    if A and w and b > a and abs(c1) <= abs(A * w):
        # du/dt = c1 + A w cos(theta) = 0 at theta = +-acos(-c1 / (A w)) + 2 pi k, theta = w d + phase
        th_a, th_b = sorted((w * (a - piece.start) + piece.phase, w * (b - piece.start) + piece.phase))
        base = math.acos(max(-1.0, min(1.0, -c1 / (A * w))))
        for root in (base, -base):
            first = root + 2 * math.pi * math.ceil((th_a - root) / (2 * math.pi))
            last = root + 2 * math.pi * math.floor((th_b - root) / (2 * math.pi))
            for th in {first, last}:
                if th_a <= th <= th_b:
                    t = piece.start + (th - piece.phase) / w
                    out.append((float(piece.value(t)), t))
    return out


def check_input_ranges(plan: Plan) -> None:
    """Refuse a plan whose inputs leave their ranges (`INPUT_RANGES`) during the run: a ParameterError
    naming the input, the value, the time and the allowed range (a ramp's end, a sine's peaks)."""
    for name, mv in zip(plan.input_names, plan.maneuvers):
        if name not in INPUT_RANGES:
            continue
        low, high, meaning = INPUT_RANGES[name]
        pieces = mv.pieces()
        ends = [p.start for p in pieces[1:]] + [math.inf]
        for piece, end in zip(pieces, ends):
            a, b = max(piece.start, plan.t0), min(end, plan.t_end)
            if a > plan.t_end:
                break
            if b < a:
                continue
            for value, t in sorted(piece_extremes(piece, a, b), key=lambda vt: vt[1]):
                # a rounding tolerance: a ramp to 1 may end at 1 + 2e-16
                if not (math.isfinite(value) and low - 1e-9 * max(1, abs(low)) <= value <= high + 1e-9 * max(1, high)):
                    allowed = (
                        "a finite number" if math.isinf(low) and math.isinf(high)
                        else f">= {low:g}" if math.isinf(high)
                        else f"<= {high:g}" if math.isinf(low)
                        else f"in [{low:g}, {high:g}]"
                    )  # fmt: skip
                    raise ParameterError(
                        f"input {name} is {value:.6g} at t = {t:.6g} s ({mv.kind}); it must be {allowed} "
                        f"({meaning}): change the scenario's [inputs] {name}"
                    )


def pieces_u(maneuvers, t: float, offset: float = 0.0) -> np.ndarray:
    """The DAE input of the maneuvers' pieces in force at ``t`` (right-continuous), with ``offset``."""
    return np.concatenate([[offset], *(mv.piece_at(t, MERGE).rebased(0.0) for mv in maneuvers)])


@dataclass(frozen=True)
class Segment:
    """A stretch of a plan between two breakpoints, integrated on a relative grid.

    ``grid`` is relative to ``start``, its last entry the segment's length; the first
    ``n_out`` entries are output times. ``u`` is the DAE's input on the whole segment.
    """

    start: float
    grid: tuple[float, ...]
    n_out: int
    u: np.ndarray

    @cached_property
    def key(self) -> tuple[float, ...]:
        """The integrator grid (0, *grid), rounded: the key of the integrator caches."""
        return tuple(np.round(np.array((0.0, *self.grid)), 12).tolist())

    @cached_property
    def U(self) -> np.ndarray:
        """``u`` as the (n_u, len(grid)) input matrix of an integrator on the segment's grid."""
        return np.repeat(self.u.reshape(-1, 1), len(self.grid), axis=1)


@dataclass(frozen=True, eq=False)
class Plan:
    """Output times, breakpoints and DAE inputs of one run (build with `make_plan`).

    Attributes
    ----------
    input_names : tuple of str
        The model's inputs, in its order.
    maneuvers : tuple of Maneuver
        One per input.
    t_out : ndarray
        Output times (s), t_out[0] = t0.
    breaks : ndarray
        Input breakpoints strictly inside (t0, t_end) (s).
    grid : ndarray
        Integration grid: t0, then every output time and breakpoint, sorted, unique.
    U : ndarray
        DAE input on each grid interval, shape (len(u_names), len(grid) - 1).
    """

    input_names: tuple[str, ...]
    maneuvers: tuple[Maneuver, ...]
    t_out: np.ndarray
    breaks: np.ndarray
    grid: np.ndarray
    U: np.ndarray
    _segments: dict = field(default_factory=dict, repr=False)

    @property
    def t0(self) -> float:
        return float(self.t_out[0])

    @property
    def t_end(self) -> float:
        return float(self.t_out[-1])

    @cached_property
    def output_columns(self) -> np.ndarray:
        """Indices into grid[1:] of the output times after t0."""
        return np.searchsorted(self.grid[1:], self.t_out[1:] - _EPS)

    @cached_property
    def output_at_break(self) -> np.ndarray:
        """Per output time after t0: True where it is also an input breakpoint."""
        if not len(self.breaks):
            return np.zeros(len(self.t_out) - 1, bool)
        k = np.clip(np.searchsorted(self.breaks, self.t_out[1:] - _EPS), 0, len(self.breaks) - 1)
        return np.abs(self.breaks[k] - self.t_out[1:]) < 1e-9

    @cached_property
    def inputs_out(self) -> np.ndarray:
        """Input values at the output times, shape (n_inputs, len(t_out))."""
        return self.inputs_at(self.t_out)

    def inputs_at(self, t) -> np.ndarray:
        """Input values (right-continuous) at times ``t``, shape (n_inputs, len(t))."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.vstack([mv(t) for mv in self.maneuvers]) if len(t) else np.zeros((len(self.maneuvers), 0))

    def u_at(self, t: float, offset: float = 0.0) -> np.ndarray:
        """The DAE input of the pieces in force at ``t`` (right-continuous), with ``offset``."""
        return pieces_u(self.maneuvers, t, offset)

    def gear0(self) -> int:
        """The gear at t0."""
        return int(round(float(self.inputs_out[self.input_names.index("gear"), 0])))

    def segments(self, max_chunk: float = math.inf) -> list[Segment]:
        """The plan cut at every breakpoint and into chunks of at most ``max_chunk`` seconds.

        Chunks are cut at output times, so segments of equal grids share integrators.
        Built once per ``max_chunk``.
        """
        if max_chunk not in self._segments:
            self._segments[max_chunk] = self._cut(max_chunk)
        return self._segments[max_chunk]

    def _cut(self, max_chunk: float) -> list[Segment]:
        bounds = [self.t0]
        for b in [*self.breaks.tolist(), self.t_end]:
            a = bounds[-1]
            n = max(1, int(math.ceil((b - a) / max_chunk - 1e-9))) if math.isfinite(max_chunk) else 1
            for k in range(1, n):
                cut = a + k * (b - a) / n
                j = int(np.argmin(np.abs(self.t_out - cut)))
                if a < self.t_out[j] < b:
                    cut = float(self.t_out[j])
                if cut > bounds[-1]:
                    bounds.append(float(cut))
            bounds.append(float(b))
        out = []
        for a, b in zip(bounds[:-1], bounds[1:]):
            inside = self.t_out[(self.t_out > a + _EPS) & (self.t_out <= b + _EPS)]
            grid = [float(t - a) for t in inside]
            if not grid or abs(grid[-1] - (b - a)) > _EPS:
                grid.append(b - a)
            out.append(Segment(a, tuple(grid), len(inside), self.u_at(a, a)))
        return out


def _merged_breaks(maneuvers, t_out: np.ndarray, t0: float, t_end: float) -> np.ndarray:
    """The maneuvers' breakpoints inside (t0, t_end), each within `MERGE` of an output time
    moved onto it, and clusters closer than `MERGE` kept as their first."""
    b = np.array(sorted({x for mv in maneuvers for x in mv.breakpoints() if t0 < x < t_end}), dtype=float)
    if not len(b):
        return b
    j = np.clip(np.searchsorted(t_out, b), 1, len(t_out) - 1)
    near = np.where(np.abs(t_out[j - 1] - b) < np.abs(t_out[j] - b), t_out[j - 1], t_out[j])
    b = np.where(np.abs(near - b) < MERGE, near, b)
    b = np.unique(b)
    b = b[np.concatenate([[True], np.diff(b) >= MERGE])]
    return b[(b > t0) & (b < t_end)]


def _u_matrix(maneuvers, grid: np.ndarray) -> np.ndarray:
    """DAE inputs on each grid interval: the absolute coefficients of the pieces in force."""
    starts = grid[:-1]
    U = np.zeros((1 + len(COEFFICIENTS) * len(maneuvers), len(starts)))
    for k, mv in enumerate(maneuvers):
        pieces = mv.pieces()
        coefs = np.array([p.rebased(0.0) for p in pieces])  # (n_pieces, 5)
        idx = np.searchsorted(np.array([p.start for p in pieces]), starts + MERGE, side="right") - 1
        U[1 + 5 * k : 6 + 5 * k] = coefs[np.maximum(idx, 0)].T
    return U


def make_plan(
    input_names, inputs: dict[str, Maneuver], t0: float, duration: float, output_step: float, times=None
) -> Plan:
    """The plan of a run over ``duration`` seconds from ``t0`` with outputs every ``output_step``.

    ``times``: output times instead of the regular grid (t0 is added; measurement times of
    a fit), then ``duration`` and ``output_step`` are not used. Raises ParameterError for an
    unknown input, a non-positive step or duration, or a run with more output times or
    input pieces than it can hold (`MAX_OUTPUTS`, `MAX_PIECES`).
    """
    man = input_list(input_names, inputs)
    if times is None:
        t_out = output_grid(t0, t0 + duration, output_step,
                            name=spelled("the scenario's [scenario] output_step", "output_step"))  # fmt: skip
    else:
        t_out = np.unique(np.concatenate([[t0], np.asarray(times, dtype=float)]))
        if t_out[0] < t0 or len(t_out) < 2:
            raise ParameterError(f"output times must lie after t0 = {t0} s and be at least one")
    t_end = float(t_out[-1])
    n_pieces = sum(mv.n_pieces() for mv in man)
    if n_pieces > MAX_PIECES:
        raise ParameterError(
            f"the inputs have {n_pieces} pieces (at most {MAX_PIECES}); each is an integrator restart. "
            "Use fewer steps or a smoother maneuver"
        )
    breaks = _merged_breaks(man, t_out, t0, t_end)
    grid = np.concatenate([t_out, breaks])
    grid = np.unique(np.round(grid, 12))
    # a breakpoint within rounding of an output time is that output time (as in `segments`)
    keep = np.concatenate([[True], np.diff(grid) > _EPS])
    grid = grid[keep]
    grid[0], grid[-1] = t_out[0], t_end
    return Plan(tuple(input_names), tuple(man), t_out, breaks, grid, _u_matrix(man, grid))


def check_gears(plan: Plan, parameter_names) -> None:
    """Refuse a gear input that is not a whole number of the gearbox (gear ratios ``i_g<k>``) held between steps."""
    gears = sorted(int(n[3:]) for n in parameter_names if n.startswith("i_g") and n[3:].isdigit())
    k = plan.input_names.index("gear")
    for piece in plan.maneuvers[k].pieces():
        if piece.start > plan.t_end:
            break
        value = piece.c0
        if piece.c1 or piece.A or value != int(value) or int(value) not in gears:
            where = f" from t = {piece.start:g} s" if piece.start > plan.t0 else ""
            raise ParameterError(
                f"input gear{where} is {_describe(piece)}; a gear is a whole number of the gearbox "
                f"({gears[0]}..{gears[-1]}), held constant between steps (use a step, staircase or table "
                "of whole numbers)"
            )


def _describe(piece) -> str:
    if piece.c1 or piece.A:
        return "not constant (it ramps or oscillates)"
    return f"{piece.c0:g}"
