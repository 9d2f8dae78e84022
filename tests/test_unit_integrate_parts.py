"""Unit tests of the integration core's parts: the CVODES options, the integrator and
initial-state caches, the output stage, the event check grid and guard crossing, and the
parameters' reference scales."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import with_wheels

import vehicle_eom.runtime.integrate.cvodes as cvodes
import vehicle_eom.runtime.integrate.event_location as event_location
import vehicle_eom.runtime.integrate.initial_state as initial_state
import vehicle_eom.runtime.integrate.integrators as integrators
import vehicle_eom.runtime.integrate.output_stage as output_stage
import vehicle_eom.runtime.studies.reference as reference
from vehicle_eom.runtime.errors import SimulationError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Step
from vehicle_eom.runtime.integrate.backend import BACKENDS
from vehicle_eom.runtime.integrate.functions import ModelFunctions
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.model import load_model


def test_cvodes_options_take_the_tolerances_and_scale_the_fuel_state():
    opts = SolverOptions(rtol=1e-7, atol=1e-5, max_num_steps=123, initial_step=1e-3)
    plain = cvodes.cvodes_options(load_model("a1-mf"), opts)
    assert plain == {"abstol": 1e-5, "reltol": 1e-7, "max_num_steps": 123, "step0": 1e-3}
    # the fuel-delivery state of Approach 2 in state form is in kg per stroke, about 1e-5
    assert cvodes.cvodes_options(load_model("a2s-mf"), opts)["abstol"] == pytest.approx(1e-10)


def test_integrators_are_kept_per_grid_and_kind(model):
    its = integrators.Integrators(BACKENDS["idas"], ModelFunctions(model), SolverOptions(cache_size=2), True)
    a = its.entry((0.0, 0.1, 0.2))
    assert its.entry((0.0, 0.1, 0.2)) is a  # the same grid: the same integrator
    assert its.entry((0.0, 0.1, 0.2), differentiable=True) is not a
    its.entry((0.0, 0.3))
    its.entry((0.0, 0.4))
    assert its.entry((0.0, 0.1, 0.2)) is not a  # evicted: at most cache_size kept


def test_a_trimmed_start_is_at_rest_in_bounce_pitch_and_roll(model):
    """The trim's independent check: the consistent accelerations of the trimmed start
    (M z = f at t = 0) have no heave, pitch or roll acceleration."""
    sim = Simulator(model)
    p = model.pack_parameters({})
    fns = ModelFunctions(model)
    starts = initial_state.InitialStates(model, fns, 4)
    plan = sim.plan({"phi_p": Constant(0.1), "delta_sw": Constant(0.0)}, 1.0, 0.1)
    u0 = sim.start_inputs(plan)
    x0, _ = starts.trim(p, u0, 10.0, plan.gear0())
    z = output_stage.OutputStage(model, fns, 4).consistent_z(0.0, x0, u0, p)
    acc = dict(zip([a["name"] for a in model.info["algebraic"]], z))
    assert max(abs(acc[k]) for k in ("z_c_ddot", "theta_ddot", "phi_ddot")) < 1e-6


def test_consistent_accelerations_zero_the_dae_residual(model):
    import casadi as ca

    sim = Simulator(model)
    p = model.pack_parameters({})
    x = sim.trim(p, sim.start_inputs(sim.plan({}, 1.0, 0.5)), 8.0, 2)[0]
    x = x + 0.01 * np.random.default_rng(1).standard_normal(len(x))  # not a trimmed state
    u = with_wheels([0.0, 0.05, 0.0, 2.0, 1.0])  # delta_sw, phi_p, M_b, gear, clutch
    z = output_stage.OutputStage(model, ModelFunctions(model), 4).consistent_z(0.3, x, u, p)
    alg = np.array(model.dae(0.3, ca.DM(x), ca.DM(z), ca.DM(u), ca.DM(p))[1]).ravel()
    assert np.max(np.abs(alg)) < 1e-6 * (1 + np.max(np.abs(z)))


def test_a_failure_is_marked_with_its_time_and_raised_with_the_solution(model):
    sim = Simulator(model)
    p = model.pack_parameters({})
    sol = sim.run(inputs={}, parameters=p, duration=0.2, output_step=0.1, initial_speed=5.0)
    err = RuntimeError('IDAS returned "IDA_CONV_FAIL"')
    with pytest.raises(SimulationError, match=r"IDAS failed at t = 0\.15 s: IDA_CONV_FAIL") as exc:
        output_stage.mark_failure(model, sol, (0.15, err), True, "IDAS failed")
    assert exc.value.solution is sol and sol.status == -1
    assert output_stage.mark_failure(model, sol, None, True, "x") is sol


def test_the_check_grid_holds_every_output_time_and_bounds_the_gaps(model):
    sim = Simulator(model)
    plan = sim.plan({"phi_p": Step(0.337, 0.0, 0.1)}, 1.0, 0.1)
    g = event_location.check_grid(plan, 0.03, 10.0)
    t = np.asarray(g.t)
    assert np.all(np.diff(t) >= 0) and np.max(np.diff(t)) <= 0.03 + 1e-12
    assert all(np.isclose(t, s).any() for s in plan.t_out)
    assert sum(g.is_out) == len(plan.t_out)
    assert any(b and abs(tk - 0.337) < 1e-9 for tk, b in zip(t, g.is_break))  # the step is a breakpoint


def test_the_first_guard_crossing_is_the_earliest_over_the_wheels():
    VS = np.zeros((4, 6))
    MARG = np.ones((4, 6))
    MARG[1, 4:] = -1.0  # wheel 2 (rolling) leaves its friction circle at index 4
    VS[3] = [0.0, 0.2, 0.1, -0.1, -0.2, -0.3]  # wheel 4 (slipping) crosses zero at index 3
    sigma = [0.0] * 4
    assert event_location.first_switch(VS, MARG, [1, 1, 1, 0], sigma) == (3, [3])
    assert sigma[3] == 1.0  # its sign since the release, from its first non-zero speed
    assert event_location.first_switch(VS, MARG, [1, 1, 1, 1], [0.0] * 4) == (4, [1])
    assert event_location.first_switch(VS, np.ones((4, 6)), [1, 1, 1, 1], [0.0] * 4) is None


def test_reference_scales_are_nominal_or_half_the_allowed_range(model):
    sim = Simulator(model)
    p = model.pack_parameters({})
    names = model.parameter_names
    nonzero = next(j for j, v in enumerate(p) if v != 0)
    entries = {e["name"]: e for e in model.manifest["parameters"]}
    zero = next(
        j
        for j, v in enumerate(p)
        if v == 0 and all(isinstance(entries[names[j]][k], (int, float)) for k in ("low", "high"))
    )
    scale, how = reference.reference_scales(sim, sim.plan({}, 1.0, 0.5), 5.0, p, [nonzero, zero])
    assert how == ["nominal", "half range"]
    e = entries[names[zero]]
    assert scale[0] == abs(p[nonzero]) and scale[1] == pytest.approx((e["high"] - e["low"]) / 2)


def test_a_library_is_built_from_its_parts_side_by_side(tmp_path, monkeypatch):
    """Function, Jacobian, forward and reverse derivative compile as separate translation units
    (the Jacobian at PART_OPTIMISATION's level), linked into one library whose derivatives
    equal CasADi's own."""
    import casadi as ca

    import vehicle_eom.runtime.integrate.compiled as compiled

    cache = tmp_path / "cache"
    monkeypatch.setenv("VEHICLE_EOM_CACHE", str(cache))
    commands = []
    run = compiled.run_compilers
    monkeypatch.setattr(compiled, "run_compilers", lambda cmds: commands.extend(cmds) or run(cmds))
    x = ca.SX.sym("x", 2)
    f = ca.Function("g2", [x], [ca.vertcat(ca.sin(x[0]) * x[1], x[0] ** 3)], ["x"], ["y"])
    ext, message = compiled.compile_function(f, "unit_g2")
    assert message.startswith("compiled model"), message
    parts = sorted(p.name.split(".")[-2] for p in cache.glob("unit_g2-*.c"))
    assert parts == ["adj", "fn", "fwd", "jac"]
    opt = {c[c.index("-o") + 1].rsplit("/", 1)[-1]: c[1] for c in commands}
    assert opt == {"fn.o": "-O2", "jac.o": compiled.PART_OPTIMISATION["jac"], "fwd.o": "-O2", "adj.o": "-O2"}
    x0, seed = ca.DM([0.3, -1.2]), ca.DM([0.7, 0.2])
    np.testing.assert_allclose(np.array(ext.jacobian()(x0, 0)), np.array(f.jacobian()(x0, 0)), rtol=1e-15)
    np.testing.assert_allclose(np.array(ext.forward(1)(x0, 0, seed)), np.array(f.forward(1)(x0, 0, seed)), rtol=1e-15)
    np.testing.assert_allclose(np.array(ext.reverse(1)(x0, 0, seed)), np.array(f.reverse(1)(x0, 0, seed)), rtol=1e-15)
