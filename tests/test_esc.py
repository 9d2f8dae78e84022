"""ESC (runtime/driver/chassis.py): its yaw-rate reference against the single-track model of the
car's own steady cornering, its cap, and FMVSS 126 sine with dwell with and without it."""

from __future__ import annotations

import math

import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.driver import ClosedLoop, gear_for_speed
from vehicle_eom.runtime.driver.chassis import understeer_gradient, yaw_rate_reference
from vehicle_eom.runtime.inputs.maneuvers import Constant, Ramp
from vehicle_eom.runtime.procedures.common import run, single_track, steady_state_values, vehicle


@pytest.mark.parametrize("kmh", [40.0, 60.0, 80.0])
def test_the_reference_is_the_single_track_steady_yaw_gain(kmh):
    """At a steady 2 m/s^2 the reference over the steering-wheel angle equals the steady yaw
    gain of the single-track model built from the run's own stiffnesses within 5 %; the car's
    own yaw rate is then inside the dead band, so the ESC does not act."""
    car = vehicle(esc=True)
    P = car.values
    v = kmh / 3.6
    delta_sw = P["i_s"] * 2.0 / v**2 * (P["a"] + P["b"]) * 1.1  # about 2 m/s^2
    inputs = {"gear": Constant(gear_for_speed(P, v)), "v_ref": Constant(v),
              "delta_sw": Ramp(0.5, 1.5, 0.0, delta_sw)}  # fmt: skip
    sol = run(car, ClosedLoop(path=None, speed_control=True), inputs, 7.0, v, dt=0.05)
    st = steady_state_values(sol, 5.0)
    reference_gain = float(sol["yaw_rate_ref"][-1]) / st["delta_sw"]
    assert reference_gain == pytest.approx(single_track(car, st).yaw_gain(st["v"]), rel=0.05)
    steady = sol.t >= 5.0
    assert max(abs(sol[f"M_b_ctrl{i}"][steady]).max() for i in (1, 2, 3, 4)) == 0.0


def test_the_reference_is_capped_at_mu_g_over_v(model):
    P = model.defaults()
    K = understeer_gradient(P, "mf")
    assert 1e-4 < K < 1e-2  # an understeering car, rad s^2/m
    for v in (10.0, 25.0):
        assert float(yaw_rate_reference(P, K, v, 10.0)) == pytest.approx(P["mu"] * P["g"] / v, rel=1e-3)
        small = 0.01
        lin = v * small / P["i_s"] / (P["a"] + P["b"] + K * v * v)
        assert float(yaw_rate_reference(P, K, v, small)) == pytest.approx(lin, rel=1e-3)


def _check_sine_with_dwell(res):
    k = res.kpis
    assert k["passed"] and k["yaw_rate_ratio_1s"] <= 0.35 and k["yaw_rate_ratio_1_75s"] <= 0.20
    assert k["lateral_displacement_1_07s"] >= 1.83
    assert not k["passed_without_esc"] and k["yaw_rate_ratio_1s_without_esc"] > 0.35
    assert {"sine_with_dwell.png", "sine_with_dwell_esc.png"} <= set(res.charts)


def test_sine_with_dwell_passes_with_esc_and_fails_without():
    _check_sine_with_dwell(ve.procedures.sine_with_dwell(esc=True))


@pytest.mark.slow
def test_sine_with_dwell_on_the_bmw_passes_with_esc_and_fails_without():
    _check_sine_with_dwell(ve.procedures.sine_with_dwell(esc=True, params=ve.procedures.published_vehicle()))


def test_esc_is_a_model_choice():
    assert ve.ModelChoice(esc=True).controllers == {"abs": False, "esc": True, "tcs": False}
    with pytest.raises(ve.ParameterError, match="esc must be True or False"):
        ve.ModelChoice(esc="yes")
    assert math.isclose(vehicle(esc=True).values["esc_deadband"], 0.02)


@pytest.mark.slow
def test_the_fishhook_with_esc_holds_the_sideslip():
    """NHTSA fishhook on the default car: no side lifts with or without ESC, and ESC keeps the
    sideslip below half of what the car reaches without it."""
    k = ve.procedures.fishhook().kpis
    assert k["passed_esc"] and k["passed_no_esc"]
    assert k["max_sideslip_deg_esc"] < 0.5 * k["max_sideslip_deg_no_esc"]
    assert list(k) == list(ve.procedures.PROCEDURES["fishhook"].kpis)


@pytest.mark.slow
def test_obstacle_avoidance_runs_with_and_without_esc():
    """ISO 3888-2 at 80 km/h: the lane-centre driver touches cones with and without ESC on the
    default car (its preview cuts the short transitions), and ESC brings the body closer to
    the lanes."""
    k = ve.procedures.obstacle_avoidance(bisection=(40.0, 41.0)).kpis
    assert list(k) == list(ve.procedures.PROCEDURES["obstacle-avoidance"].kpis)
    assert k["min_cone_clearance_esc"] > k["min_cone_clearance_no_esc"]


@pytest.mark.parametrize("variant", ["a1-mf", "a1-tanh"])
def test_the_axle_stiffnesses_read_from_the_model_give_the_same_understeer_gradient(variant):
    """K_us from the tyre law's formula equals K_us from the model's own lateral forces at the
    static loads (the route a tyre law without a formula takes) within 1e-3."""
    from vehicle_eom.runtime.driver.chassis import probe_stiffness
    from vehicle_eom.runtime.model import load_model

    m = load_model(variant)
    P = m.defaults()
    C = tuple(float(c) for c in probe_stiffness(m, m.pack_parameters({})))
    tyre = m.spec["tyre"]
    assert understeer_gradient(P, tyre, C) == pytest.approx(understeer_gradient(P, tyre), rel=1e-3)
