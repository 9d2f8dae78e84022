"""Shared fixtures: the loaded models and helpers for conservative parameter sets."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.model import load_model


@pytest.fixture(scope="session")
def model():
    return load_model("a1-mf")


@pytest.fixture(scope="session")
def model_tanh():
    return load_model("a1-tanh")


@pytest.fixture(scope="session")
def sim(model):
    return Simulator(model)


@pytest.fixture(scope="session")
def sim_tanh(model_tanh):
    return Simulator(model_tanh)


def with_wheels(u) -> np.ndarray:
    """An input vector given as (delta_sw, phi_p, M_b, gear, clutch[, mode1..mode4]) with the
    per-wheel inputs at their run defaults inserted after the first five: M_b_fl..M_b_rr 0,
    mu_fl..mu_rr 1, and before the modes the road under the wheels, z_road, sx_road, sy_road 0
    (`plan.default_input`)."""
    u = [float(v) for v in u]
    return np.array(u[:5] + [0.0] * 4 + [1.0] * 4 + [0.0] * 12 + u[5:])


def conservative(model, **extra) -> np.ndarray:
    """Parameters with every non-conservative element switched off.

    No drag, damping, rolling resistance or engine torque; tyres without friction
    (mu tiny: wheels spin freely); the lift-off clamp and full-load cap sharpened so the
    elastic energy 1/2 c delta^2 is exact while every corner is loaded. The driveline's
    damper stays (the twist's rate is (T - k_dl z) / c_dl): with the clutch open and no
    twist it does nothing; otherwise its dissipation and the clutch's are accounted.
    """
    values = {
        "w_x": 0.0,
        "w_y": 0.0,
        "beta_ok_f": 0.0,
        "beta_ok_r": 0.0,
        "f_r": 0.0,
        "mu": 1e-12,
        "c_s": 0.0,
        "N_eps": 1e-9,
        "M_eps": 1e-12,
    }
    values |= {f"a{i}": 0.0 for i in range(1, 7)}
    values |= extra
    return model.pack_parameters(values)
