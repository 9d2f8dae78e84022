"""Road height under the wheels (derive/elements/suspension.py, hop.py; runtime/road/compose.py).

tests/data/dae_on_the_plane.json holds, for every variant, the DAE residuals at random
points of the model as it was before it took road inputs (the plane z = 0); with zero
road inputs the model gives them again.
"""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from vehicle_eom.runtime.model import load_model

REFERENCE = json.loads((Path(__file__).parent / "data" / "dae_on_the_plane.json").read_text())
ROAD = [f"{n}{i}" for i in range(1, 5) for n in ("z_road", "sx_road", "sy_road")]


def _flat(value) -> np.ndarray:
    """A CasADi or NumPy value as a flat float array."""
    return np.asarray(ca.DM(value).full(), float).ravel()


def _u(model, names, values, road=None):
    given = dict(zip(names, values)) | dict(road or {})
    missing = set(model.input_names) - set(given)
    assert missing <= set(ROAD), missing
    return np.array([given.get(n, 0.0) for n in model.input_names])


@pytest.mark.parametrize("variant", sorted(REFERENCE["variants"]))
def test_zero_road_inputs_give_the_plane_models_equations(variant):
    ref = REFERENCE["variants"][variant]
    model = load_model(variant)
    assert set(ROAD) <= set(model.input_names)
    assert model.state_names == ref["states"] and model.algebraic_names == ref["algebraic"]
    p = model.pack_parameters({k: v for k, v in REFERENCE["parameters"].items() if k in model.parameter_names})
    for pt in ref["points"]:
        ode, alg = model.dae(0.0, pt["x"], pt["z"], _u(model, ref["inputs"], pt["u"]), p)
        np.testing.assert_allclose(_flat(ode), pt["ode"], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(_flat(alg), pt["alg"], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("variant", ["a1-mf", "a1-mf-hop"])
def test_a_uniform_road_height_equals_the_car_raised_by_it(variant):
    ref = REFERENCE["variants"][variant]
    model = load_model(variant)
    p = model.pack_parameters({})
    k = model.state_names.index("z_c")
    rng = np.random.default_rng(3)
    for pt in ref["points"]:
        z0 = rng.uniform(-0.2, 0.2)
        raised = np.array(pt["x"])
        raised[k] += z0
        heights = {f"z_road{i}": z0 for i in range(1, 5)}
        a = model.dae(0.0, pt["x"], pt["z"], _u(model, ref["inputs"], pt["u"]), p)
        b = model.dae(0.0, raised, pt["z"], _u(model, ref["inputs"], pt["u"], heights), p)
        c = model.dae(0.0, pt["x"], pt["z"], _u(model, ref["inputs"], pt["u"], heights), p)
        for one, two in zip(a, b):
            np.testing.assert_allclose(_flat(two), _flat(one), rtol=1e-9, atol=1e-8)
        assert np.max(np.abs(_flat(c[1]) - _flat(a[1]))) > 1.0  # the height does act (the forces: alg)


def test_a_road_rising_under_a_wheel_compresses_it_at_the_rate_of_its_slope():
    model = load_model("a1-mf")
    ref = REFERENCE["variants"]["a1-mf"]
    pt = ref["points"][0]
    names = model.output_names
    p = model.pack_parameters({})
    x = np.array(pt["x"])
    v = x[model.state_names.index("x_c_dot")]
    y0 = _flat(model.outputs(0.0, x, pt["z"], _u(model, ref["inputs"], pt["u"]), p))
    y1 = _flat(model.outputs(0.0, x, pt["z"], _u(model, ref["inputs"], pt["u"], {"sx_road1": 0.1}), p))
    beta = float(dict(zip(model.parameter_names, p))["beta_ok_f"])
    dN = y1[names.index("N1")] - y0[names.index("N1")]
    assert dN == pytest.approx(beta * 0.1 * v, rel=0.05)  # N1 is far from the lift-off clamp here
    assert y1[names.index("N2")] == pytest.approx(y0[names.index("N2")], abs=1e-9)


def _half_car(P: dict, omega: float, v: float, amplitude: float) -> np.ndarray:
    """Complex amplitudes of (heave z_c, pitch theta, z_u front, z_u rear) on a sine road of both tracks.

    The linear full car of the -hop variant with equal tracks (no roll): sprung body at G_s, the
    carriers sliding along the body's z axis at x = a, -b, corner springs and tyres doubled per
    axle, the rear axle's input delayed by the wheelbase over the speed; theta positive nose down.
    Kinetic energy to second order: the carriers and G_s move fore-aft by their height times
    theta'; the static loads m g, acting h below G, add the pitch stiffness -m g h.
    """
    m_uf, m_ur = P["m_u_f"], P["m_u_r"]
    m_s = P["m"] - 2 * m_uf - 2 * m_ur
    a, b, h, rw = P["a"], P["b"], P["h"], P["r_w"]
    x_s, z_s = 2 * (m_ur * b - m_uf * a) / m_s, 2 * (m_uf + m_ur) * (h - rw) / m_s
    e = np.eye(4)
    M = m_s * np.outer(e[0] - x_s * e[1], e[0] - x_s * e[1]) + (P["I_yy"] + m_s * z_s**2) * np.outer(e[1], e[1])
    K, C, F = np.zeros((4, 4)), np.zeros((4, 4)), np.zeros(4, complex)
    for j, (x, axle, delay) in enumerate(((a, "f", 0.0), (-b, "r", (a + b) / v))):
        g = e[0] - x * e[1] + e[2 + j]  # the carrier's height from (z_c, theta, z_u)
        M += 2 * P[f"m_u_{axle}"] * (np.outer(g, g) + (h - rw) ** 2 * np.outer(e[1], e[1]))
        K += 2 * P[f"c_s_{axle}"] * np.outer(e[2 + j], e[2 + j]) + 2 * P[f"c_t_{axle}"] * np.outer(g, g)
        C += 2 * P[f"beta_s_{axle}"] * np.outer(e[2 + j], e[2 + j]) + 2 * P[f"beta_t_{axle}"] * np.outer(g, g)
        F += 2 * (P[f"c_t_{axle}"] + 1j * omega * P[f"beta_t_{axle}"]) * g * amplitude * np.exp(-1j * omega * delay)
    K[1, 1] -= P["m"] * P["g"] * h
    return np.linalg.solve(-(omega**2) * M + 1j * omega * C + K, F)


def _amplitude(t, y, omega) -> float:
    A = np.column_stack([np.ones_like(t), t, np.sin(omega * t), np.cos(omega * t)])
    c = np.linalg.lstsq(A, y, rcond=None)[0]
    return float(np.hypot(c[2], c[3]))


def _run(model, road, inputs, duration, step, speed):
    from vehicle_eom.runtime.integrate import SolverOptions, make_simulator
    from vehicle_eom.runtime.road.compose import road_model, road_parameters

    rm = road_model(model, road)
    sim = make_simulator(rm, SolverOptions(compiled=False))
    p = rm.pack_parameters(road_parameters(road))
    return sim.run(inputs=inputs, parameters=p, duration=duration, output_step=step, initial_speed=speed)


@pytest.fixture(scope="module")
def hop():
    return load_model("a1-mf-hop")


@pytest.mark.slow
@pytest.mark.parametrize("frequency", [0.5, 1.5, 4.0, 12.0])
def test_sine_road_amplitudes_equal_the_linear_full_cars(hop, frequency):
    from vehicle_eom.runtime.inputs.maneuvers import Constant
    from vehicle_eom.runtime.road.kinds import Sine
    from vehicle_eom.runtime.studies.modes import cruise_trim

    p = hop.pack_parameters({})
    P = dict(zip(hop.parameter_names, p))
    v, gear = 20.0, 3
    pedal = float(cruise_trim(hop, p, v, gear)[2][hop.input_names.index("phi_p")])
    wavelength, amplitude, duration = v / frequency, 0.01 if frequency < 3 else 0.004, 3.0 + 4 / frequency
    road = Sine(amplitude=amplitude, wavelength=wavelength, length=v * (duration + 1) + 10, position=P["a"] + 0.5)
    inputs = {"gear": Constant(gear), "phi_p": Constant(pedal)}
    sol = _run(hop, road, inputs, duration, 1 / (40 * frequency), v)
    steady = sol.t >= duration - 4 / frequency  # the last four periods, the start's transient gone
    speed = float(np.mean(sol["v"][steady]))
    assert abs(speed - v) < 0.01 * v
    omega = 2 * np.pi * speed / wavelength
    want = np.abs(_half_car(P, omega, speed, amplitude))
    got = [_amplitude(sol.t[steady], sol[n][steady], omega) for n in ("z_c", "theta", "z_u1", "z_u3")]
    np.testing.assert_allclose(got, want, rtol=0.03)
    # both tracks: the left and right wheels alike (but for the engine's drive torque reaction)
    assert np.max(np.abs(sol["z_u1"][steady] - sol["z_u2"][steady])) < 0.03 * got[2]


@pytest.mark.parametrize("variant", ["a1-mf", "a1-mf-hop"])
def test_a_pothole_under_the_left_wheels_rolls_the_car_towards_them(variant):
    from vehicle_eom.runtime.inputs.maneuvers import Constant
    from vehicle_eom.runtime.road.kinds import Pothole

    model = load_model(variant)
    road = Pothole(depth=0.04, length=1.5, position=3.0, track="left")
    sol = _run(model, road, {"gear": Constant(2)}, 0.6, 0.005, 10.0)
    phi = sol["phi"]
    inside = sol["z_road1"] < -0.02  # the front-left wheel deep in the pothole
    assert inside.any() and np.all(np.abs(sol["z_road2"]) < 1e-12)
    # positive roll lowers the right side: towards the left wheels is negative
    assert np.max(phi[inside]) < 0 and np.min(phi[inside]) < -3e-3
    assert np.min(phi) < -3 * max(np.max(phi), 0.0)
