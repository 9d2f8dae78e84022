"""Typed results: short reprs, HTML tables, figures and xarray conversions with units.

`Model`, `SensitivityResult`, `SweepResult` and `FitResult` each say what they hold in a
few lines (never the manifest or the arrays) and in a small HTML table for notebooks.
The runs are as short as the results allow: one second of the paper's experiment.
"""

from __future__ import annotations

import dataclasses
from importlib.resources import files

import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure

import vehicle_eom as ve
from vehicle_eom.runtime.display import html_table
from vehicle_eom.runtime.errors import FitError, ParameterError, ScenarioError
from vehicle_eom.runtime.inputs.data import Measurement
from vehicle_eom.runtime.studies.fit import Experiment, FitResult
from vehicle_eom.runtime.studies.sensitivity import SensitivityResult, ranking
from vehicle_eom.runtime.studies.sweep import make_design
from vehicle_eom.runtime.studies.sweep_result import SweepResult

matplotlib.use("Agg")

MAX_CHARS = 800
MAX_LINES = 12


def _short(text: str) -> None:
    assert len(text) < MAX_CHARS and len(text.splitlines()) <= MAX_LINES, text


def _labelled(fig, n: int | None = None) -> None:
    """The first ``n`` axes of a Figure (every one by default) have both axis labels."""
    assert isinstance(fig, Figure)
    for ax in fig.axes[:n]:
        assert ax.get_xlabel() and ax.get_ylabel(), ax.get_title()


def _paper(duration: float = 1.0, output_step: float = 0.25):
    return dataclasses.replace(ve.load_scenario("paper"), duration=duration, output_step=output_step)


def test_html_table_escapes_every_cell():
    text = html_table(("a<b",), [("<script>",)], caption="x & y", note="1 < 2")
    assert text.startswith("<table") and "<script>" not in text
    assert "&lt;script&gt;" in text and "x &amp; y" in text and "1 &lt; 2" in text


# --------------------------------------------------------------------------- Model
def test_model_repr_is_a_summary_not_the_manifest():
    model = ve.load_model("a2-mf")
    text = repr(model)
    _short(text)
    assert text.startswith("Model a2-mf") and "Approach 2" in text
    assert f"{model.nx} states" in text and f"{model.nz} algebraic" in text
    assert f"{len(model.parameter_names)} parameters" in text and f"{len(model.output_names)} outputs" in text
    assert "default" not in text and "source_hash" not in text  # nothing of the manifest
    page = model._repr_html_()
    assert "<table" in page and "a2-mf" in page and len(page) < 4000
    assert model.sizes()["states"] == model.nx


# --------------------------------------------------------------------------- sensitivities
@pytest.fixture(scope="module")
def sens():
    return ve.sensitivity(_paper(), free=["m", "q1", "b4"], outputs=["v", "y_c"], approach="1")


def test_sensitivity_result_repr_and_html(sens):
    assert isinstance(sens, SensitivityResult)
    text = repr(sens)
    _short(text)
    assert "a1-mf" in text and "v [m/s]" in text and "y_c [m]" in text and "b4" in text  # b4 = 0: by reference
    page = sens._repr_html_()
    assert "<table" in page and "m/s" in page


def test_sensitivity_result_reads_as_the_dict_it_was(sens):
    assert list(sens) == ["t", "names", "y", "dy_dp", "S", "method", "reference"]
    assert sens["S"]["v"] is sens.S["v"] and sens["S"]["v"].shape == (4, 3)
    assert sens["names"] == ["m", "q1", "b4"] and sens.get("reference") == sens.reference
    assert set(sens.reference) == {"b4"}
    assert sens.ranking("v") == ranking(sens, "v") and {n for n, _ in sens.ranking("v")} == {"m", "q1"}
    assert [n for n, _ in sens.ranking_at_zero("v")] == ["b4"]  # at zero: ranked apart
    assert sens.units["v"] == "m/s" and sens.units["m"] == "kg"
    with pytest.raises(KeyError, match="keys: t, names"):
        sens["x"]
    with pytest.raises(KeyError, match="outputs: v, y_c"):
        sens.ranking("yaw_rate")


def test_sensitivity_result_to_xarray_has_units(sens):
    ds = sens.to_xarray()
    assert ds["S"].dims == ("output", "parameter", "time") and ds["S"].shape == (2, 3, 4)
    assert ds["S"].attrs["units"] == "1" and ds["time"].attrs["units"] == "s"
    assert ds["output_unit"].values.tolist() == ["m/s", "m"]
    assert ds["parameter_unit"].sel(parameter="m").item() == "kg"
    np.testing.assert_array_equal(ds["dy_dp"].sel(output="v").values, sens.dy_dp["v"].T)
    assert np.isnan(ds["reference_value"].sel(parameter="m")) and ds["reference_value"].sel(parameter="b4") > 0


def test_sensitivity_result_plot(sens):
    fig = sens.plot("y_c")
    _labelled(fig, 2)  # the heat map and the time histories (then the colour bar)
    assert "y_c" in fig.axes[0].get_title()
    with pytest.raises(KeyError):
        sens.plot("yaw_rate")


# --------------------------------------------------------------------------- sweeps
@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    text = (files("vehicle_eom.runtime.inputs") / "scenarios" / "paper.toml").read_text(encoding="utf-8")
    scenario = folder / "short.toml"
    scenario.write_text(text.replace("duration = 10.0", "duration = 1.0"), encoding="utf-8")
    return ve.sweep(scenario, {"mu": (0.6, 1.0)}, design="grid", n=2, out=folder / "out", output_step=0.5,
                    approach="2", progress=False)  # fmt: skip


def test_sweep_result_unpacks_and_summarises(sweep):
    design, ds = sweep
    assert design is sweep.design and ds is sweep.to_xarray() and sweep.complete
    text = repr(sweep)
    _short(text)
    assert "grid design of 2 samples, 0 failed" in text and "mu 0.6 .. 1 [-]" in text and "m/s" in text
    page = sweep._repr_html_()
    assert "<table" in page and "v_final" in page


def test_sweep_dataset_has_units(sweep):
    import xarray as xr

    ds = sweep.to_xarray()
    assert ds["v"].attrs["units"] == "m/s" and ds["y_c"].attrs["units"] == "m"
    assert ds["v_final"].attrs["units"] == "m/s" and ds["peak_abs_sideslip"].attrs["units"] == "rad"
    assert ds["min_normal_load"].attrs["units"] == "N" and ds["time"].attrs["units"] == "s"
    assert ds["parameter_unit"].values.tolist() == ["-"]
    with xr.open_dataset(sweep.out / "sweep.nc", engine="scipy") as saved:  # sweep.nc keeps them
        assert saved["v"].attrs["units"] == "m/s" and saved["parameter_unit"].values.tolist() == ["-"]


def test_sweep_result_plot(sweep):
    fig = sweep.plot("v_final")
    _labelled(fig)
    assert fig.axes[0].get_xlabel() == "mu [-]" and fig.axes[0].get_ylabel() == "v_final [m/s]"
    with pytest.raises(ParameterError, match="not a sweep metric"):
        sweep.plot("v")
    with pytest.raises(ScenarioError, match="sobol or morris"):
        sweep.indices()


def test_sweep_result_indices_and_an_unfinished_sweep():
    """Morris indices of a Dataset made by hand (y = 2 a + b): no runs needed."""
    import xarray as xr

    design = make_design("morris", {"a": (0.0, 1.0), "b": (0.0, 1.0)}, 4, seed=1)
    y = 2 * design.samples[:, 0] + design.samples[:, 1]
    ds = xr.Dataset(
        {"v_final": ("sample", y, {"units": "m/s"}), "failed": ("sample", np.zeros(len(y), bool))},
        coords={"parameter": ["a", "b"], "parameter_unit": ("parameter", ["kg", "m"]), "time": ("time", [0.0])},
    )
    result = SweepResult(design, ds)
    mu = result.indices("v_final")["mu_star"]
    assert mu[0] > mu[1] > 0
    fig = result.plot("v_final", kind="indices")
    _labelled(fig)
    with pytest.raises(ParameterError, match="scatter"):
        result.plot(kind="bars")
    stopped = SweepResult(design, None)
    _short(repr(stopped))
    assert "stopped" in repr(stopped) and "<table" in stopped._repr_html_()
    with pytest.raises(ScenarioError, match="run it again"):
        stopped.to_xarray()


# --------------------------------------------------------------------------- fits
def _fit_result(n_free: int = 2) -> FitResult:
    """A FitResult as `fit` makes it, by hand (no runs): two signals of one experiment."""
    free = ["m", "q1", "alpha", "mu", "c_s", "f_r", "w_x", "w_y", "k_dl", "c_dl"][:n_free]
    t = np.linspace(0.1, 1.0, 10)
    measured = {"v": 5 + t, "n_d": 1000 + 100 * t}
    exp = Experiment(Measurement(None, t, measured, {"v": 0.01, "n_d": 1.0}), {}, 5.0, "synthetic")
    return FitResult(
        free=free,
        estimate={n: 1.5 for n in free},
        initial={n: 1.0 for n in free},
        std_error={n: 0.01 for n in free},
        interval95={n: (1.48, 1.52) for n in free},
        correlation=np.eye(n_free),
        sigma={"0:v": 0.01, "0:n_d": 1.0},
        converged=True,
        message="`ftol` termination condition is satisfied.",
        iterations=7,
        simulations=8,
        sensitivity_runs=7,
        seconds=1.25,
        cost=0.5,
        condition_number=10.0,
        warnings=["m and q1 are not separately identifiable from these data (correlation +0.9990)"],
        residuals={(0, s): np.zeros_like(t) for s in measured},
        fitted={(0, s): v for s, v in measured.items()},
        units={"m": "kg", "q1": "kg", "alpha": "1/s"},
        signal_units={"v": "m/s", "n_d": "rpm"},
        experiments=[exp],
    )


def test_fit_result_repr_is_short():
    text = repr(_fit_result())
    _short(text)
    assert "converged after 7 iterations; cost 0.5" in text
    assert "m = 1.5 ± 0.01 kg" in text and "1 warning(s)" in text
    many = repr(_fit_result(10))
    _short(many)
    assert "(10 parameters in all)" in many


def test_fit_result_html_and_plot():
    result = _fit_result()
    page = result._repr_html_()
    assert "<table" in page and "kg" in page and "[1.48, 1.52]" in page
    fig = result.plot()
    _labelled(fig)
    assert [ax.get_ylabel() for ax in fig.axes] == ["v [m/s]", "n_d [rpm]"]
    with pytest.raises(FitError, match="1 experiment"):
        result.plot(1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.cost = 0.0


def test_fit_fills_units_and_keeps_its_experiments(tmp_path):
    from vehicle_eom.runtime.integrate.simulator import Simulator
    from vehicle_eom.runtime.run import prepare
    from vehicle_eom.runtime.studies.fit import fit, synthetic_experiment

    sc, model, p, _ = prepare("paper", approach="2")
    sim = Simulator(model)
    exp = synthetic_experiment(sim, sc.inputs, p, 0.5, 0.25, {"v": 0.01}, np.random.default_rng(0))
    result = fit([sim], [exp], p, ["m"], max_iterations=1, progress=lambda s: None)
    assert result.units == {"m": "kg"} and result.signal_units == {"v": "m/s"}
    assert result.experiments == [exp] and "kg" in repr(result)
