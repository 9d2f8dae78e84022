"""Traction control on a low-friction launch, and runs the chassis controllers do not act in,
which they must leave as they are (runtime/driver/chassis.py: exactly inactive below threshold)."""

from __future__ import annotations

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.integrate.simulator import SolverOptions


def _driven_slip(sol) -> float:
    return float(np.max(np.maximum(sol["kappa3"], sol["kappa4"])))


def test_traction_control_keeps_the_driven_slip_below_its_target_on_mu_0_3():
    """The built-in launch on packed snow (mu 0.3): the driven wheels spin beyond 0.3 without
    traction control, and stay below tcs_slip_high (0.1) with it."""
    off = ve.simulate("launch_low_mu")
    on = ve.simulate("launch_low_mu", tcs=True)
    assert _driven_slip(off) > 0.3
    assert _driven_slip(on) < 0.1
    assert np.max(on["M_b_ctrl3"]) > 0  # it brakes the spinning wheel


@pytest.mark.parametrize("approach", ["1", "2"])
def test_controllers_that_do_not_act_leave_the_paper_run_unchanged(approach):
    """The paper's experiment at rtol 1e-10 with ABS, ESC and traction control on ends within
    1e-8 (relative) of the run without them: none of them acts in it."""
    opts = SolverOptions(rtol=1e-10, atol=1e-10)
    plain = ve.simulate("paper", approach=approach, options=opts)
    ruled = ve.simulate("paper", approach=approach, options=opts, abs=True, esc=True, tcs=True)
    assert all(np.all(ruled[f"M_b_ctrl{i}"] == 0.0) for i in (1, 2, 3, 4))
    for name in ("x_c", "y_c", "v", "yaw_rate", "n_d"):
        a, b = plain[name][-1], ruled[name][-1]
        assert abs(a - b) <= 1e-8 * max(abs(a), 1.0), (name, a, b)
