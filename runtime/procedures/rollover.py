"""The NHTSA fishhook (roll-rate-feedback-free form) with and without ESC.

The steering-wheel angle for 0.3 g, A, comes from the FMVSS 126 slowly increasing steer at
80 km/h (`avoidance.steer_for_0_3g`). From each entry speed (56, 64, 72 and 80 km/h: 35 to
50 mph), coasting in gear with the pedal released, the steering wheel turns at 720 deg/s to
6.5 A (left), dwells 250 ms, turns at 720 deg/s to -6.5 A, holds 3 s and returns to 0 at
720 deg/s. Wheel lift is both wheels of one side unloaded at once (normal load below 1 % of
the static corner load; the model's equivalent corner spring has no travel to measure the
standard's 2 in by). The car passes when no entry speed lifts a side. The series runs with
ESC (runtime/driver/chassis.py) and without; KPIs per run: passed, the lowest entry speed
that lifts (NaN: none), the least normal load, the largest sideslip and roll angles.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vehicle_eom.derive.corners import FRONT, WHEELS
from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.driver import ClosedLoop, gear_for_speed
from vehicle_eom.runtime.inputs.maneuvers import Constant, Table
from vehicle_eom.runtime.procedures.avoidance import steer_for_0_3g
from vehicle_eom.runtime.procedures.common import DEG, ProcedureResult, check_range, run, vehicle
from vehicle_eom.runtime.procedures.record import PROCEDURES

SPEEDS_KMH = (56.0, 64.0, 72.0, 80.0)
RATE = 720.0 / DEG  # rad/s of the steering wheel
DWELL, HOLD, T0 = 0.25, 3.0, 1.0  # s
LIFT = 0.01  # of the static corner load: a wheel below it is off the road
RUNS = {"esc": "with ESC", "no_esc": "without ESC"}


def fishhook_steer(amplitude: float) -> Table:
    """The fishhook's steering-wheel angle (rad) for the amplitude 6.5 A (rad), from `T0`."""
    ramp = amplitude / RATE
    t1 = T0 + ramp
    t2 = t1 + DWELL
    t3 = t2 + 2 * ramp
    t4 = t3 + HOLD
    return Table((T0, t1, t2, t3, t4, t4 + ramp), (0.0, amplitude, amplitude, -amplitude, -amplitude, 0.0))


def static_loads(P: dict) -> dict[int, float]:
    """Each wheel's static normal load (N) on a flat road."""
    L = P["a"] + P["b"]
    return {i: P["m"] * P["g"] * (P["b"] if i in FRONT else P["a"]) / (2 * L) for i in WHEELS}


def side_lifted(sol, static: dict[int, float]) -> bool:
    """Whether both wheels of one side were below `LIFT` of their static loads at once in ``sol``."""
    off = {i: sol[f"N{i}"] < LIFT * static[i] for i in WHEELS}
    return bool(np.any(off[1] & off[3]) or np.any(off[2] & off[4]))


@checked()
def fishhook(*, speeds_kmh: tuple = SPEEDS_KMH, out: Path | None = None, **model) -> ProcedureResult:
    """The fishhook series at ``speeds_kmh`` with and without ESC (module docstring)."""
    speeds = [check_range("speeds_kmh", float(s), 30.0, 140.0, "km/h") for s in speeds_kmh]
    car = vehicle(**model).without("esc")
    P = car.values
    v_a = 80.0 / 3.6
    A, _ = steer_for_0_3g(car, v_a, gear_for_speed(P, v_a))
    steer = fishhook_steer(6.5 * A)
    static = static_loads(P)
    kpis, runs = {}, {}
    for key in RUNS:
        one = car if key == "no_esc" else vehicle(**{**model, "esc": True})
        lifts, n_min, beta, roll = [], math.inf, 0.0, 0.0
        for kmh in speeds:
            v = kmh / 3.6
            inputs = {"gear": Constant(gear_for_speed(P, v)), "phi_p": Constant(0.0), "M_b": Constant(0.0),
                      "delta_sw": steer}  # fmt: skip
            sol = runs[f"{kmh:g} km/h {RUNS[key]}"] = run(one, ClosedLoop(path=None, speed_control=False), inputs,
                                                          steer.times[-1] + 1.0, v, dt=0.01, throw=False)  # fmt: skip
            if side_lifted(sol, static) or not sol.success:
                lifts.append(kmh)
            n_min = min(n_min, float(min(np.min(sol[f"N{i}"]) for i in WHEELS)))
            beta = max(beta, float(np.max(np.abs(sol["beta"]))) * DEG)
            roll = max(roll, float(np.max(np.abs(sol["phi"]))) * DEG)
        kpis.update({f"passed_{key}": not lifts, f"wheel_lift_speed_kmh_{key}": min(lifts) if lifts else math.nan,
                     f"min_normal_load_{key}": n_min, f"max_sideslip_deg_{key}": beta,
                     f"max_roll_deg_{key}": roll})  # fmt: skip
    kpis["steering_amplitude_deg"] = 6.5 * A * DEG
    res = ProcedureResult(
        "fishhook",
        PROCEDURES["fishhook"].standard,
        {
            "speeds_kmh": list(speeds),
            "steering_rate_deg_per_s": RATE * DEG,
            "dwell_s": DWELL,
            "hold_s": HOLD,
            "direction": "left, then right",
            "pedal": "released",
            "variant": car.model.variant,
        },  # fmt: skip
        kpis,
        runs=runs,
    )
    res.notes.append("wheel lift: both wheels of one side below 1 % of their static load at once")
    last = f"{speeds[-1]:g} km/h"
    res.charts["fishhook.png"] = lambda path: _chart(path, runs[f"{last} with ESC"], runs[f"{last} without ESC"], last)
    if out is not None:
        res.save(out)
    return res


def _chart(path, on, off, label):
    from vehicle_eom.runtime.reports.plots import WHEEL_COLOURS, WHEEL_LABELS, subplots

    fig, axes = subplots(4, 1, figsize=(8, 10), sharex=True)
    for sol, name, ls in ((on, "with ESC", "-"), (off, "without ESC", "--")):
        axes[0].plot(sol.t, sol["delta_sw"] * DEG, ls=ls, color="k", label=name)
        axes[1].plot(sol.t, sol["beta"] * DEG, ls=ls, color="tab:red", label=name)
        axes[2].plot(sol.t, sol["phi"] * DEG, ls=ls, color="tab:brown", label=name)
        for i in WHEELS:
            axes[3].plot(sol.t, sol[f"N{i}"] / 1000, ls=ls, color=WHEEL_COLOURS[i],
                         label=WHEEL_LABELS[i] if name == "with ESC" else None)  # fmt: skip
    axes[0].set_ylabel("steering-wheel angle [deg]")
    axes[1].set_ylabel("sideslip [deg]")
    axes[2].set_ylabel("roll angle [deg]")
    axes[3].set_ylabel("normal load [kN]")
    axes[3].set_xlabel("time [s] (solid: with ESC, dashed: without)")
    for ax in axes[:3]:
        ax.legend(loc="upper right", fontsize=8)
    top = max(float(np.max(sol[f"N{i}"])) for sol in (on, off) for i in WHEELS) / 1000
    axes[3].set_ylim(-0.05 * top, 1.45 * top)  # room for the legend above the loads
    axes[3].legend(loc="upper right", fontsize=8, ncol=4, title="wheel", title_fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"NHTSA fishhook at {label}, with and without ESC")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=110, format="png")
