"""Per-wheel brakes and friction factors (derive/elements/brakes.py, tyre.py): the actuator's
step response against its analytic first-order answer, the friction factor against the
tyre's own peak, and runs without brake demand unchanged by the actuator's time constant."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import with_wheels

import vehicle_eom as ve
from vehicle_eom.derive.vocabulary import INPUTS
from vehicle_eom.runtime.inputs.maneuvers import Step
from vehicle_eom.runtime.integrate import trim
from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
from vehicle_eom.runtime.model import load_model

WHEELS = ("fl", "fr", "rl", "rr")


@pytest.fixture(scope="module")
def compiled_sim():
    model = load_model("a1-mf")
    return model, Simulator(model, SolverOptions(compiled=True, rtol=1e-8, atol=1e-8))


@pytest.mark.parametrize("tau", [0.03, 0.08])
def test_the_actuator_follows_its_first_order_step_response(compiled_sim, tau):
    """A step of one wheel's demand D at t_s: M_brake = D (1 - exp(-(t - t_s)/tau)) within 1e-4 D;
    the other wheels' actuators stay exactly 0."""
    model, sim = compiled_sim
    D, t_s = 400.0, 0.3
    sol = sim.run(inputs={"M_b_rl": Step(t_s, 0.0, D)}, parameters=model.pack_parameters({"tau_brake": tau}),
                  duration=0.3 + 6 * tau, output_step=0.002, initial_speed=15.0)  # fmt: skip
    t = sol.t
    expected = np.where(t >= t_s, D * (1 - np.exp(-(t - t_s) / tau)), 0.0)
    assert np.max(np.abs(sol["M_brake3"] - expected)) < 1e-4 * D
    for i in (1, 2, 4):
        assert np.all(sol[f"M_brake{i}"] == 0.0)


def test_the_trim_starts_each_actuator_at_its_demand(model):
    """A run that starts braking: each actuator at its share of M_b plus its own input."""
    p = model.pack_parameters({})
    P = model.defaults()
    u = with_wheels([0.0, 0.0, 600.0, 2.0, 1.0])
    u[model.input_names.index("M_b_fr")] = 50.0
    x0, _ = trim.trim_state(model, p, u, 10.0, 2)
    x = model.unpack_state(x0)
    front, rear = P["brake_front"] * 600.0 / 2, (1 - P["brake_front"]) * 600.0 / 2
    for i, want in zip((1, 2, 3, 4), (front, front + 50.0, rear, rear)):
        assert x[f"M_brake{i}"] == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize("variant", ["a1-mf", "a1-tanh", "a1-mf61"])
def test_a_friction_factor_scales_its_wheels_peak_braking_force_and_no_other(variant):
    """At a state of the car, sweep wheel 1's spin from rolling to locked: the largest braking
    force at mu_fl = 0.25 is 0.25 of that at mu_fl = 1 (within 0.2 %), the other wheels' forces
    are unchanged."""
    model = load_model(variant)
    p = model.pack_parameters({})
    u1 = with_wheels([0.0, 0.0, 0.0, 3.0, 1.0])
    x0, z0 = trim.trim_state(model, p, u1, 20.0, 3)
    u_q = u1.copy()
    u_q[model.input_names.index("mu_fl")] = 0.25
    on, sn = model.output_names, model.state_names
    r_w = model.defaults()["r_w"]
    peak, others = {}, {}
    for label, u in (("full", u1), ("quarter", u_q)):
        fx = []
        for slip in np.linspace(0.0, 1.0, 801):
            x = np.array(x0, float).ravel().copy()
            x[sn.index("gamma1_dot")] = 20.0 * (1 - slip) / r_w
            y = np.array(model.outputs(0.0, x, z0, u, p)).ravel()
            fx.append(y[on.index("Fx1")])
            others.setdefault(label, []).append([y[on.index(f"Fx{i}")] for i in (2, 3, 4)])
        peak[label] = -min(fx)
    assert peak["quarter"] / peak["full"] == pytest.approx(0.25, rel=2e-3)
    assert np.array_equal(others["full"], others["quarter"])


def test_without_demand_the_paper_run_does_not_depend_on_the_actuator():
    """No brake demand: every actuator stays exactly 0, and the paper's experiment ends the same
    (to 1e-12) whatever tau_brake is."""
    runs = [ve.simulate("paper", approach="1", params={"tau_brake": tau}) for tau in (0.01, 0.03, 0.5)]
    for sol in runs:
        assert all(np.all(sol[f"M_brake{i}"] == 0.0) for i in (1, 2, 3, 4))
    for sol in runs[1:]:
        for name in ("v", "y_c", "x_c", "yaw_rate"):
            scale = max(1.0, float(np.max(np.abs(runs[0][name]))))
            assert np.max(np.abs(sol[name] - runs[0][name])) <= 1e-12 * scale, name


def test_the_readme_scenario_table_lists_every_input():
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    section = text[text.index("### Parameter and scenario files") : text.index("## Layout")]
    for name, _, _ in INPUTS:
        assert f"`{name}`" in section, name
    assert all(f"M_b_{w}" in [n for n, _, _ in INPUTS] and f"mu_{w}" in [n for n, _, _ in INPUTS] for w in WHEELS)
    assert math.isclose(load_model("a1-mf").defaults()["tau_brake"], 0.03)


def test_a_friction_factor_scales_the_rolling_constraints_friction_limit():
    """Variable DOF: the event guards' limit F_max of a wheel is mu mu_i N_i, so a rolling wheel
    on a patch of mu_fl = 0.25 releases at a quarter of the force of the dry road's."""
    from vehicle_eom.runtime.integrate.plan import default_input

    model = load_model("a1-mf-vdof")
    p = model.pack_parameters({})
    u = np.array([default_input(n) for n in model.input_names], float)
    u[model.input_names.index("gear")] = 3.0
    x0, z0 = trim.trim_state(model, p, u, 20.0, 3)
    u_q = u.copy()
    u_q[model.input_names.index("mu_fl")] = 0.25
    contact = model.contact
    full = np.array(contact(0.0, x0, z0, u, p)[2]).ravel()
    quarter = np.array(contact(0.0, x0, z0, u_q, p)[2]).ravel()
    assert quarter[0] == pytest.approx(0.25 * full[0], rel=1e-12)
    assert np.array_equal(quarter[1:], full[1:])


def test_a_friction_factor_of_zero_is_refused_naming_the_input():
    sim = Simulator(load_model("a1-tanh"))
    with pytest.raises(ve.ParameterError, match="mu_fl"):
        sim.run(inputs={"mu_fl": Step(0.5, 1.0, 0.0)}, parameters=sim.model.pack_parameters({}), duration=1.0,
                output_step=0.1, initial_speed=10.0)  # fmt: skip
