"""Modal analysis at a steady turn (runtime/studies/steady_turn.py): the trim against the steady
state of the closed-loop step steer, the turn's limit as the straight run, the cyclic coordinates,
the yaw/sideslip mode against the single-track model at the turn's own axle stiffnesses."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import vehicle_eom as ve
from tests.test_modes import (
    COMPLIANT_CAR,
    SINGLE_TRACK_CAR,
    _pair,
    _yaw_pair,
    operating_stiffness,
    single_track_eigenvalues,
)
from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.choice import ModelChoice
from vehicle_eom.runtime.studies.steady_turn import CYCLIC

TURN = {"radius": 100.0, "lateral_acceleration": 4.0}  # 72 km/h


@pytest.fixture(scope="module")
def turn():
    return ve.linearise(**TURN)


def _inertial_rates(model, p, point):
    """x' of the trimmed state in the inertial frame (heading along x at the instant: the same state)."""
    x = model.pack_state(point.state)
    u = np.array([point.inputs[n] for n in model.input_names])
    M, f = model.mass_forcing(0.0, x, u, p)
    z = np.linalg.solve(M, f)
    return dict(zip(model.state_names, np.array(model.dae(0.0, x, z, u, p)[0]).ravel()))


def test_the_trimmed_turn_is_steady(turn):
    r = ModelChoice.of().resolve()
    pt = turn.point
    d = _inertial_rates(r.model, r.parameters, pt)
    V, yaw = 20.0, 0.2
    s = pt.state
    assert math.hypot(s["x_c_dot"], s["y_c_dot"]) == pytest.approx(V, rel=1e-9)
    assert s["psi_dot"] == pytest.approx(yaw, rel=1e-9)
    # the velocity turns with the heading: x_c'' = -r y_c', y_c'' = r x_c' (4 m/s^2 towards the centre)
    assert d["x_c_dot"] == pytest.approx(-yaw * s["y_c_dot"], abs=1e-8)
    assert d["y_c_dot"] == pytest.approx(yaw * s["x_c_dot"], abs=1e-8)
    for n in ("z_c_dot", "psi_dot", "theta_dot", "phi_dot", "delta_dot", "phi_d_dot", "dl_twist",
              "gamma1_dot", "gamma2_dot", "gamma3_dot", "gamma4_dot"):  # fmt: skip
        assert abs(d[n]) < 1e-7, n
    assert pt.inputs["delta_sw"] > 0 and s["phi"] > 0  # steered left, rolled out of the turn


def test_the_trim_is_the_closed_loop_step_steers_steady_state(turn):
    """The same turn reached by IDAS: ISO 7401 step steer at 72 km/h to 4 m/s^2, driver holding
    the speed, mean of its last second; the amplitude there is found by a secant on the run."""
    from vehicle_eom.runtime.procedures.handling import step_steer

    res = step_steer(speed_kmh=72, lateral_acceleration=4.0)
    run = res.data["run"]
    k = run.t >= run.t[-1] - 1.0
    pt = turn.point
    assert pt.inputs["delta_sw"] == pytest.approx(res.data["amplitude"], rel=0.01)
    assert pt.state["phi"] == pytest.approx(float(np.mean(run["phi"][k])), rel=0.01)
    assert pt.state["delta"] == pytest.approx(float(np.mean(run["delta"][k])), rel=0.01)
    beta = math.atan2(pt.state["y_c_dot"], pt.state["x_c_dot"])
    assert beta == pytest.approx(float(np.mean(run["beta"][k])), rel=0.02)


def test_a_gentle_turn_has_the_straight_runs_modes():
    straight = ve.linearise(speed_kmh=72).modes()
    gentle = ve.linearise(speed_kmh=72, lateral_acceleration=1e-4).modes()
    assert not gentle.point.straight and gentle.point.radius == pytest.approx(4e6)
    assert len(gentle) == len(straight)
    for a, b in zip(straight, gentle):
        assert abs(a.eigenvalue - b.eigenvalue) <= 1e-3 * abs(a.eigenvalue)


def test_the_cyclic_coordinates_appear_in_no_row_but_their_own(turn):
    """x_c, y_c, gamma_i, phi_d: zero columns of A; psi only in the rows of x_c and y_c (the path):
    in the heading frame the rest does not depend on the heading."""
    A = turn.A
    others = [k for k, n in enumerate(turn.states) if n not in ("x_c", "y_c")]
    for name in CYCLIC:
        col = A[:, turn.states.index(name)]
        rows = others if name == "psi" else range(len(turn.states))
        assert np.max(np.abs(col[list(rows)])) <= 1e-12 * np.max(np.abs(A)), name  # psi's: rounding
    assert A[turn.states.index("y_c"), turn.states.index("psi")] == pytest.approx(turn.point.state["x_c_dot"])


@pytest.mark.parametrize("params, trails", [(SINGLE_TRACK_CAR, False), (COMPLIANT_CAR, True)],
                         ids=["single-track car", "trails"])  # fmt: skip
def test_the_turns_yaw_mode_is_the_single_track_models(params, trails):
    lin = ve.linearise(params=params, **TURN)
    C_f, C_r, P = operating_stiffness(lin, params)
    straight_f, _, _ = operating_stiffness(ve.linearise(params=params, speed_kmh=72), params)
    assert C_f < 0.9 * straight_f  # the tyres' slope falls with the slip angle: a different operating point
    f_model, zeta_model = _pair(_yaw_pair(lin.modes()))
    f_ref, zeta_ref = _pair(single_track_eigenvalues(P, C_f, C_r, lin.point.speed, trails=trails))
    assert f_model == pytest.approx(f_ref, rel=0.05)
    assert zeta_model == pytest.approx(zeta_ref, rel=0.05)


def test_the_roll_frequency_stays_the_straight_runs(turn):
    """The corner springs are linear, so load transfer changes no roll stiffness: the roll mode
    moves only as far as its coupling with the softer tyres moves it (README: within 3 %)."""
    straight = ve.linearise(speed_kmh=72).modes()

    def roll(modes):
        return max((m for m in modes if m.oscillatory), key=lambda m: m.share("phi") - m.share("psi", "y_c"))

    assert roll(turn.modes()).frequency == pytest.approx(roll(straight).frequency, rel=0.03)


def test_the_command_linearises_a_turn(tmp_path, capsys):
    argv = ["modes", "--radius", "100", "--lateral-acceleration", "4", "--out", str(tmp_path), "--no-plots"]
    assert main(argv) == 0
    assert "at 72 km/h in a 100 m left turn" in capsys.readouterr().out
    point = json.loads((tmp_path / "modes.json").read_text())["operating_point"]
    assert point["radius_m"] == pytest.approx(100) and point["lateral_acceleration_m_s2"] == pytest.approx(4)
    assert main(["modes", "--radius", "100", "--out", str(tmp_path)]) == 2


def test_a_turn_beyond_the_grip_is_refused():
    with pytest.raises(ve.SimulationError, match="no steady turn of radius 30 m"):
        ve.linearise(radius=30, lateral_acceleration=9.5)
