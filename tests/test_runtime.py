"""Runtime behaviour: paper headline numbers, compiled mode, breakpoints, errors, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.errors import ParameterError, ScenarioError, SimulationError
from vehicle_eom.runtime.inputs.maneuvers import Constant, SineWithDwell, Staircase, Step, Table
from vehicle_eom.runtime.inputs.params import read_parameter_file, resolve_parameters
from vehicle_eom.runtime.inputs.scenario import load_scenario
from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
from vehicle_eom.runtime.run import simulate_scenario
from vehicle_eom.runtime.studies.experiment import paper_checks, run_comparison

VOCABULARY = (
    "t x_c y_c z_c psi theta phi v vx_b vy_b ax_b ay_b yaw_rate beta delta omega_w1 omega_w2 omega_w3 omega_w4 "
    "N1 N2 N3 N4 Fx1 Fx2 Fx3 Fx4 Fy1 Fy2 Fy3 Fy4 kappa1 kappa2 kappa3 kappa4 alpha1 alpha2 alpha3 alpha4 "
    "omega_d n_d M_e M_c q_c h phi_p delta_sw gear clutch omega_cl P_cl M_brake1 M_brake2 M_brake3 M_brake4"
).split()


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    return out, run_comparison(out)


def test_paper_headline_numbers(comparison):
    out, (sols, summaries, checks) = comparison
    assert all(ok for _, ok in checks), checks
    assert abs(summaries["1"]["v_final"] - 13.0) <= 0.5 and abs(summaries["2"]["v_final"] - 15.0) <= 0.5
    assert summaries["2"]["lateral_displacement"] > summaries["1"]["lateral_displacement"]
    for name in ("approach1.csv", "approach2.csv", "fig3.png", "fig4.png", "summary.json"):
        assert (out / name).stat().st_size > 0
    header = (out / "approach1.csv").read_text().splitlines()[0].split(",")
    assert header == VOCABULARY
    # Approach 2's fuel delivery follows eq 18 exactly
    sc = load_scenario("paper")
    P = sc.parameters
    t = sols["2"].t
    np.testing.assert_allclose(sols["2"]["q_c"], P["q0"] + P["q1"] * (1 - np.exp(-P["alpha"] * t)), rtol=1e-12)


def test_paper_checks_can_fail():
    good = {
        "status": 0,
        "v_initial": 5.0,
        "v_final": 13.0,
        "lateral_displacement": 40.0,
        "peak_abs_sideslip": 0.02,
        "min_normal_load": 2000.0,
    }
    bad = dict(good, v_final=14.0, lateral_displacement=30.0)
    assert all(ok for _, ok in paper_checks({"1": good, "2": dict(good, v_final=15.0, lateral_displacement=50)}))
    assert not all(ok for _, ok in paper_checks({"1": good, "2": bad}))


def test_trimmed_start_has_no_bounce(model, sim):
    p = model.pack_parameters({})
    sol = sim.run(inputs={"phi_p": Constant(0.05)}, parameters=p, duration=2.0, output_step=0.02, initial_speed=10.0)
    # the same start without the trim: design ride height, level, wheels at v0 / r_w
    x0 = sol.x[:, 0].copy()
    P = dict(zip(model.parameter_names, p))
    x0[model.state_names.index("z_c")] = P["h"]
    x0[model.state_names.index("theta")] = 0.0
    for i in (1, 2, 3, 4):
        x0[model.state_names.index(f"gamma{i}_dot")] = 10.0 / P["r_w"]
    raw = sim.run(inputs={"phi_p": Constant(0.05)}, parameters=p, duration=2.0, output_step=0.02, x0=x0)
    bounce = np.abs(sol.state("z_c_dot")).max()
    assert bounce < 1e-3  # m/s: the ride height only creeps as the load changes
    assert np.abs(raw.state("z_c_dot")).max() > 5 * bounce
    assert np.ptp(sol["phi"]) < 2e-4  # rad; the crank torque reaction rolls the body slightly


@pytest.mark.slow
def test_compiled_equals_interpreted(model, tmp_path, monkeypatch):
    monkeypatch.setenv("VEHICLE_EOM_CACHE", str(tmp_path))
    sc = load_scenario("paper")
    # the residual functions and the Jacobians IDAS gets are the same SX expressions,
    # compiled or interpreted, so the runs agree to round-off (measured: bit for bit); at
    # the default and at tight tolerances, states and every output to 1e-9
    for tol in (1e-6, 1e-10):
        a = simulate_scenario(sc, options=SolverOptions(rtol=tol, atol=tol), compiled=False)
        b = simulate_scenario(sc, options=SolverOptions(rtol=tol, atol=tol))  # compiled by default
        assert not a.meta["compiled"] and b.meta["compiled"]
        assert b.meta["compile_message"].startswith("compiled model")
        state_scale = np.maximum(1.0, np.abs(a.x).max(axis=1))[:, None]
        assert np.max(np.abs(a.x - b.x) / state_scale) <= 1e-9
        for name in VOCABULARY:
            scale = max(1.0, np.abs(a[name]).max())
            assert np.abs(a[name] - b[name]).max() <= 1e-9 * scale, (tol, name)


def test_compiled_residual_is_bitwise_identical(model):
    a, b = Simulator(model), Simulator(model, SolverOptions(compiled=True))
    fa, fb = a.functions.dae(), b.functions.dae()
    rng = np.random.default_rng(0)
    p = model.pack_parameters({})
    for _ in range(50):
        x = rng.uniform(-1, 1, model.nx)
        x[2], x[12] = 0.5, rng.uniform(3, 20)
        args = (
            0.1,
            x,
            rng.uniform(-1, 1, 12),
            p,
            np.concatenate([[0.3], rng.uniform(0, 1, 5 * len(model.input_names))]),
        )
        for ra, rb in zip(fa(*args)[:2], fb(*args)[:2]):
            assert np.array_equal(np.array(ra), np.array(rb))


def test_compiled_falls_back_without_compiler(model, monkeypatch):
    import vehicle_eom.runtime.integrate.compiled as compiled

    monkeypatch.setattr(compiled, "find_compiler", lambda: None)
    sim = Simulator(model, SolverOptions(compiled=True))
    sim.functions.dae()
    assert "no C compiler found" in sim.compile_message


def test_breakpoints_land_exactly(model):
    """A pedal step off the output grid: the run equals two runs joined at the step."""
    sim = Simulator(model, SolverOptions(rtol=1e-9, atol=1e-10))
    p = model.pack_parameters({})
    t_step = 1.234
    full = sim.run(
        inputs={"phi_p": Step(t_step, 0.05, 0.09)}, parameters=p, duration=2.0, output_step=0.1, initial_speed=8.0
    )
    assert t_step in full.meta["breakpoints"]
    first = sim.run(
        inputs={"phi_p": Constant(0.05)}, parameters=p, duration=t_step, output_step=t_step, initial_speed=8.0
    )
    second = sim.run(
        inputs={"phi_p": Constant(0.09)},
        parameters=p,
        duration=2.0 - t_step,
        output_step=0.1,
        t0=t_step,
        x0=first.x[:, -1],
    )
    np.testing.assert_allclose(full.x[:, -1], second.x[:, -1], rtol=1e-6, atol=1e-7)
    # the output at a step time shows the value after the step
    stair = sim.run(
        inputs={"phi_p": Staircase(0.0, 1.0, 0.05, 0.09, 4)},
        parameters=p,
        duration=1.0,
        output_step=0.05,
        initial_speed=8.0,
    )
    np.testing.assert_allclose(stair["phi_p"][stair.t.searchsorted(0.5 - 1e-9)], 0.05 + 3 * 0.01)
    assert set(np.round([0.25, 0.5, 0.75], 9)) <= set(np.round(stair.meta["breakpoints"], 9))


def test_forced_failure_returns_partial_solution(model):
    sim = Simulator(model)
    p = model.pack_parameters({})
    real = sim.integrate

    def failing(grid, x0, z0, p, U, **kw):
        if np.asarray(U)[0, 0] + grid[-1] > 1.45:  # any segment reaching past t = 1.45 s (u[0]: its start)
            raise RuntimeError("IDAS_CONV_FAIL (forced by the test)")
        return real(grid, x0, z0, p, U, **kw)

    sim.integrate = failing
    with pytest.raises(SimulationError) as info:
        sim.run(inputs={"phi_p": Constant(0.05)}, parameters=p, duration=3.0, output_step=0.1, initial_speed=8.0)
    err = info.value
    assert err.t_fail == pytest.approx(1.4)
    assert err.solution.t[-1] == pytest.approx(1.4) and len(err.solution.t) == 15
    assert err.solution.status == -1 and "t = 1.4" in str(err)
    assert set(err.state) >= {"x_c", "x_c_dot"} and math.isfinite(err.state["x_c"])
    sol = sim.run(
        inputs={"phi_p": Constant(0.05)}, parameters=p, duration=3.0, output_step=0.1, initial_speed=8.0, throw=False
    )
    assert sol.status == -1 and sol.t[-1] == pytest.approx(1.4)


def test_cli_writes_partial_results_and_fails(tmp_path):
    code = main(["simulate", "--scenario", "paper", "--out", str(tmp_path), "--max-steps", "3", "--no-plots"])
    assert code == 3
    rows = (tmp_path / "timeseries.csv").read_text().splitlines()
    assert rows[0].split(",") == VOCABULARY and len(rows) >= 2
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == -1


def test_cli_simulate_and_params(tmp_path, capsys):
    assert main(["simulate", "--scenario", "paper", "--approach", "2", "--tyre", "tanh", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "overview.png").exists() and (tmp_path / "timeseries.csv").exists()
    capsys.readouterr()
    assert main(["params", "--format", "json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert {"name", "value", "unit", "description", "source"} <= set(listed[0])
    assert main(["params", "--format", "toml"]) == 0
    text = capsys.readouterr().out
    (tmp_path / "p.toml").write_text(text)
    from vehicle_eom.runtime.model import read_manifest

    values = read_parameter_file(tmp_path / "p.toml", read_manifest())
    assert values["m"] == 1400.0 and len(values) > 60


@pytest.mark.parametrize(
    "content, pattern",
    [
        ("[parameters]\nalpah = 1.2\n", "unknown parameter 'alpah'.*did you mean 'alpha'"),
        ("m = nan\n", "'m'.*finite"),
        ("m = -5.0\n", "'m' .*outside its allowed range"),
        ("mu = 0.0\n", "'mu' .*outside"),
        ("k_dl = -1\n", "'k_dl'"),
        ("m = 'heavy'\n", "'m'.*must be a number"),
        ("m = = 3\n", "not valid TOML"),
    ],
)
def test_bad_parameter_files(tmp_path, content, pattern):
    from vehicle_eom.runtime.model import read_manifest

    path = tmp_path / "bad.toml"
    path.write_text(content)
    with pytest.raises(ParameterError, match=pattern):
        resolve_parameters(read_manifest(), [path])


@pytest.mark.parametrize(
    "content, pattern",
    [
        ("[scenario]\nduraton = 5\n", "duraton.*did you mean 'duration'"),
        ("[scenario]\nname='x'\n", "needs duration"),
        ("[scenario]\nduration = -1\n", "duration must be a positive"),
        ("[scenario]\nduration = 1\n[inputs]\nsteer = 0.1\n", "unknown input 'steer'"),
        ("[scenario]\nduration = 1\n[inputs.phi_p]\nkind = 'zigzag'\n", "unknown maneuver kind 'zigzag'"),
        (
            "[scenario]\nduration = 1\n[inputs.phi_p]\nkind = 'ramp'\nt_start = 2\nt_end = 1\n"
            "start_value=0\nend_value=1\n",
            "t_end",
        ),
        (
            "[scenario]\nduration = 1\n[inputs.phi_p]\nkind = 'step'\nt_step = 1\nbefore = 0\nafter = nan\n",
            "'after' must be finite",
        ),
        ("[scenario]\nduration = 1\n[inputs.phi_p]\nkind = 'step'\nt_step = 1\nbefor = 0\nafter = 1\n", "bad fields"),
    ],
)
def test_bad_scenario_files(tmp_path, content, pattern):
    path = tmp_path / "bad.toml"
    path.write_text(content)
    with pytest.raises(ScenarioError, match=pattern):
        load_scenario(path)


def test_unknown_builtin_scenario_suggests():
    with pytest.raises(ScenarioError, match="did you mean 'paper'"):
        load_scenario("papr")


def test_table_from_csv_and_maneuver_values(tmp_path):
    csv = tmp_path / "steer.csv"
    csv.write_text("t,delta_sw\n0,0\n1,0.5\n2,0.5\n3,-0.5\n")
    tab = Table.from_csv(csv, "delta_sw")
    np.testing.assert_allclose(tab([0.5, 1.5, 2.5, 5.0]), [0.25, 0.5, 0.0, -0.5])
    assert tab.breakpoints() == [1.0, 2.0, 3.0]
    bad = tmp_path / "bad.csv"
    bad.write_text("t,delta_sw\n0,0\n1,x\n")
    with pytest.raises(ScenarioError, match="row 3"):
        Table.from_csv(bad, "delta_sw")
    with pytest.raises(ScenarioError, match="no column 'steer'"):
        Table.from_csv(csv, "steer")
    swd = SineWithDwell(amplitude=1.0, frequency=0.5, t_start=1.0, dwell=0.5)
    np.testing.assert_allclose(
        swd([0.5, 1.5, 2.5, 3.0, 3.25, 3.5, 4.0, 5.0]),
        [0, 1, -1, -1, -1 / np.sqrt(2) * 0 - np.cos(np.pi / 4), 0, 0, 0],
        atol=1e-12,
    )


def test_solver_options_validated():
    with pytest.raises(ParameterError, match="rtol"):
        SolverOptions(rtol=-1)
    with pytest.raises(ParameterError, match="linear_solver must be one of csparse, qr, lapacklu"):
        SolverOptions(linear_solver="umfpack")


def test_linear_solvers_agree():
    """IDAS's Newton iteration with sparse LU, sparse QR and dense LU: the same run."""
    sc = load_scenario("paper")
    solvers = ("csparse", "qr", "lapacklu")
    runs = [simulate_scenario(sc, options=SolverOptions(rtol=1e-9, atol=1e-9, linear_solver=ls),
                              compiled=False) for ls in solvers]  # fmt: skip
    for other in runs[1:]:
        for col in ("v", "y_c", "omega_w3", "N1"):
            scale = np.abs(runs[0][col]).max()
            assert np.abs(other[col] - runs[0][col]).max() <= 1e-10 * scale, col  # measured <= 5e-13


def test_bench_prints_a_table(monkeypatch, capsys):
    import vehicle_eom.runtime.app.bench as bench

    fake = {
        "machine": "m",
        "repeat": 1,
        "seconds": {"x": 0.01},
        "extra": {"approach1_ratio_a": 3.0},
        "targets": {"x [s]": ("<=", 0.02)},
    }
    for name in ("bench_derive", "bench_simulate", "bench_fit", "bench_sweep"):
        monkeypatch.setattr(bench, name, lambda repeat, fake=fake: fake)
    for what in ("derive", "simulate", "fit", "sweep"):
        assert bench.run_bench(what) == 0
    out = capsys.readouterr().out
    assert "target: x [s] <= 0.02" in out and "10.00 ms" in out
