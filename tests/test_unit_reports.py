"""Unit tests of runtime/reports/ (plots, animate, fit_report, sensitivity_report, sweep_report).

Every figure function returns (or writes) a figure whose axes are labelled, with units where
a quantity has one; every report function writes its files. Inputs are small hand-made
results and one short run.
"""

from __future__ import annotations

import json

import matplotlib
import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure

import vehicle_eom.runtime.reports as reports
import vehicle_eom.runtime.reports.animate as animate_module
import vehicle_eom.runtime.reports.fit_report as fit_report
import vehicle_eom.runtime.reports.plots as plots
import vehicle_eom.runtime.reports.sensitivity_report as sensitivity_report
import vehicle_eom.runtime.reports.sweep_report as sweep_report
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.solution import Solution
from vehicle_eom.runtime.studies.fit_result import FitResult
from vehicle_eom.runtime.studies.sensitivity import SensitivityResult
from vehicle_eom.runtime.studies.sweep import Design

matplotlib.use("Agg")

PNG = b"\x89PNG\r\n\x1a\n"


def _labelled(fig: Figure) -> None:
    """Every visible axes with data has an x and a y label (twin axes: a y label)."""
    for ax in fig.axes:
        if not ax.get_visible() or not (ax.lines or ax.images or ax.patches or ax.collections):
            continue
        assert ax.get_ylabel(), f"axes {ax.get_title()!r} has no y label"
        if ax.get_xlabel() == "" and ax.get_shared_x_axes().get_siblings(ax):
            assert any(a.get_xlabel() for a in ax.get_shared_x_axes().get_siblings(ax))


@pytest.fixture(scope="module")
def run(sim, model):
    from vehicle_eom.runtime.inputs.scenario import load_scenario

    sc = load_scenario("paper")
    return sim.run(inputs=sc.inputs, parameters=model.pack_parameters({}), duration=0.3, output_step=0.05,
                   initial_speed=5.0)  # fmt: skip


def test_the_package_says_what_it_is_for():
    assert "reports" in (reports.__doc__ or "").lower() or "figures" in (reports.__doc__ or "").lower()


def test_overview_figure_has_labelled_axes_with_units(run):
    fig = plots.overview_figure(run, "title")
    assert isinstance(fig, Figure)
    _labelled(fig)
    labels = {ax.get_ylabel() for ax in fig.axes}
    assert {"v [m/s]", "N [N]", "Fx [N]", "torque [N·m]", "n_d [rpm]"} <= labels
    assert fig._suptitle.get_text() == "title"


def test_columns_figure_takes_unit_and_description_from_the_run(run):
    fig = plots.columns_figure(run, ["v", "yaw_rate", "N1", "n_d"])
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 4 and len(fig.axes) == 6  # a 2 x 3 grid, two panels hidden
    for ax, n in zip(visible, ["v", "yaw_rate", "N1", "n_d"]):
        assert ax.get_ylabel() == f"{n} [{run.units[n]}]" and ax.get_xlabel() == "t [s]"
        assert ax.get_title() == run.descriptions.get(n, n)
        assert np.array_equal(ax.lines[0].get_ydata(), run[n])


def test_paper_figures_are_written_as_png(run, tmp_path):
    for path in (plots.figure3(run, tmp_path / "f3.png"), plots.figure4({"A1": run}, tmp_path / "f4.png")):
        assert path.read_bytes()[:8] == PNG
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f3.png", "f4.png"]  # no temporary left


def test_modes_figure_of_a_variable_dof_run(tmp_path):
    t = np.linspace(0, 1, 11)
    cols = {"t": t, "n_dof": np.where(t < 0.5, 8, 9)}
    for i in (1, 2, 3, 4):
        cols[f"mode{i}"] = np.where((i == 1) & (t >= 0.5), 0.0, 1.0)
        cols[f"vs{i}"] = 0.1 * i * t
    sol = Solution(t, cols, np.zeros((0, 11)), [], meta={"events": [{"kind": "slip", "t": 0.5}]})
    path = plots.modes({"run": sol}, tmp_path / "modes.png")
    assert path.read_bytes()[:8] == PNG


def test_animate_writes_a_gif_and_refuses_what_it_cannot_draw(run, tmp_path):
    cols = dict(run.columns)
    path = animate_module.animate(cols, tmp_path / "a.gif", fps=10, cones=[(1.0, 1.0, -1.0), (3.0, 1.0, -1.0)])
    assert path.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    with pytest.raises(ParameterError, match=r"no column\(s\) \['psi'\]"):
        animate_module.animate({k: v for k, v in cols.items() if k != "psi"}, tmp_path / "b.gif")
    with pytest.raises(ParameterError, match=r"\.gif or \.mp4"):
        animate_module.animate(cols, tmp_path / "b.avi")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]


def test_animate_a_10_s_run_in_seconds_with_a_progress_bar(tmp_path, capfd, monkeypatch):
    """126 frames of a 10 s run (12.5 per second), static parts drawn once: well under 30 s; the bar
    is drawn on a terminal (here: standard error taken for one), never in a pipe."""
    import time

    from vehicle_eom.runtime import progress

    monkeypatch.setattr(progress, "shown", lambda stream=None: True)

    from PIL import Image

    t = np.linspace(0.0, 10.0, 501)
    cols = {"t": t, "x_c": 10 * t, "y_c": 0.2 * t**2, "psi": 0.04 * t, "phi": 0.01 * np.sin(t),
            "theta": -0.005 * np.sin(t), "z_c": 0.55 + 0.0 * t}  # fmt: skip
    t0 = time.perf_counter()
    path = animate_module.animate(cols, tmp_path / "run.gif")
    assert time.perf_counter() - t0 < 30.0
    im = Image.open(path)
    assert im.n_frames == 126 and im.size == (880, 368)
    assert "/126 [" in capfd.readouterr().err  # the progress bar (tqdm refreshes a few times a second)


class _Measurement:
    def __init__(self, t, signals):
        self.t, self.signals = t, signals


class _Experiment:
    def __init__(self, name, t, signals):
        self.name, self.measurement = name, _Measurement(t, signals)


def _fit_result():
    t = np.linspace(0, 2, 21)
    exp = _Experiment("step", t, {"v": 5 + t, "n_d": 1000 + 100 * t})
    fitted = {(0, "v"): 5 + 1.01 * t, (0, "n_d"): 1000 + 99 * t}
    residuals = {k: fitted[k] - exp.measurement.signals[k[1]] for k in fitted}
    return FitResult(
        free=["alpha", "q1"], estimate={"alpha": 1.2, "q1": 2e-5}, initial={"alpha": 1.0, "q1": 1e-5},
        std_error={"alpha": 0.01, "q1": 1e-7}, interval95={"alpha": (1.18, 1.22), "q1": (1.98e-5, 2.02e-5)},
        correlation=np.array([[1.0, 0.3], [0.3, 1.0]]), sigma={"0:v": 0.05, "0:n_d": 10.0}, converged=True,
        message="ftol", iterations=7, simulations=9, sensitivity_runs=7, seconds=1.5, cost=0.25,
        condition_number=12.0, residuals=residuals, fitted=fitted, units={"alpha": "1/s", "q1": "kg"},
        signal_units={"v": "m/s", "n_d": "rpm"}, experiments=[exp],
    )  # fmt: skip


def test_fit_experiment_figure_has_the_signals_with_units():
    res = _fit_result()
    fig = fit_report.experiment_figure(res, 0, res.experiments[0], res.signal_units)
    assert [ax.get_ylabel() for ax in fig.axes] == ["v [m/s]", "n_d [rpm]"]
    assert all(ax.get_xlabel() == "t [s]" for ax in fig.axes)
    assert [ax.get_ylabel() for ax in res.plot(0).axes] == ["v [m/s]", "n_d [rpm]"]  # FitResult's own units
    assert np.array_equal(fig.axes[0].lines[1].get_ydata(), res.fitted[(0, "v")])


def test_output_units_read_the_manifest(model):
    assert fit_report.output_units(model.manifest, ["v", "n_d", "nope"]) == ["m/s", "rpm", ""]


def test_dynamic_fit_report_files(model, tmp_path):
    res = _fit_result()
    values = {p["name"]: float(p["default"]) for p in model.manifest["parameters"]}
    fit_report.write_dynamic_report(tmp_path, res, res.experiments, values, model.manifest, model.output_names)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fit_experiment0.png", "fitted.toml", "report.json",
                                                          "report.md"]  # fmt: skip
    assert json.loads((tmp_path / "report.json").read_text())["estimate"] == res.estimate
    md = (tmp_path / "report.md").read_text()
    assert "| alpha | 1 | 1.2 | 0.01 | [1.18, 1.22] |" in md
    rms = np.sqrt(np.mean(res.residuals[(0, "v")] ** 2))
    assert f"| 0 | v | 0.05 | {rms:.4g} |" in md
    from vehicle_eom.runtime.inputs.params import read_parameter_file

    fitted = read_parameter_file(tmp_path / "fitted.toml", model.manifest)
    assert fitted["alpha"] == pytest.approx(1.2) and fitted["q1"] == pytest.approx(2e-5)
    assert set(fitted) == set(res.estimate)  # the estimates only: never the defaults over a scenario's values


class _MapFit:
    def __init__(self, estimate):
        self.map, self.n, self.r2, self.sigma = "eq15", 30, 0.999, 1.5
        self.estimate = estimate
        self.std_error = {k: 0.1 for k in estimate}
        self.interval95 = {k: (v - 0.2, v + 0.2) for k, v in estimate.items()}

    def to_json(self):
        return {"map": self.map, "estimate": self.estimate}


def test_map_fit_report_files(model, tmp_path):
    values = {p["name"]: float(p["default"]) for p in model.manifest["parameters"]}
    n = np.linspace(1000, 4000, 5)
    data = {"maps.csv": {"n_d": n, "M": 100 + 0.01 * n}}
    fit_report.write_map_report(tmp_path, [_MapFit({"a1": values["a1"]})], model.manifest, values, data)
    assert {"fitted.toml", "report.json", "report.md", "map_family.png"} <= {p.name for p in tmp_path.iterdir()}
    assert "## eq15: n = 30, R² = 0.999000" in (tmp_path / "report.md").read_text()
    from vehicle_eom.runtime.inputs.params import read_parameter_file

    assert read_parameter_file(tmp_path / "fitted.toml", model.manifest) == {"a1": values["a1"]}


def _sensitivity():
    t = np.linspace(0, 2, 21)
    names = ["m", "mu", "k_s"]
    S = np.column_stack([-0.5 * t, 0.1 * np.ones_like(t), np.zeros_like(t)])
    return SensitivityResult(t=t, names=names, y={"v": 5 + t}, dy_dp={"v": S}, S={"v": S}, method="forward",
                             reference={"k_s": (1000.0, "typical")}, units={"v": "m/s"})  # fmt: skip


def test_sensitivity_figure_and_report(tmp_path):
    res = _sensitivity()
    fig = sensitivity_report.sensitivity_figure(res, "v")
    heat, hist = fig.axes[0], fig.axes[1]
    assert heat.get_xlabel() == "t [s]" and heat.get_ylabel() == "parameter"
    assert hist.get_ylabel() == "(p/v) ∂v/∂p [-]"
    # ranked by the time-averaged |S|: m (0.5 mean), then mu (0.1); the reference-normalised k_s last
    assert [tk.get_text() for tk in heat.get_yticklabels()] == ["m", "mu", "k_s (by reference 1e+03)"]
    sensitivity_report.write_sensitivity_report(tmp_path, res)
    assert {"report.md", "ranking.json", "sensitivities.npz", "sensitivity_v.png"} <= {
        p.name for p in tmp_path.iterdir()
    }
    doc = json.loads((tmp_path / "ranking.json").read_text())
    rank = doc["ranking"]["v"]
    # signed: m's S = -0.5 t has the time-averaged |S| 0.5 (mean of 0.5 t over [0, 2]) and falls with m
    assert (
        rank[0][0] == "m"
        and rank[0][1] == pytest.approx(-0.5, rel=1e-12)
        and rank[1][0] == "mu"
        and rank[1][1] == pytest.approx(0.1)
    )
    assert doc["at_zero"]["v"] == [["k_s", 0.0]] and "+ means" in doc["score"]  # apart, not ranked with m, mu
    text = (tmp_path / "report.md").read_text()
    assert "signed: + means" in text and "| 1 | m | -0.5 |" in text and "| k_s | 1000 (typical) | 0 |" in text
    npz = np.load(tmp_path / "sensitivities.npz")
    assert np.array_equal(npz["S_v"], res.S["v"])


def _sweep():
    rng = np.random.default_rng(3)
    samples = rng.uniform([1000, 0.5], [2000, 1.0], size=(8, 2))
    design = Design("random", ("m", "mu"), np.array([[1000, 2000], [0.5, 1.0]]), samples, 3)
    failed = np.zeros(8, bool)
    failed[5] = True
    v = 20 - samples[:, 0] / 200
    ds = xr.Dataset(
        {"v_final": ("sample", v, {"units": "m/s"}), "failed": ("sample", failed),
         "error": ("sample", np.array(["" if not f else "IDA_CONV_FAIL" for f in failed]))},
        coords={"parameter": ("parameter", ["m", "mu"]), "parameter_unit": ("parameter", ["kg", "-"])},
    )  # fmt: skip
    return design, ds


def test_sweep_figures_and_report(tmp_path):
    design, ds = _sweep()
    assert sweep_report.metrics(ds) == ["v_final"]
    fig = sweep_report.scatter_figure(design, ds, "v_final")
    assert [ax.get_xlabel() for ax in fig.axes] == ["m [kg]", "mu [-]"]
    assert all(ax.get_ylabel() == "v_final [m/s]" for ax in fig.axes)
    assert len(fig.axes[0].lines[0].get_xdata()) == 7  # the failed sample left out
    indices = {"S1": np.array([0.9, 0.05]), "S1_conf": np.array([0.01, 0.01]), "ST": np.array([0.95, 0.06]),
               "ST_conf": np.array([0.02, 0.02])}  # fmt: skip
    fig = sweep_report.indices_figure(design, "v_final", indices, ds)
    assert fig.axes[0].get_ylabel() == "Sobol index [-]" and "[" in fig.axes[0].get_xlabel()
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["m [kg]", "mu [-]"]
    morris = {"mu_star": np.array([2.0, 0.5]), "mu_star_conf": np.array([0.1, 0.1]), "sigma": np.array([0.2, 0.1])}
    fig = sweep_report.indices_figure(design, "v_final", morris, ds)
    assert fig.axes[0].get_ylabel() == "elementary effect on v_final [m/s]"
    sweep_report.write_sweep_report(tmp_path, design, ds, "v_final", indices)
    md = (tmp_path / "report.md").read_text()
    assert "8 runs, 1 failed" in md and "- sample 5: IDA_CONV_FAIL" in md
    ok = ds["v_final"].values[~ds["failed"].values]
    assert f"| v_final | {ok.min():.4g} | {np.median(ok):.4g} | {ok.max():.4g} |" in md
    assert json.loads((tmp_path / "indices.json").read_text())["S1"] == [0.9, 0.05]
    assert {"scatter.png", "indices.png"} <= {p.name for p in tmp_path.iterdir()}
