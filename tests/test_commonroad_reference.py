"""The CommonRoad cars of the vehicle library against CommonRoad's own multibody model.

The reference (tests/commonroad_reference.py) integrates CommonRoad's vehicle_dynamics_mb on
its own parameters_vehicle1..3; this model runs the converted cars (runtime/inputs/vehicles/).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("vehiclemodels", reason="commonroad-vehicle-models (the dev extra) is the reference")

import commonroad_reference as cr  # noqa: E402

import vehicle_eom as ve  # noqa: E402
from vehicle_eom.runtime.driver import ClosedLoop, gear_for_speed  # noqa: E402
from vehicle_eom.runtime.inputs.maneuvers import Constant, Ramp  # noqa: E402
from vehicle_eom.runtime.procedures.common import run, vehicle  # noqa: E402

SPEED = 15.0  # m/s
STEER = 0.02  # rad, road wheel
CARS = list(cr.CARS)


def _steady_turn(key: str, speed: float, steer: float, duration: float = 6.0) -> dict[str, float]:
    """This model's steady turn at ``speed`` with the road wheels at ``steer`` (the steering-wheel
    angle found by a secant, as the steering system's compliance takes some of it)."""
    car = vehicle(vehicle=key)
    loop = ClosedLoop(path=None, speed_control=True)
    sw = steer * car.values["i_s"]
    prev = None
    for _ in range(6):
        inputs = {"gear": Constant(gear_for_speed(car.values, speed)), "v_ref": Constant(speed),
                  "delta_sw": Ramp(0.5, 0.6, 0.0, sw)}  # fmt: skip
        sol = run(car, loop, inputs, duration, speed)
        k = sol.t >= duration - 1.0
        got = float(np.mean(sol["delta"][k]))
        if abs(got / steer - 1) < 1e-4:
            break
        nxt = sw * steer / got if prev is None else sw + (steer - got) * (sw - prev[0]) / (got - prev[1])
        prev, sw = (sw, got), nxt
    return {"yaw_rate": float(np.mean(sol["yaw_rate"][k])), "ay": float(np.mean(sol["ay_b"][k])),
            "roll": float(np.mean(sol["phi"][k]))}  # fmt: skip


def test_conversion_is_the_files():
    """Every converted value in the cars' files is the conversion of CommonRoad's own parameters."""
    table = ve.vehicles()
    for key in CARS:
        car = table[key].parameters
        for name, value in cr.conversion(key).items():
            assert car[name] == pytest.approx(value, rel=2e-4, abs=0.1), (key, name)


def test_roll_statics_against_the_multibody_model():
    """The linear roll statics the conversion rests on against CommonRoad's integrated model (1 %)."""
    for key in ("commonroad_bmw320i",):
        got = cr.steady_turn(key, SPEED, STEER)
        linear = cr.roll_statics(cr.parameters(key))["phi_s"] * got["ay"]
        assert -got["roll"] == pytest.approx(linear, rel=0.01)


@pytest.mark.parametrize("key", CARS)
def test_steady_turn_against_commonroad(key):
    """Yaw rate and lateral acceleration within 5 %, roll within 10 % of CommonRoad's model."""
    ref = cr.steady_turn(key, SPEED, STEER)
    got = _steady_turn(key, SPEED, STEER)
    assert got["yaw_rate"] == pytest.approx(ref["yaw_rate"], rel=0.05)
    assert got["ay"] == pytest.approx(ref["ay"], rel=0.05)
    assert got["roll"] == pytest.approx(-ref["roll"], rel=0.10)  # CommonRoad's roll: positive to the right


@pytest.mark.slow
@pytest.mark.parametrize("key", CARS)
def test_ride_modes_on_unsprung_masses(key):
    """``--variant a1-mf-hop`` runs on the car's unsprung parameters: body bounce 1-1.8 Hz and wheel hop
    9-16 Hz, the bounce between the front and rear quarter cars' of the same masses and rates, the
    front wheel hop within 10 % of its quarter car's."""
    P = ve.vehicles()[key].parameters
    modes = ve.linearise(speed_kmh=60, variant="a1-mf-hop", vehicle=key).modes()
    bounce = modes.find("z_c")[0].frequency
    hop = min(m.frequency for m in modes.find("z_u1", n=2))
    L, m_s = P["a"] + P["b"], P["m"] - 2 * P["m_u_f"] - 2 * P["m_u_r"]
    quarter = [np.sqrt(P[f"c_ok_{x}"] / (m_s * P[d] / L / 2)) / (2 * np.pi) for x, d in (("f", "b"), ("r", "a"))]
    assert 1.0 < bounce < 1.8 and 9.0 < hop < 16.0
    assert 0.9 * min(quarter) < bounce < 1.1 * max(quarter)  # heave and pitch couple the two axles' bounce
    assert hop == pytest.approx(np.sqrt((P["c_s_f"] + P["c_t_f"]) / P["m_u_f"]) / (2 * np.pi), rel=0.10)
