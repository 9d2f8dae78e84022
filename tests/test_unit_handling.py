"""Unit tests of runtime/procedures/handling.py: its KPI arithmetic on synthetic runs and its pure helpers.

The steady-state circular test reads KPIs off a run; here the run is replaced by a synthetic
one whose understeer, sideslip and roll gradients are known, so the KPIs must equal them.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import vehicle_eom.runtime.procedures.handling as handling
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.procedures.common import DEG, G
from vehicle_eom.runtime.solution import Solution


def test_slope_of_a_noisy_line_is_its_least_squares_slope():
    rng = np.random.default_rng(0)
    x = np.linspace(0.5, 2.0, 40)
    y = 0.0123 * x + 0.4 + 1e-4 * rng.standard_normal(40)
    want = np.polyfit(x, y, 1)[0]
    assert handling._slope(x, y) == pytest.approx(want, rel=1e-12)
    assert handling._slope(x, 3.0 * x - 1.0) == pytest.approx(3.0, rel=1e-12)


def test_max_steady_is_the_largest_one_second_mean_where_the_mask_holds():
    t = np.arange(0.0, 10.0, 0.1)
    y = np.sin(t)
    # the 1 s windows of 10 samples: the largest mean of sin over a 1 s window is 2 sin(0.5) (centred on pi/2)
    assert handling._max_steady(t, y, np.ones_like(t, bool)) == pytest.approx(2 * math.sin(0.5), rel=2e-3)
    mask = t < 1.0  # only the first second: the one window of the mask
    assert handling._max_steady(t, y, mask) == pytest.approx(np.mean(y[:10]))
    assert math.isnan(handling._max_steady(t, y, np.zeros_like(t, bool)))


def test_stepped_sine_is_a_sine_from_its_start_and_zero_outside():
    s = handling.SteppedSine((1.0, 4.0), 0.2, (0.5, 2.0), 6.0)
    t = np.array([0.5, 1.3, 3.9, 4.1, 5.0, 6.5])
    got = np.asarray(s(t), float).ravel()
    want = [0.0, 0.2 * math.sin(2 * math.pi * 0.5 * 0.3), 0.2 * math.sin(2 * math.pi * 0.5 * 2.9),
            0.2 * math.sin(2 * math.pi * 2.0 * 0.1), 0.2 * math.sin(2 * math.pi * 2.0 * 1.0), 0.0]  # fmt: skip
    assert np.allclose(got, want, atol=1e-12)


@pytest.mark.parametrize("f", [0.1, 0.3, 1.0, 3.0])
def test_sine_inputs_fit_whole_cycles(f):
    inputs, times, end, t0 = handling._sine_inputs(20.0, 3, 0.05, f)
    assert t0 >= 1.0 and (t0 * f) == pytest.approx(round(t0 * f))  # at least 1 s straight, whole cycles
    assert len(times) == 2 * handling.FIT_PER_CYCLE
    assert (end - times[0]) * f == pytest.approx(2.0)  # the fit spans two cycles
    assert (times[0] - t0) * f == pytest.approx(round((times[0] - t0) * f))  # the fit starts on a whole cycle
    assert (times[0] - t0) >= 1.0 - 1e-12
    assert np.allclose(np.diff(times), 1 / (handling.FIT_PER_CYCLE * f))


def test_fourier_recovers_amplitude_and_phase():
    f, amp, phase = 0.7, 0.3, -0.6
    times = 2.0 + np.arange(50) / (25 * f)
    y = 5.0 + amp * np.sin(2 * math.pi * f * (times - 2.0) + phase)
    c = handling._fourier(f, times, y, t0=2.0)
    assert abs(c) == pytest.approx(amp, rel=1e-12)
    assert np.angle(c) == pytest.approx(phase, rel=1e-12)


def test_crossing_gradient_equals_a_finite_difference():
    h, level = 0.01, 0.9

    def crossing(p):
        ra, rb = 0.8 + 0.1 * p, 0.95 + 0.3 * p**2  # two samples' relative values as functions of p
        return h * (level - ra) / (rb - ra)

    p = 0.2
    d = handling._crossing_gradient(h, 0.8 + 0.1 * p, 0.95 + 0.3 * p**2, 0.1, 0.6 * p, level)
    eps = 1e-6
    assert d == pytest.approx((crossing(p + eps) - crossing(p - eps)) / (2 * eps), rel=1e-7)


def test_relative_and_its_derivative_equal_a_finite_difference():
    def parts(p):
        return 2 + p**2, 1 + 0.5 * p, 3 * p + 1  # y, y0, span

    p, eps = 0.7, 1e-6
    y, y0, span = parts(p)
    rel, drel = handling._relative(y, 2 * p, y0, 0.5, span, 3.0)
    assert rel == pytest.approx((y - y0) / span)

    def rel_of(q):
        a, b, c = parts(q)
        return (a - b) / c

    assert drel == pytest.approx((rel_of(p + eps) - rel_of(p - eps)) / (2 * eps), rel=1e-7)


def test_steer_step_is_a_ramp_at_400_deg_per_second():
    r = handling._steer_step(40.0 / DEG, 1.0)
    assert r.t_start == 1.0 and r.t_end == pytest.approx(1.1) and r.end_value == pytest.approx(40.0 / DEG)
    assert handling._steer_step(1.0 / DEG, 1.0).t_end == pytest.approx(1.02)  # at least 20 ms


@pytest.fixture
def synthetic_circle(monkeypatch, model):
    """steady_state_circular on a synthetic run with known gradients (no simulation)."""
    P = {p["name"]: float(p["default"]) for p in model.manifest["parameters"]}
    L = P["a"] + P["b"]
    K, Kb, Kr = 0.0021, -0.0035, 0.012  # rad per m/s^2
    car = SimpleNamespace(values=P, wheelbase=L, model=SimpleNamespace(variant="synthetic"))
    seen = {}

    def fake_run(car_, loop, inputs, duration, v0, dt=0.01, throw=True):
        seen.update(loop=loop, duration=duration, v0=v0)
        t = np.arange(0.0, duration + dt / 2, dt)
        v = np.asarray(inputs["v_ref"](t), float).ravel()
        R = loop.path.radius
        r = v / R
        ay = v * r
        cols = {"t": t, "v": v, "yaw_rate": r, "delta_sw": P["i_s"] * (L * r / v + K * ay), "beta": Kb * ay,
                "ay_b": ay, "e_path": np.zeros_like(t)}  # fmt: skip
        return Solution(t, cols, (Kr * ay)[None, :], ["phi"])

    monkeypatch.setattr(handling, "vehicle", lambda *a, **k: car)
    monkeypatch.setattr(handling, "run", fake_run)
    return K, Kb, Kr, seen


def test_steady_state_circular_kpis_are_the_synthetic_gradients(synthetic_circle):
    K, Kb, Kr, seen = synthetic_circle
    res = handling.steady_state_circular(radius=60.0, accel=0.5)
    assert res.kpis["understeer_gradient_deg_per_g"] == pytest.approx(K * DEG * G, rel=1e-9)
    assert res.kpis["sideslip_gradient_deg_per_g"] == pytest.approx(Kb * DEG * G, rel=1e-9)
    assert res.kpis["roll_gradient_deg_per_g"] == pytest.approx(Kr * DEG * G, rel=1e-9)
    sol = res.runs["circle"]
    ay = sol["ay_b"]
    # the speed rises to the end: the largest 1 s mean is the last 20 samples' mean
    assert res.kpis["max_lateral_acceleration"] == pytest.approx(np.mean(ay[-20:]), rel=1e-12)
    assert seen["loop"].path.radius == 60.0 and seen["v0"] == pytest.approx(max(math.sqrt(0.3 * 60), 5.0))
    lin = res.data["linear"]
    assert ay[lin].min() >= handling.LINEAR_RANGE[0] and ay[lin].max() <= handling.LINEAR_RANGE[1]


def test_steady_state_circular_refuses_a_radius_out_of_range():
    with pytest.raises(ParameterError, match="radius must be between 20.0 and 1000.0 m"):
        handling.steady_state_circular(radius=5.0)


def test_frequency_response_refuses_frequencies_out_of_range():
    with pytest.raises(ParameterError, match="frequencies must lie between 0.01 and 10 Hz"):
        handling.frequency_response(frequencies=(0.5, 20.0))
