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
@pytest.mark.parametrize("car_file", [None, "commonroad_bmw320i"])
def test_the_reference_is_the_single_track_steady_yaw_gain(kmh, car_file):
    """At a steady 2 m/s^2 the reference over the steering-wheel angle equals the steady yaw
    gain of the single-track model built from the run's own stiffnesses within 5 %, on the
    default car and the BMW 320i; the car's own yaw rate is then inside the dead band, so the
    ESC does not act."""
    car = vehicle(esc=True, **({"params": ve.procedures.published_vehicle(car_file)} if car_file else {}))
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


#: h of the BMW 320i for a static stability factor t/2h of 1.40, a passenger car's (its data: 1.20)
BMW_H_SSF_1_40 = 0.491


def _lifts(res, params):
    """The runs of ``res`` in which both wheels of a side leave the road."""
    from vehicle_eom.runtime.procedures.rollover import side_lifted, static_loads

    static = static_loads(vehicle(params=params).values)
    return {name for name, sol in res.runs.items() if "A" in name and side_lifted(sol, static)}


@pytest.mark.slow
def test_sine_with_dwell_rolls_the_bmw_over_and_passes_it_at_a_lower_centre_of_mass():
    """The BMW 320i data (h 0.575 m on a 1.375 m mean track: t/2h = 1.20) lift a side in the
    sine with dwell from 4.5 A with ESC and from 4 A without: the quasi-static lift threshold
    t/2h / (1 + roll gradient) is below the tyre's mu (README, chassis control). At the h of
    t/2h = 1.40 no side lifts and the car passes with and without ESC."""
    src = ve.procedures.published_vehicle()
    res = ve.procedures.sine_with_dwell(esc=True, params=src)
    assert {"4.5A", "5A", "6.5A", "4.5A without ESC", "6.5A without ESC"} <= _lifts(res, src)
    assert not res.kpis["passed_without_esc"]
    low = [src, {"h": BMW_H_SSF_1_40}]
    res = ve.procedures.sine_with_dwell(esc=True, params=low)
    assert _lifts(res, low) == set() and res.kpis["passed"] and res.kpis["passed_without_esc"]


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
def test_the_bmw_lifts_a_side_in_the_fishhook_and_not_at_a_lower_centre_of_mass():
    """The BMW 320i data: its lift threshold t/2h / (1 + R) (R the roll gradient in rad/g,
    from the roll stiffness of springs and bars with the whole mass rolling at h) is below
    its tyre's mu, and the fishhook lifts a side with and without ESC. At the h of t/2h =
    1.40 the threshold is above mu and no side lifts."""
    src = ve.procedures.published_vehicle()
    for h, lifts in ((None, True), (BMW_H_SSF_1_40, False)):
        P = vehicle(params=[src] + ([{"h": h}] if h else [])).values
        k_roll = sum(P[f"c_ok_{x}"] * P[f"t_{x}"] ** 2 / 2 + P[f"k_arb_{x}"] for x in "fr")
        R = P["m"] * P["g"] * P["h"] / (k_roll - P["m"] * P["g"] * P["h"])  # rad per g
        threshold = (P["t_f"] + P["t_r"]) / 4 / P["h"] / (1 + R)
        assert (threshold < P["mu"]) == lifts, (h, threshold)
        k = ve.procedures.fishhook(params=[src] + ([{"h": h}] if h else [])).kpis
        assert k["passed_esc"] is not lifts and k["passed_no_esc"] is not lifts, (h, k)


@pytest.mark.slow
def test_obstacle_avoidance_runs_with_and_without_esc():
    """ISO 3888-2 at 80 km/h: the lane-centre driver touches cones with and without ESC on the
    default car (its preview cuts the short transitions), and ESC brings the body closer to
    the lanes."""
    k = ve.procedures.obstacle_avoidance(bisection=(40.0, 41.0), path="centre").kpis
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
