"""Gradients by IDAS adjoints against forward sensitivities and central differences."""

from __future__ import annotations

import json

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
from vehicle_eom.runtime.public import resolve
from vehicle_eom.runtime.studies.gradient import gradients, parse_results

FREE = ["mu", "m", "i_g2"]
TIGHT = SolverOptions(rtol=1e-10, atol=1e-10, compiled=True)


@pytest.fixture(scope="module")
def paper1():
    """Approach 1: its pedal staircase is four restarts the adjoint runs through."""
    return resolve("paper", approach="1")[:3]


def _central(sc, model, p, name, fn, h_rel=1e-4):
    ref = Simulator(model, SolverOptions(rtol=1e-11, atol=1e-11))
    k = model.parameter_names.index(name)
    h = h_rel * abs(p[k])
    vals = []
    for s in (1, -1):
        q = p.copy()
        q[k] += s * h
        vals.append(fn(ref.run(inputs=sc.inputs, parameters=q, duration=sc.duration, output_step=sc.output_step,
                               initial_speed=sc.initial_speed)))  # fmt: skip
    return (np.array(vals[0]) - np.array(vals[1])) / (2 * h)


@pytest.mark.slow
def test_adjoint_gradients_equal_forward_sensitivities_and_central_differences(paper1):
    sc, model, p = paper1
    sim = Simulator(model, TIGHT)
    results = parse_results("v@10,y_c@10,integral(v)", model.output_names, sc.duration)
    adj = gradients(sim, sc, p, results, FREE, method="adjoint")
    assert adj.method.startswith("adjoint")
    fwd = gradients(sim, sc, p, results[:2], FREE, method="forward")

    def fn(sol):
        return sol["v"][-1], sol["y_c"][-1], np.trapezoid(sol["v"], sol.t)

    for name in FREE:
        cd = _central(sc, model, p, name, fn)
        got = [adj.gradients[r.text][name] for r in results]
        np.testing.assert_allclose(got, cd, rtol=2e-5, err_msg=name)
        np.testing.assert_allclose([fwd.gradients[r.text][name] for r in results[:2]], cd[:2], rtol=2e-5)


@pytest.mark.slow
def test_result_values_equal_plain_runs(paper1):
    """The values the gradients belong to are those of a plain run on the same grid (to the
    tolerance: the gradient's run is cut at every output time, another step sequence at rtol 1e-6)."""
    sc, model, p = paper1
    sim = Simulator(model)
    results = parse_results("final(v),integral(v),mean(ay_b),rms(ay_b),max(yaw_rate),peak(yaw_rate),y_c@5",
                            model.output_names, sc.duration)  # fmt: skip
    g = gradients(sim, sc, p, results, ["mu"])
    sol = sim.run(inputs=sc.inputs, parameters=p, duration=sc.duration, output_step=sc.output_step,
                  initial_speed=sc.initial_speed)  # fmt: skip
    v, ay, r = sol["v"], sol["ay_b"], sol["yaw_rate"]
    T = sol.t[-1]
    assert g.values["final(v)"] == pytest.approx(v[-1], rel=1e-5)
    assert g.values["integral(v)"] == pytest.approx(np.trapezoid(v, sol.t), rel=1e-5)
    assert g.values["mean(ay_b)"] == pytest.approx(np.trapezoid(ay, sol.t) / T, rel=1e-5)
    assert g.values["rms(ay_b)"] == pytest.approx(np.sqrt(np.trapezoid(ay**2, sol.t) / T), rel=1e-5)
    assert g.values["max(yaw_rate)"] == pytest.approx(r.max(), rel=1e-5)
    n = len(sol.t)
    assert np.abs(r).max() * (1 - 1e-5) <= g.values["peak(yaw_rate)"] <= np.abs(r).max() * (1 + np.log(n) / 500)
    assert g.values["y_c@5"] == pytest.approx(sol["y_c"][np.argmin(np.abs(sol.t - 5))], rel=1e-5)
    # the gradient of an integral is the integral of the gradient: d/dmu of final v and of its mean agree in sign
    assert np.sign(g.gradients["final(v)"]["mu"]) == np.sign(g.gradients["integral(v)"]["mu"])


def test_gradient_command_writes_json_and_chart(tmp_path, capsys):
    assert main(["gradient", "--scenario", "paper", "--of", "v@10,mean(ay_b)", "--free", "mu,m,alpha",
                 "--out", str(tmp_path)]) == 0  # fmt: skip
    doc = json.loads((tmp_path / "gradients.json").read_text())
    assert set(doc["results"]) == {"v@10", "mean(ay_b)"}
    assert set(doc["results"]["v@10"]["gradient"]) == {"mu", "m", "alpha"}
    assert doc["results"]["v@10"]["gradient"]["m"] < 0  # a heavier car is slower
    assert (tmp_path / "gradients.png").stat().st_size > 10_000
    assert "v@10" in capsys.readouterr().out


def test_python_api_gradient_defaults_to_every_used_parameter():
    """Every parameter the variant uses, but g and the road slopes unless asked (settings=True)."""
    from vehicle_eom.runtime.public import SETTINGS

    g = ve.gradient("paper", "v@10", approach="2")
    sc, model, p = resolve("paper", approach="2")[:3]
    unused = set(model.info.get("unused_parameters", ()))
    assert set(g.free) == set(model.parameter_names) - unused - set(SETTINGS)
    assert "v@10" in repr(g)
    every = ve.gradient("paper", "v@10", approach="2", settings=True)
    assert set(every.free) == set(model.parameter_names) - unused


@pytest.mark.parametrize(
    "of",
    ["v@20", "v@0", "avg(v)", "vv@2", "v", "", "mean(v"],
)
def test_gradient_errors_exit_2_with_one_line(of, tmp_path, capsys):
    assert main(["gradient", "--scenario", "paper", "--of", of, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1


@pytest.mark.slow
def test_sensitivity_by_adjoint_equals_forward(paper1):
    from vehicle_eom.runtime.studies.sensitivity import local_sensitivities

    sc, model, p = paper1
    sim = Simulator(model, SolverOptions(rtol=1e-9, atol=1e-9))
    names = ["mu", "m", "alpha", "i_s"]
    adj = local_sensitivities(sim, sc, p, ["v", "y_c"], names, dt=2.5, method="adjoint")
    fwd = local_sensitivities(sim, sc, p, ["v", "y_c"], names, dt=2.5, method="forward")
    assert adj["method"].startswith("adjoint") and not fwd["method"].startswith("adjoint")
    np.testing.assert_allclose(adj["t"], fwd["t"])
    for o in ("v", "y_c"):
        # two integrations at rtol 1e-9 (the forward sensitivities take part in IDAS's error test)
        np.testing.assert_allclose(adj["y"][o], fwd["y"][o], rtol=3e-7)
        scale = np.abs(fwd["dy_dp"][o]).max(axis=0)
        assert np.all(np.abs(adj["dy_dp"][o] - fwd["dy_dp"][o]) <= 1e-4 * scale), o
        np.testing.assert_allclose(adj["S"][o], fwd["S"][o], rtol=1e-3, atol=1e-6)
    # auto: 2 outputs x 4 times < 65 parameters -> adjoint
    free = [n for n in model.parameter_names if n not in model.info.get("unused_parameters", ())]
    auto = local_sensitivities(Simulator(model), sc, p, ["v"], free, dt=5.0, method="auto")
    assert auto["method"].startswith("adjoint")


def test_sensitivity_command_takes_the_method(tmp_path, capsys):
    assert main(["sensitivity", "--scenario", "paper", "--outputs", "v", "--free", "mu,m", "--output-step", "5",
                 "--method", "adjoint", "--out", str(tmp_path)]) == 0  # fmt: skip
    assert "adjoint" in capsys.readouterr().out


@pytest.mark.slow
def test_optimise_meets_a_kpi_target_where_the_answer_is_known(tmp_path):
    """At a fixed steady a_y the yaw-rate gain scales as 1 / i_s, so the i_s that gives a target
    gain g* is i_s0 g0 / g*: the optimiser must land there."""
    base = ve.procedures.step_steer().kpis["yaw_rate_gain"]
    i_s0 = ve.Parameters.defaults()["i_s"]
    res = ve.optimise("step-steer", {"yaw_rate_gain": 0.36}, ["i_s"], progress=None)
    assert res.success
    assert res.optimum["i_s"] == pytest.approx(i_s0 * base / 0.36, rel=1e-4)
    assert len(res.history) <= 4  # exact gradients: Gauss-Newton converges in a step or two
    files = res.save(tmp_path, ve.load_model("a1-mf").manifest)
    assert ve.Parameters.from_toml(files[0])["i_s"] == pytest.approx(res.optimum["i_s"])


@pytest.mark.parametrize(
    "args",
    [
        ["--procedure", "double-lane-change", "--target", "passed=1", "--free", "mu"],
        ["--procedure", "step-steer", "--target", "yaw_rate_peak_time_s=0.5", "--free", "mu"],
        ["--procedure", "step-steer", "--target", "yaw_rate_gain", "--free", "mu"],
        ["--procedure", "step-steer", "--target", "yaw_rate_gain=0.3", "--free", "foo"],
        ["--procedure", "step-steer", "--target", "yaw_rate_gain=0.3", "--free", "mu", "--bounds", "mu=2:3"],
    ],
)
def test_optimise_errors_exit_2_with_one_line(args, tmp_path, capsys):
    assert main(["optimise", *args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1


def test_rankings_leave_out_g_and_the_road_unless_asked_and_mark_parameters_at_zero(tmp_path, capsys):
    """g and the road slopes set the test, they do not describe the car: out of the default rankings;
    b4 (at zero) is marked, and the heat map's colour scale is that of the physical parameters."""
    import vehicle_eom as ve
    from vehicle_eom.runtime.app.cli import main
    from vehicle_eom.runtime.public import SETTINGS
    from vehicle_eom.runtime.reports.sensitivity_report import sensitivity_figure

    res = ve.sensitivity("paper", outputs=["v"], output_step=0.5, method="forward")
    assert not set(SETTINGS) & set(res["names"]) and "b4" in res["names"] and "m" in res["names"]
    assert set(ve.sensitivity("paper", outputs=["v"], output_step=0.5, settings=True)["names"]) >= set(SETTINGS)
    assert "b4" in res.reference  # at zero: normalised by a reference value
    fig = sensitivity_figure(res, "v", top=12)
    shown = [tk.get_text().split()[0] for tk in fig.axes[0].get_yticklabels()]
    assert "b4" in shown and "b4" not in [n for n, _ in res.ranking("v")]  # shown below the line, ranked apart
    plain = [res["names"].index(n) for n in shown if n not in res.reference]
    assert fig.axes[0].images[0].get_clim()[1] == pytest.approx(np.abs(res["S"]["v"][:, plain]).max())
    assert main(["gradient", "--scenario", "paper", "--of", "v@10", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "to 1 result" not in out and "1 result to" in out and " g " not in out
    assert "* at zero, normalised by a reference value and ranked apart" in out and "; at zero: b4*" in out
    assert main(["gradient", "--scenario", "paper", "--of", "v@10", "--include-settings", "--out", str(tmp_path)]) == 0
