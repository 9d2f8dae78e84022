"""Clutch, idle governor and the longitudinal procedures (braking to standstill, 0-100 km/h),
against independent answers: the engine maps solved by hand for the idle speed, the
double integral of the run's own deceleration, the gear kinematics of a locked clutch."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid
from scipy.optimize import brentq

import vehicle_eom as ve
from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.inputs.maneuvers import Constant
from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.model import load_model


@pytest.fixture(scope="module")
def braking():
    return ve.procedures.braking()


@pytest.fixture(scope="module")
def launch():
    return ve.procedures.acceleration()


def _idle_speed_by_hand(P):
    """The crank speed at which the governed engine's torque is zero (eq 14-16 and the governor law
    with its band as the README states it, written out here; the full-load cap's smoothing width
    taken to zero)."""

    def governed_pedal(demand, pedal=0.0):
        u = min(max((demand - pedal) / P["phi_gov_eps"], 0.01), 0.99)
        return pedal + (demand - pedal) * (1 - math.tanh((1 / u - 1 / (1 - u)) / 2)) / 2

    def torque(w):
        phi = governed_pedal(P["k_gov"] * (math.pi * P["n_idle"] / 30 - w))
        h, wp = P["i_r"] * phi, P["i_p"] * w
        q = P["b1"] + P["b2"] * wp + P["b3"] * h + P["b4"] * wp**2 + P["b5"] * h**2 + P["b6"] * wp * h
        return P["a1"] + P["a2"] * q + P["a3"] * w + P["a4"] * q**2 + P["a5"] * w**2 + P["a6"] * q * w

    return brentq(torque, 0.5 * math.pi * P["n_idle"] / 30, math.pi * P["n_idle"] / 30)


def test_a_car_at_rest_with_the_clutch_open_idles_and_stays_at_rest():
    model = load_model("a1-mf")
    sim = Simulator(model)
    P = model.defaults()
    sol = sim.run(inputs={"clutch": Constant(0.0), "M_b": Constant(500.0)}, parameters=model.pack_parameters({}),
                  duration=5.0, output_step=0.05, initial_speed=0.0)  # fmt: skip
    w_idle = _idle_speed_by_hand(P)
    assert sol["omega_d"][0] == pytest.approx(w_idle, rel=1e-3)  # the trim idles the engine
    assert np.ptp(sol["omega_d"]) < 1e-6 * w_idle  # and it stays there
    assert 0 < P["n_idle"] - sol["n_d"][-1] < 20  # the governor's droop, a few rpm
    assert np.max(np.abs(sol["x_c"] - sol["x_c"][0])) < 1e-9 and np.max(np.abs(sol["vx_b"])) < 1e-6
    assert np.max(np.abs(sol["M_c"])) < 1e-9  # an open clutch carries nothing


def test_above_idle_with_the_pedal_released_the_governor_adds_no_fuel():
    """A coast in 3rd gear from 20 m/s, pedal at 0: the engine runs far above idle, so the
    governor's demand is below the pedal and the rack is exactly 0; the run is the run of
    an engine without a governor (k_gov = 0) to round-off."""
    model = load_model("a1-mf")
    sim = Simulator(model)
    inputs = {"phi_p": Constant(0.0), "gear": Constant(3.0)}

    def coast(**values):
        return sim.run(inputs=inputs, parameters=model.pack_parameters(values), duration=4.0, output_step=0.1,
                       initial_speed=20.0)  # fmt: skip

    governed, ungoverned = coast(), coast(k_gov=0.0)
    assert governed["n_d"].min() > model.defaults()["n_idle"] + 500  # far above the governor's band
    assert np.all(governed["h"] == 0.0)  # no fuel at all, not a smoothed remainder
    for name in ("v", "x_c", "n_d"):
        assert np.max(np.abs(governed[name] - ungoverned[name])) <= 1e-12 * max(1.0, np.max(np.abs(ungoverned[name])))


def test_braking_to_standstill_stops_and_the_distance_is_the_integral_of_the_deceleration(braking):
    k = braking.kpis
    assert list(k) == list(ve.procedures.PROCEDURES["braking"].kpis)  # the record lists every KPI
    sol = braking.runs["braking"]
    P = braking.data["car"].values
    assert k["stopped"] and k["movement_last_second"] < 1e-3 and k["max_wheel_rollback"] < 5e-3
    # the body pitching back at rest is not reversing
    assert "vehicle reversing" not in {w["kind"] for w in sol.summary()["warnings"]}
    # the clutch opened near idle and the engine idles at rest, never below 0 rpm
    assert sol["clutch"][0] > 0.999 and sol["clutch"][-1] < 1e-3
    assert abs(k["engine_speed_at_rest_rpm"] - P["n_idle"]) < 20 and k["min_engine_speed_rpm"] > 0.9 * P["n_idle"]
    # stopping distance: the double integral of the run's own body-axis deceleration
    t0, t1 = braking.data["brake_onset"], braking.data["t_stop"]
    m = (sol.t >= t0 - 1e-9) & (sol.t <= t1)
    t = sol.t[m]
    v = np.interp(t0, sol.t, sol["vx_b"]) + cumulative_trapezoid(sol["ax_b"][m], t, initial=0.0)
    s = float(cumulative_trapezoid(v, t)[-1]) + float(np.interp(t1, sol.t, sol["vx_b"])) * 0  # v(t_stop) ~ 0
    assert k["stopping_distance"] == pytest.approx(s, rel=5e-3)
    # the brake torque was set for 6 m/s^2: MFDD is that, less the wheels' share of inertia
    assert k["mean_fully_developed_deceleration"] == pytest.approx(6.0, rel=0.05)


def test_braking_with_the_clutch_held_closed_stalls_the_engine(braking):
    """Without the driver's clutch control the engine is dragged below idle: the logic is what keeps it running."""
    from vehicle_eom.runtime.driver import ClosedLoop, Straight
    from vehicle_eom.runtime.procedures.common import run

    car = braking.data["car"]
    loop = ClosedLoop(path=Straight(), speed_control=False, clutch_control=False)
    sol = braking.runs["braking"]
    inputs = {"gear": Constant(braking.settings["gear"]), "phi_p": Constant(0.0), "clutch": Constant(1.0),
              "M_b": Constant(braking.settings["brake_torque_Nm"])}  # fmt: skip
    held = run(car, loop, inputs, float(sol.t[-1]), float(sol["v"][0]), dt=0.01)
    assert np.min(held["n_d"]) < 0.5 * car.values["n_idle"]


def test_launch_from_rest_and_0_100_with_shifts(launch):
    k = launch.kpis
    assert list(k) == list(ve.procedures.PROCEDURES["acceleration"].kpis)  # the record lists every KPI
    sol = launch.runs["acceleration"]
    P = launch.data["car"].values
    assert sol["v"][0] < 1e-2 and sol["gear"][0] == 1  # from standstill in first gear
    assert 6.0 < k["time_0_100_s"] < 20.0 and k["shifts"] == 3
    assert k["engine_speed_at_shifts_rpm"] == pytest.approx([4500.0] * 3, rel=0.01)
    assert list(np.unique(sol["gear"])) == [1, 2, 3, 4]
    assert k["min_engine_speed_rpm"] > 0.9 * P["n_idle"]  # the engine never stalls
    # the speed crosses 100 km/h at the KPI's time
    assert np.interp(k["time_0_100_s"], sol.t, sol["v"]) == pytest.approx(100 / 3.6, rel=1e-3)
    # the clutch slipped at the launch and at each shift, and was locked in between: there the
    # crank turns with the driven wheels through the gear ratio
    assert np.max(np.abs(sol["omega_cl"][sol.t < 0.5])) > 10
    settled = sol.t > 1.5  # the launch's shuffle has died out, and 1.5 s after each shift
    for ts in k["shift_times_s"]:
        settled &= (sol.t < ts) | (sol.t > ts + 1.5)
    locked = (np.abs(sol["omega_cl"]) < 1e-3) & settled
    ratio = np.array([P[f"i_g{int(g)}"] for g in sol["gear"][locked]]) * P["i_0"]
    wheels = (sol["omega_w3"][locked] + sol["omega_w4"][locked]) / 2
    assert locked.sum() > 200
    # up to the twist rate of the driveline's shuffle mode (0.6 % in first gear)
    assert np.max(np.abs(sol["omega_d"][locked] / (ratio * wheels) - 1)) < 1e-2
    # the clutch's slip work is positive and of the launch's order: half the crank's
    # power over the slip time, bounded by the engine's work
    W_cl = float(cumulative_trapezoid(sol["P_cl"], sol.t)[-1])
    W_e = float(cumulative_trapezoid(sol["M_e"] * sol["omega_d"], sol.t)[-1])
    assert 0 < W_cl < 0.2 * W_e


def test_longitudinal_procedures_refuse_approach_2():
    with pytest.raises(ve.ParameterError, match="Approach 2"):
        ve.procedures.braking(approach="2")


def test_procedure_command_runs_braking(tmp_path, capsys):
    assert main(["procedure", "braking", "--speed", "60", "--out", str(tmp_path)]) == 0
    kpis = json.loads((tmp_path / "kpis.json").read_text())
    assert {"stopping_distance", "mean_fully_developed_deceleration", "stopped"} <= set(kpis) and kpis["stopped"]
    assert (tmp_path / "braking.png").stat().st_size > 10_000
    assert "speed_kmh: 60" in (tmp_path / "report.md").read_text()
    assert main(["procedure", "step-steer", "--deceleration", "5", "--out", str(tmp_path / "x")]) == 2


@pytest.mark.slow
def test_stopping_distance_gradient_equals_central_differences_of_the_procedure(braking):
    """Adjoints and the implicit-function theorem on the stop, against the procedure rerun at p +- h
    (its brake torque m r_w a set anew each time)."""
    g = ve.procedures.braking_gradient(braking, free=["r_w", "w_x", "mu", "brake_front", "m"])
    assert g["value"] == pytest.approx(braking.kpis["stopping_distance"], rel=1e-6)
    P = braking.data["car"].values
    # mu moves the stop by 0.5 mm at a step of 0.1 %, inside the run's own noise: it takes 1 %
    for n, tol in (("r_w", 1e-2), ("w_x", 1e-2), ("mu", 1e-2), ("brake_front", 1e-2), ("m", 2e-2)):
        h = (1e-2 if n == "mu" else 1e-3) * P[n]
        up = ve.procedures.braking(params={n: P[n] + h}).kpis["stopping_distance"]
        down = ve.procedures.braking(params={n: P[n] - h}).kpis["stopping_distance"]
        assert g["gradient"][n] == pytest.approx((up - down) / (2 * h), rel=tol), n


@pytest.mark.slow
def test_optimise_meets_a_stopping_distance_target():
    """The README's optimise example: the optimum and the number of evaluations it quotes."""
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    quoted = re.search(r"the drag coefficient, 0\.42 →\s+([0-9.]+) kg/m, in (\d+) evaluations", readme)
    assert quoted, "the README's optimise example lost its figures"
    res = ve.optimise("braking", {"stopping_distance": 62.0}, ["w_x"], progress=None)
    assert res.success and res.kpis["stopping_distance"] == pytest.approx(62.0, rel=1e-3)
    assert res.start["w_x"] == 0.42 and res.optimum["w_x"] > 1.0  # more drag: a shorter stop
    assert f"{res.optimum['w_x']:.4g}" == quoted.group(1) and len(res.history) == int(quoted.group(2))


@pytest.mark.slow
def test_a_retried_restart_leaves_no_solver_noise(capsys):
    """The BMW's launch restarts once where IDACalcIC's line search gives up (the retry
    succeeds): its note is held back; compile notices still pass."""
    import sys

    from vehicle_eom.runtime.integrate.segments import held_stderr

    with held_stderr() as held:
        print("compiling f with gcc (once)", file=sys.stderr)
        print("The linesearch algorithm failed with too small a step.", file=sys.stderr)
    err = capsys.readouterr().err
    assert "compiling f" in err and "linesearch" not in err and "linesearch" in held()
    res = ve.procedures.acceleration(params=ve.procedures.published_vehicle())
    assert res.kpis["shifts"] >= 2 and "linesearch" not in capsys.readouterr().err
