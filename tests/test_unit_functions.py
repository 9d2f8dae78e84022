"""Unit tests of runtime/integrate/functions.py (the cache, the run's Functions) and buffered.py (the buffered call)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from vehicle_eom.runtime.integrate import trim
from vehicle_eom.runtime.integrate.buffered import BufferedCall
from vehicle_eom.runtime.integrate.functions import (
    BoundedCache,
    ModelFunctions,
    depends_on_z,
    input_values,
    run_accelerations,
    run_dae,
    run_ode,
    selected_outputs,
    signals_function,
)
from vehicle_eom.runtime.integrate.plan import COEFFICIENTS, u_names


def test_bounded_cache_evicts_the_least_recently_used():
    built = []

    def build(k):
        def f():
            built.append(k)
            return k * 10

        return f

    cache = BoundedCache(2)
    assert cache.get("a", build("a")) == "a" * 10
    cache.get("b", build("b"))
    assert cache.get("a", build("a")) == "a" * 10  # a hit: not built again, and now the most recent
    cache.get("c", build("c"))  # evicts b, the least recently used
    assert len(cache) == 2 and built == ["a", "b", "c"]
    cache.get("a", build("a"))
    assert built == ["a", "b", "c"]
    cache.get("b", build("b"))  # b was evicted: built again
    assert built == ["a", "b", "c", "b"]


def test_buffered_call_equals_the_plain_call():
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y", 2, 2)
    fn = ca.Function("f", [x, y], [ca.vertcat(x[0] * y[0, 1], ca.sin(x[1]) + y[1, 0]), y @ y + x[2]],
                     ["x", "y"], ["a", "b"])  # fmt: skip
    call = BufferedCall(fn, ["x", "y"], ["a", "b"])
    assert call.ok
    rng = np.random.default_rng(0)
    for _ in range(3):
        xv, yv = rng.standard_normal(3), rng.standard_normal((2, 2))
        got = call(x=xv, y=yv)
        want = fn(x=xv, y=yv)
        assert np.allclose(got["a"], np.array(want["a"]), rtol=0, atol=1e-15)
        assert np.allclose(got["b"], np.array(want["b"]), rtol=0, atol=1e-15)  # a non-symmetric matrix: order kept


def test_buffered_call_of_a_sparse_function_falls_back_or_densifies():
    x = ca.SX.sym("x", 3)
    fn = ca.Function("s", [x], [ca.diag(x)], ["x"], ["d"])  # a sparse 3x3 output
    plain = BufferedCall(fn, ["x"], ["d"])
    assert not plain.ok
    dense = BufferedCall.dense(fn)
    assert dense.ok
    v = np.array([1.0, -2.0, 3.0])
    assert np.array_equal(plain(x=v)["d"], np.diag(v))
    assert np.array_equal(dense(x=v)["d"], np.diag(v))


def test_input_values_are_c0_c1_s_a_sin_w_s_phase():
    n = len(COEFFICIENTS)
    assert n == 5
    t_offset, t = 2.0, 0.25
    coeffs = [(1.0, 0.5, 0.0, 0.0, 0.0), (-0.3, 0.0, 0.2, 2 * math.pi, 0.4)]
    u = np.concatenate([[t_offset], *coeffs])
    s, values = input_values(ca.DM(u), t, 2)
    s_hand = t_offset + t
    assert float(s) == s_hand
    assert float(values[0]) == pytest.approx(1.0 + 0.5 * s_hand)
    assert float(values[1]) == pytest.approx(-0.3 + 0.2 * math.sin(2 * math.pi * s_hand + 0.4))


@pytest.fixture(scope="module")
def point(model):
    """A trimmed state at 8 m/s in 2nd gear, its inputs and parameters."""
    p = model.pack_parameters({})
    wheels = ("fl", "fr", "rl", "rr")
    road = [f"{n}{i}" for i in range(1, 5) for n in ("z_road", "sx_road", "sy_road")]  # the plane: 0
    names = ["delta_sw", "phi_p", "M_b", "gear", "clutch", *(f"M_b_{w}" for w in wheels), *(f"mu_{w}" for w in wheels),
             *road]  # fmt: skip
    assert list(model.input_names) == names
    u0 = np.array([0.05, 0.1, 0.0, 2.0, 1.0] + [0.0] * 4 + [1.0] * 4 + [0.0] * len(road))
    x0, z0 = trim.trim_state(model, p, u0, 8.0, 2)
    return np.asarray(x0, float).ravel(), np.asarray(z0, float).ravel(), u0, p


def _u_constant(model, u0, t_offset=0.0):
    """The DAE's ``u`` of constant inputs (c0 = value, every other coefficient 0)."""
    names = u_names(model.input_names)
    u = np.zeros(len(names))
    u[0] = t_offset
    for k, n in enumerate(model.input_names):
        u[names.index(f"{n}.c0")] = u0[k]
    return u


def test_run_dae_evaluates_the_model_at_its_input_pieces(model, point):
    x, z, u0, p = point
    # delta_sw as a ramp piece c0 + c1 s: at s = t_offset + t it is the model's input value
    names = u_names(model.input_names)
    u = _u_constant(model, u0, t_offset=1.0)
    u[names.index("delta_sw.c0")] = 0.01
    u[names.index("delta_sw.c1")] = 0.02
    t = 0.5
    ode, alg, quad, zero = run_dae(model)(t, x, z, p, u)
    u_hand = u0.copy()
    u_hand[0] = 0.01 + 0.02 * (1.0 + t)
    ode_m, alg_m = model.dae(1.0 + t, x, z, u_hand, p)
    assert np.allclose(np.array(ode), np.array(ode_m), rtol=1e-14, atol=1e-12)
    assert np.allclose(np.array(alg), np.array(alg_m), rtol=1e-14, atol=1e-9)
    assert quad.shape == (0, 1) and zero.shape == (0, 1)


def test_accelerations_solve_the_dae_and_the_ode_form_agrees(model, point):
    x, _, u0, p = point
    u = _u_constant(model, u0)
    z = np.array(run_accelerations(model)(0.0, x, p, u)).ravel()
    ode, alg, _, _ = run_dae(model)(0.0, x, z, p, u)
    f_scale = np.max(np.abs(np.array(model.mass_forcing_function(0.0, x, u0, p)[1])))
    assert np.max(np.abs(np.array(alg))) < 1e-9 * max(f_scale, 1.0)  # M z - f = 0
    ode_form = run_ode(model)(0.0, x, np.zeros(0), p, u)[0]
    assert np.allclose(np.array(ode_form), np.array(ode), rtol=1e-12, atol=1e-12)


def test_model_functions_interpreted_dae_equals_run_dae_and_is_built_once(model, point):
    x, z, u0, p = point
    u = _u_constant(model, u0)
    fns = ModelFunctions(model, compiled=False)
    dae = fns.dae()
    assert fns.dae() is dae
    assert fns.dae(differentiable=True) is not dae
    want = run_dae(model)(0.0, x, z, p, u)
    for got in (dae(0.0, x, z, p, u), fns.dae(differentiable=True)(0.0, x, z, p, u)):
        assert np.allclose(np.array(got[0]), np.array(want[0]), rtol=1e-14, atol=1e-14)
        assert np.allclose(np.array(got[1]), np.array(want[1]), rtol=1e-14, atol=1e-10)
    # the wrapper gives IDAS the SX function's full Jacobian
    jx = ca.Function("j", [s := ca.MX.sym("x", model.nx)], [ca.jacobian(dae(0.0, s, z, p, u)[0], s)])
    jw = ca.Function("j", [s2 := ca.SX.sym("x", model.nx)], [ca.jacobian(run_dae(model)(0.0, s2, z, p, u)[0], s2)])
    assert np.allclose(np.array(jx(x)), np.array(jw(x)), rtol=1e-12, atol=1e-12)


def test_selected_outputs_are_the_rows_of_every_output(model, point):
    x, z, u0, p = point
    names = ("v", "yaw_rate", "N1", "ax_b")
    sel = selected_outputs(model, names)(0.0, x, z, u0, p)
    every = np.array(model.outputs(0.0, x, z, u0, p)).ravel()
    assert np.allclose(np.array(sel).ravel(), [every[model.output_names.index(n)] for n in names], rtol=1e-14)
    assert depends_on_z(selected_outputs(model, ("ax_b",)))  # an acceleration reads z
    assert not depends_on_z(selected_outputs(model, ("v",)))
    # signals solve z = M^-1 f inside: the same as the outputs at the consistent accelerations
    z_c = np.array(run_accelerations(model)(0.0, x, p, _u_constant(model, u0))).ravel()
    k = [model.output_names.index(n) for n in names]
    sig = np.array(signals_function(model, k)(0.0, x, u0, p)).ravel()
    want = np.array(model.outputs(0.0, x, z_c, u0, p)).ravel()[k]
    assert np.allclose(sig, want, rtol=1e-9, atol=1e-9)
