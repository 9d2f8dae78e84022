"""Ride KPIs on a run's signals (runtime/studies/ride.py) against independent answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_eom.runtime.errors import ArgumentTypeError, DataError, ParameterError
from vehicle_eom.runtime.road import iso2631
from vehicle_eom.runtime.solution import Solution
from vehicle_eom.runtime.studies import ride

STATES = ("z_c_dot", "phi_dot", "theta_dot", "psi_dot")


def _run(t, states=None, **columns):
    """A Solution of the given state and output series (zeros where not given)."""
    states = {n: np.zeros_like(t) for n in STATES} | (states or {})
    cols = {n: np.zeros_like(t) for n in ("ax_b", "ay_b")} | {f"N{i}": np.full_like(t, 4000.0) for i in range(1, 5)}
    cols |= columns
    return Solution(t, cols, np.array([states[n] for n in STATES]), list(STATES))


@pytest.mark.parametrize(("f", "axis"), [(1.0, "z"), (4.0, "z"), (8.0, "z"), (1.0, "x"), (2.0, "y")])
def test_weighted_rms_of_a_sine_is_its_rms_times_the_weighting_gain(f, axis):
    t = np.arange(0.0, 60.0, 0.01)  # a run's output step of 10 ms
    amp = 0.7
    w = 2 * math.pi * f
    if axis == "z":  # the vertical acceleration is the derivative of the heave velocity state
        sol = _run(t, {"z_c_dot": amp / w * np.sin(w * t)})
    else:
        sol = _run(t, **{f"a{axis}_b": amp * np.cos(w * t)})
    k = ride.ride_kpis(sol, t_start=10.0)  # after the filters' start
    want = amp / math.sqrt(2) * float(iso2631.gain(ride.WEIGHTING[axis], f))
    assert k[f"aw_{axis}"] == pytest.approx(want, rel=0.01)
    # VDV of a steady sine: (3/8 a_peak^4 T)^(1/4), a_peak the weighted amplitude
    T = t[-1] - 10.0
    assert k[f"vdv_{axis}"] == pytest.approx((3 / 8 * (want * math.sqrt(2)) ** 4 * T) ** 0.25, rel=0.02)


def test_seat_point_acceleration_of_a_pitching_body():
    """Pitch theta = A sin(w t) about the centre of mass: a seat at x_s ahead moves vertically
    by -x_s theta (small angles), so its vertical acceleration is x_s A w^2 sin(w t); one at
    height z_s gains z_s theta'' along x and the centripetal -x_s theta_dot^2."""
    t = np.arange(0.0, 20.0, 0.005)
    A, w, xs, zs = 0.01, 2 * math.pi * 1.5, 1.2, 0.5
    sol = _run(t, {"theta_dot": A * w * np.cos(w * t)})
    a = ride.seat_acceleration(sol, xs, 0.0, zs, t_start=2.0)
    tf = a["t"]
    q, dq = A * w * np.cos(w * tf), -A * w**2 * np.sin(w * tf)
    assert np.max(np.abs(a["z"] - (-xs * dq - zs * q**2))) < 1e-3 * A * w**2 * xs
    assert np.max(np.abs(a["x"] - (zs * dq - xs * q**2))) < 1e-3 * A * w**2 * xs
    assert np.max(np.abs(a["y"])) < 1e-12


def test_dynamic_load_coefficient_and_least_contact_force():
    t = np.arange(0.0, 10.0, 0.01)
    n = 4000.0 + 800.0 * np.sin(2 * math.pi * 3 * t)  # std of a sine: amplitude / sqrt(2)
    sol = _run(t, N3=n)
    k = ride.ride_kpis(sol)
    assert k["dlc3"] == pytest.approx(800.0 / math.sqrt(2) / 4000.0, rel=1e-3)
    assert k["N_min3"] == pytest.approx(3200.0, abs=1.0)
    assert k["dlc1"] == 0.0 and k["N_min1"] == 4000.0
    assert ride.dynamic_load_coefficient([1.0, 3.0]) == pytest.approx(0.5)
    with pytest.raises(DataError, match="off the road"):
        ride.dynamic_load_coefficient([-1.0, 0.0])


def test_psd_of_a_sine_peaks_at_its_frequency_and_holds_its_power(tmp_path):
    t = np.arange(0.0, 64.0, 0.01)
    sol = _run(t, ay_b=0.5 * np.sin(2 * math.pi * 3.0 * t))
    psd = ride.acceleration_psd(sol, segment=8.0)
    f, p = psd["f"], psd["y"]
    assert f[np.argmax(p)] == pytest.approx(3.0, abs=0.2)
    assert np.trapezoid(p, f) == pytest.approx(0.5**2 / 2, rel=0.02)  # Parseval: the mean square
    path = ride.psd_chart(sol, tmp_path / "psd.png")
    assert path.stat().st_size > 1000


def test_bad_arguments_name_themselves():
    t = np.arange(0.0, 5.0, 0.01)
    with pytest.raises(ParameterError, match="t_start must be a time"):
        ride.ride_kpis(_run(t), t_start=50.0)
    with pytest.raises(ArgumentTypeError, match="solution must be a Solution"):
        ride.ride_kpis({"t": t})
