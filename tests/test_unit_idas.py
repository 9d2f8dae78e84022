"""Unit tests of runtime/integrate/idas.py: tolerances, options, failure messages and one short IDAS run."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import with_wheels

from vehicle_eom.runtime.integrate.functions import ModelFunctions
from vehicle_eom.runtime.integrate.idas import (
    IDAS_FAILURES,
    NOMINAL_SCALE,
    IdasBackend,
    absolute_tolerances,
    idas_integrator,
    idas_options,
    short_message,
)
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.model import load_model


@pytest.mark.parametrize("code", sorted(IDAS_FAILURES))
def test_short_message_puts_each_sundials_code_in_words(code):
    err = RuntimeError(f"Error in Function::call for 'idas'\n .../idas_interface.cpp: IDASolve returned \"{code}\".")
    msg = short_message(err)
    assert msg.startswith(f"{code}: ") and msg == f"{code}: {IDAS_FAILURES[code]}"
    assert len(msg.split(": ", 1)[1]) > 20  # words, with what to try


def test_short_message_without_a_known_code_keeps_the_failing_line():
    err = RuntimeError("first line\nIDACalcIC failed with flag -14\ntrailing context")
    assert short_message(err) == "IDACalcIC failed with flag -14"
    assert short_message(RuntimeError("one\ntwo")) == "two"
    assert short_message(RuntimeError("")) == "RuntimeError('')"


def test_absolute_tolerances_scale_the_fuel_state():
    model = load_model("a2s-mf")
    opts = SolverOptions(atol=1e-6)
    atol = absolute_tolerances(model, opts)
    names = model.state_names + model.algebraic_names
    assert len(atol) == model.nx + model.nz
    k = names.index("q_fuel")
    assert model.info["states"][k]["unit"] == "kg"
    assert atol[k] == pytest.approx(1e-6 * NOMINAL_SCALE["kg"]) == pytest.approx(1e-11)
    others = np.delete(atol, k)
    assert np.all(others == 1e-6)
    # IDAS gets one scalar: the smallest
    assert idas_options(model, opts)["abstol"] == pytest.approx(1e-11)


def test_idas_options_carry_the_solver_options(model):
    opts = SolverOptions(rtol=1e-5, atol=1e-7, max_num_steps=123, initial_step=2e-4, linear_solver="qr")
    o = idas_options(model, opts, calc_ic=False, step0=1e-3)
    assert o["abstol"] == 1e-7 and o["reltol"] == 1e-5 and o["max_num_steps"] == 123
    assert o["calc_ic"] is False and o["step0"] == 1e-3 and o["linear_solver"] == "qr"
    assert o["second_order_correction"] is True  # interpreted default
    assert idas_options(model, opts)["step0"] == 2e-4


def test_idas_integrator_on_a_small_dae_matches_the_analytic_solution():
    # x' = -k x + u0, 0 = z - 2 x: x(t) = u/k + (x0 - u/k) e^{-kt}, z = 2 x
    t, x, z = ca.SX.sym("t"), ca.SX.sym("x"), ca.SX.sym("z")
    p, u = ca.SX.sym("p"), ca.SX.sym("u")
    dae = ca.Function("dae", [t, x, z, p, u], [-p * x + u, z - 2 * x, ca.SX(0, 1), ca.SX(0, 1)],
                      ["t", "x", "z", "p", "u"], ["ode", "alg", "quad", "zero"])  # fmt: skip
    grid = [0.0, 0.25, 0.5, 1.0]
    opts = idas_options(load_model("a1-mf"), SolverOptions(rtol=1e-10, atol=1e-10))
    F = idas_integrator("small", dae, grid, opts)
    k, u0, x0 = 1.5, 0.6, 2.0
    res = F(x0=x0, z0=0.0, p=k, u=u0)
    times = np.array(grid[1:])
    want = u0 / k + (x0 - u0 / k) * np.exp(-k * times)
    assert np.allclose(np.array(res["xf"]).ravel(), want, rtol=1e-7)
    assert np.allclose(np.array(res["zf"]).ravel(), 2 * want, rtol=1e-7)


def test_the_backend_integrates_the_model_dae_over_a_short_grid(model):
    """A tenth of a second of the model from a trimmed straight run: the speed and position agree."""
    from vehicle_eom.runtime.integrate import trim
    from vehicle_eom.runtime.integrate.plan import u_names

    p = model.pack_parameters({})
    u0 = with_wheels([0.0, 0.0, 0.0, 2.0, 0.0])  # clutch open, no pedal: coasting
    x0, z0 = trim.trim_state(model, p, u0, 10.0, 2)
    names = u_names(model.input_names)
    u = np.zeros(len(names))
    for k, n in enumerate(model.input_names):
        u[names.index(f"{n}.c0")] = u0[k]
    backend = IdasBackend()
    backend.check(model)
    F = backend.integrator(ModelFunctions(model), SolverOptions(), [0.0, 0.05, 0.1])
    res = F(x0=x0, z0=z0, p=p, u=u)
    xf = np.array(res["xf"])
    sn = model.state_names
    vx = xf[sn.index("x_c_dot")]
    # coasting slows the car a little; it travels about v t
    assert np.all(np.diff(np.concatenate([[10.0], vx])) < 0) and vx[-1] > 9.9
    assert xf[sn.index("x_c"), -1] - x0[sn.index("x_c")] == pytest.approx(0.5 * (10.0 + vx[-1]) * 0.1, rel=1e-3)
