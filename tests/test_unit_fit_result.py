"""Unit tests of runtime/studies/fit_result.py: the repr, the HTML table, the JSON and the plot of a FitResult."""

from __future__ import annotations

import json

import matplotlib
import numpy as np
import pytest

from vehicle_eom.runtime.errors import FitError
from vehicle_eom.runtime.studies.fit_result import FitResult

matplotlib.use("Agg")


class _Experiment:
    def __init__(self, t, signals):
        self.name = "launch"
        self.measurement = type("M", (), {"t": t, "signals": signals})()


def _result(n_free: int = 2, warnings=()):
    names = ["alpha", "q1"] + [f"a{k}" for k in range(1, n_free - 1)]
    names = names[:n_free]
    t = np.linspace(0, 1, 11)
    exp = _Experiment(t, {"v": 5 + t})
    return FitResult(
        free=names, estimate={n: 1.5 for n in names}, initial={n: 1.0 for n in names},
        std_error={n: 0.02 for n in names}, interval95={n: (1.46, 1.54) for n in names},
        correlation=np.eye(len(names)), sigma={"0:v": 0.05}, converged=True, message="ftol satisfied",
        iterations=4, simulations=6, sensitivity_runs=4, seconds=0.5, cost=0.125, condition_number=3.0,
        warnings=list(warnings), residuals={(0, "v"): 0.01 * t}, fitted={(0, "v"): 5 + 1.01 * t},
        units={"alpha": "1/s", "q1": "kg"}, signal_units={"v": "m/s"}, experiments=[exp],
    )  # fmt: skip


def test_repr_is_a_few_lines_with_units():
    lines = repr(_result()).splitlines()
    assert lines[0] == "FitResult: converged after 4 iterations; cost 0.125, 6 simulations, 0.50 s"
    assert lines[1:] == ["  alpha = 1.5 ± 0.02 1/s", "  q1 = 1.5 ± 0.02 kg"]


def test_repr_of_many_parameters_and_a_long_warning_stays_short():
    text = repr(_result(n_free=12, warnings=["x" * 300, "second"]))
    lines = text.splitlines()
    assert "... (12 parameters in all)" in lines[-2]
    assert lines[-1].startswith("  2 warning(s): ") and lines[-1].endswith("...") and len(lines[-1]) < 130


def test_not_converged_says_so_in_the_repr():
    r = _result()
    object.__setattr__(r, "converged", False)
    assert repr(r).splitlines()[0].startswith("FitResult: NOT converged (ftol satisfied)")


def test_html_table_escapes_and_lists_each_parameter():
    html = _result(warnings=["<a> & <b> are not separable"])._repr_html_()
    assert html.count("<tr>") == 3  # header and two parameters
    assert "&lt;a&gt; &amp; &lt;b&gt;" in html and "<a>" not in html


def test_to_json_round_trips_through_json():
    r = _result()
    doc = json.loads(json.dumps(r.to_json()))
    assert doc["estimate"] == r.estimate and doc["interval95"]["alpha"] == [1.46, 1.54]
    assert np.array_equal(np.array(doc["correlation"]), r.correlation) and doc["units"]["q1"] == "kg"


def test_plot_is_measured_against_fitted_and_names_a_missing_experiment():
    r = _result()
    fig = r.plot(0)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "v [m/s]" and ax.get_xlabel() == "t [s]"
    assert [line.get_label() for line in ax.lines] == ["measured", "fitted"]
    with pytest.raises(FitError, match=r"experiment 3: this fit has 1 experiment"):
        r.plot(3)
