"""A road in a run: a scenario's [road] table, --road FILE and road= of the public functions."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.errors import ParameterError, ScenarioError

SCENARIO = """
[scenario]
name = "split-brake"
duration = 1.2
output_step = 0.05
initial_speed = 15.0

[inputs]
gear = 2

[inputs.M_b]
kind = "step"
t_step = 0.2
before = 0.0
after = 1500.0
"""


def _write(path, text):
    path.write_text(text)
    return path


def test_a_scenario_road_runs_and_its_mu_road_columns_show_the_split(tmp_path):
    road = '\n[road]\nkind = "split_mu"\nmu_left = 0.8\nmu_right = 0.3\n'
    sc = _write(tmp_path / "split.toml", SCENARIO + road)
    sol = ve.simulate(sc, compiled=False)
    assert "+road(split_mu)" in sol.meta["variant"]
    # 1 fl, 2 fr, 3 rl, 4 rr: left wheels on y > 0
    for i, want in ((1, 0.8), (2, 0.3), (3, 0.8), (4, 0.3)):
        assert np.allclose(sol[f"mu_road{i}"], want)
    assert np.allclose(sol["z_road1"], 0.0)
    # the split pulls the car towards the high-friction side (left, yaw > 0); an even road does not
    even = ve.simulate(sc, compiled=False, road=ve.Road.of(kind="split_mu", mu_left=0.55, mu_right=0.55))
    assert sol["psi"][-1] > 0.01 > abs(even["psi"][-1]) * 10


def test_road_keyword_wins_over_the_scenario_road_and_reuses_the_model(tmp_path):
    from vehicle_eom.runtime.choice import MODELS, ModelChoice
    from vehicle_eom.runtime.road.compose import road_parameters

    sc = ve.load_scenario(_write(tmp_path / "s.toml", SCENARIO + '[road]\nkind = "split_mu"\nmu_left = 0.9\n'))
    a = ModelChoice(compiled=False).resolve(sc)
    b = ModelChoice(compiled=False, road=ve.Road.of(kind="split_mu", mu_left=0.4, mu_right=0.6)).resolve(sc)
    assert a.model is b.model  # one kind, one grid: one composed model (and one compiled library)
    assert MODELS.road(ve.load_model("a1-mf"), ve.Road.of(kind="split_mu", mu_right=0.1)) is a.model
    for r, road in ((a, sc.road), (b, b.choice.road)):  # each run packs its own road's data
        assert {n: r.values[n] for n in road_parameters(road)} == road_parameters(road)
    assert road_parameters(sc.road) != road_parameters(b.choice.road)
    sol = ve.simulate(sc, compiled=False, road=ve.Road.of(kind="split_mu", mu_left=0.4, mu_right=0.6))
    assert sol["mu_road1"][0] == pytest.approx(0.4) and sol["mu_road2"][0] == pytest.approx(0.6)


def test_road_option_on_simulate_writes_the_road_columns(tmp_path):
    from vehicle_eom.runtime.app.cli import main

    road = _write(tmp_path / "road.toml", '[road]\nkind = "mu_jump"\nposition = 8.0\nmu_before = 1.0\n'
                  'mu_after = 0.4\n')  # fmt: skip
    sc = _write(tmp_path / "s.toml", SCENARIO)
    out = tmp_path / "run"
    assert main(["simulate", "--scenario", str(sc), "--road", str(road), "--out", str(out), "--interpreted",
                 "--no-plots"]) == 0  # fmt: skip
    with open(out / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    for i in range(1, 5):
        assert f"z_road{i}" in rows[0] and f"mu_road{i}" in rows[0]
    x = np.array([float(r["x_c"]) for r in rows])
    mu = np.array([float(r["mu_road1"]) for r in rows])
    assert mu[0] == pytest.approx(1.0) and mu[-1] == pytest.approx(0.4)
    assert x[-1] > 8.0 + 2.0  # the front wheels passed the jump


def test_a_bad_road_key_names_the_file_and_the_key(tmp_path):
    from vehicle_eom.runtime.app.cli import main

    sc = _write(tmp_path / "bad.toml", SCENARIO + '[road]\nkind = "split_mu"\nmu_lefft = 0.8\n')
    with pytest.raises(ScenarioError, match=r"bad\.toml: \[road\]: the split_mu road has no key 'mu_lefft'"):
        ve.load_scenario(sc)
    road = _write(tmp_path / "road.toml", '[road]\nkind = "mu_jump"\npositon = 3.0\n')
    with pytest.raises(ParameterError, match=r"road\.toml: the mu_jump road has no key 'positon' \(keys: "):
        ve.read_road(road)
    good = _write(tmp_path / "good.toml", SCENARIO)
    assert main(["simulate", "--scenario", str(good), "--road", str(road), "--out", str(tmp_path / "o"),
                 "--interpreted"]) == 2  # fmt: skip
    with pytest.raises(ParameterError, match="road must be a Road"):
        ve.simulate(good, compiled=False, road=3)


def test_split_mu_braking_on_its_road_equals_scripted_factors_while_each_wheel_keeps_its_side():
    """The procedure's split_mu road against the per-wheel friction factors scripted by hand
    (mu_side / mu on each wheel): the same run while every wheel is on its own side's friction."""
    from vehicle_eom.runtime.driver import ClosedLoop
    from vehicle_eom.runtime.driver.closed_loop import gear_for_speed
    from vehicle_eom.runtime.driver.paths import Straight
    from vehicle_eom.runtime.inputs.maneuvers import Constant, Table
    from vehicle_eom.runtime.procedures.common import run, vehicle

    res = ve.procedures.split_mu_braking(mu_left=0.8, mu_right=0.2)
    side = {1: 0.8, 2: 0.2, 3: 0.8, 4: 0.2}
    for key, sol in res.runs.items():
        away = np.flatnonzero(np.any([np.abs(sol[f"mu_road{i}"] - m) > 1e-9 for i, m in side.items()], axis=0))
        end = sol.t[away[0] - 1] if len(away) else sol.t[-1]
        assert end > 1.0  # braking began at 0.5 s
        car = vehicle(abs=key == "abs")
        mu = car.values["mu"]
        loop = ClosedLoop(path=Straight(), speed_control=False, clutch_control=True, abs=key == "abs")
        sim, p = car.simulator(loop)
        full = float(p[sim.model.parameter_names.index("drv_M_b_max")])
        inputs = {"gear": Constant(gear_for_speed(car.values, 100 / 3.6)), "phi_p": Constant(0.0),
                  "clutch": Constant(1.0), "M_b": Table((0.5, 0.7), (0.0, full)),
                  **{f"mu_{w}": Constant(side[i] / mu) for i, w in enumerate(("fl", "fr", "rl", "rr"), 1)}}
        scripted = run(car, loop, inputs, float(end), 100 / 3.6, dt=0.01)
        n = len(scripted.t)
        for name in ("x_c", "y_c", "psi", "v"):
            assert np.max(np.abs(scripted[name] - sol[name][:n])) < 1e-5, (key, name)
