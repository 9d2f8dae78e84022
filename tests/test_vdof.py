"""Variable number of DOF: rolling constraints that engage and release with wheel slip.

Each check has an independent answer: the smooth slip model (same derivation, no
constraints), the smooth model with an ever stiffer tyre, fine-step runs with the modes
prescribed (no event handling), and the energy balance dE_kin/dt = power of the loads.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import with_wheels

from vehicle_eom.runtime.errors import ParameterError, SimulationError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Step
from vehicle_eom.runtime.inputs.scenario import load_scenario
from vehicle_eom.runtime.integrate.events import EventOptions, VariableDofSimulator
from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.model import load_model
from vehicle_eom.runtime.run import prepare

WHEELS = (1, 2, 3, 4)


@pytest.fixture(scope="module")
def vmodel():
    return load_model("a1-mf-vdof")


@pytest.fixture(scope="module")
def launch(vmodel):
    """The low-friction launch with variable DOF, output every 1 ms."""
    sc, _, p, values = prepare("launch_low_mu", model=vmodel)
    sim = VariableDofSimulator(vmodel)
    sol = sim.run(
        inputs=sc.inputs, parameters=p, duration=sc.duration, output_step=0.001, initial_speed=sc.initial_speed
    )
    return sc, sim, p, values, sol


def test_unconstrained_rows_equal_the_smooth_model(vmodel):
    """All wheels slipping: the first 12 rows are the smooth model's, multipliers zero;
    rolling: the multiplier's generalised force is -J^T lambda with J = d(vs)/dq' (an ideal
    constraint, power -lambda vs), i.e. alg = M z - f changes by +J^T lambda."""
    smooth = load_model("a1-mf")
    rng = np.random.default_rng(3)
    p = vmodel.pack_parameters({})
    nq = 12
    for _ in range(10):
        x = smooth.pack_state({"z_c": 0.55, "x_c_dot": 10.0}) + rng.normal(0, 0.02, smooth.nx)
        x[nq + 6 : nq + 10] = 10.0 / 0.3 + rng.normal(0, 1.0, 4)
        u = with_wheels([0.1, 0.08, 0.0, 2.0, 1.0])
        zq = rng.normal(0, 1.0, nq)
        a_s = np.array(smooth.dae(0.0, x, zq, u, p)[1]).ravel()
        lam = rng.normal(0, 500.0, 4)
        a_v = np.array(vmodel.dae(0.0, x, np.r_[zq, lam], np.r_[u, 0, 0, 0, 0], p)[1]).ravel()
        assert np.allclose(a_v[:nq], a_s, rtol=1e-12, atol=1e-9)
        assert np.allclose(a_v[nq:], lam / 1000.0, rtol=1e-12)
        J = np.array(vmodel.contact(0.0, x, np.r_[zq, lam], np.r_[u, 1, 1, 1, 1], p)[3])
        a_0 = np.array(vmodel.dae(0.0, x, np.r_[zq, 0 * lam], np.r_[u, 1, 1, 1, 1], p)[1]).ravel()
        a_l = np.array(vmodel.dae(0.0, x, np.r_[zq, lam], np.r_[u, 1, 1, 1, 1], p)[1]).ravel()
        assert np.allclose(a_l[:nq] - a_0[:nq], J.T @ lam, rtol=1e-9, atol=1e-6)


def test_gentle_acceleration_stays_rolling_and_matches_stiff_smooth_model(vmodel):
    """Paper scenario (mu 0.9): no wheel releases; the smooth model approaches the
    constrained one as its tyre stiffens (B_mf x3, x10), first order in 1/stiffness."""
    sc = load_scenario("paper")
    _, smooth, _, values = prepare(sc, variant="a1-mf")
    errors = {}
    for f in (3.0, 10.0):
        P = values | {"B_mf": values["B_mf"] * f}
        sv = VariableDofSimulator(vmodel).run_scenario(sc, vmodel.pack_parameters(P))
        ss = Simulator(smooth).run_scenario(sc, smooth.pack_parameters(P))
        assert sv.meta["events"] == [] and np.all(sv["n_dof"] == 8)
        errors[f] = {k: np.abs(ss[k] - sv[k]).max() for k in ("v", "y_c", "omega_w3", "psi")}
    e = errors[10.0]
    # stated tolerance of the x10 tyre: speed 0.01 m/s, path 0.03 m, wheel speed 0.1 rad/s
    assert e["v"] < 0.01 and e["y_c"] < 0.03 and e["omega_w3"] < 0.1 and e["psi"] < 1e-3
    for k in ("v", "omega_w3", "psi"):
        assert errors[10.0][k] < 0.5 * errors[3.0][k], k


def _crossing(t, g):
    """First time a sampled signal changes sign (linear interpolation)."""
    k = int(np.flatnonzero(np.sign(g[1:]) != np.sign(g[:-1]))[0])
    return t[k] - g[k] * (t[k + 1] - t[k]) / (g[k + 1] - g[k])


def _fine_run(vmodel, sc, p, values, sol, t_from, modes_before, switched, window=0.03, dt=1e-5):
    """Run with the modes prescribed (no events) from the output before t_from, finely sampled."""
    k = int(np.searchsorted(sol.t, t_from) - 1)
    inputs = dict(sc.inputs)
    for i in WHEELS:
        inputs[f"mode{i}"] = Constant(float(modes_before[i - 1]))
    for i, (t_s, new) in switched.items():
        inputs[f"mode{i}"] = Step(t_s, float(modes_before[i - 1]), float(new))
    return Simulator(vmodel).run(
        inputs=inputs, parameters=p, duration=window, output_step=dt, t0=float(sol.t[k]), x0=sol.x[:, k]
    )


def test_launch_releases_and_engages_at_independently_located_times(vmodel, launch):
    """Hard launch on mu 0.3: the driven (rear) wheels release after the pedal step and
    engage after the lift; every event time agrees with a fine-step run (1e-5 s samples)
    in which the modes are prescribed and no event handling takes part (to 1e-5 s)."""
    sc, sim, p, values, sol = launch
    ev = sol.meta["events"]
    kinds = [(e["wheel"], e["kind"]) for e in ev]
    assert sorted(kinds) == [(3, "engage"), (3, "release"), (4, "engage"), (4, "release")]
    rel = {e["wheel"]: e["t"] for e in ev if e["kind"] == "release"}
    eng = {e["wheel"]: e["t"] for e in ev if e["kind"] == "engage"}
    assert all(0.5 < t < 0.7 for t in rel.values()) and all(1.5 < t < 4.0 for t in eng.values())
    assert all(e["bracket"] <= 1e-6 for e in ev)
    mu = values["mu"]
    first, second = sorted(rel, key=rel.get)

    # release: the friction-circle margin mu N - |F| from the output columns
    def margin(run, w):
        return mu * run[f"N{w}"] - np.hypot(run[f"Fx{w}"], run[f"Fy{w}"])

    fine = _fine_run(vmodel, sc, p, values, sol, rel[first], (1, 1, 1, 1), {})
    assert abs(_crossing(fine.t, margin(fine, first)) - rel[first]) < 1e-5
    fine = _fine_run(vmodel, sc, p, values, sol, rel[first], (1, 1, 1, 1), {first: (rel[first], 0)})
    after = fine.t > rel[first] + 1e-9
    assert abs(_crossing(fine.t[after], margin(fine, second)[after]) - rel[second]) < 1e-5
    # engagement: the sliding velocity's zero crossing with both rear wheels slipping
    first, second = sorted(eng, key=eng.get)
    fine = _fine_run(vmodel, sc, p, values, sol, eng[first], (1, 1, 0, 0), {})
    assert abs(_crossing(fine.t, fine[f"vs{first}"]) - eng[first]) < 1e-5
    fine = _fine_run(vmodel, sc, p, values, sol, eng[first], (1, 1, 0, 0), {first: (eng[first], 1)})
    after = fine.t > eng[first] + 1e-9
    assert abs(_crossing(fine.t[after], fine[f"vs{second}"][after]) - eng[second]) < 1e-5
    # modes and number of DOF in the output
    assert {8.0, 10.0} <= set(np.unique(sol["n_dof"])) <= {8.0, 9.0, 10.0}
    assert np.all(sol["n_dof"] == 12 - sum(sol[f"mode{i}"] for i in WHEELS))
    assert np.all(sol["mode1"] == 1) and np.all(sol["mode2"] == 1)


def test_power_balance_across_switches(vmodel, launch):
    """E_kin(t) - E_kin(0) equals the integrated power of the loads through all four
    switches (no energy created by switching), and the constraint forces do no work."""
    sc, sim, p, values, sol = launch
    n = len(sol.t)
    E, P = np.empty(n), np.empty(n)
    for k in range(n):
        u = with_wheels(
            [
                sol["delta_sw"][k],
                sol["phi_p"][k],
                0.0,
                sol["gear"][k],
                sol["clutch"][k],
                *(sol[f"mode{i}"][k] for i in WHEELS),
            ]
        )
        z = sim.consistent_z(sol.t[k], sol.x[:, k], u, p)
        e = np.array(vmodel.energy(sol.t[k], sol.x[:, k], z, u, p)).ravel()
        E[k], P[k] = e[0], e[3]
    work = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(sol.t))])
    scale = np.sum(np.abs(P[1:]) * np.diff(sol.t))
    assert scale > 1e3  # the launch does work
    assert np.max(np.abs((E - E[0]) - work)) < 1e-3 * scale
    for i in WHEELS:  # an ideal constraint: -lambda vs = 0 while rolling
        assert np.max(np.abs(sol[f"mode{i}"] * sol[f"Fx{i}"] * sol[f"vs{i}"])) < 1e-3


def test_engagement_projection_never_adds_energy(vmodel, launch):
    """At an engagement the velocities are projected onto the constraints with a plastic
    impulse: vs becomes zero and the kinetic energy does not grow."""
    sc, sim, p, values, sol = launch
    k = int(np.searchsorted(sol.t, 2.0))
    x = sol.x[:, k]
    u = with_wheels([0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    assert abs(sol["vs3"][k]) > 0.1
    y = sim.project(sol.t[k], x, u, p, np.array([1, 1, 1, 1]))
    vs_after = np.array(vmodel.contact(sol.t[k], y, np.zeros(vmodel.nz), u, p)[0]).ravel()
    assert np.max(np.abs(vs_after)) < 1e-10
    e0 = float(vmodel.energy(sol.t[k], x, np.zeros(vmodel.nz), u, p)[0])
    e1 = float(vmodel.energy(sol.t[k], y, np.zeros(vmodel.nz), u, p)[0])
    assert e1 < e0
    assert np.allclose(y[:12], x[:12])  # positions unchanged


def test_too_many_switches_returns_partial_solution(vmodel):
    sc, _, p, _ = prepare("launch_low_mu", model=vmodel)
    sim = VariableDofSimulator(vmodel, events=EventOptions(max_events=1))
    with pytest.raises(SimulationError) as err:
        sim.run_scenario(sc, p)
    partial = err.value.solution
    assert "mode switches" in str(err.value) and 0.5 < partial.t[-1] < sc.duration
    assert len(partial.meta["events"]) == 2


def test_bad_event_options_and_inputs(vmodel):
    with pytest.raises(ParameterError, match="engage_margin"):
        EventOptions(engage_margin=1.5)
    with pytest.raises(ParameterError, match="event_step"):
        EventOptions(event_step=0.0)
    sim = VariableDofSimulator(vmodel)
    with pytest.raises(ParameterError, match="switched by the event handling"):
        sim.run(inputs={"mode1": Constant(0.0)}, parameters=vmodel.pack_parameters({}), duration=0.1)
    with pytest.raises(Exception, match="-vdof"):
        VariableDofSimulator(load_model("a1-mf"))


@pytest.mark.slow
def test_cli_simulate_and_compare_variable_dof(tmp_path, capsys):
    from vehicle_eom.runtime.app.cli import main

    assert main(["simulate", "--scenario", "launch_low_mu", "--dof", "variable", "--out", str(tmp_path / "s")]) == 0
    text = capsys.readouterr().out
    assert "wheel 3 release" in text and "wheel 4 engage" in text
    head = (tmp_path / "s" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert {"mode1", "mode4", "n_dof", "vs3"} <= set(head)
    assert (tmp_path / "s" / "modes.png").stat().st_size > 10_000
    assert main(["compare", "--dof", "variable", "--out", str(tmp_path / "c")]) == 0
    text = capsys.readouterr().out
    assert "variable DOF" in text and "FAIL" not in text and (tmp_path / "c" / "modes.png").exists()


def test_sweep_with_variable_dof_and_differentiating_commands_refuse(tmp_path, capsys):
    """A sweep runs the event handling in its workers; fit and sensitivity, which
    differentiate the run, refuse a variable-DOF variant with a clear error."""
    import xarray as xr

    from vehicle_eom.runtime.app.cli import main

    ranges = tmp_path / "ranges.toml"
    ranges.write_text("[ranges]\nmu = [0.25, 0.35]\n")
    args = ["sweep", "--design", "random", "--n", "3", "--ranges", str(ranges), "--scenario", "launch_low_mu"]
    assert main([*args, "--dof", "variable", "--workers", "1", "--out", str(tmp_path / "sw")]) == 0
    with xr.open_dataset(tmp_path / "sw" / "sweep.nc", engine="scipy") as ds:
        assert not bool(ds["failed"].any())
        v_final = ds["v_final"].values
    smooth = tmp_path / "smooth"
    assert main([*args, "--workers", "1", "--out", str(smooth)]) == 0
    with xr.open_dataset(smooth / "sweep.nc", engine="scipy") as ds:
        assert not np.allclose(ds["v_final"].values, v_final)  # another model: other results
    capsys.readouterr()
    rc = main(["sensitivity", "--scenario", "paper", "--dof", "variable", "--out", str(tmp_path / "s")])
    assert rc == 2 and "not differentiable" in capsys.readouterr().err


def test_output_times_are_the_requested_grid(vmodel):
    """Check points between output times never leak into the solution (any output step)."""
    from vehicle_eom.runtime.integrate.plan import output_grid

    sc, _, p, _ = prepare("launch_low_mu", model=vmodel)
    for dt in (0.03, 0.1):
        sol = VariableDofSimulator(vmodel).run(
            inputs=sc.inputs, parameters=p, duration=1.0, output_step=dt, initial_speed=sc.initial_speed
        )
        assert np.array_equal(sol.t, output_grid(0.0, 1.0, dt))
