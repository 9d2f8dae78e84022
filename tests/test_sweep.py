"""Global sweeps: identical results on every executor, resumable, correct indices."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_eom.runtime.errors import ParameterError, ScenarioError
from vehicle_eom.runtime.studies.sweep import Task, analyze, make_design, read_ranges, run_sweep

RANGES = {"alpha": (0.5, 2.0), "mu": (0.6, 1.0)}


def _task(**kw):
    base = dict(
        scenario="paper",
        approach="2",
        tyre=None,
        param_files=(),
        model_dir=None,
        names=tuple(RANGES),
        compiled=False,
        output_step=0.5,
    )
    return Task(**(base | kw))


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    design = make_design("lhs", RANGES, 12, seed=3)
    out = tmp_path_factory.mktemp("serial")
    return design, run_sweep(design, _task(), out, batch_size=4, progress=False)


def test_serial_sweep_dataset(serial):
    design, ds = serial
    assert ds.sizes["sample"] == 12 and ds["v"].shape[0] == 12
    assert not bool(ds["failed"].any())
    # faster fuel transients give higher final speeds
    order = np.argsort(design.samples[:, 0])
    assert ds["v_final"].values[order][-1] > ds["v_final"].values[order][0]


@pytest.mark.slow
def test_pool_and_dask_give_identical_results(serial, tmp_path):
    from distributed import Client, LocalCluster

    design, ds = serial
    pool = run_sweep(design, _task(), tmp_path / "pool", workers=2, batch_size=4, progress=False)
    np.testing.assert_array_equal(pool["v"].values, ds["v"].values)
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        dk = run_sweep(design, _task(), tmp_path / "dask", scheduler=client, batch_size=4, progress=False)
    np.testing.assert_array_equal(dk["v"].values, ds["v"].values)
    np.testing.assert_array_equal(dk["v_final"].values, ds["v_final"].values)


def test_interrupted_sweep_resumes(serial, tmp_path):
    design, ds = serial
    assert run_sweep(design, _task(), tmp_path, batch_size=4, progress=False, stop_after=1) is None
    assert len(list((tmp_path / "runs").glob("batch_*.npz"))) == 1
    resumed = run_sweep(design, _task(), tmp_path, batch_size=4, progress=False)
    np.testing.assert_array_equal(resumed["v"].values, ds["v"].values)
    assert (tmp_path / "sweep.nc").exists()


def test_failed_samples_are_recorded(tmp_path):
    design = make_design("grid", {"mu": (-0.5, 0.9)}, 2)  # mu = -0.5 is not a valid value
    ds = run_sweep(design, _task(names=("mu",)), tmp_path, batch_size=2, progress=False)
    assert ds["failed"].values.tolist() == [True, False]
    assert "mu" in str(ds["error"].values[0])


def test_sobol_indices_of_ishigami():
    a, b = 7.0, 0.1
    design = make_design("sobol", {"x1": (-np.pi, np.pi), "x2": (-np.pi, np.pi), "x3": (-np.pi, np.pi)}, 4096, seed=1)
    x = design.samples
    y = np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])
    r = analyze(design, y, seed=1)
    # analytic indices of the Ishigami function
    var = a**2 / 8 + b * np.pi**4 / 5 + b**2 * np.pi**8 / 18 + 0.5
    s1 = np.array([0.5 * (1 + b * np.pi**4 / 5) ** 2, a**2 / 8, 0.0]) / var
    st = (
        np.array([0.5 * (1 + b * np.pi**4 / 5) ** 2 + 8 * b**2 * np.pi**8 / 225, a**2 / 8, 8 * b**2 * np.pi**8 / 225])
        / var
    )
    np.testing.assert_allclose(r["S1"], s1, atol=0.03)
    np.testing.assert_allclose(r["ST"], st, atol=0.03)


def test_morris_ranks_the_dominant_input():
    design = make_design("morris", {"x1": (0, 1), "x2": (0, 1), "x3": (0, 1)}, 40, seed=2)
    x = design.samples
    r = analyze(design, 10 * x[:, 0] + x[:, 1] + 0.01 * x[:, 2] ** 2, seed=2)
    assert np.argsort(r["mu_star"]).tolist() == [2, 1, 0]
    np.testing.assert_allclose(r["mu_star"][0], 10.0, rtol=1e-6)


def test_ranges_and_design_errors(tmp_path, model):
    bad = tmp_path / "r.toml"
    bad.write_text("[ranges]\nalpah = [0.5, 2.0]\n")
    with pytest.raises(ParameterError, match="did you mean 'alpha'"):
        read_ranges(bad, model.manifest)
    bad.write_text("[ranges]\nalpha = [2.0, 0.5]\n")
    with pytest.raises(ScenarioError, match="low < high"):
        read_ranges(bad, model.manifest)
    with pytest.raises(ScenarioError, match="power of two"):
        make_design("sobol", RANGES, 100)


def _central_differences(sim, sc, p, name, h_rel=1e-4, output="v", h=None):
    """d output / d p_name at the 0.5 s outputs of the paper scenario, by central differences."""
    k = sim.model.parameter_names.index(name)
    h = h_rel * abs(p[k]) if h is None else h
    ys = []
    for sign in (1, -1):
        q = p.copy()
        q[k] += sign * h
        sol = sim.run(
            inputs=sc.inputs, parameters=q, duration=sc.duration, output_step=0.5, initial_speed=sc.initial_speed
        )
        ys.append(sol[output][1:])
    return (ys[0] - ys[1]) / (2 * h)


@pytest.mark.slow
def test_local_sensitivities_match_finite_differences():
    from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
    from vehicle_eom.runtime.run import prepare
    from vehicle_eom.runtime.studies.sensitivity import local_sensitivities, ranking

    sc, model, p, _ = prepare("paper", approach="2")
    sim = Simulator(model, SolverOptions(rtol=1e-9, atol=1e-10))
    names = ["alpha", "m", "mu", "q1"]  # q1 ~ 6e-6 kg: relative seeds keep it accurate
    # v depends on the states only; ax_b also on z = M^-1 f, N1 explicitly on parameters.
    # At this tolerance the Newton iteration without second-order terms fails, so the
    # compiled DAE with the full Newton matrix runs; the interpreted DAE is checked too
    outs = ["v", "y_c", "ax_b", "N1"]
    r = local_sensitivities(sim, sc, p, outs, names, dt=0.5)
    assert r["method"].startswith("compiled")
    r_int = local_sensitivities(sim, sc, p, outs, names, dt=0.5, compiled=False)
    assert r_int["method"] == "interpreted"
    # the differences are taken of tight-tolerance runs: a quotient of step h amplifies
    # the runs' integration error by 1/h
    ref = Simulator(model, SolverOptions(rtol=1e-12, atol=1e-13))
    for j, n in enumerate(names):
        fd = _central_differences(ref, sc, p, n)
        for res in (r, r_int):
            assert np.abs(res["dy_dp"]["v"][:, j] - fd).max() <= 1e-5 * np.abs(fd).max(), (n, res["method"])
        for o in ("ax_b", "N1"):  # steps of 1e-3 p: ax_b amplifies the runs' tolerance noise
            fd = _central_differences(ref, sc, p, n, h_rel=1e-3, output=o)
            for res in (r, r_int):
                err = np.abs(res["dy_dp"][o][:, j] - fd).max() / np.abs(fd).max()
                assert err <= 1e-4, (o, n, err, res["method"])  # measured <= 1e-5
    # heavier cars accelerate less; the fuel transient matters most for the final speed
    assert r["S"]["v"][-1, names.index("m")] < 0
    assert ranking(r, "v")[0][0] in ("alpha", "m")


def test_compiled_sensitivities_match_finite_differences():
    """The default (fast) path: compiled DAE, Newton matrix without second-order terms, at
    the default tolerances; against central differences of tight-tolerance runs."""
    from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
    from vehicle_eom.runtime.run import prepare
    from vehicle_eom.runtime.studies.sensitivity import local_sensitivities

    sc, model, p, _ = prepare("paper", approach="2")
    names = ["alpha", "m", "mu", "q1"]
    r = local_sensitivities(Simulator(model), sc, p, ["v"], names, dt=0.5)
    assert r["method"] == "compiled, no second-order terms"
    ref = Simulator(model, SolverOptions(rtol=1e-10, atol=1e-11))
    for j, n in enumerate(names):
        # steps of 1e-3 p: at 1e-4 p the tight runs' own noise moves the differences of mu by 1.3e-4
        fd = _central_differences(ref, sc, p, n, h_rel=1e-3)
        assert np.abs(r["dy_dp"]["v"][:, j] - fd).max() <= 1e-4 * np.abs(fd).max(), n  # measured <= 5.1e-5


def test_sensitivity_to_a_parameter_at_zero():
    """b4 = 0 (the omega^2 term of Approach 1's fuel map): a unit seed would put 1e8 into
    the sensitivity states and IDAS's initialisation failed; the seed now has the
    change that moves the fuel map by its own value at the trimmed start, q_c / omega_p^2."""
    from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
    from vehicle_eom.runtime.run import prepare
    from vehicle_eom.runtime.studies.sensitivity import local_sensitivities

    sc, model, p, _ = prepare("paper", approach="1")
    assert p[model.parameter_names.index("b4")] == 0
    r = local_sensitivities(Simulator(model), sc, p, ["v"], ["b4", "m", "alpha_x"], dt=0.5)
    assert set(r["reference"]) == {"b4", "alpha_x"}  # m is normalised by itself
    assert r["reference"]["alpha_x"] == (0.5, "half range")  # the slope's range is +-0.5 rad
    start = Simulator(model).run(
        inputs=sc.inputs, parameters=p, duration=0.5, output_step=0.5, initial_speed=sc.initial_speed
    )  # eq 16 at t = 0, from the run's own outputs: q_c and omega_p = i_p omega_d
    omega_p = p[model.parameter_names.index("i_p")] * start["omega_d"][0]
    assert r["reference"]["b4"] == (pytest.approx(start["q_c"][0] / omega_p**2, rel=1e-6), "map scale")
    ref = Simulator(model, SolverOptions(rtol=1e-10, atol=1e-11))
    fd = _central_differences(ref, sc, p, "b4", h=1e-12)  # map scale about 2.5e-9
    assert np.abs(fd).max() > 0
    assert np.abs(r["dy_dp"]["v"][:, 0] - fd).max() <= 1e-4 * np.abs(fd).max()


def test_cli_sweep_and_sensitivity(tmp_path):
    from vehicle_eom.runtime.app.cli import main

    ranges = tmp_path / "ranges.toml"
    ranges.write_text("[ranges]\nalpha = [0.5, 2.0]\nm = [1300.0, 1500.0]\n")
    out = tmp_path / "sweep"
    assert (
        main(
            [
                "sweep",
                "--design",
                "morris",
                "--n",
                "4",
                "--ranges",
                str(ranges),
                "--scenario",
                "paper",
                "--approach",
                "2",
                "--workers",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    for name in ("sweep.nc", "report.md", "indices.json", "indices.png", "scatter.png"):
        assert (out / name).exists(), name
    import xarray as xr

    with xr.open_dataset(out / "sweep.nc") as ds:
        assert ds.sizes["sample"] == 12 and "v_final" in ds
    assert (
        main(
            [
                "sensitivity",
                "--scenario",
                "paper",
                "--approach",
                "2",
                "--free",
                "alpha,m",
                "--outputs",
                "v",
                "--output-step",
                "1.0",
                "--rtol",
                "1e-7",
                "--out",
                str(tmp_path / "sens"),
            ]
        )
        == 0
    )
    assert (tmp_path / "sens" / "sensitivity_v.png").exists()


def test_a_sweep_with_chassis_controllers_is_refused_naming_them(tmp_path):
    import vehicle_eom as ve

    with pytest.raises(ParameterError, match="esc=True"):
        ve.sweep("paper", {"mu": (0.6, 1.0)}, n=2, out=tmp_path / "s", esc=True)
    assert not (tmp_path / "s").exists()
