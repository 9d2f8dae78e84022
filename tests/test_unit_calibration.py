"""Unit tests of runtime/studies/calibration.py without its long runs: the scenario it writes reads back,
the runs it composes carry the unknowns, and its least squares finds a known answer of a stand-in model."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import vehicle_eom.runtime.studies.calibration as calibration
from vehicle_eom.runtime.inputs.maneuvers import Staircase
from vehicle_eom.runtime.inputs.scenario import load_scenario

VALUES = {"pedal_start": 0.05, "pedal_end": 0.1234, "duration": 4.5, "steps": 5, "alpha": 1.1, "q0": 1.05e-5,
          "q1": 1.6e-5, "v_final_1": 13.0, "v_final_2": 15.0}  # fmt: skip


def test_the_written_paper_scenario_reads_back_with_the_calibrated_values(tmp_path, monkeypatch):
    monkeypatch.setattr(calibration, "BUILTIN_DIR", tmp_path)
    path = calibration.write_paper_scenario(VALUES)
    assert path == str(tmp_path / "paper.toml")
    sc = load_scenario(tmp_path / "paper.toml")
    assert sc.duration == 10.0 and sc.initial_speed == 5.0
    stair = sc.inputs["phi_p"]
    assert isinstance(stair, Staircase)
    assert (stair.duration, stair.start_value, stair.end_value, stair.steps) == (4.5, 0.05, 0.1234, 5)
    assert sc.parameters == {"q0": 1.05e-5, "q1": 1.6e-5, "alpha": 1.1}
    assert "13.000 m/s (Approach 1) and 15.000 m/s (Approach 2)" in (tmp_path / "paper.toml").read_text()


def test_the_runs_carry_the_staircase_and_the_parameters(model):
    seen = {}

    class FakeSimulator:
        def __init__(self, approach):
            self.model, self.approach = model, approach

        def run_scenario(self, sc, p):
            seen[self.approach] = (sc, p)
            return {"approach": self.approach}

    base = load_scenario("paper")
    theta = (0.11, 3.5, 0.9, 1.2e-5, 1.4e-5)
    out = calibration._runs(theta, {"1": FakeSimulator("1"), "2": FakeSimulator("2")}, base)
    assert out == {"1": {"approach": "1"}, "2": {"approach": "2"}}
    for a in ("1", "2"):
        sc, p = seen[a]
        assert sc.inputs["phi_p"] == Staircase(0.0, 3.5, calibration.PEDAL_START, 0.11, calibration.STEPS)
        values = dict(zip(model.parameter_names, p))
        assert (values["alpha"], values["q0"], values["q1"]) == (0.9, 1.2e-5, 1.4e-5)
    assert base.inputs["phi_p"] != seen["1"][0].inputs["phi_p"]  # the base scenario is left alone


def test_calibrate_finds_the_known_answer_of_a_linear_stand_in(monkeypatch):
    """v_final of each approach linear in the unknowns: the residuals vanish at one known point."""
    answer = {"pedal_end": 0.12, "duration": 4.0, "alpha": 1.0, "q0": 1.1e-5, "q1": 1.5e-5}

    def fake_runs(theta, sims, base):
        pedal_end, duration, alpha, q0, q1 = theta
        v1 = 13.0 + 40.0 * (pedal_end - 0.12) + 0.1 * (duration - 4.0)
        v2 = 15.0 + 30.0 * (pedal_end - 0.12) + 2e5 * (q1 - 1.5e-5) + 0.2 * (alpha - 1.0)
        return {"1": {"v": np.array([5.0, v1]), "q_c": np.array([1.1e-5])}, "2": {"v": np.array([5.0, v2])}}

    monkeypatch.setattr(calibration, "_runs", fake_runs)
    monkeypatch.setattr(calibration, "prepare", lambda *a, **k: (None, SimpleNamespace(), None, None))
    monkeypatch.setattr(calibration, "Simulator", lambda model: None)
    got = calibration.calibrate(verbose=False)
    for k, v in answer.items():
        assert got[k] == pytest.approx(v, rel=1e-6), k
    assert got["v_final_1"] == pytest.approx(13.0, abs=1e-6) and got["v_final_2"] == pytest.approx(15.0, abs=1e-6)
    assert got["cost"] < 1e-10 and got["steps"] == calibration.STEPS
