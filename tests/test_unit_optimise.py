"""Unit tests of runtime/studies/optimise.py: targets, the result's files, and the bounded least squares
on a stand-in procedure whose KPIs and gradients are analytic (no simulation)."""

from __future__ import annotations

import json
from types import SimpleNamespace

import matplotlib
import pytest

import vehicle_eom.runtime.procedures as procedures
from vehicle_eom.runtime.errors import ParameterError, SimulationError
from vehicle_eom.runtime.studies.optimise import OptimiseResult, optimise, parse_targets

matplotlib.use("Agg")


def test_parse_targets_of_text_and_of_a_dict():
    assert parse_targets("yaw_rate_gain=0.36,response_time=0.2") == {"yaw_rate_gain": 0.36, "response_time": 0.2}
    assert parse_targets({"a": 1}) == {"a": 1.0}
    with pytest.raises(ParameterError):
        parse_targets("")


class _Record:
    """A procedure whose KPIs are g = c_g k_s / k0 and r = c_r i0 / i_s, with exact gradients."""

    differentiated = ("g", "r")
    not_differentiable = {"peak": "not smooth"}
    name = "stand-in"

    def __init__(self, k0, i0, fail_above=None):
        self.k0, self.i0, self.fail_above, self.calls = k0, i0, fail_above, 0

    def __call__(self, params, **model):
        self.calls += 1
        k, i = params["k_s"], params["i_s"]
        if self.fail_above is not None and k > self.fail_above:
            raise SimulationError("no trimmed start")
        return SimpleNamespace(kpis={"g": 0.3 * k / self.k0, "r": 0.2 * self.i0 / i, "peak": 1.0}, params=params)

    def gradients(self, res, free, kpis):
        i = res.params["i_s"]
        d = {"g": {"k_s": 0.3 / self.k0, "i_s": 0.0}, "r": {"k_s": 0.0, "i_s": -0.2 * self.i0 / i**2}}
        return {key: {"gradient": {n: d[key][n] for n in free}} for key in kpis}


@pytest.fixture
def stand_in(monkeypatch, model):
    values = {p["name"]: float(p["default"]) for p in model.manifest["parameters"]}
    record = _Record(values["k_s"], values["i_s"])
    car = SimpleNamespace(model=model, values=values, choice=None)
    monkeypatch.setattr(procedures, "PROCEDURES", {"stand-in": record})
    monkeypatch.setattr(procedures, "vehicle", lambda *a, **k: car)
    return record, values


def test_optimise_meets_targets_at_the_analytic_optimum(stand_in):
    record, values = stand_in
    res = optimise("stand-in", {"g": 0.33, "r": 0.25}, ["k_s", "i_s"], progress=None)
    assert res.success, res.message
    # g = 0.3 k / k0 = 0.33 -> k = 1.1 k0; r = 0.2 i0 / i = 0.25 -> i = 0.8 i0
    assert res.optimum["k_s"] == pytest.approx(1.1 * values["k_s"], rel=1e-3)
    assert res.optimum["i_s"] == pytest.approx(0.8 * values["i_s"], rel=1e-3)
    assert res.start == {"k_s": values["k_s"], "i_s": values["i_s"]}
    assert len(res.history) == record.calls <= 20
    assert "g 0.33" in repr(res) and "targets met" in repr(res)


def test_a_bound_stops_the_optimum_at_the_bound(stand_in):
    _, values = stand_in
    top = 1.05 * values["k_s"]
    res = optimise("stand-in", {"g": 0.33}, ["k_s"], bounds={"k_s": (0.5 * values["k_s"], top)}, progress=None)
    assert not res.success and res.message.startswith("not met")
    assert res.optimum["k_s"] == pytest.approx(top, rel=1e-6)
    assert res.kpis["g"] == pytest.approx(0.3 * 1.05, rel=1e-6)


def test_a_failing_evaluation_steps_back(stand_in, monkeypatch):
    record, values = stand_in
    record.fail_above = 1.08 * values["k_s"]
    lines = []
    res = optimise("stand-in", {"g": 0.33}, ["k_s"], progress=lines.append)
    assert any("failed (no trimmed start)" in line for line in lines)
    assert res.optimum["k_s"] <= record.fail_above  # the best evaluated point is one that ran


@pytest.mark.parametrize(
    "procedure, targets, free, match",
    [
        ("nope", {"g": 1.0}, ["k_s"], "--procedure 'nope'"),
        ("stand-in", {"peak": 1.0}, ["k_s"], r"--target peak \(not smooth\)"),
        ("stand-in", {"g": 0.0}, ["k_s"], "finite, non-zero"),
        ("stand-in", {"g": 1.0}, [], "--free: name the parameters"),
    ],
)
def test_optimise_refuses_what_it_cannot_do(stand_in, procedure, targets, free, match):
    with pytest.raises(ParameterError, match=match):
        optimise(procedure, targets, free, progress=None)


def test_the_result_writes_a_parameter_file_json_and_a_chart(model, tmp_path):
    from vehicle_eom.runtime.inputs.params import read_parameter_file

    res = OptimiseResult("step-steer", {"g": 0.33}, ["k_s"], {"k_s": 20000.0}, {"k_s": 22000.0}, {"g": 0.33}, True,
                         "targets met", [{"x": {"k_s": 20000.0}, "kpis": {"g": 0.3}},
                                         {"x": {"k_s": 22000.0}, "kpis": {"g": 0.33}}], 1.0)  # fmt: skip
    files = res.save(tmp_path, model.manifest)
    assert [p.name for p in files] == ["optimised.toml", "optimise.json", "optimise.png"]
    assert read_parameter_file(files[0], model.manifest)["k_s"] == 22000.0
    assert json.loads(files[1].read_text())["optimum"] == {"k_s": 22000.0}
    assert files[2].read_bytes()[:4] == b"\x89PNG"
