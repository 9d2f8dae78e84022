"""Unit tests of runtime/procedures/longitudinal.py: the braking KPIs of a synthetic constant deceleration
(no simulation) against their analytic values, the launch's input schedule and the helpers."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import vehicle_eom.runtime.procedures.longitudinal as lon
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.solution import Solution


def test_crossing_interpolates_the_first_rise_through_a_level():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    y = np.array([0.0, 2.0, 1.0, 3.0, 5.0])
    assert lon._crossing(t, y, 1.5) == pytest.approx(0.75)
    assert lon._crossing(t, y, 4.0) == pytest.approx(3.5)
    assert lon._crossing(t, y, 6.0) is None
    assert lon._crossing(t, 10 - 2 * t, 5.0) is None  # falls through it: no rise


def test_shift_inputs_follow_the_shift_schedule():
    pedal = 0.3
    inp = lon.shift_inputs([2.0, 5.0], pedal)
    S = lon.SHIFT
    phi, clutch, gear = inp["phi_p"], inp["clutch"], inp["gear"]

    def at(mv, t):
        return float(np.asarray(mv(np.array([t]))).ravel()[0])

    assert at(phi, 0.1) == pytest.approx(pedal / 2)  # launch: the pedal ramps in over 0.2 s
    assert at(clutch, 0.15) == pytest.approx(0.5)  # and the clutch closes over 0.3 s
    assert at(gear, 1.0) == 1.0
    for k, ts in enumerate([2.0, 5.0]):
        assert at(phi, ts + S["open"]) == 0.0 and at(clutch, ts + S["open"]) == 0.0
        assert at(gear, ts + S["gear"] - 1e-6) == 1.0 + k and at(gear, ts + S["gear"]) == 2.0 + k
        assert at(clutch, ts + S["closed"]) == 1.0 and at(phi, ts + S["pedal_back"]) == pytest.approx(pedal)
        # halfway through the clutch's closing it is half closed
        mid = ts + (S["close_from"] + S["closed"]) / 2
        assert at(clutch, mid) == pytest.approx(0.5)
    assert at(inp["M_b"], 3.0) == 0.0


def test_approach_2_is_refused():
    car = SimpleNamespace(model=SimpleNamespace(spec={"approach": "2"}))
    with pytest.raises(ParameterError, match="Approach 2"):
        lon.require_engine_on_rack(car)
    lon.require_engine_on_rack(SimpleNamespace(model=SimpleNamespace(spec={"approach": "1"})))


@pytest.mark.parametrize("kwargs, match", [({"speed_kmh": 10.0}, "speed_kmh must be between"),
                                           ({"deceleration": 20.0}, "deceleration must be between")])  # fmt: skip
def test_braking_refuses_settings_out_of_range(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        lon.braking(**kwargs)


@pytest.fixture
def constant_deceleration(monkeypatch, model):
    """braking() on a synthetic run: v0 until the onset, then a constant deceleration a to rest."""
    P = {p["name"]: float(p["default"]) for p in model.manifest["parameters"]}
    car = SimpleNamespace(values=P, model=SimpleNamespace(variant="synthetic", spec={"approach": "1"}),
                          choice=SimpleNamespace(abs=False))  # fmt: skip
    a = 7.0
    seen = {}

    def fake_run(car_, loop, inputs, duration, v0, dt=0.01, throw=True):
        seen.update(inputs=inputs, v0=v0, loop=loop)
        t = np.arange(0.0, duration + dt / 2, dt)
        tb = np.clip(t - lon.BRAKE_ONSET, 0.0, v0 / a)  # time spent braking
        vx = v0 - a * tb
        x = v0 * np.minimum(t, lon.BRAKE_ONSET) + v0 * tb - 0.5 * a * tb**2
        gamma = x / P["r_w"]
        cols = {"t": t, "vx_b": vx, "v": vx, "x_c": x, "n_d": np.full_like(t, 800.0),
                "ax_b": np.where((t > lon.BRAKE_ONSET) & (vx > 0), -a, 0.0), "psi": 0 * t, "delta_sw": 0 * t,
                **{f"kappa{i}": 0 * t for i in (1, 2, 3, 4)}}  # fmt: skip
        return Solution(t, cols, np.vstack([gamma] * 4), ["gamma1", "gamma2", "gamma3", "gamma4"])

    monkeypatch.setattr(lon, "vehicle", lambda *a_, **k: car)
    monkeypatch.setattr(lon, "run", fake_run)
    return a, P, seen


def test_braking_kpis_of_a_constant_deceleration_are_analytic(constant_deceleration):
    a, P, seen = constant_deceleration
    res = lon.braking(speed_kmh=90.0, deceleration=6.0)
    v0 = 90.0 / 3.6
    k = res.kpis
    assert k["mean_fully_developed_deceleration"] == pytest.approx(a, rel=1e-6)  # R13-H of a constant a is a
    # to V_REST from the onset: (v0^2 - V_REST^2) / (2 a) and (v0 - V_REST) / a
    assert k["stopping_distance"] == pytest.approx((v0**2 - lon.V_REST**2) / (2 * a), rel=1e-6)
    assert k["stopping_time_s"] == pytest.approx((v0 - lon.V_REST) / a, rel=1e-6)
    assert k["peak_deceleration"] == a
    assert k["stopped"] is True and k["max_wheel_rollback"] == 0.0 and k["movement_last_second"] == 0.0
    assert k["heading_change_deg"] == 0.0 and k["max_steer_deg"] == 0.0 and k["locked_wheels"] == []
    # the brake torque asked of the driver is m r_w times the deceleration, ramped in at the onset
    M_b = seen["inputs"]["M_b"]
    assert M_b.values == (0.0, pytest.approx(P["m"] * 6.0 * P["r_w"]))
    assert M_b.times == (lon.BRAKE_ONSET, lon.BRAKE_ONSET + lon.BRAKE_RAMP)
    assert seen["v0"] == pytest.approx(v0) and seen["loop"].clutch_control and not seen["loop"].speed_control
