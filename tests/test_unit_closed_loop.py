"""Unit tests of runtime/driver/closed_loop.py: the driver's defaults, gear choice, and its rows in the DAE
evaluated at a hand-chosen point against the control laws of the module docstring."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import with_wheels

from vehicle_eom.runtime.driver.closed_loop import (
    DRIVER_PARAMETERS,
    ClosedLoop,
    closed_loop_model,
    default_driver_parameters,
    driver_defaults,
    gear_for_speed,
)
from vehicle_eom.runtime.driver.paths import Straight
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.integrate import trim
from vehicle_eom.runtime.model import load_model

ROAD_INPUTS = [f"{n}{i}" for i in range(1, 5) for n in ("z_road", "sx_road", "sy_road")]  # the runtime sets them
WHEEL_INPUTS = ["M_b_fl", "M_b_fr", "M_b_rl", "M_b_rr", "mu_fl", "mu_fr", "mu_rl", "mu_rr", *ROAD_INPUTS]
WHEEL_DEFAULTS = (0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0) + (0.0,) * len(ROAD_INPUTS)


@pytest.fixture(scope="module")
def P(model):
    return {p["name"]: float(p["default"]) for p in model.manifest["parameters"]}


def test_default_gains_from_the_vehicle(P):
    d = default_driver_parameters(P)
    f_ref = 200.0 * P["i_g3"] * P["i_0"] / P["r_w"]  # the drive force of 200 N m in 3rd gear
    assert d["drv_K_p"] == pytest.approx(2.0 * P["m"] / f_ref)
    assert d["drv_K_i"] == pytest.approx(0.3 * d["drv_K_p"])
    assert d["drv_M_b_max"] == pytest.approx(P["mu"] * P["g"] * P["m"] * P["r_w"])  # locks all four wheels
    assert d["drv_n_engage"] == pytest.approx(P["n_idle"] + 400.0)
    assert set(d) == {p.name for p in DRIVER_PARAMETERS}
    for p in DRIVER_PARAMETERS:
        assert p.low <= d[p.name] <= p.high, p.name


def test_gear_for_speed_is_the_gear_nearest_the_target_rpm(P):
    v = 20.0
    rpm = {g: v / P["r_w"] * P[f"i_g{g}"] * P["i_0"] * 30 / math.pi for g in range(1, 6)}
    assert gear_for_speed(P, v) == min(rpm, key=lambda g: abs(rpm[g] - 2500.0))
    assert gear_for_speed(P, v, target_rpm=1e5) == max(rpm, key=rpm.get)


def test_tags_and_the_trivial_loop(model):
    assert ClosedLoop(path=Straight(), clutch_control=True).tag() == "+driver(path-straight,speed,clutch)"
    assert closed_loop_model(model, ClosedLoop(speed_control=False)) is model
    with pytest.raises(ParameterError, match="smooth variants"):
        closed_loop_model(load_model("a1-mf-vdof"), ClosedLoop())


@pytest.fixture(scope="module")
def speed_loop(model):
    return closed_loop_model(model, ClosedLoop(speed_control=True))


def test_the_loop_model_declares_its_states_inputs_and_parameters(model, speed_loop):
    cm = speed_loop
    assert cm.variant == "a1-mf+driver(speed)"
    assert cm.state_names == model.state_names + ["drv_speed_int"]
    assert cm.input_names == ["delta_sw", "gear", "clutch", *WHEEL_INPUTS, "v_ref", "drive_release"]
    assert cm.parameter_names == model.parameter_names + [p.name for p in DRIVER_PARAMETERS]
    assert driver_defaults(cm) == pytest.approx(default_driver_parameters(
        {p["name"]: float(p["default"]) for p in model.manifest["parameters"]}))  # fmt: skip
    assert {"e_path", "v_ref", "M_b", "drive_command"} <= set(cm.output_names)


def test_the_speed_control_rows_follow_the_control_law(model, speed_loop):
    cm = speed_loop
    p_v = model.pack_parameters({})
    x_v, z = trim.trim_state(model, p_v, with_wheels([0.0, 0.1, 0.0, 3.0, 1.0]), 12.0, 3)
    x_v, z = np.asarray(x_v, float).ravel(), np.asarray(z, float).ravel()
    integ, v_ref = 0.2, 13.0
    x = np.concatenate([x_v, [integ]])
    p = cm.pack_parameters({})
    D = driver_defaults(cm)
    u = np.array([0.0, 3.0, 1.0, *WHEEL_DEFAULTS, v_ref, 0.0])
    ode, _ = cm.dae(0.0, x, z, u, p)
    sn = model.state_names
    v = math.sqrt(x_v[sn.index("x_c_dot")] ** 2 + x_v[sn.index("y_c_dot")] ** 2 + 1e-6)
    cmd = D["drv_K_p"] * (v_ref - v) + integ
    s = math.tanh(cmd)
    # dI/dt = K_i (v_ref - v) + (s - u) / T_aw (back-calculation anti-windup)
    assert float(ode[-1]) == pytest.approx(D["drv_K_i"] * (v_ref - v) + (s - cmd) / D["drv_T_aw"], rel=1e-12)
    y = np.array(cm.outputs(0.0, x, z, u, p)).ravel()
    on = cm.output_names
    assert y[on.index("drive_command")] == pytest.approx(s, rel=1e-12)
    # pedal phi_max (s + sqrt(s^2 + eps^2)) / 2 when driving; the brake its mirror image
    eps = 1e-3
    assert y[on.index("phi_p")] == pytest.approx(D["drv_phi_max"] * 0.5 * (s + math.sqrt(s * s + eps * eps)))
    assert y[on.index("M_b")] == pytest.approx(D["drv_M_b_max"] * 0.5 * (-s + math.sqrt(s * s + eps * eps)))
    # drive_release = 1 lets go of pedal and brake
    y = np.array(cm.outputs(0.0, x, z, np.array([0.0, 3.0, 1.0, *WHEEL_DEFAULTS, v_ref, 1.0]), p)).ravel()
    assert y[on.index("phi_p")] == 0.0 and y[on.index("M_b")] == 0.0


def test_the_path_row_steers_towards_the_path(model):
    cm = closed_loop_model(model, ClosedLoop(path=Straight(0.0), speed_control=False))
    p_v = model.pack_parameters({})
    x_v, z = trim.trim_state(model, p_v, with_wheels([0.0, 0.1, 0.0, 3.0, 1.0]), 15.0, 3)
    x_v, z = np.asarray(x_v, float).ravel().copy(), np.asarray(z, float).ravel()
    sn = model.state_names
    x_v[sn.index("y_c")] = 0.5  # half a metre left of the line, heading along it
    D = driver_defaults(cm)
    P = dict(zip(model.parameter_names, p_v))
    lag = 0.01
    x = np.concatenate([x_v, [lag]])
    u = np.array([0.0, 0.0, 3.0, 1.0, *WHEEL_DEFAULTS])  # phi_p, M_b, gear, clutch, wheels (delta_sw: the driver's)
    assert cm.input_names == ["phi_p", "M_b", "gear", "clutch", *WHEEL_INPUTS]
    ode, _ = cm.dae(0.0, x, z, u, cm.pack_parameters({}))
    v = math.sqrt(x_v[sn.index("x_c_dot")] ** 2 + x_v[sn.index("y_c_dot")] ** 2 + 1e-6)
    Lp = math.sqrt((v * D["drv_T_p"]) ** 2 + D["drv_L_min"] ** 2)
    L = P["a"] + P["b"]
    e_prev = 0.5 + Lp * math.sin(x_v[sn.index("psi")])
    cmd = P["i_s"] * (-4 * D["drv_zeta"] ** 2 * L / Lp**2 * e_prev)  # no curvature: feedback only
    assert float(ode[-1]) == pytest.approx((cmd - lag) / D["drv_tau_n"], rel=1e-10)
    assert cmd < 0  # left of the path: steer right
