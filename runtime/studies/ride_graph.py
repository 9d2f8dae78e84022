"""The ride KPIs of runtime/studies/ride.py as CasADi expressions of a run's samples, so that one
reverse sweep through the run (runtime/studies/gradient.py, `SeriesResults`) gives their
gradients (the README's "Roads": ride KPIs, and "Gradients by adjoints").

Each step is the numpy one written as CasADi operations on the samples of the output grid:

- `CubicSplineOperator`: scipy's not-a-knot cubic spline through the samples, evaluated (and
  differentiated) on the weighting filters' grid. Its knot slopes solve the spline's sparse
  linear system (a constant matrix: one sparse factorisation), each value is the cubic
  Hermite form of the two knots around it;
- `weighted`: the ISO 2631-1 weighting (runtime/road/iso2631.py) as the recursion scipy's
  ``sosfilt`` runs, the transposed direct form II of each second-order section, zero start;
- the weighted r.m.s. (ISO 2631-1 eq 1), the VDV (eq 5), the dynamic load coefficient
  std(N) / mean(N), the least contact force (the sample at the minimum, whose derivative is
  the derivative there), and the suspension travel's r.m.s. and peak about its mean.

Their values equal the numpy KPIs' to rounding (tests/test_ride_gradient.py).
"""

from __future__ import annotations

import re

import casadi as ca
import numpy as np
import scipy.sparse as sp

from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.road import iso2631
from vehicle_eom.runtime.studies import ride as ride_study

WHEELS = (1, 2, 3, 4)


def _dm(matrix) -> ca.DM:
    """A scipy sparse matrix as a sparse CasADi DM."""
    m = sp.csc_matrix(matrix)
    m.sort_indices()
    return ca.DM(ca.Sparsity(m.shape[0], m.shape[1], m.indptr.tolist(), m.indices.tolist()), m.data)


class CubicSplineOperator:
    """scipy.interpolate.CubicSpline(t, y) (not-a-knot) at the times ``at``, as linear maps of y.

    ``t``: the knots (s, increasing, at least 4); ``at``: the evaluation times within them.
    """

    def __init__(self, t, at):
        x = np.asarray(t, float)
        n = len(x)
        if n < 4 or np.any(np.diff(x) <= 0):
            raise ValueError("CubicSplineOperator: give at least 4 increasing knots")
        dx = np.diff(x)
        # slope = D y, the divided differences
        D = sp.diags([-1 / dx, 1 / dx], [0, 1], shape=(n - 1, n))
        # the knot slopes s solve A s = B slope (scipy's banded system, not-a-knot at both ends)
        A = sp.lil_matrix((n, n))
        B = sp.lil_matrix((n, n - 1))
        for i in range(1, n - 1):
            A[i, i - 1], A[i, i], A[i, i + 1] = dx[i], 2 * (dx[i - 1] + dx[i]), dx[i - 1]
            B[i, i - 1], B[i, i] = 3 * dx[i], 3 * dx[i - 1]
        d = x[2] - x[0]
        A[0, 0], A[0, 1] = dx[1], d
        B[0, 0], B[0, 1] = (dx[0] + 2 * d) * dx[1] / d, dx[0] ** 2 / d
        d = x[-1] - x[-3]
        A[n - 1, n - 1], A[n - 1, n - 2] = dx[-2], d
        B[n - 1, n - 3], B[n - 1, n - 2] = dx[-1] ** 2 / d, (2 * d + dx[-1]) * dx[-2] / d
        self._A = ca.MX(_dm(A))
        self._R = _dm(sp.csr_matrix(B) @ D)
        at = np.asarray(at, float)
        i = np.clip(np.searchsorted(x, at, side="right") - 1, 0, n - 2)  # scipy's PPoly interval
        h, tau = dx[i], at - x[i]
        u = tau / h
        rows = np.arange(len(at))

        def hermite(w0, w1, ws0, ws1):
            """(matrix on y, matrix on s) of the weights of y_i, y_i+1, s_i, s_i+1 per time."""
            Y = sp.csr_matrix((np.r_[w0, w1], (np.r_[rows, rows], np.r_[i, i + 1])), shape=(len(at), n))
            S = sp.csr_matrix((np.r_[ws0, ws1], (np.r_[rows, rows], np.r_[i, i + 1])), shape=(len(at), n))
            return _dm(Y), _dm(S)

        self._value = hermite(1 - 3 * u**2 + 2 * u**3, 3 * u**2 - 2 * u**3, tau * (1 - u) ** 2, tau * u * (u - 1))
        self._slope = hermite(6 * (u**2 - u) / h, 6 * (u - u**2) / h, 1 - 4 * u + 3 * u**2, 3 * u**2 - 2 * u)

    def __call__(self, y, derivative: bool = False):
        """The spline through the samples ``y`` (MX row or column) at the times, or its time
        derivative; a (1, len(at)) row."""
        y = ca.vec(y)
        s = ca.solve(self._A, ca.mtimes(self._R, y), "qr", {})
        Y, S = self._slope if derivative else self._value
        return (ca.mtimes(Y, y) + ca.mtimes(S, s)).T


def weighted(signal, weighting: str, fs: float):
    """``signal`` (MX row, sampled at ``fs`` Hz) through the ISO 2631-1 ``weighting`` ("Wk" or "Wd"),
    the recursion of scipy's ``sosfilt`` on `iso2631.sections` from rest; a row."""
    sos = iso2631.sections(weighting, fs)
    z, x_in = ca.SX.sym("z", 2 * len(sos)), ca.SX.sym("x")
    x, nxt = x_in, []
    for j, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        y = b0 * x + z[2 * j]
        nxt += [b1 * x - a1 * y + z[2 * j + 1], b2 * x - a2 * y]
        x = y
    step = ca.Function(f"{weighting}_step", [z, x_in], [ca.vertcat(*nxt), x])
    filt = step.mapaccum(f"{weighting}_filter", signal.numel())
    return filt(ca.DM.zeros(2 * len(sos)), ca.vec(signal).T)[1]


def _cross(a, b):
    """a x b of two triples of rows."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def seat_acceleration(t, series, seat, t_start: float):
    """The seat point's acceleration along the body axes (rows x, y, z) on the weighting filters' grid
    and that grid (s), as `ride.seat_acceleration` from the samples at ``t`` of ``series``
    (ax_b, ay_b, z_c_dot, phi_dot, theta_dot, psi_dot)."""
    tf = ride_study.fine_grid(np.asarray(t, float), t_start)
    spline = CubicSplineOperator(t, tf)
    a_c = (spline(series["ax_b"]), spline(series["ay_b"]), spline(series["z_c_dot"], derivative=True))
    rates = [series[n] for n in ("phi_dot", "theta_dot", "psi_dot")]
    omega = tuple(spline(r) for r in rates)
    alpha = tuple(spline(r, derivative=True) for r in rates)
    r = tuple(float(c) for c in seat)
    turn = _cross(alpha, r)
    centripetal = _cross(omega, _cross(omega, r))
    return tuple(a_c[k] + turn[k] + centripetal[k] for k in range(3)), tf


def _rms(row):
    return ca.sqrt(ca.sumsqr(row) / row.numel())


def _about_mean(row):
    return row - ca.sum2(row) / row.numel()


def _corner_compression(series, parameter, i):
    """The lumped corner's compression over the road (m): road height minus the corner point's
    height, as comfort's suspension travel of the lumped variants."""
    a, b, t_f, t_r = (parameter(n) for n in ("a", "b", "t_f", "t_r"))
    x, y = {1: (a, t_f / 2), 2: (a, -t_f / 2), 3: (-b, t_r / 2), 4: (-b, -t_r / 2)}[i]
    theta, phi = series["theta"], series["phi"]
    height = series["z_c"] - x * ca.sin(theta) + y * ca.cos(theta) * ca.sin(phi)
    return series[f"z_road{i}"] - height


def kpi_expressions(t, series, parameter, seat, t_start: float, names, hop: bool) -> list:
    """The MX of each ride KPI of ``names`` (`ride.ride_kpis` and comfort's travel) from the samples
    ``series`` at times ``t`` (module docstring); ``hop``: the travel is the carriers' z_u."""
    t = np.asarray(t, float)
    on = np.flatnonzero(t >= t_start).tolist()
    need_seat = any(n.startswith(("aw_", "vdv_")) for n in names)
    if need_seat:
        accel, tf = seat_acceleration(t, series, seat, t_start)
        fs = 1.0 / (tf[1] - tf[0])
        w = {ax: weighted(accel[k], ride_study.WEIGHTING[ax], fs) for k, ax in enumerate(ride_study.AXES)}
    out = []
    for name in names:
        kind, tail = _parse(name)
        if kind == "aw":
            out.append(_rms(w[tail]))
        elif kind == "vdv":
            out.append((ca.sum2(w[tail] ** 4) / fs) ** 0.25)
        elif kind in ("dlc", "N_min"):
            n = series[f"N{tail}"][:, on]
            if kind == "dlc":
                out.append(_rms(_about_mean(n)) / (ca.sum2(n) / n.numel()))
            else:
                out.append(ca.mmin(n))
        elif kind in ("travel_rms", "travel_peak"):
            i = int(tail)
            travel = series[f"z_u{i}"] if hop else _corner_compression(series, parameter, i)
            travel = _about_mean(travel[:, on])
            out.append(_rms(travel) if kind == "travel_rms" else ca.mmax(ca.fabs(travel)))
    return out


_KPI = re.compile(r"^(aw|vdv)_([xyz])$|^(dlc|N_min|travel_rms|travel_peak)([1-4])$")


def _parse(name: str) -> tuple[str, str]:
    """(kind, axis or wheel) of a ride KPI's name, e.g. ("aw", "z"), ("dlc", "3")."""
    m = _KPI.match(name)
    if not m:
        raise ParameterError(f"{name!r} is not a ride KPI; name aw_x..z, vdv_x..z, dlc1..4, N_min1..4, "
                             "travel_rms1..4 or travel_peak1..4")  # fmt: skip
    return (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))


def series_needed(names, hop: bool) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(outputs, states) the KPIs ``names`` read."""
    outputs, states = [], []
    if any(n.startswith(("aw_", "vdv_")) for n in names):
        outputs += ["ax_b", "ay_b"]
        states += ["z_c_dot", "phi_dot", "theta_dot", "psi_dot"]
    for n in names:
        kind, i = _parse(n)
        if kind in ("dlc", "N_min"):
            outputs.append(f"N{i}")
        elif kind.startswith("travel"):
            outputs += [f"z_u{i}"] if hop else [f"z_road{i}", "z_c", "theta", "phi"]
    return tuple(dict.fromkeys(outputs)), tuple(states)
