"""Anti-roll bars (derive/elements/suspension.py): a roll torque per axle carried as -+ k_arb phi / t
on the axle's normal loads, checked against that law at a rolled state."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.model import load_model


@pytest.fixture(scope="module")
def rolled():
    """The a1-mf model and a state 0.01 rad rolled from its trimmed straight run."""
    model = load_model("a1-mf")
    sim = Simulator(model)
    p0 = model.pack_parameters({})
    u = sim.start_inputs(sim.plan({}, 1.0, 0.5))
    x, _ = sim.trim(p0, u, 10.0, 2)
    x = np.array(x, dtype=float)
    x[model.state_names.index("phi")] += 0.01
    return model, x, u


def _forcing_and_loads(model, x, u, values):
    p = model.pack_parameters(values)
    M, f = model.mass_forcing_function(0.0, ca.DM(x), ca.DM(u), ca.DM(p))
    z = np.linalg.solve(np.array(M), np.array(f).ravel())
    y = np.array(model.outputs(0.0, ca.DM(x), ca.DM(z), ca.DM(u), ca.DM(p))).ravel()
    loads = np.array([y[model.output_names.index(f"N{i}")] for i in (1, 2, 3, 4)])
    return np.array(f).ravel(), loads


def test_a_bar_moves_load_across_its_axle_and_resists_roll_only(rolled):
    model, x, u = rolled
    P = model.defaults()
    k_f, k_r = 20_000.0, 8_000.0
    f0, N0 = _forcing_and_loads(model, x, u, {})
    f1, N1 = _forcing_and_loads(model, x, u, {"k_arb_f": k_f, "k_arb_r": k_r})
    phi = x[model.state_names.index("phi")]
    # the normal loads: -+ k phi / t, left wheels (1, 3) lose, right wheels (2, 4) gain
    expected = np.array([-k_f / P["t_f"], k_f / P["t_f"], -k_r / P["t_r"], k_r / P["t_r"]]) * phi
    np.testing.assert_allclose(N1 - N0, expected, rtol=1e-6)
    # the generalised forces: a restoring roll moment k phi (to first order in the attitude),
    # no vertical force and no pitch moment
    q = [s for s in model.state_names][: len(f0)]
    row = {name: k for k, name in enumerate(q)}
    dQ = f1 - f0
    assert dQ[row["phi"]] == pytest.approx(-(k_f + k_r) * phi, rel=2e-2)
    assert abs(dQ[row["z_c"]]) < 1e-6 * (k_f + k_r) * abs(phi)
    assert abs(dQ[row["theta"]]) < 2e-2 * (k_f + k_r) * abs(phi)


def test_no_bar_leaves_the_model_as_it_was(rolled):
    model, x, u = rolled
    f0, N0 = _forcing_and_loads(model, x, u, {})
    fz, Nz = _forcing_and_loads(model, x, u, {"k_arb_f": 0.0, "k_arb_r": 0.0})
    assert np.array_equal(f0, fz) and np.array_equal(N0, Nz)
    assert model.defaults()["k_arb_f"] == 0.0 == model.defaults()["k_arb_r"]
