"""Ride comfort and road holding from a run's signals (the README's "Roads": ride KPIs).

What a run gives (no road height is needed for the computation itself):

- the acceleration of a seat point at (x_s, y_s, z_s) (m, body axes: x forward, y left,
  z up, from the centre of mass): a_P = a_C + alpha x r + omega x (omega x r), with
  a_C = (ax_b, ay_b, d(z_c_dot)/dt), omega = (phi_dot, theta_dot, psi_dot) the roll, pitch
  and yaw rates (small roll and pitch: the body rates are the angle rates) and alpha its
  derivative. The derivatives are those of cubic splines through the run's velocity
  states, evaluated on a grid of at least `WEIGHT_RATE` Hz, so the weighting filters see
  their band limits whatever the run's output step;
- ISO 2631-1:1997 frequency-weighted r.m.s. (W_k vertical, W_d horizontal, eq 1) and the
  vibration dose value (eq 5) of those accelerations (runtime/road/iso2631.py);
- the dynamic load coefficient std(N_i) / mean(N_i) and the least contact force min(N_i)
  per wheel (N);
- the power spectral density of the seat accelerations (Welch's method, scipy.signal) and
  its chart.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.errors import ArgumentTypeError, DataError, ParameterError
from vehicle_eom.runtime.road import iso2631

WEIGHT_RATE = 500.0  # Hz: the least sampling rate the weighting filters run at (their band limit is 100 Hz)
AXES = ("x", "y", "z")
#: the weighting of each axis (ISO 2631-1 Table 1, seated: W_d horizontal, W_k vertical)
WEIGHTING = {"x": "Wd", "y": "Wd", "z": "Wk"}


def _signal(solution, name: str) -> np.ndarray:
    """An output column, else a state, of ``solution`` by name."""
    columns = solution.columns
    if name in columns:
        return np.asarray(columns[name], float)
    if name in getattr(solution, "state_names", ()):
        return np.asarray(solution.state(name), float)
    raise DataError(f"the run has no {name!r} (an output or state the ride KPIs need); run a vehicle variant")


def _times(solution, t_start: float) -> tuple[np.ndarray, np.ndarray]:
    """(the run's times, the mask of those from ``t_start`` on), checked."""
    if not (hasattr(solution, "t") and hasattr(solution, "columns")):
        raise ArgumentTypeError(f"solution must be a Solution (ve.simulate), got {type(solution).__name__}")
    t = np.asarray(solution.t, float)
    if len(t) < 8:
        raise DataError(f"ride KPIs need a run of at least 8 output times, got {len(t)}")
    if not (isinstance(t_start, (int, float)) and np.isfinite(t_start) and t[0] <= t_start < t[-4]):
        raise ParameterError(f"t_start must be a time (s) within the run, {t[0]:g} .. {t[-4]:g} s, got {t_start!r}")
    return t, t >= t_start


def fine_grid(t: np.ndarray, t_start: float) -> np.ndarray:
    """The weighting filters' even grid (s) from ``t_start`` to the end of the run's times ``t``:
    the run's own step where it is finer than 1 / `WEIGHT_RATE`."""
    dt = float(np.median(np.diff(t)))
    step = min(dt, 1.0 / WEIGHT_RATE)
    return np.arange(t_start, t[-1] + step / 2, step)


@checked(x_s="number", y_s="number", z_s="number", t_start="number")
def seat_acceleration(solution, x_s: float = 0.0, y_s: float = 0.0, z_s: float = 0.0, *,
                      t_start: float = 0.0) -> dict[str, np.ndarray]:  # fmt: skip
    """The acceleration (m/s^2) of the seat point (x_s, y_s, z_s) (m, body axes from the centre
    of mass) along the body's x, y and z axes (module docstring), from ``t_start`` (s) on.

    Returns {"t": times (s), "x", "y", "z": accelerations}, on an even grid of at least
    `WEIGHT_RATE` Hz (the run's own output step where it is finer).
    """
    from scipy.interpolate import CubicSpline

    t, _ = _times(solution, t_start)
    tf = fine_grid(t, t_start)

    def spline(name):
        return CubicSpline(t, _signal(solution, name))

    a_c = np.array([CubicSpline(t, _signal(solution, "ax_b"))(tf), CubicSpline(t, _signal(solution, "ay_b"))(tf),
                    spline("z_c_dot").derivative()(tf)])  # fmt: skip
    rates = [spline(n) for n in ("phi_dot", "theta_dot", "psi_dot")]
    omega = np.array([r(tf) for r in rates])
    alpha = np.array([r.derivative()(tf) for r in rates])
    r = np.array([x_s, y_s, z_s], float)[:, None]
    a = a_c + np.cross(alpha, r, axis=0) + np.cross(omega, np.cross(omega, r, axis=0), axis=0)
    return {"t": tf, "x": a[0], "y": a[1], "z": a[2]}


def dynamic_load_coefficient(normal_load) -> float:
    """std(N) / mean(N) of a wheel's contact force series ``normal_load`` (N)."""
    n = np.asarray(normal_load, float)
    if n.ndim != 1 or len(n) < 2 or not np.all(np.isfinite(n)):
        raise DataError("dynamic_load_coefficient: give a series of at least 2 finite contact forces (N)")
    mean = float(np.mean(n))
    if mean <= 0:
        raise DataError(f"dynamic_load_coefficient: the mean contact force is {mean:g} N; the wheel is off the road")
    return float(np.std(n) / mean)


@checked(x_s="number", y_s="number", z_s="number", t_start="number")
def ride_kpis(solution, x_s: float = 0.0, y_s: float = 0.0, z_s: float = 0.0, *,
              t_start: float = 0.0) -> dict[str, float]:  # fmt: skip
    """Ride and road-holding KPIs of a run from ``t_start`` (s) on, at the seat point
    (x_s, y_s, z_s) (m, body axes from the centre of mass).

    Returns ``aw_x``, ``aw_y`` (W_d), ``aw_z`` (W_k): frequency-weighted r.m.s. (m/s^2);
    ``vdv_x``, ``vdv_y``, ``vdv_z``: vibration dose values (m/s^1.75); ``dlc1..4``: dynamic
    load coefficients (-); ``N_min1..4``: least contact forces (N); wheels 1 fl, 2 fr, 3 rl, 4 rr.
    """
    a = seat_acceleration(solution, x_s, y_s, z_s, t_start=t_start)
    fs = 1.0 / (a["t"][1] - a["t"][0])
    out = {}
    for axis in AXES:
        out[f"aw_{axis}"] = iso2631.weighted_rms(a[axis], fs, WEIGHTING[axis])
    for axis in AXES:
        out[f"vdv_{axis}"] = iso2631.vdv(a[axis], fs, WEIGHTING[axis])
    _, on = _times(solution, t_start)
    for i in range(1, 5):
        n = _signal(solution, f"N{i}")[on]
        out[f"dlc{i}"] = dynamic_load_coefficient(n)
        out[f"N_min{i}"] = float(np.min(n))
    return out


#: units of `ride_kpis`
UNITS = {**{f"aw_{a}": "m/s^2" for a in AXES}, **{f"vdv_{a}": "m/s^1.75" for a in AXES},
         **{f"dlc{i}": "-" for i in range(1, 5)}, **{f"N_min{i}": "N" for i in range(1, 5)}}  # fmt: skip


@checked(x_s="number", y_s="number", z_s="number", t_start="number", segment="number")
def acceleration_psd(solution, x_s: float = 0.0, y_s: float = 0.0, z_s: float = 0.0, *, t_start: float = 0.0,
                     segment: float = 8.0) -> dict[str, np.ndarray]:  # fmt: skip
    """One-sided PSD ((m/s^2)^2/Hz) of the seat accelerations by Welch's method (Hann windows of
    ``segment`` s, half overlapping). Returns {"f": frequencies (Hz), "x", "y", "z"}."""
    from scipy import signal

    a = seat_acceleration(solution, x_s, y_s, z_s, t_start=t_start)
    fs = 1.0 / (a["t"][1] - a["t"][0])
    if not segment > 0:
        raise ParameterError(f"segment must be a positive number of seconds, got {segment!r}")
    n = min(len(a["t"]), max(8, int(round(segment * fs))))
    out = {}
    for axis in AXES:
        f, p = signal.welch(a[axis], fs=fs, nperseg=n, detrend="constant")
        out["f"], out[axis] = f, p
    return out


def psd_chart(solution, path: Path, x_s: float = 0.0, y_s: float = 0.0, z_s: float = 0.0, *, t_start: float = 0.0,
              segment: float = 8.0, f_max: float = 50.0) -> Path:  # fmt: skip
    """A PNG chart of `acceleration_psd` (log-log, 0.5 .. ``f_max`` Hz), written whole at ``path``."""
    from vehicle_eom.runtime.files import atomic_path
    from vehicle_eom.runtime.reports.plots import subplots

    psd = acceleration_psd(solution, x_s, y_s, z_s, t_start=t_start, segment=segment)
    f = psd["f"]
    keep = (f >= 0.5) & (f <= f_max)
    fig, ax = subplots(1, 1, figsize=(7, 4.5))
    styles = {"x": ("tab:blue", "longitudinal x"), "y": ("tab:green", "lateral y"), "z": ("tab:red", "vertical z")}
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

    top = max(float(np.max(psd[axis][keep], initial=0.0)) for axis in AXES)
    for axis in AXES:
        p = psd[axis][keep]
        if np.any(p > 0):
            ax.loglog(f[keep], np.where(p > 0, p, np.nan), color=styles[axis][0], label=styles[axis][1])
    if top > 0:
        ax.set_ylim(top * 1e-10, top * 3)  # ten decades below the largest: numerical floor left out
    ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("acceleration PSD [(m/s²)²/Hz]")
    ax.set_title(f"seat acceleration at ({x_s:g}, {y_s:g}, {z_s:g}) m (Welch, {segment:g} s windows)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return path
