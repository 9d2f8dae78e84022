"""Braking on split friction (ISO 14512), with and without ABS.

The car brakes from ``speed_kmh`` in the gear for that speed, pedal released, with the
full brake torque of the driver (``drv_M_b_max`` = mu g m r_w, applied over 0.2 s from
t = 0.5 s) on a ``split_mu`` road (runtime/road/kinds.py): friction ``mu_left`` on the
left (y > 0) and ``mu_right`` on the right (y < 0) of the line the car starts on, composed
into the DAE (runtime/road/compose.py), so each wheel's friction is that of the ground
under it, while the path-following driver holds the straight line. It runs twice, with
ABS (runtime/driver/chassis.py) and without, and reports for each the stopping distance,
the largest yaw angle, the driver's largest steering-wheel angle, whether the car came to
rest and which wheels locked.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.driver import ClosedLoop
from vehicle_eom.runtime.driver.chassis import tyre_friction
from vehicle_eom.runtime.driver.closed_loop import gear_for_speed
from vehicle_eom.runtime.driver.paths import Straight
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Table
from vehicle_eom.runtime.integrate.plan import INPUT_RANGES
from vehicle_eom.runtime.procedures.common import ProcedureResult, check_range, option_name, run, vehicle
from vehicle_eom.runtime.procedures.longitudinal import (
    BRAKE_ONSET,
    BRAKE_RAMP,
    LOCK_SLIP,
    LOCK_SPEED,
    V_REST,
    WHEEL_NAMES,
    require_engine_on_rack,
)
from vehicle_eom.runtime.procedures.record import PROCEDURES
from vehicle_eom.runtime.road.kinds import SplitMu

RUNS = {"abs": "with ABS", "no_abs": "without ABS"}


@checked()
def split_mu_braking(
    *,
    speed_kmh: float = 100.0,
    mu_left: float = 0.8,
    mu_right: float = 0.2,
    out: Path | None = None,
    **model,
) -> ProcedureResult:
    """Full braking with the left wheels on ``mu_left`` and the right ones on ``mu_right`` (module docstring)."""
    speed_kmh = check_range("speed_kmh", speed_kmh, 20.0, 200.0, "km/h")
    mu_left = check_range("mu_left", mu_left, 0.05, 1.5, "")
    mu_right = check_range("mu_right", mu_right, 0.05, 1.5, "")
    if model.get("road") is not None:
        raise ParameterError("split-mu-braking lays its own split_mu road from --mu-left and --mu-right "
                             "(mu_left=, mu_right=); leave --road (road=) out")  # fmt: skip
    road = SplitMu(mu_left=mu_left, mu_right=mu_right)
    base = vehicle(**model, road=road).without("abs")
    require_engine_on_rack(base)
    P = base.values
    # the road's friction is a factor on the tyres' own (mu, or an mf61 tyre's mu_x: road_mu_nominal)
    mu_x = tyre_friction(P, base.model.spec.get("tyre", "mf"))[0]
    low, high, _ = INPUT_RANGES["mu_fl"]
    for keyword, mu in (("mu_left", mu_left), ("mu_right", mu_right)):
        if not low <= mu / mu_x <= high:  # the inputs are factors on the tyres' own friction
            raise ParameterError(
                f"{option_name(keyword)} {mu:g} is {mu / mu_x:.3g} times this car's tyre friction (mu_x "
                f"{mu_x:.3g}), outside the factors [{low:g}, {high:g}] a road can put on it; give "
                f"{option_name(keyword)} between {low * mu_x:.3g} and {high * mu_x:.3g}"
            )
    v0 = speed_kmh / 3.6
    gear = gear_for_speed(P, v0)
    duration = BRAKE_ONSET + BRAKE_RAMP + 1.5 * v0 / (min(mu_left, mu_right) * P["g"]) + 2.0
    kpis, sols = {}, {}
    for key in RUNS:
        # the ABS run's car resolves with ABS on, so its abs_* defaults are this car's (abs_slip its tyre's peak)
        car = vehicle(**{**model, "abs": True, "road": road}) if key == "abs" else base
        car = replace(car, values={**car.values, "road_mu_nominal": float(mu_x)})
        loop = ClosedLoop(path=Straight(), speed_control=False, clutch_control=True, abs=key == "abs")
        sim, p = car.simulator(loop)
        full = float(p[sim.model.parameter_names.index("drv_M_b_max")])
        inputs = {"gear": Constant(gear), "phi_p": Constant(0.0), "clutch": Constant(1.0),
                  "M_b": Table((BRAKE_ONSET, BRAKE_ONSET + BRAKE_RAMP), (0.0, full))}  # fmt: skip
        sol = sols[key] = run(car, loop, inputs, duration, v0, dt=0.01, throw=False)
        kpis.update({f"{k}_{key}": v for k, v in _kpis(sol, v0).items()})
    res = ProcedureResult(
        "split-mu-braking",
        PROCEDURES["split-mu-braking"].standard,
        {
            "speed_kmh": speed_kmh,
            "mu_left": mu_left,
            "mu_right": mu_right,
            "gear": gear,
            "brake_onset_s": BRAKE_ONSET,
            "variant": base.model.variant,
        },  # fmt: skip
        kpis,
        runs=dict(sols),
    )
    res.notes.append("full brake torque (drv_M_b_max); the driver holds the straight line; left wheels on mu_left")
    res.charts["split_mu_braking.png"] = lambda path: _chart(path, sols, mu_left, mu_right)
    if out is not None:
        res.save(out)
    return res


def _kpis(sol, v0: float) -> dict:
    t, x = sol.t, sol["x_c"]
    after = t >= BRAKE_ONSET
    x_on = float(np.interp(BRAKE_ONSET, t, x))
    slow = np.flatnonzero(after & (sol["v"] < V_REST))
    stopped = bool(len(slow)) and sol.success
    s_stop = float(np.hypot(x[slow[0]] - x_on, sol["y_c"][slow[0]])) if stopped else float("nan")
    moving = after & (sol["v"] > LOCK_SPEED)
    return {
        "stopping_distance": s_stop,
        "yaw_angle_deg": float(np.degrees(np.max(np.abs(sol["psi"][after])))),
        "max_steer_deg": float(np.degrees(np.max(np.abs(sol["delta_sw"][after])))),
        "stopped": stopped,
        "locked_wheels": [w for i, w in WHEEL_NAMES.items() if np.any(sol[f"kappa{i}"][moving] < LOCK_SLIP)],
    }


def _chart(path, sols, mu_left, mu_right):
    from vehicle_eom.runtime.reports.plots import subplots

    fig, axes = subplots(3, 1, figsize=(8, 9))
    styles = {"abs": dict(color="tab:blue", ls="-"), "no_abs": dict(color="tab:red", ls="--")}
    for key, sol in sols.items():
        label = RUNS[key]
        axes[0].plot(sol["x_c"], sol["y_c"], label=label, **styles[key])
        axes[1].plot(sol.t, np.degrees(sol["psi"]), label=label, **styles[key])
        axes[2].plot(sol.t, np.degrees(sol["delta_sw"]), label=label, **styles[key])
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("y [m] (left +)")
    axes[0].set_title(f"path (left wheels on μ {mu_left:g}, right on μ {mu_right:g})", fontsize=10)
    axes[1].set_ylabel("yaw angle [deg]")
    axes[2].set_ylabel("steering-wheel angle [deg]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8, frameon=True)
    fig.suptitle("split-μ braking (ISO 14512), with and without ABS")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=110, format="png")
