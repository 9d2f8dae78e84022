"""Parameter identification: exact sensitivities, recovery with honest intervals, bad data."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.errors import DataError, ParameterError
from vehicle_eom.runtime.inputs.data import read_measurement
from vehicle_eom.runtime.inputs.params import read_parameter_file
from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
from vehicle_eom.runtime.run import prepare
from vehicle_eom.runtime.studies.fit import (
    finite_difference_check,
    fit,
    parse_bounds,
    synthetic_experiment,
    trajectory_function,
    write_measurement_csv,
)
from vehicle_eom.runtime.studies.mapfit import fit_map, synthetic_table


@pytest.fixture(scope="module")
def paper2():
    sc, model, p, values = prepare("paper", approach="2")
    return sc, model, p, values


@pytest.mark.slow
def test_sensitivities_match_finite_differences(paper2):
    sc, model, p, _ = paper2
    sim = Simulator(model, SolverOptions(rtol=1e-9, atol=1e-10))
    exp = synthetic_experiment(sim, sc.inputs, p, 10.0, 0.5, {"v": 0.0, "n_d": 0.0}, np.random.default_rng(0))
    free = ["alpha", "q1", "m"]
    traj = trajectory_function(sim, exp, p, free)
    tight = trajectory_function(Simulator(model, SolverOptions(rtol=1e-12, atol=1e-13)), exp, p, free)
    theta = np.array([p[model.parameter_names.index(n)] for n in free])
    J, fd = finite_difference_check(traj, theta, step=1e-4, reference=tight)
    assert np.abs(J).max() > 0
    for k in range(len(free)):
        col = np.abs(J[:, k]).max()
        assert np.abs(J[:, k] - fd[:, k]).max() <= 1e-6 * col, free[k]


def test_trajectory_at_irregular_times_equals_a_plain_run(paper2):
    """The differentiable graph (trim, IDAS segments, outputs) against Simulator.run."""
    from vehicle_eom.runtime.inputs.data import Measurement
    from vehicle_eom.runtime.studies.fit import Experiment, _measured_columns

    sc, model, p, _ = paper2
    t = np.array([0.3, 0.8, 1.7, 2.0, 5.55, 10.0])  # 0.8: an input breakpoint
    exp = Experiment(Measurement(None, t, {"v": 0 * t, "N1": 0 * t}, {"v": 1.0, "N1": 1.0}), sc.inputs, 5.0)
    y = np.array(trajectory_function(Simulator(model), exp, p, ["m"])(p[model.parameter_names.index("m")]))
    sim = Simulator(model)
    for k, name in enumerate(["v", "N1"]):
        ref = [sim.run(inputs=sc.inputs, parameters=p, duration=tk, output_step=tk)[name][-1] for tk in t]
        np.testing.assert_allclose(y.ravel()[k * len(t) : (k + 1) * len(t)], ref, rtol=1e-5, err_msg=name)
    assert _measured_columns(np.array([0.0, 0.1, 0.2]), np.array([0.1, 0.2])) == slice(1, 3)
    assert _measured_columns(np.array([0.0, 0.1, 0.2]), np.array([0.2, 0.2])) == [2, 2]


@pytest.mark.slow
def test_fit_recovers_parameters_with_honest_intervals(paper2):
    """Synthetic runs with known parameters and seeded noise: coverage over 8 seeds."""
    sc, model, p_true, _ = paper2
    sim = Simulator(model)
    free = ["alpha", "q1"]
    idx = [model.parameter_names.index(n) for n in free]
    start = p_true.copy()
    start[idx] = p_true[idx] * np.array([0.6, 0.7])
    inside = np.zeros(len(free))
    estimates, errors = [], []
    for seed in range(8):
        exp = synthetic_experiment(
            sim, sc.inputs, p_true, 10.0, 0.25, {"v": 0.05, "n_d": 10.0}, np.random.default_rng(seed)
        )
        r = fit([sim], [exp], start, free, progress=lambda s: None)
        assert r.converged
        for k, n in enumerate(free):
            lo, hi = r.interval95[n]
            inside[k] += lo <= p_true[idx[k]] <= hi
        estimates.append([r.estimate[n] for n in free])
        errors.append([r.std_error[n] for n in free])
    # 95 % intervals: at least 6 of 8 must hold the truth (probability of fewer is below 1 %)
    assert np.all(inside >= 6), inside
    spread = np.std(estimates, axis=0, ddof=1)
    mean_se = np.mean(errors, axis=0)
    assert np.all(spread < 2.5 * mean_se) and np.all(spread > mean_se / 2.5), (spread, mean_se)


def test_unidentifiable_product_is_reported():
    """With b5 = b6 = 0, the rack ratio i_r and b3 enter only as the product b3 * i_r."""
    sc, model, _, values = prepare("paper", approach="1")
    p = model.pack_parameters(values | {"b5": 0.0, "b6": 0.0})
    sim = Simulator(model)
    exp = synthetic_experiment(sim, sc.inputs, p, 10.0, 0.5, {"v": 0.05}, np.random.default_rng(3))
    r = fit([sim], [exp], p, ["i_r", "b3"], progress=lambda s: None)
    assert any("i_r" in w and "b3" in w for w in r.warnings), r.warnings


def test_static_map_fit_recovers_coefficients(model):
    values = model.defaults()
    rng = np.random.default_rng(11)
    for which, noise in (("eq15", 0.5), ("eq16", 2e-7), ("eq14", 0.5)):
        cols = synthetic_table(values, which, rng, n=120, noise=noise)
        f = fit_map(cols, which)
        assert f.r2 > 0.99
        hits = sum(f.interval95[k][0] <= values[k] <= f.interval95[k][1] for k in f.estimate)
        assert hits >= len(f.estimate) - 1, (which, f.estimate)
        assert f.sigma == pytest.approx(noise, rel=0.25)


def _write(tmp_path, text, name="m.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text, pattern",
    [
        ("t,v\n0.1,5\n0.2,nan\n", "column 'v', row 3"),
        ("t,v\n0.1,5\n0.1,5.1\n", "column 't', row 3: times must be strictly increasing"),
        ("v\n5\n", "missing column"),
        ("t,speed\n0.1,5\n", "'speed'.*not in the output vocabulary"),
        ("t,v\n0.1,5\n20.0,6\n", "row 3: time 20.0 s is beyond the scenario's duration"),
        ("t,v\n0.1,5\n0.2,fast\n", "column 'v', row 3: 'fast' is not a number"),
    ],
)
def test_bad_measurement_files(tmp_path, model, text, pattern):
    with pytest.raises(DataError, match=pattern):
        read_measurement(_write(tmp_path, text), model.output_names, duration=10.0)


def test_bounds_parsing():
    assert parse_bounds("alpha=0.1:10,q1=0:", ["alpha", "q1"]) == {"alpha": (0.1, 10.0), "q1": (0.0, np.inf)}
    with pytest.raises(ParameterError, match="not a free parameter"):
        parse_bounds("m=1:2", ["alpha"])


@pytest.mark.slow
def test_cli_fit_writes_report_and_flags_non_convergence(tmp_path, paper2):
    sc, model, p, _ = paper2
    sim = Simulator(model)
    exp = synthetic_experiment(sim, sc.inputs, p, 10.0, 0.5, {"v": 0.05, "n_d": 10.0}, np.random.default_rng(5))
    data = tmp_path / "run.csv"
    write_measurement_csv(data, exp)
    out = tmp_path / "fit"
    fit_args = ["fit", "--data", str(data), "--scenario", "paper", "--approach", "2", "--free", "alpha,q1"]
    assert main([*fit_args, "--sigma", "v=0.05,n_d=10", "--out", str(out)]) == 0
    for name in ("fitted.toml", "report.md", "report.json", "fit_experiment0.png"):
        assert (out / name).exists()
    # the estimates alone: no Magic Formula 6.1 coefficient of the mf61 variants, no default
    written = set(read_parameter_file(out / "fitted.toml", model.manifest))
    assert written == {"alpha", "q1"}
    assert not any(n.startswith(("front.", "rear.")) for n in written)
    # the fitted file is a parameter file simulate accepts
    sim_args = ["simulate", "--scenario", "paper", "--approach", "2", "--params", str(out / "fitted.toml")]
    assert main([*sim_args, "--out", str(tmp_path / "sim"), "--no-plots"]) == 0
    code = main([*fit_args, "--max-iterations", "1", "--out", str(tmp_path / "fit1")])
    assert code == 4 and "NOT converged" in (tmp_path / "fit1" / "report.md").read_text()


def test_cli_fit_map(tmp_path, model):
    rng = np.random.default_rng(2)
    files = []
    for which in ("eq15", "eq16", "eq14"):
        cols = synthetic_table(
            model.defaults(), which, rng, n=50, noise={"eq15": 0.5, "eq16": 2e-7, "eq14": 0.5}[which]
        )
        path = tmp_path / f"{which}.csv"
        names = list(cols)
        path.write_text(
            ",".join(names) + "\n" + "\n".join(",".join(f"{cols[n][k]:.12g}" for n in names) for k in range(50)) + "\n"
        )
        files += ["--data", str(path)]
    assert main(["fit-map", *files, "--out", str(tmp_path / "maps")]) == 0
    assert (tmp_path / "maps" / "map_family.png").exists()
    assert "R²" in (tmp_path / "maps" / "report.md").read_text()


def test_fit_takes_a_dataframe_a_dict_of_arrays_or_a_csv_alike(tmp_path, paper2):
    """ve.fit(df, ...): one run per table in memory (never its column names read as files)."""
    import pandas as pd

    import vehicle_eom as ve

    sc, model, p, _ = paper2
    exp = synthetic_experiment(Simulator(model), sc.inputs, p, 10.0, 0.5, {"v": 0.02}, np.random.default_rng(3))
    csv = tmp_path / "run.csv"
    write_measurement_csv(csv, exp)
    columns = {"t": exp.measurement.t, "v": exp.measurement.signals["v"]}
    kw = dict(free=["alpha"], approach="2", sigma={"v": 0.02}, progress=lambda *a, **k: None)
    from_csv = ve.fit(csv, "paper", **kw).estimate["alpha"]
    for data in (pd.DataFrame(columns), columns, [pd.DataFrame(columns)]):
        assert ve.fit(data, "paper", **kw).estimate["alpha"] == pytest.approx(from_csv, rel=1e-9), type(data)
    with pytest.raises(DataError, match="missing column"):
        ve.fit(pd.DataFrame({"v": columns["v"]}), "paper", **kw)
    with pytest.raises(DataError, match="not in the output vocabulary"):
        ve.fit(pd.DataFrame({**columns, "speed": columns["v"]}), "paper", **kw)
