"""Physics checks of the model (the README's model section and Tests), on the generated functions and through IDAS.

Each check compares with an independent answer: statics, energy conservation, an
analytic coast-down, the linear single-track model, mirror symmetry, gear kinematics.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import conservative, with_wheels

from vehicle_eom.runtime.inputs.maneuvers import Constant, Ramp
from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
from vehicle_eom.runtime.integrate.trim import trim_state

U_REST = with_wheels([0.0, 0.0, 0.0, 2.0, 1.0])


def _outputs(model, sim, t, x, u, p):
    Mf, out = sim.functions.mass_forcing(), sim.functions.outputs()
    M, f = Mf(t, x, u, p)
    z = np.linalg.solve(np.array(M), np.array(f).ravel())
    y = np.array(out(t, x, z, u, p)).ravel()
    return dict(zip(model.output_names, y)), z


def test_static_equilibrium_loads(model, sim):
    P = model.defaults() | {f"a{i}": 0.0 for i in range(1, 7)} | {"M_eps": 1e-9}
    p = model.pack_parameters(P)
    x0, _ = trim_state(model, p, U_REST, speed=0.0, gear=2)
    y, z = _outputs(model, sim, 0.0, x0, U_REST, p)
    N = np.array([y[f"N{i}"] for i in (1, 2, 3, 4)])
    L = P["a"] + P["b"]
    assert N.sum() == pytest.approx(P["m"] * P["g"], rel=1e-9)
    assert (N[0] + N[1]) / N.sum() == pytest.approx(P["b"] / L, rel=1e-6)
    assert N[0] == pytest.approx(N[1], rel=1e-9) and N[2] == pytest.approx(N[3], rel=1e-9)
    assert np.abs(z).max() < 1e-9  # at rest and in equilibrium: no acceleration at all
    # ride height exact up to the lift-off clamp's smoothing, N_eps^2 / (4 N c) ~ 1e-7 m
    assert y["z_c"] == pytest.approx(P["h"], abs=1e-6) and abs(y["theta"]) < 1e-7 and abs(y["phi"]) < 1e-12


def test_static_equilibrium_on_a_cross_slope(model, sim):
    P = model.defaults() | {f"a{i}": 0.0 for i in range(1, 7)} | {"M_eps": 1e-9, "alpha_y": 0.05}
    p = model.pack_parameters(P)
    x0, _ = trim_state(model, p, U_REST, speed=0.0, gear=2)
    y, _ = _outputs(model, sim, 0.0, x0, U_REST, p)
    N = np.array([y[f"N{i}"] for i in (1, 2, 3, 4)])
    # the road normal carries m g cos(slope) (eq 3); at rest the slip-based tyres carry no
    # side force, so the downhill component accelerates the car and shifts no load
    assert N.sum() == pytest.approx(P["m"] * P["g"] * np.cos(0.05), rel=1e-9)


def _energy_rate(model, t, x, u, p):
    """d(E_kin + V_grav + V_el)/dt and P_loads at one state, from the generated functions."""
    xs = ca.SX.sym("x", model.nx)
    M, f = model.mass_forcing(t, x, u, p)
    z = np.linalg.solve(M, f)
    E = model.energy(t, xs, z, u, p)
    total = E[0] + E[1] + E[2]
    grad = ca.Function("g", [xs], [ca.gradient(total, xs), ca.gradient(E[0] + E[1], xs), E[3]])
    xdot = np.array(model.dae(t, x, z, u, p)[0]).ravel()
    g_all, g_mech, P = (np.array(v).ravel() for v in grad(x))
    return float(g_all @ xdot), float(g_mech @ xdot), float(P[0])


def _kinetic_rate(model, t, x, u, p):
    xs = ca.SX.sym("x", model.nx)
    M, f = model.mass_forcing(t, x, u, p)
    z = np.linalg.solve(M, f)
    grad = ca.Function("g", [xs], [ca.gradient(model.energy(t, xs, z, u, p)[0], xs)])
    xdot = np.array(model.dae(t, x, z, u, p)[0]).ravel()
    return float(np.array(grad(x)).ravel() @ xdot), float(model.energy(t, x, z, u, p)[3])


def test_energy_rate_equals_power_of_loads(model):
    """dE_kin/dt = power of all loads (gravity included), at random states (default parameters)."""
    rng = np.random.default_rng(7)
    p = model.pack_parameters({"alpha_x": 0.03, "alpha_y": -0.02})
    for _ in range(20):
        x = rng.uniform(-1, 1, model.nx)
        x[model.state_names.index("z_c")] = 0.5
        x[model.state_names.index("x_c_dot")] = rng.uniform(3, 20)
        u = with_wheels([rng.uniform(-1, 1), rng.uniform(0, 0.3), rng.uniform(0, 500), 2.0, rng.uniform(0, 1)])
        dE_kin, P = _kinetic_rate(model, 0.3, x, u, p)
        assert dE_kin == pytest.approx(P, rel=1e-9, abs=1e-6 * max(1.0, abs(P)))


def _driveline_dissipation(model, t, x, u, p):
    """Clutch slip power (output P_cl) plus the driveline damper's c_dl (dz/dt)^2, in W."""
    M, f = model.mass_forcing(t, x, u, p)
    z = np.linalg.solve(M, f)
    y = dict(zip(model.output_names, np.array(model.outputs(t, x, z, u, p)).ravel()))
    dz = float(np.array(model.dae(t, x, z, u, p)[0]).ravel()[model.state_names.index("dl_twist")])
    return y["P_cl"] + dict(zip(model.parameter_names, p))["c_dl"] * dz**2, y


def _released(model, values):
    """A state with the brake actuators at 0 (released) and ``values`` in the other states."""
    x = np.zeros(model.nx)
    x[[k for k, n in enumerate(model.state_names) if not n.startswith("M_brake")]] = values
    return x


def test_energy_rate_zero_without_dissipation(model):
    """Clutch open, no twist: nothing dissipates; the total energy's rate is zero."""
    rng = np.random.default_rng(8)
    p = conservative(model)
    for _ in range(20):
        x = _released(model, rng.uniform(-0.05, 0.05, model.nx - 4))
        x[model.state_names.index("z_c")] = 0.5  # every corner compressed
        x[12:24] = rng.uniform(-3, 3, 12)
        x[model.state_names.index("dl_twist")] = 0.0
        dE, _, _ = _energy_rate(model, 0.0, x, with_wheels([0.2, 0.1, 0.0, 2.0, 0.0]), p)
        assert abs(dE) < 1e-8 * 1e4


def test_energy_rate_with_the_clutch_is_its_dissipation(model):
    """Any clutch command and twist, locked or slipping: dE/dt = -(P_cl + c_dl (dz/dt)^2)."""
    rng = np.random.default_rng(18)
    p = conservative(model)
    slipping = locked = 0
    for _ in range(40):
        x = _released(model, rng.uniform(-0.05, 0.05, model.nx - 4))
        x[model.state_names.index("z_c")] = 0.5
        x[12:24] = rng.uniform(-3, 3, 12)
        x[model.state_names.index("phi_d_dot")] = rng.uniform(-100, 300)
        x[model.state_names.index("dl_twist")] = rng.uniform(-0.2, 0.2)
        u = with_wheels([0.2, 0.1, 0.0, rng.integers(1, 6), rng.uniform(0, 1)])
        dE, _, _ = _energy_rate(model, 0.0, x, u, p)
        D, y = _driveline_dissipation(model, 0.0, x, u, p)
        assert y["P_cl"] >= -1e-9 and D > 0
        assert dE == pytest.approx(-D, rel=1e-9, abs=1e-9 * max(1.0, D))
        slipping += abs(y["omega_cl"]) > 1.0
        locked += abs(y["omega_cl"]) < 1e-3
    assert slipping > 5 and locked > 5  # both regimes were met


def test_energy_conserved_over_10s_through_idas(model):
    sim = Simulator(model, SolverOptions(rtol=1e-9, atol=1e-10))
    p = conservative(model)
    P = dict(zip(model.parameter_names, p))
    x0 = np.zeros(model.nx)
    names = model.state_names
    # bounce, pitch, roll, spin, steer and crank all excited, the car rolling forward
    for n, v in {
        "z_c": P["h"] - 0.03,
        "theta": 0.01,
        "phi": -0.015,
        "delta": 0.01,
        "phi_d": 0.3,
        "x_c_dot": 10.0,
        "y_c_dot": 0.5,
        "z_c_dot": 0.1,
        "theta_dot": 0.1,
        "phi_dot": -0.2,
        "psi_dot": 0.05,
        "gamma1_dot": 30.0,
        "gamma2_dot": 31.0,
        "gamma3_dot": 29.0,
        "gamma4_dot": 33.0,
        "delta_dot": 0.2,
        "phi_d_dot": 200.0,
    }.items():
        x0[names.index(n)] = v
    u = with_wheels([0.1, 0.0, 0.0, 2.0, 0.0])
    inputs = {"delta_sw": Constant(0.1), "clutch": Constant(0.0)}
    sol = sim.run(inputs=inputs, parameters=p, duration=10.0, output_step=0.1, x0=x0)
    E = []
    for k in range(len(sol.t)):
        e = np.array(model.energy(sol.t[k], sol.x[:, k], np.zeros(model.nz), u, p)).ravel()
        E.append(e[0] + e[1] + e[2])
    E = np.array(E)
    assert np.ptp(sol["z_c"]) > 0.02 and np.ptp(sol["theta"]) > 0.005 and np.ptp(sol["phi"]) > 0.01
    assert np.ptp(E) / abs(E[0]) < 1e-6


def test_energy_through_a_slipping_clutch_is_its_dissipation(model):
    """Crank and wheels at different speeds, clutch at 30 %: it slips, then locks.

    Energy balance over 3 s through IDAS: E(t) + the integral of P_cl + c_dl (dz/dt)^2
    (Simpson on a 1 ms grid) stays E(0), and the work lost is the clutch's and the damper's.
    """
    from scipy.integrate import cumulative_simpson

    sim = Simulator(model, SolverOptions(rtol=1e-10, atol=1e-10))
    p = conservative(model)
    P = dict(zip(model.parameter_names, p))
    names = model.state_names
    x0 = np.zeros(model.nx)
    for n, v in {"z_c": P["h"] - 0.01, "x_c_dot": 10.0, "gamma3_dot": 31.0, "gamma4_dot": 33.0,
                 "gamma1_dot": 32.0, "gamma2_dot": 32.0, "phi_d_dot": 150.0}.items():  # fmt: skip
        x0[names.index(n)] = v
    u = with_wheels([0.0, 0.0, 0.0, 2.0, 0.3])
    sol = sim.run(inputs={"clutch": Constant(0.3)}, parameters=p, duration=3.0, output_step=1e-3, x0=x0)
    E, D, slip = [], [], []
    for k in range(len(sol.t)):
        e = np.array(model.energy(sol.t[k], sol.x[:, k], np.zeros(model.nz), u, p)).ravel()
        E.append(e[0] + e[1] + e[2])
        d, y = _driveline_dissipation(model, sol.t[k], sol.x[:, k], u, p)
        D.append(d)
        slip.append(y["omega_cl"])
    E, D, slip = np.array(E), np.array(D), np.array(slip)
    W = cumulative_simpson(D, x=sol.t, initial=0.0)
    assert abs(slip[0]) > 50 and np.max(np.abs(slip[-500:])) < 1e-2  # slipped, then locked
    assert W[-1] > 100.0  # the clutch really dissipated (J)
    # Simpson's rule is second order only across the lock (the slip power drops within
    # the smoothing width there): 3e-5 of the dissipated energy on this grid
    assert np.max(np.abs(E + W - E[0])) < 1e-4 * W[-1]


def test_coast_down_with_drag_only(model):
    """Frictionless road, drag only: v(t) = v0 / (1 + w v0 t / m)."""
    sim = Simulator(model, SolverOptions(rtol=1e-10, atol=1e-10))
    p = conservative(model, w_x=0.42, w_y=0.42)
    P = dict(zip(model.parameter_names, p))
    x0 = np.zeros(model.nx)
    x0[model.state_names.index("z_c")] = P["h"]
    v0 = 30.0
    x0[model.state_names.index("x_c_dot")] = v0
    sol = sim.run(inputs={}, parameters=p, duration=10.0, output_step=0.5, x0=x0)
    exact = v0 / (1 + P["w_x"] * v0 * sol.t / P["m"])
    assert np.max(np.abs(sol["v"] - exact)) < 1e-6 * v0
    assert sol["v"][-1] < 0.95 * v0  # drag really acted


def _single_track_yaw_gain(P, v):
    """Linear single-track model with the tyre trails: yaw-rate gain r/delta (1/s)."""
    L = P["a"] + P["b"]
    Nf = P["m"] * P["g"] * P["b"] / L
    Nr = P["m"] * P["g"] * P["a"] / L
    Cf, Cr = P["K_s"] * Nf, P["K_s"] * Nr  # tanh law: cornering stiffness K_s per unit load
    xf = P["a"] - P["t_p"] - P["t_c"]  # lateral forces act behind the contact points
    xr = -P["b"] - P["t_p"]
    # steady state: Ff + Fr = m v r, Ff xf + Fr xr = 0; slips at the wheel centres
    K = P["m"] * (-xr / Cf - xf / Cr) / (xf - xr)  # understeer gradient, rad per m/s^2
    return v / (L + K * v**2), K


@pytest.mark.parametrize("v0", [10.0, 20.0])
def test_linear_range_matches_single_track(model_tanh, sim_tanh, v0):
    model = model_tanh
    P = model.defaults() | {"w_x": 0.0, "w_y": 0.0, "f_r": 0.0, "M_eps": 1e-9} | {f"a{i}": 0.0 for i in range(1, 7)}
    p = model.pack_parameters(P)
    sol = sim_tanh.run(
        inputs={"delta_sw": Ramp(0.0, 0.5, 0.0, 0.15), "gear": Constant(4)},
        parameters=p,
        duration=6.0,
        output_step=0.1,
        initial_speed=v0,
    )
    k = -1
    gain_sim = sol["yaw_rate"][k] / sol["delta"][k]
    gain_lin, K = _single_track_yaw_gain(P, sol["v"][k])
    assert gain_sim == pytest.approx(gain_lin, rel=0.01)
    # understeer gradient from the simulated gain: delta / r = L / v + K v
    L = P["a"] + P["b"]
    K_sim = (1 / gain_sim - L / sol["v"][k]) / sol["v"][k]
    assert K > 0
    assert K_sim == pytest.approx(K, rel=0.1)
    assert abs(sol["ay_b"][k]) < 0.3 * P["g"]  # really the linear range


def test_mirror_symmetry(model):
    sim = Simulator(model, SolverOptions(rtol=1e-10, atol=1e-12))
    # a crank spinning about the body x axis is not mirror-symmetric (its gyroscopic pitch
    # moment r * I_d * omega_d changes sign with the turn; the asymmetry scales with I_d,
    # 1.2e-6 rad of pitch at I_d = 1e-3); with a negligible crank inertia the vehicle is
    p = model.pack_parameters({"I_d": 1e-5})
    runs = {}
    for sign in (1, -1):
        runs[sign] = sim.run(
            inputs={"delta_sw": Ramp(0.0, 1.0, 0.0, sign * 1.5), "phi_p": Constant(0.07)},
            parameters=p,
            duration=4.0,
            output_step=0.1,
            initial_speed=8.0,
        )
    L, R = runs[1], runs[-1]
    assert np.abs(L["y_c"]).max() > 2.0
    for name in ("x_c", "v", "z_c", "theta", "vx_b", "M_e"):
        np.testing.assert_allclose(L[name], R[name], rtol=1e-5, atol=1e-6 * np.abs(L[name]).max())
    for name in ("y_c", "psi", "phi", "yaw_rate", "beta", "delta", "vy_b", "ay_b"):
        np.testing.assert_allclose(L[name], -R[name], rtol=1e-5, atol=1e-5 * np.abs(L[name]).max())
    for a, b in ((1, 2), (3, 4)):
        np.testing.assert_allclose(L[f"N{a}"], R[f"N{b}"], rtol=1e-5)
        np.testing.assert_allclose(L[f"Fy{a}"], -R[f"Fy{b}"], rtol=1e-5, atol=1e-5 * np.abs(L[f"Fy{a}"]).max())


def test_gear_kinematics_in_steady_running(model, sim):
    p = model.pack_parameters({})
    P = model.defaults()
    for gear in (2, 3):
        sol = sim.run(
            inputs={"phi_p": Constant(0.07), "gear": Constant(gear)},
            parameters=p,
            duration=4.0,
            output_step=0.1,
            initial_speed=10.0,
        )
        ratio = P[f"i_g{gear}"] * P["i_0"]
        wheels = (sol["omega_w3"] + sol["omega_w4"]) / 2
        np.testing.assert_allclose(sol["omega_d"][10:], ratio * wheels[10:], rtol=2e-3)
        assert sol["n_d"][-1] == pytest.approx(sol["omega_d"][-1] * 30 / np.pi)
