"""Gradients of the ride and bump KPIs: the CasADi KPI pipeline against the numpy one, and the
adjoint gradients against central differences of the whole procedure."""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.procedures import comfort
from vehicle_eom.runtime.procedures.record import PROCEDURES
from vehicle_eom.runtime.road import iso2631
from vehicle_eom.runtime.studies import ride_graph


def _evaluate(build, rows: dict) -> np.ndarray:
    """``build(symbols)`` (a list of MX) evaluated at the numeric ``rows``."""
    syms = {n: ca.MX.sym(n, 1, len(v)) for n, v in rows.items()}
    F = ca.Function("f", list(syms.values()), [ca.vertcat(*[ca.vec(e) for e in build(syms)])])
    return np.array(F(*rows.values())).ravel()


def test_the_spline_operator_is_scipys_not_a_knot_spline():
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.5, 1.5, 40)) * 0.01
    y = np.sin(30 * t) + rng.normal(0, 0.1, len(t))
    at = np.concatenate([np.linspace(t[0], t[-1], 333), t])  # the knots and both ends too
    spline = ride_graph.CubicSplineOperator(t, at)
    got = _evaluate(lambda s: [spline(s["y"]), spline(s["y"], derivative=True)], {"y": y})
    want = np.concatenate([CubicSpline(t, y)(at), CubicSpline(t, y).derivative()(at)])
    assert np.max(np.abs(got - want)) < 1e-9 * np.max(np.abs(want))


@pytest.mark.parametrize("weighting", ["Wk", "Wd"])
def test_the_weighting_recursion_is_the_numpy_filter(weighting):
    rng = np.random.default_rng(5)
    fs = 500.0
    signal = rng.normal(0, 1, 2000) + np.sin(2 * np.pi * 4 * np.arange(2000) / fs)
    got = _evaluate(lambda s: [ride_graph.weighted(s["a"], weighting, fs)], {"a": signal})
    want = iso2631.weight(signal, fs, weighting)
    assert np.max(np.abs(got - want)) < 1e-9 * np.max(np.abs(want))


def _fake_run(hop: bool):
    """A run's signals (smooth random series of plausible size) as `ride_kpis` and comfort's travel read them."""
    rng = np.random.default_rng(11)
    t = np.round(np.arange(0, 4.0001, 0.005), 12)

    def wave(scale, offset=0.0):
        f = rng.uniform(0.5, 15, 6)
        ph = rng.uniform(0, 2 * np.pi, 6)
        return offset + scale * np.sum(np.sin(2 * np.pi * f[:, None] * t + ph[:, None]), axis=0) / 6

    columns = {"ax_b": wave(0.3), "ay_b": wave(0.05), "z_c": wave(0.01, 0.5), "theta": wave(0.005),
               "phi": wave(0.003)}  # fmt: skip
    for i in range(1, 5):
        columns[f"N{i}"] = wave(800.0, 4000.0)
        columns[f"z_u{i}"] = wave(0.01)
        columns[f"z_road{i}"] = wave(0.02)
    states = {"z_c_dot": wave(0.1), "phi_dot": wave(0.05), "theta_dot": wave(0.08), "psi_dot": wave(0.01)}
    if not hop:
        for i in range(1, 5):
            del columns[f"z_u{i}"]
    return _Run(t, columns, states), {**columns, **states}


class _Run:
    """What `ride_kpis` and comfort's travel read of a Solution: t, columns, states."""

    def __init__(self, t, columns, states):
        self.t, self.columns, self._states = t, columns, states
        self.state_names = list(states)

    def __getitem__(self, name):
        return self.columns[name]

    def state(self, name):
        return self._states[name]


@pytest.mark.parametrize("hop", [True, False])
def test_the_kpi_graph_gives_the_numpy_kpis(hop):
    sol, signals = _fake_run(hop)
    values = {"a": 1.3, "b": 1.5, "t_f": 1.55, "t_r": 1.58}
    car = SimpleNamespace(values=values)
    seat = (0.4, 0.35, 0.5)
    want = comfort._kpis(sol, car, seat)
    names = list(want)
    outputs, states = ride_graph.series_needed(names, hop)
    rows = {n: signals[n] for n in outputs + states}

    def build(s):
        return ride_graph.kpi_expressions(sol.t, s, lambda n: ca.MX(values[n]), seat, comfort.T_SETTLE, names, hop)

    got = dict(zip(names, _evaluate(build, rows)))
    for k in names:
        assert got[k] == pytest.approx(want[k], rel=1e-9, abs=1e-12), k


def test_a_name_that_is_no_ride_kpi_is_named():
    with pytest.raises(ParameterError, match="'aw_q' is not a ride KPI"):
        ride_graph.series_needed(["aw_q"], True)


def test_ride_and_bump_differentiate_every_kpi():
    for name in ("ride", "bump"):
        rec = PROCEDURES[name]
        assert rec.differentiated == tuple(rec.kpis)
        assert rec.gradient.resolve() is comfort.ride_gradient


def test_the_gradient_needs_a_ride_or_bump_result():
    with pytest.raises(ParameterError, match="the result of ride or bump"):
        comfort.ride_gradient(comfort.ProcedureResult("braking", "", {}, {}))


def test_default_gradient_parameters_leave_the_road_data_out():
    from vehicle_eom.runtime.procedures.common import vehicle
    from vehicle_eom.runtime.procedures.record import gradient_parameters
    from vehicle_eom.runtime.road.kinds import Bump

    car = vehicle(variant="a2-mf-hop", road=Bump(height=0.05, length=0.5, position=20.0, track="both"))
    assert any(n.startswith("road_") for n in car.model.parameter_names)
    names = gradient_parameters(car, None)
    assert {"beta_s_f", "beta_s_r", "c_s_f", "c_s_r"} <= set(names)
    assert not [n for n in names if n.startswith("road_")]


FREE = ["beta_s_f", "beta_s_r", "c_s_f", "c_s_r"]


def _against_central_differences(procedure, kwargs, kpis, step=1e-2, tol=0.02, least=0.01):
    """The adjoint gradient of ``kpis`` against central differences of the whole procedure (each
    parameter stepped by ``step`` of its value) within ``tol``, for the pairs whose normalised
    gradient exceeds ``least`` (the smaller ones are at the level of the runs' tolerances)."""
    base = procedure(**kwargs)
    grads = comfort.ride_gradient(base, FREE, kpis=kpis)
    checked = 0
    for n in FREE:
        v = base.data["car"].values[n]
        up = procedure(**kwargs, params={n: v * (1 + step)}).kpis
        down = procedure(**kwargs, params={n: v * (1 - step)}).kpis
        for k in kpis:
            fd = (up[k] - down[k]) / (2 * step * v)
            if abs(grads[k]["normalised"][n]) > least:
                assert grads[k]["gradient"][n] == pytest.approx(fd, rel=tol), (k, n)
                checked += 1
    assert checked >= len(kpis)
    for k in kpis:
        assert grads[k]["value"] == pytest.approx(base.kpis[k], rel=1e-3)
    return grads


@pytest.mark.slow
def test_bump_gradients_match_central_differences():
    kpis = ["aw_z", "vdv_z", "dlc1", "N_min3", "travel_rms1", "travel_peak3"]
    grads = _against_central_differences(comfort.bump, {"variant": "a2-mf-hop", "height": 0.03}, kpis)
    # a softer damper gives less weighted body acceleration over the bump
    assert grads["aw_z"]["gradient"]["beta_s_f"] > 0


@pytest.mark.slow
def test_ride_gradients_on_class_c_match_central_differences():
    kwargs = {"variant": "a2-mf-hop", "road_class": "C", "length": 80.0, "speed_kmh": 72.0, "seed": 2}
    _against_central_differences(comfort.ride, kwargs, ["aw_z", "vdv_z", "dlc1", "travel_rms1"])


@pytest.mark.slow
def test_procedure_bump_gradient_writes_the_chart(tmp_path):
    import json

    from vehicle_eom.runtime.app.cli import main

    out = tmp_path / "bump"
    assert main(["procedure", "bump", "--variant", "a2-mf-hop", "--height", "0.03", "--gradient", "--out",
                 str(out)]) == 0  # fmt: skip
    grads = json.loads((out / "kpi_gradients.json").read_text())
    assert set(grads) == set(PROCEDURES["bump"].kpis)
    assert "beta_s_f" in grads["aw_z"]["gradient"] and not [n for n in grads["aw_z"]["gradient"] if n[:5] == "road_"]
    assert (out / "kpi_gradients.png").stat().st_size > 10_000
