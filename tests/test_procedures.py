"""The closed-loop driver and the standard test procedures, against independent answers:
the linear single-track model built from each run's own cornering stiffnesses, analytic
cone clearances, central differences of closed-loop runs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.driver import Circle, ClosedLoop, LaneChange, Straight, closed_loop_model, gear_for_speed
from vehicle_eom.runtime.inputs.maneuvers import Constant, Step
from vehicle_eom.runtime.inputs.scenario import Scenario
from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
from vehicle_eom.runtime.procedures import single_track
from vehicle_eom.runtime.procedures.avoidance import cone_clearance
from vehicle_eom.runtime.procedures.common import G, response_times, vehicle

DEG = 180 / math.pi


@pytest.fixture(scope="module")
def car():
    return vehicle()


@pytest.fixture(scope="module")
def ssc():
    return ve.procedures.steady_state_circular()


@pytest.fixture(scope="module")
def step():
    return ve.procedures.step_steer()


def test_the_records_list_every_kpi_the_procedures_return(ssc, step):
    """Each KPI of a result has a unit and description in its procedure's record, in the result's order
    (the other five are checked where their runs are, here and in test_driveline)."""
    for res in (ssc, step):
        assert list(res.kpis) == list(ve.procedures.PROCEDURES[res.name].kpis)
        assert all(res.units[k] for k in res.kpis)


def _window(sol, mask):
    k = mask
    return {
        "v": float(np.mean(sol["v"][k])),
        "vx": float(np.mean(sol["vx_b"][k])),
        "vy": float(np.mean(sol["vy_b"][k])),
        "r": float(np.mean(sol["yaw_rate"][k])),
        "ay": float(np.mean(sol["ay_b"][k])),
        "delta_sw": float(np.mean(sol["delta_sw"][k])),
    }


def test_steady_state_circular_agrees_with_the_single_track_model(ssc, car):
    """Understeer and sideslip gradients against the single-track model of the run's own
    effective stiffnesses at a_y = 1 m/s^2 (the KPI is a slope over 0.5..2 m/s^2)."""
    sol = ssc.runs["circle"]
    ay = sol["v"] * sol["yaw_rate"]
    track = single_track(car, _window(sol, ssc.data["on"] & (np.abs(ay - 1.0) < 0.05)))
    K = track.understeer * DEG * G
    assert ssc.kpis["understeer_gradient_deg_per_g"] == pytest.approx(K, rel=0.05)
    beta = -track.m * track.a / (track.L * track.C_r) * DEG * G  # d beta / d a_y at constant radius
    assert ssc.kpis["sideslip_gradient_deg_per_g"] == pytest.approx(beta, rel=0.1)
    assert 0 < ssc.kpis["understeer_gradient_deg_per_g"] < 6  # an understeering passenger car
    assert ssc.kpis["roll_gradient_deg_per_g"] > 0  # rolls outward
    mu_g = car.values["mu"] * car.values["g"]
    assert 0.75 * mu_g < ssc.kpis["max_lateral_acceleration"] < 1.05 * mu_g


def test_step_steer_agrees_with_the_single_track_model(step):
    sol, track, v = step.runs["step"], step.data["single_track"], step.data["speed"]
    assert step.kpis["yaw_rate_gain"] == pytest.approx(track.yaw_gain(v), rel=0.05)
    r_lin, ay_lin = track.step(v, sol.t, sol["delta_sw"])
    k = sol.t >= step.data["t_step"] - 0.5
    t_lin, _, _ = response_times(sol.t[k], sol["delta_sw"][k], r_lin[k], step.data["t_step"])
    assert step.kpis["yaw_rate_response_time_s"] == pytest.approx(t_lin, rel=0.10)
    # the steady state reached is the one asked for
    assert np.mean((sol["v"] * sol["yaw_rate"])[-50:]) == pytest.approx(4.0, rel=0.01)
    assert 0.1 < step.kpis["yaw_rate_response_time_s"] < step.kpis["yaw_rate_peak_time_s"] < 1.5


def test_frequency_response_agrees_with_the_single_track_model():
    res = ve.procedures.frequency_response(frequencies=(0.1, 0.5, 1.0, 2.0))
    assert list(res.kpis) == list(ve.procedures.PROCEDURES[res.name].kpis)  # the record lists every KPI
    f, Hr, track, v = res.data["f"], res.data["yaw_rate"], res.data["single_track"], res.data["speed"]
    g0 = res.kpis["yaw_rate_steady_gain"]
    assert abs(Hr[0]) / g0 == pytest.approx(1.0, abs=0.03)  # 0.1 Hz is quasi-steady
    Lr, _ = track.response(v, f)
    Lr0, _ = track.response(v, np.array([1e-4]))
    k1 = list(f).index(1.0)
    assert res.kpis["yaw_rate_gain_1hz_ratio"] == pytest.approx(abs(Lr[k1]) / abs(Lr0[0]), rel=0.10)
    assert res.kpis["yaw_rate_phase_1hz_deg"] == pytest.approx(np.angle(Lr[k1]) * DEG, abs=6.0)
    assert res.kpis["yaw_rate_phase_1hz_deg"] < 0


def test_the_speed_control_settles_without_windup(car):
    loop = ClosedLoop(path=Straight(), speed_control=True)
    sim, p = car.simulator(loop)
    gear = gear_for_speed(car.values, 20.0)
    small = sim.run(inputs={"gear": Constant(gear), "v_ref": Step(2.0, 18.0, 20.0)}, parameters=p,
                    duration=25.0, output_step=0.05, initial_speed=18.0)  # fmt: skip
    assert small["v"][-1] == pytest.approx(20.0, abs=0.05)
    assert small["v"].max() < 20.0 + 0.1 * 2.0
    # a step the pedal cannot follow (saturated for seconds): back-calculation limits the overshoot
    big = sim.run(inputs={"gear": Constant(gear), "v_ref": Step(2.0, 15.0, 25.0)}, parameters=p,
                  duration=40.0, output_step=0.05, initial_speed=15.0)  # fmt: skip
    assert np.max(np.tanh(np.abs(big["drive_command"]))) > 0.7  # it did saturate
    assert big["v"][-1] == pytest.approx(25.0, abs=0.05)
    assert big["v"].max() < 25.0 + 0.1 * 10.0
    # a trimmed start is steady: the speed does not move before the step
    assert np.abs(small["v"][small.t < 2.0] - 18.0).max() < 1e-3


def test_the_driver_returns_to_a_straight_path(car):
    loop = ClosedLoop(path=Straight(y0=0.5), speed_control=True)
    sim, p = car.simulator(loop)
    sol = sim.run(inputs={"gear": Constant(3), "v_ref": Constant(15.0)}, parameters=p, duration=12.0,
                  output_step=0.05, initial_speed=15.0)  # fmt: skip
    e = sol["e_path"]
    assert e[0] == pytest.approx(-0.5)
    assert abs(e[-1]) < 0.01 and np.abs(e[sol.t > 6]).max() < 0.05
    assert np.max(e) < 0.5 * 0.2  # well damped: overshoot below 20 %


def test_closed_loop_sensitivities_match_central_differences(car):
    """The closed loop is one DAE: IDAS sensitivities of v and y_c with respect to a driver
    gain and a vehicle parameter against central differences of tight-tolerance runs."""
    from vehicle_eom.runtime.studies.sensitivity import local_sensitivities

    cm = closed_loop_model(car.model, ClosedLoop(path=Circle(60.0), speed_control=True))
    p = cm.pack_parameters({n: v for n, v in car.values.items()})
    sc = Scenario(name="closed", duration=3.0, output_step=0.5, initial_speed=12.0,
                  inputs={"gear": Constant(3), "v_ref": Step(1.0, 12.0, 14.0)})  # fmt: skip
    names = ["drv_K_p", "drv_T_p", "mu"]
    r = local_sensitivities(Simulator(cm, SolverOptions(rtol=1e-8, atol=1e-8)), sc, p, ["v", "y_c"], names, dt=0.5)
    ref = Simulator(cm, SolverOptions(rtol=1e-11, atol=1e-12))
    for j, n in enumerate(names):
        k = cm.parameter_names.index(n)
        h = 1e-4 * abs(p[k])
        runs = []
        for s in (1, -1):
            q = p.copy()
            q[k] += s * h
            runs.append(ref.run(inputs=sc.inputs, parameters=q, duration=3.0, output_step=0.5, initial_speed=12.0))
        for out in ("v", "y_c"):
            sel = np.searchsorted(runs[0].t, r["t"] - 1e-9)
            fd = ((runs[0][out] - runs[1][out]) / (2 * h))[sel]
            got = r["dy_dp"][out][:, j]
            assert np.abs(got - fd).max() <= 1e-4 * max(np.abs(fd).max(), 1e-6), (n, out)


def test_cone_clearance_of_a_straight_run_is_the_half_lane_margin(car):
    """A car on y = 0 through the layout: at lane 1's cones the clearance is (lane - car) / 2."""
    path = LaneChange(width=1.8)

    class Run:
        t = np.linspace(0, 3, 301)

        def state(self, name):
            return {"x_c": 15 + 10 * self.t, "y_c": 0 * self.t, "psi": 0 * self.t}[name]

    sol = Run()
    # lane 1 only: the car stops before lane 3
    lane1 = LaneChange(width=1.8)
    clear, where = cone_clearance(sol, lane1, 2.0, 2.4, 1.8)
    w1 = path.sections["lane1"][3]
    assert clear == pytest.approx((w1 - 1.8) / 2)
    assert where[0] in (path.sections["lane1"][0], path.sections["lane1"][1])


def test_double_lane_change_passes_slowly_and_fails_fast():
    res = ve.procedures.double_lane_change(speed_kmh=60.0)
    assert list(res.kpis) == list(ve.procedures.PROCEDURES[res.name].kpis)  # the record lists every KPI
    assert res.kpis["passed"] and res.kpis["min_cone_clearance"] > 0
    assert 60.0 <= res.kpis["max_passed_speed_kmh"] < 110.0
    fast = ve.procedures.double_lane_change(speed_kmh=res.kpis["max_passed_speed_kmh"] + 8.0, bisection=(50.0, 51.0))
    assert not fast.kpis["passed"]


def test_sine_with_dwell_angle_for_0_3_g_matches_the_single_track_model(car):
    res = ve.procedures.sine_with_dwell(max_factor=2.0)
    assert list(res.kpis) == list(ve.procedures.PROCEDURES[res.name].kpis)  # the record lists every KPI
    sis = res.runs["slowly_increasing_steer"]
    ay = sis["ay_b"]
    track = single_track(car, _window(sis, np.abs(ay - 0.2 * G) < 0.05))
    v = 80 / 3.6
    a_y = 0.3 * G
    expected = track.i_s * (track.L * a_y / v**2 + track.understeer * a_y)
    assert res.kpis["steering_angle_0_3g_deg"] == pytest.approx(expected * DEG, rel=0.05)
    # small amplitudes: the yaw rate dies out after the steer (stable), the car moves aside
    assert res.kpis["yaw_rate_ratio_1s"] < 0.35
    assert all(row[3] > 0.5 for row in res.data["rows"])  # left first: the car moves to the left


def test_procedure_command_writes_kpis_charts_and_report(tmp_path, capsys):
    assert main(["procedure", "step-steer", "--speed", "60", "--out", str(tmp_path)]) == 0
    kpis = json.loads((tmp_path / "kpis.json").read_text())
    assert set(kpis) >= {"yaw_rate_response_time_s", "yaw_rate_peak_time_s", "yaw_rate_overshoot",
                         "lateral_acceleration_response_time_s", "yaw_rate_gain"}  # fmt: skip
    assert kpis["units"] == {k: ve.procedures.PROCEDURES["step-steer"].kpi(k).unit for k in kpis if k != "units"}
    assert (tmp_path / "step_steer.png").stat().st_size > 10_000
    report = (tmp_path / "report.md").read_text()
    assert "ISO 7401" in report and "speed_kmh: 60" in report
    assert "| yaw_rate_gain |" in report and "| 1/s | steady yaw rate" in report  # units from the record
    out = capsys.readouterr().out
    assert "yaw_rate_gain" in out


@pytest.mark.parametrize(
    "args",
    [
        ["step-steer", "--speed", "500"],
        ["step-steer", "--radius", "50"],
        ["steady-state-circular", "--speed", "80"],
        ["steady-state-circular", "--radius", "2"],
        ["step-steer", "--dof", "variable"],
    ],
)
def test_procedure_errors_exit_2_with_one_line(args, tmp_path, capsys):
    assert main(["procedure", *args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1


def test_step_steer_kpi_gradient_equals_central_differences_of_the_kpi(step, tmp_path):
    """The yaw-rate gain's gradient (adjoints + the implicit-function theorem on the amplitude
    search) against central differences of the whole procedure, and its analytic i_s part:
    at a fixed steady a_y the amplitude scales with i_s, so (i_s/g) dg/di_s = -1."""
    from vehicle_eom.runtime.procedures import save_kpi_gradient, step_steer_gradient

    g = step_steer_gradient(step, free=["mu", "m", "i_s", "a"])
    assert g["value"] == pytest.approx(step.kpis["yaw_rate_gain"], rel=1e-4)
    base = step.data["car"].values
    for name in ("mu", "m"):
        h = 1e-3 * base[name]
        k = [ve.procedures.step_steer(params={name: base[name] + s * h}).kpis["yaw_rate_gain"] for s in (1, -1)]
        assert g["gradient"][name] == pytest.approx((k[0] - k[1]) / (2 * h), rel=1e-3), name
    assert g["normalised"]["i_s"] == pytest.approx(-1.0, abs=0.01)
    files = save_kpi_gradient(g, tmp_path)
    assert [f.name for f in files] == ["kpi_gradients.json", "kpi_gradients.png"]
    assert json.loads(files[0].read_text())["yaw_rate_gain"]["not_differentiated"]


def test_a_procedures_kpi_gradient_leaves_out_g_and_the_road_slopes_unless_asked(step):
    record = ve.procedures.PROCEDURES["step-steer"]
    default = record.gradients(step, kpis=["yaw_rate_gain"])["yaw_rate_gain"]
    assert not {"g", "alpha_x", "alpha_y"} & set(default["gradient"]) and "m" in default["gradient"]
    every = record.gradients(step, kpis=["yaw_rate_gain"], settings=True)["yaw_rate_gain"]
    assert set(every["gradient"]) == set(default["gradient"]) | {"g", "alpha_x", "alpha_y"}
    assert every["gradient"]["m"] == pytest.approx(default["gradient"]["m"], rel=1e-9)
    assert {"alpha_x", "alpha_y"} <= set(every["reference_values"])  # at zero: normalised by a reference


@pytest.mark.slow
def test_understeer_gradient_kpi_gradient_equals_central_differences_of_the_procedure(ssc):
    from vehicle_eom.runtime.procedures import steady_state_circular_gradient

    g = steady_state_circular_gradient(ssc, free=["mu", "b", "k_s"])
    assert g["value"] == pytest.approx(ssc.kpis["understeer_gradient_deg_per_g"], rel=2e-3)  # 40 of the samples
    base = ssc.data["car"].values
    for name in ("mu", "b"):
        h = 1e-3 * base[name]
        k = [ve.procedures.steady_state_circular(params={name: base[name] + s * h}).kpis[
            "understeer_gradient_deg_per_g"] for s in (1, -1)]  # fmt: skip
        assert g["gradient"][name] == pytest.approx((k[0] - k[1]) / (2 * h), rel=1e-2), name
    assert g["gradient"]["b"] > 0  # the centre of mass forward (b up): more understeer


@pytest.mark.slow
def test_sine_with_dwell_kpi_gradient_equals_central_differences_of_the_kpi():
    """yaw_rate_ratio_1s's gradient (adjoints in the worst run) against the procedure rerun at
    p +- h with the same A (``steering_angle_0_3g_deg``)."""
    res = ve.procedures.sine_with_dwell()
    g = ve.procedures.sine_with_dwell_gradient(res, free=["mu", "I_zz", "B_mf"])
    assert g["value"] == pytest.approx(res.kpis["yaw_rate_ratio_1s"], rel=1e-4)
    P, A = res.data["car"].values, res.data["A"] * DEG
    for n in ("mu", "I_zz", "B_mf"):
        h = 1e-3 * P[n]
        up, down = (ve.procedures.sine_with_dwell(params={n: P[n] + s * h}, steering_angle_0_3g_deg=A)
                    .kpis["yaw_rate_ratio_1s"] for s in (1, -1))  # fmt: skip
        assert g["gradient"][n] == pytest.approx((up - down) / (2 * h), rel=1e-2), n


@pytest.mark.slow
def test_step_steer_crossing_time_gradients_equal_central_differences_of_the_kpis(step, tmp_path):
    """Response times (implicit-function theorem on the 90 % crossing) and the overshoot, against
    the procedure rerun at p +- h with the same steering step (``steering_angle_deg``)."""
    from vehicle_eom.runtime.procedures import PROCEDURES, save_kpi_gradient

    G = PROCEDURES["step-steer"].gradients(step, free=["mu", "I_zz", "m", "B_mf"],
                                           kpis=["yaw_rate_response_time_s", "yaw_rate_overshoot",
                                                 "lateral_acceleration_response_time_s"])  # fmt: skip
    assert set(G) == {"yaw_rate_response_time_s", "yaw_rate_overshoot", "lateral_acceleration_response_time_s"}
    P, A = step.data["car"].values, step.data["amplitude"] * DEG
    for n in ("mu", "I_zz", "m", "B_mf"):
        h = 1e-3 * P[n]
        up, down = (ve.procedures.step_steer(params={n: P[n] + s * h}, steering_angle_deg=A).kpis for s in (1, -1))
        for k, g in G.items():
            assert g["value"] == pytest.approx(step.kpis[k], rel=1e-3)
            assert g["gradient"][n] == pytest.approx((up[k] - down[k]) / (2 * h), rel=1e-2, abs=1e-9), (k, n)
    files = save_kpi_gradient(G, tmp_path)
    assert set(json.loads(files[0].read_text())) == set(G) and files[1].stat().st_size > 20_000


@pytest.mark.slow
def test_frequency_response_kpi_gradients_equal_central_differences_of_the_kpis():
    """1 Hz gain ratio and phase: adjoints of the fit samples and the steady samples, against the
    procedure rerun at p +- h with the same amplitude (h = 1 % of p: the runs' own integration
    noise would dominate a smaller step)."""
    res = ve.procedures.frequency_response(frequencies=(1.0,))
    G = ve.procedures.PROCEDURES["frequency-response"].gradients(res, free=["mu", "I_zz", "m", "B_mf"])
    assert list(G) == ["yaw_rate_gain_1hz_ratio", "yaw_rate_phase_1hz_deg"]
    P, A = res.data["car"].values, res.data["amplitude"] * DEG
    for k, g in G.items():
        assert g["value"] == pytest.approx(res.kpis[k], rel=1e-3)
    for n in ("mu", "I_zz", "m", "B_mf"):
        h = 1e-2 * P[n]
        up, down = (ve.procedures.frequency_response(params={n: P[n] + s * h}, steering_angle_deg=A,
                                                     frequencies=(1.0,)).kpis for s in (1, -1))  # fmt: skip
        for k, g in G.items():
            assert g["gradient"][n] == pytest.approx((up[k] - down[k]) / (2 * h), rel=1e-2), (k, n)
