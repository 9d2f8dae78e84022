"""ISO 3888-2 obstacle avoidance (the "moose test") with and without ESC.

The path-following driver drives, through the standard's cone layout for the car's width
(`driver.paths.ObstacleAvoidance`), the smoothest path inside the cones for this car
(``path="gates"``, `driver.gates.gate_path`, computed once per car: it is the same at every
speed) or the lane centres (``path="centre"``), from the entry speed, pedal released at the
entry of lane 1 (`avoidance.lane_change_run`); the body outline (`avoidance.cone_clearance`)
must touch no cone; a side lifts when both its wheels are unloaded at once (`rollover.side_lifted`).
The highest entry speed that passes comes from a bisection over
40-140 km/h to 1 km/h. Both run with ESC (runtime/driver/chassis.py) and without.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.driver import ObstacleAvoidance, gear_for_speed
from vehicle_eom.runtime.procedures.avoidance import (
    OVERHANG_FRONT,
    OVERHANG_REAR,
    check_path,
    driver_path,
    lane_change_run,
    path_driver,
)
from vehicle_eom.runtime.procedures.common import ProcedureResult, check_range, vehicle
from vehicle_eom.runtime.procedures.record import PROCEDURES
from vehicle_eom.runtime.procedures.rollover import side_lifted, static_loads

RUNS = {"esc": "with ESC", "no_esc": "without ESC"}


@checked()
def obstacle_avoidance(*, speed_kmh: float = 80.0, out: Path | None = None, bisection: tuple = (40.0, 140.0),
                       tolerance_kmh: float = 1.0, path: str = "gates", **model) -> ProcedureResult:  # fmt: skip
    """ISO 3888-2 at ``speed_kmh`` and the highest passing entry speed, with and without ESC.

    ``path``: ``"gates"`` (the smoothest path inside the cones, `driver.gates.gate_path`, with
    `avoidance.GATE_DRIVER`'s gains) or ``"centre"`` (the lane centres).
    """
    speed_kmh = check_range("speed_kmh", speed_kmh, 20.0, 200.0, "km/h")
    check_path(path)
    base = path_driver(vehicle(**model).without("esc"), path)
    P = base.values
    width = max(P["t_f"], P["t_r"]) + 0.25
    front, rear = P["a"] + OVERHANG_FRONT, P["b"] + OVERHANG_REAR
    course = ObstacleAvoidance(width=width)
    driven = driver_path(course, path, width, front, rear)
    kpis, sols = {}, {}
    for key in RUNS:
        car = base if key == "no_esc" else path_driver(vehicle(**{**model, "esc": True}), path)

        def attempt(kmh, car=car):
            v = kmh / 3.6
            return lane_change_run(car, v, gear_for_speed(P, v), course, front, rear, width, path=driven)

        sol, clearance, _ = attempt(speed_kmh)
        sols[key] = sol
        lo, hi = bisection
        best = math.nan
        if attempt(lo)[1] >= 0:
            while hi - lo > tolerance_kmh:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if attempt(mid)[1] >= 0 else (lo, mid)
            best = lo
        kpis.update({f"passed_{key}": bool(clearance >= 0), f"max_passed_speed_kmh_{key}": best,
                     f"min_cone_clearance_{key}": float(clearance),
                     f"peak_lateral_acceleration_{key}": float(np.max(np.abs(sol["ay_b"]))),
                     f"wheel_lift_{key}": side_lifted(sol, static_loads(P))})  # fmt: skip
    res = ProcedureResult(
        "obstacle-avoidance",
        PROCEDURES["obstacle-avoidance"].standard,
        {
            "speed_kmh": speed_kmh,
            "vehicle_width_m": width,
            "body_length_m": front + rear,
            "pedal": "released at the entry of lane 1",
            "path": path,
            "variant": base.model.variant,
        },  # fmt: skip
        kpis,
        runs={RUNS[k]: s for k, s in sols.items()},
    )
    res.notes.append("max_passed_speed_kmh_* come from a bisection over runs; NaN: not even the lowest speed passes")
    res.data.update(path=course, driven=driven)
    res.charts["obstacle_avoidance.png"] = lambda p: _chart(p, sols, course, speed_kmh, driven)
    if out is not None:
        res.save(out)
    return res


def _chart(target, sols, path, kmh, driven):
    from vehicle_eom.runtime.reports.plots import subplots

    fig, axes = subplots(2, 1, figsize=(11, 6.5), sharex=True, height_ratios=(2, 1))
    x_end = path.sections["lane5"][1] + 10
    xs, ys = driven.centre_line(x_end)
    axes[0].plot(xs, ys, ":", color="0.5", lw=1, label="driver's path")
    cones = np.array(path.cones())
    axes[0].plot(cones[:, 0], cones[:, 1], "^", color="tab:orange", label="cones")
    axes[0].plot(cones[:, 0], cones[:, 2], "^", color="tab:orange")
    for key, style in (("esc", dict(color="tab:blue")), ("no_esc", dict(color="tab:red", ls="--"))):
        sol = sols[key]
        k = sol.state("x_c") <= x_end
        axes[0].plot(sol.state("x_c")[k], sol.state("y_c")[k], label=f"centre of mass, {RUNS[key]}", **style)
        axes[1].plot(sol.state("x_c")[k], sol["ay_b"][k], label=RUNS[key], **style)
    axes[0].set_ylabel("y [m]")
    axes[1].set_ylabel("lateral acceleration [m/s²]")
    axes[1].set_xlabel("x [m]")
    axes[0].legend(loc="upper left", fontsize=8)
    axes[1].legend(loc="upper left", fontsize=8)
    for a in axes:
        a.grid(alpha=0.3)
    fig.suptitle(f"ISO 3888-2 obstacle avoidance, entry at {kmh:g} km/h, with and without ESC")
    fig.tight_layout()
    fig.savefig(target, dpi=110, format="png")
