"""One way into model resolution (`ModelChoice.resolve`) and one composition of a run's model
(`ModelCache.compose`: the variant on its road, then the driver with the chassis controllers)."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime import driver as driver_module
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.integrate.simulator import Simulator

SCENARIO = """
[scenario]
name = "every-way-in"
duration = 1.0
output_step = 0.05
initial_speed = 15.0
vehicle = "commonroad_bmw320i"

[inputs]
gear = 3
delta_sw = 0.3

[inputs.M_b]
kind = "step"
t_step = 0.3
before = 0.0
after = 1200.0

[parameters]
i_s = 15.5

[road]
kind = "split_mu"
mu_left = 0.9
mu_right = 0.4
"""


@pytest.fixture
def runs(monkeypatch):
    """The packed parameter vector of every `Simulator.run`, in order."""
    seen = []
    run = Simulator.run

    def spy(self, **kwargs):
        seen.append(np.array(kwargs["parameters"], dtype=float))
        return run(self, **kwargs)

    monkeypatch.setattr(Simulator, "run", spy)
    return seen


def test_one_scenario_resolves_alike_through_every_way_in(tmp_path, runs):
    """A scenario with [parameters], a vehicle and a road: ve.simulate, `vehicle-eom simulate`,
    run.simulate_scenario, run.prepare, public.resolve and ModelChoice.resolve pack the same
    parameters (the vehicle's and the scenario's on the defaults, the road's data) and run alike."""
    from vehicle_eom.runtime.app.cli import main
    from vehicle_eom.runtime.inputs.vehicles import find_vehicle
    from vehicle_eom.runtime.public import resolve
    from vehicle_eom.runtime.road.compose import road_parameters
    from vehicle_eom.runtime.run import prepare, simulate_scenario

    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    sc = ve.load_scenario(path)
    r = ve.ModelChoice(compiled=False).resolve(path)
    assert r.variant == "a1-mf+road(split_mu)" and r.model.variant == r.variant
    bmw = find_vehicle("commonroad_bmw320i").parameters
    named = dict(zip(r.model.parameter_names, r.parameters))
    assert named["i_s"] == 15.5  # the scenario's [parameters] over the vehicle's
    assert all(named[n] == v for n, v in bmw.items() if n != "i_s" and n in named)
    assert all(named[n] == v for n, v in road_parameters(sc.road).items())

    packed = {"ModelChoice.resolve": r.parameters, "public.resolve": resolve(path, compiled=False)[2],
              "run.prepare": prepare(path, compiled=False)[2]}  # fmt: skip
    sol = ve.simulate(path, compiled=False)
    packed["ve.simulate"] = runs[-1]
    again = simulate_scenario(sc, compiled=False)
    packed["run.simulate_scenario"] = runs[-1]
    out = tmp_path / "run"
    assert main(["simulate", "--scenario", str(path), "--out", str(out), "--interpreted", "--no-plots"]) == 0
    packed["vehicle-eom simulate"] = runs[-1]
    for where, p in packed.items():
        assert np.array_equal(p, r.parameters), where
    assert np.array_equal(sol["v"], again["v"]) and np.array_equal(sol["psi"], again["psi"])
    with open(out / "timeseries.csv") as f:
        v_cli = np.array([float(row["v"]) for row in csv.DictReader(f)])
    assert np.allclose(v_cli, sol["v"], rtol=1e-9, atol=0)  # the CSV's 10 digits
    assert sol["mu_road2"][0] == pytest.approx(0.4)  # the road ran
    # the simulator runs packed parameters; what it would drop of the scenario is an error, never lost
    with pytest.raises(ParameterError, match=r"gives \[parameters\] and vehicle.*ve\.simulate"):
        r.simulator().run_scenario(sc)
    with pytest.raises(ParameterError, match=r"\[road\] \(split_mu\).*a1-mf does not carry.*ve\.simulate"):
        Simulator(ve.load_model("a1-mf")).run_scenario(sc, r.parameters)
    direct = r.simulator().run_scenario(sc, r.parameters)
    assert np.array_equal(direct["v"], sol["v"])


def test_a_model_given_on_its_road_is_not_composed_again(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    r = ve.ModelChoice(compiled=False).resolve(path)
    again = ve.ModelChoice(compiled=False).resolve(path, model=r.model)
    assert again.model is r.model and np.array_equal(again.parameters, r.parameters)
    with pytest.raises(ParameterError, match="runs on a split_mu road, not the mu_jump road"):
        ve.ModelChoice(compiled=False, road=ve.Road.of(kind="mu_jump", position=5.0)).resolve(path, model=r.model)


@pytest.fixture
def compositions(monkeypatch):
    """Every driver composition (`closed_loop_model`) as (the model it composes on, the loop), in a fresh cache."""
    from vehicle_eom.runtime import choice

    monkeypatch.setattr(choice, "MODELS", choice.ModelCache())
    calls = []
    compose = driver_module.closed_loop_model

    def spy(model, loop):
        calls.append((model.variant, loop))
        return compose(model, loop)

    monkeypatch.setattr(driver_module, "closed_loop_model", spy)
    return calls


def test_a_procedure_composes_the_chassis_controllers_once_with_its_driver(compositions):
    """A procedure's car with ESC: the controllers are composed with the run's driver on the bare
    variant, once; never alone as well (the resolution needs only their parameter table)."""
    from vehicle_eom.runtime.driver import ClosedLoop
    from vehicle_eom.runtime.inputs.maneuvers import Constant, Ramp
    from vehicle_eom.runtime.procedures.common import run, vehicle

    car = vehicle(esc=True, compiled=False)
    assert compositions == [] and car.model.variant == "a1-mf"
    assert car.values["esc_k_yaw"] > 0  # the controllers' parameters resolved with the car
    inputs = {"gear": Constant(3), "v_ref": Constant(20.0), "delta_sw": Ramp(0.2, 0.6, 0.0, 0.4)}
    sol = run(car, ClosedLoop(path=None, speed_control=True), inputs, 1.0, 20.0, dt=0.05)
    assert [(v, loop.speed_control, loop.esc) for v, loop in compositions] == [("a1-mf", True, True)]
    assert sol.meta["variant"] == "a1-mf+driver(speed,esc)"  # each layer once
    run(car, ClosedLoop(path=None, speed_control=True), inputs, 1.0, 20.0, dt=0.05)
    assert len(compositions) == 1  # kept


def test_sine_with_dwell_with_esc_equals_the_run_composed_by_hand(compositions):
    """The KPI of the procedure with ESC equals that of the same runs of the bare variant composed by
    hand with ESC (`closed_loop_model`, the model's default parameters) within 1e-9."""
    from vehicle_eom.runtime.driver import ClosedLoop, gear_for_speed
    from vehicle_eom.runtime.inputs.maneuvers import Constant, SineWithDwell

    A_deg, kmh, f, dwell, t0 = 24.658207703601626, 80.0, 0.7, 0.5, 1.0
    res = ve.procedures.sine_with_dwell(esc=True, steering_angle_0_3g_deg=A_deg, max_factor=2.0, compare=False,
                                        compiled=False)  # fmt: skip
    assert len(compositions) == 1 and compositions[0][0] == "a1-mf"  # the series' one model
    by_hand = driver_module.closed_loop_model(ve.load_model("a1-mf"), ClosedLoop(path=None, speed_control=False,
                                                                                  esc=True))  # fmt: skip
    sim = Simulator(by_hand, ve.SolverOptions(compiled=False))
    p = by_hand.pack_parameters({})
    v = kmh / 3.6
    gear = gear_for_speed(by_hand.defaults(), v)
    t_cos = t0 + 1 / f + dwell
    ratios = []
    for factor in (1.5, 2.0):
        inputs = {"gear": Constant(gear), "phi_p": Constant(0.0), "M_b": Constant(0.0),
                  "delta_sw": SineWithDwell(amplitude=factor * A_deg / 180 * math.pi, frequency=f, t_start=t0,
                                            dwell=dwell)}  # fmt: skip
        sol = sim.run(inputs=inputs, parameters=p, duration=t_cos + 2.5, output_step=0.005, initial_speed=v)
        r = sol["yaw_rate"]
        after = sol.t >= t0 + 0.75 / f
        peak = r[after][np.argmax(np.abs(r[after]))]
        ratios.append(np.interp(t_cos + 1.0, sol.t, r) / peak)
        if factor == 2.0:
            assert max(abs(sol[f"M_b_ctrl{i}"]).max() for i in (1, 2, 3, 4)) > 100.0  # the ESC acts
    assert res.kpis["yaw_rate_ratio_1s"] == pytest.approx(max(ratios), abs=1e-9)


def test_a_sweep_runs_the_car_of_its_model_choice(tmp_path):
    """sweep's workers resolve what the sweep resolved: ``vehicle=`` too (the car's parameters)."""
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.replace('vehicle = "commonroad_bmw320i"\n', "").split("[road]")[0])
    result = ve.sweep(path, {"mu": (0.8, 0.9)}, design="random", n=2, out=tmp_path / "sweep", output_step=0.5,
                      progress=False, vehicle="commonroad_vw_vanagon", compiled=False)  # fmt: skip
    design, ds = result
    for k, (mu,) in enumerate(design.samples):
        sol = ve.simulate(path, vehicle="commonroad_vw_vanagon", params={"mu": float(mu)}, compiled=False)
        assert float(ds["v"][k, -1]) == pytest.approx(sol["v"][-1], rel=1e-9)
    plain = ve.simulate(path, params={"mu": float(design.samples[0, 0])}, compiled=False)
    assert abs(plain["v"][-1] - float(ds["v"][0, -1])) > 1e-3  # another car
