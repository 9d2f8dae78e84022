"""Straight-line braking to standstill and the 0-100 km/h acceleration, with the driver's clutch.

Both run the closed-loop model with the path-following driver on a straight line and the
driver's clutch control (runtime/driver/closed_loop.py): the clutch opens as braking pulls
the engine towards idle, closes with the engine speed to drive off, and is held open by
the driver's clutch command during a shift. The idle governor holds the engine at idle
while the clutch is open.

- `braking`: from ``speed_kmh`` in the gear for that speed, pedal released, the brake torque
  for ``deceleration`` (m r_w a) applied over 0.2 s at t = 0.5 s and held. KPIs:
  ``stopping_distance`` (from the brake's onset to rest), ``mean_fully_developed_deceleration``
  (UN R13-H: (v_b^2 - v_e^2) / (2 (s_e - s_b)) between 80 % and 10 % of the initial speed),
  ``stopped`` (at rest at the end, held still for the last second, no wheel turned
  backwards by more than `ROLLBACK` at its tread and the crank never backwards), the
  engine speed at rest, the heading change and the largest steering-wheel angle of the
  driver holding the straight line, and the wheels that locked (slip ratio below -0.9 above
  2 m/s). With ``abs=True`` the ABS (runtime/driver/chassis.py) works the brakes. The
  brake torque's sign(wheel speed) is smoothed (omega_eps), so
  as the body pitches back at the stop the wheels creep back by about a millimetre
  (``max_wheel_rollback``); a wheel that turns back further counts as turning backwards.
- `acceleration`: from rest with the engine idling and the clutch open, full pedal and the
  clutch command closing over 0.3 s in first gear; the traction control keeps the driven
  wheels near their peak slip. A gear schedule shifts up when the engine reaches
  ``shift_rpm``: pedal off and clutch open over 0.1 s, the next gear at 0.15 s, clutch
  closing and pedal back from 0.2 s (0.5 s in all). The shift times are found run by run
  (each run repeats the whole launch with one more shift). KPIs: ``time_0_100_s`` (to
  ``speed_kmh``), ``shifts`` (their number) and ``shift_times_s``.

Approach 2 by eq 18 makes the fuel delivery a function of time alone, so neither pedal
nor governor reaches the engine: these two procedures refuse it (use Approach 1, 1l or 2s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vehicle_eom.derive.corners import WHEEL_SUFFIX, WHEELS
from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.driver import ClosedLoop
from vehicle_eom.runtime.driver.closed_loop import gear_for_speed
from vehicle_eom.runtime.driver.paths import Straight
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Held, Table
from vehicle_eom.runtime.integrate.trim import driven_wheels
from vehicle_eom.runtime.procedures.common import (
    ProcedureResult,
    check_range,
    kpi_gradient,
    run,
    vehicle,
)
from vehicle_eom.runtime.procedures.record import PROCEDURES, gradient_parameters

BRAKE_ONSET, BRAKE_RAMP = 0.5, 0.2  # s
V_REST = 0.01  # m/s: at rest below this speed
MAX_DURATION = 60.0  # s: the longest acceleration run
ROLLBACK = 5e-3  # m at the tread: more is a wheel turning backwards
LOCK_SLIP, LOCK_SPEED = -0.9, 2.0  # a wheel is locked when its slip ratio falls below -0.9 above 2 m/s
WHEEL_NAMES = WHEEL_SUFFIX
SHIFT = {"open": 0.1, "gear": 0.15, "close_from": 0.2, "closed": 0.5, "pedal_back": 0.4}  # s after the shift starts


def require_engine_on_rack(car) -> None:
    if car.model.spec.get("approach") == "2":
        raise ParameterError(
            "Approach 2 (eq 18) drives the engine by a time law the pedal and the idle governor do not reach; "
            "run braking and acceleration with --approach 1, 1l or 2s"
        )


def _crossing(t, y, level):
    """First time y rises through ``level`` (linear interpolation), or None."""
    k = np.flatnonzero((y[:-1] < level) & (y[1:] >= level))
    if not len(k):
        return None
    k = int(k[0])
    return float(t[k] + (level - y[k]) / (y[k + 1] - y[k]) * (t[k + 1] - t[k]))


@checked()
def braking(
    *,
    speed_kmh: float = 100.0,
    deceleration: float = 6.0,
    out: Path | None = None,
    **model,
) -> ProcedureResult:
    """Straight-line braking from ``speed_kmh`` to standstill (module docstring).

    ``deceleration`` (m/s^2) sets the brake torque m r_w a; the default 6 m/s^2 stays below
    the default car's rear-wheel lock (its brake balance puts 65 % on the front).
    """
    speed_kmh = check_range("speed_kmh", speed_kmh, 20.0, 200.0, "km/h")
    deceleration = check_range("deceleration", deceleration, 1.0, 12.0, "m/s^2")
    car = vehicle(**model)
    require_engine_on_rack(car)
    P = car.values
    v0 = speed_kmh / 3.6
    gear = gear_for_speed(P, v0)
    M_b = P["m"] * deceleration * P["r_w"]
    loop = ClosedLoop(path=Straight(), speed_control=False, clutch_control=True)
    duration = BRAKE_ONSET + BRAKE_RAMP + 1.5 * v0 / deceleration + 2.0
    inputs = {
        "gear": Constant(gear),
        "phi_p": Constant(0.0),
        "clutch": Constant(1.0),
        "M_b": Table((BRAKE_ONSET, BRAKE_ONSET + BRAKE_RAMP), (0.0, M_b)),
    }
    sol = run(car, loop, inputs, duration, v0, dt=0.005)
    t, vx, x = sol.t, sol["vx_b"], sol["x_c"]
    after = t >= BRAKE_ONSET
    k_on = int(np.argmax(after))
    x_on = float(np.interp(BRAKE_ONSET, t, x))
    slow = np.flatnonzero(after & (vx < V_REST))
    if not len(slow):
        raise ParameterError(f"the car did not stop within {duration:.1f} s; raise the deceleration")
    k_stop = int(slow[0])
    t_stop = float(np.interp(V_REST, vx[k_stop - 1 : k_stop + 1][::-1], t[k_stop - 1 : k_stop + 1][::-1]))
    s_stop = float(np.interp(t_stop, t, x)) - x_on
    # R13-H: between 80 % and 10 % of the initial speed (speed falls monotonically there)
    seg = slice(k_on, k_stop + 1)
    vs, xs = vx[seg][::-1], x[seg][::-1]
    s_b, s_e = (float(np.interp(f * v0, vs, xs)) for f in (0.8, 0.1))
    mfdd = ((0.8 * v0) ** 2 - (0.1 * v0) ** 2) / (2 * (s_e - s_b))
    last = t >= t[-1] - 1.0
    rollback = max(float(np.max(np.maximum.accumulate(g) - g)) for g in
                   (sol.state(f"gamma{i}") * P["r_w"] for i in WHEELS))  # fmt: skip
    crank_min = float(np.min(sol["n_d"]))
    held = float(np.ptp(x[last]))
    moving = after & (sol["v"] > LOCK_SPEED)
    locked = [w for i, w in WHEEL_NAMES.items() if np.any(sol[f"kappa{i}"][moving] < LOCK_SLIP)]
    stopped = bool(vx[-1] < V_REST and held < 1e-3 and rollback < ROLLBACK and crank_min > 0)
    kpis = {
        "stopping_distance": s_stop,
        "mean_fully_developed_deceleration": mfdd,
        "stopped": stopped,
        "stopping_time_s": t_stop - BRAKE_ONSET,
        "engine_speed_at_rest_rpm": float(sol["n_d"][-1]),
        "peak_deceleration": float(-np.min(sol["ax_b"])),
        "max_wheel_rollback": rollback,
        "min_engine_speed_rpm": crank_min,
        "movement_last_second": held,
        "heading_change_deg": float(
            np.degrees(np.max(np.abs(sol["psi"][after] - np.interp(BRAKE_ONSET, t, sol["psi"]))))
        ),
        "max_steer_deg": float(np.degrees(np.max(np.abs(sol["delta_sw"][after])))),
        "locked_wheels": locked,
    }
    res = ProcedureResult(
        "braking",
        PROCEDURES["braking"].standard,
        {
            "speed_kmh": speed_kmh,
            "gear": gear,
            "brake_torque_Nm": M_b,
            "target_deceleration_m_per_s2": deceleration,
            "brake_onset_s": BRAKE_ONSET,
            "brake_ramp_s": BRAKE_RAMP,
            "variant": car.model.variant,
            "abs": car.choice.abs,
        },
        kpis,
        runs={"braking": sol},
    )
    res.notes.append("pedal released from the start; the driver's clutch control opens the clutch near idle")
    res.data.update(car=car, t_stop=t_stop, brake_onset=BRAKE_ONSET, loop=loop, inputs=inputs, speed=v0)
    res.charts["braking.png"] = lambda path: _braking_chart(path, sol, t_stop, P)
    if out is not None:
        res.save(out)
    return res


def _braking_chart(path, sol, t_stop, P):
    from vehicle_eom.runtime.reports.plots import WHEEL_COLOURS, WHEEL_LABELS, subplots

    fig, axes = subplots(3, 1, figsize=(8, 8.5), sharex=True)
    t = sol.t
    axes[0].plot(t, sol["v"] * 3.6, color="tab:blue", label="speed")
    axes[0].axvline(t_stop, color="0.4", ls=":", lw=1)
    axes[0].set_ylabel("speed [km/h]")
    ax2 = axes[0].twinx()
    ax2.plot(t, -sol["ax_b"], color="tab:red", label="deceleration")
    ax2.set_ylabel("deceleration [m/s²]", color="tab:red")
    for i, style in zip(WHEELS, ("-", "--", "-.", ":")):
        axes[1].plot(t, sol[f"omega_w{i}"] * P["r_w"] * 3.6, style, color=WHEEL_COLOURS[i], label=WHEEL_LABELS[i])
    axes[1].plot(t, sol["v"] * 3.6, color="k", lw=0.8, label="car")
    axes[1].set_ylabel("r_w × wheel speed [km/h]")
    axes[1].legend(loc="upper right", ncol=5, fontsize=8, frameon=False)
    axes[2].plot(t, sol["n_d"], color="tab:green")
    axes[2].axhline(P["n_idle"], color="tab:green", ls=":", lw=1)
    axes[2].set_ylabel("engine speed [rpm]", color="tab:green")
    ax3 = axes[2].twinx()
    ax3.plot(t, sol["clutch"], color="tab:purple")
    ax3.set_ylabel("clutch (0 open .. 1 closed) [-]", color="tab:purple")
    ax3.set_ylim(-0.05, 1.05)
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("straight-line braking to standstill (dotted: at rest)")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=110, format="png")


def shift_inputs(shifts: list[float], pedal: float, first_gear: int = 1) -> dict:
    """Pedal, clutch command and gear of a launch with upshifts starting at ``shifts`` (s)."""
    tp, vp = [0.0, 0.2], [0.0, pedal]
    tc, vc = [0.0, 0.3], [0.0, 1.0]
    tg, vg = [0.0], [float(first_gear)]
    for k, ts in enumerate(shifts):
        tp += [ts, ts + SHIFT["open"], ts + SHIFT["close_from"], ts + SHIFT["pedal_back"]]
        vp += [pedal, 0.0, 0.0, pedal]
        tc += [ts, ts + SHIFT["open"], ts + SHIFT["close_from"], ts + SHIFT["closed"]]
        vc += [1.0, 0.0, 0.0, 1.0]
        tg.append(ts + SHIFT["gear"])
        vg.append(float(first_gear + k + 1))
    return {"phi_p": Table(tuple(tp), tuple(vp)), "clutch": Table(tuple(tc), tuple(vc)),
            "gear": Held(tuple(tg), tuple(vg)), "M_b": Constant(0.0)}  # fmt: skip


@checked()
def acceleration(
    *,
    speed_kmh: float = 100.0,
    shift_rpm: float = 4500.0,
    out: Path | None = None,
    **model,
) -> ProcedureResult:
    """Full-pedal acceleration from rest to ``speed_kmh`` with upshifts at ``shift_rpm`` (module docstring)."""
    speed_kmh = check_range("speed_kmh", speed_kmh, 20.0, 200.0, "km/h")
    shift_rpm = check_range("shift_rpm", shift_rpm, 1500.0, 8000.0, "rpm")
    car = vehicle(**model)
    require_engine_on_rack(car)
    P = car.values
    gears = sorted(int(n[3:]) for n in P if n.startswith("i_g") and n[3:].isdigit())
    loop = ClosedLoop(path=Straight(), speed_control=False, clutch_control=True, traction_control=True)
    sim, p = car.simulator(loop)
    pedal = float(p[sim.model.parameter_names.index("drv_phi_max")])
    target = speed_kmh / 3.6
    shifts: list[float] = []
    horizon = 15.0
    while True:
        start = shifts[-1] + SHIFT["closed"] if shifts else 0.0
        duration = min(MAX_DURATION, start + horizon)
        sol = run(car, loop, shift_inputs(shifts, pedal), duration, 0.0, dt=0.01)
        t100 = _crossing(sol.t, sol["v"], target)
        k = np.flatnonzero((sol.t > start) & (sol["n_d"] >= shift_rpm))
        if len(shifts) + 1 < len(gears) and len(k) and (t100 is None or sol.t[k[0]] < t100):
            ts = _crossing(sol.t[k[0] - 1 :], sol["n_d"][k[0] - 1 :], shift_rpm)
            shifts.append(round(ts if ts is not None else float(sol.t[k[0]]), 3))
            horizon = 15.0
            continue
        if (t100 is not None and sol.t[-1] >= t100 + 1.0) or duration >= MAX_DURATION:
            break
        horizon *= 2  # neither the next shift nor the target speed yet: run longer
    if t100 is None:
        raise ParameterError(
            f"the car did not reach {speed_kmh:g} km/h within {MAX_DURATION:g} s (top speed "
            f"{3.6 * float(np.max(sol['v'])):.1f} km/h); lower --speed or check the engine and gear parameters"
        )
    end = t100 + 1.0
    left, right = driven_wheels(sim.model)
    kpis = {
        "time_0_100_s": t100,
        "shifts": len(shifts),
        "shift_times_s": shifts,
        "engine_speed_at_shifts_rpm": [float(np.interp(ts, sol.t, sol["n_d"])) for ts in shifts],
        "peak_acceleration": float(np.max(sol["ax_b"][sol.t <= end])),
        "peak_driven_wheel_slip": float(np.max(np.maximum(sol[f"kappa{left}"], sol[f"kappa{right}"])[sol.t <= end])),
        "min_engine_speed_rpm": float(np.min(sol["n_d"][sol.t <= end])),
    }
    if speed_kmh != 100.0:
        kpis[f"time_0_{speed_kmh:g}_s"] = kpis.pop("time_0_100_s")
    res = ProcedureResult(
        "acceleration",
        PROCEDURES["acceleration"].standard,
        {
            "speed_kmh": speed_kmh,
            "shift_rpm": shift_rpm,
            "pedal_rad": pedal,
            "shift_duration_s": SHIFT["closed"],
            "variant": car.model.variant,
        },  # fmt: skip
        kpis,
        runs={"acceleration": sol},
    )
    res.notes.append("launch with the engine idling and the clutch open; traction control on the driven wheels")
    res.data.update(car=car, shifts=shifts, t_end=t100)
    res.charts["acceleration.png"] = lambda path: _acceleration_chart(path, sol, shifts, t100, target, P)
    if out is not None:
        res.save(out)
    return res


def _acceleration_chart(path, sol, shifts, t100, target, P):
    from vehicle_eom.runtime.reports.plots import subplots

    k = sol.t <= t100 + 1.0
    t = sol.t[k]
    fig, axes = subplots(3, 1, figsize=(8, 8.5), sharex=True)
    axes[0].plot(t, sol["v"][k] * 3.6, color="tab:blue")
    axes[0].axhline(target * 3.6, color="0.5", ls=":", lw=1)
    axes[0].axvline(t100, color="0.5", ls=":", lw=1)
    axes[0].set_ylabel("speed [km/h]")
    axes[0].annotate(f"{t100:.2f} s", (t100, target * 3.6), xytext=(-60, -25), textcoords="offset points")
    axes[1].plot(t, sol["n_d"][k], color="tab:green")
    axes[1].set_ylabel("engine speed [rpm]", color="tab:green")
    ax = axes[1].twinx()
    ax.step(t, sol["gear"][k], where="post", color="tab:brown")
    ax.set_ylabel("gear [-]", color="tab:brown")
    axes[2].plot(t, sol["ax_b"][k], color="tab:red")
    axes[2].set_ylabel("acceleration [m/s²]", color="tab:red")
    ax = axes[2].twinx()
    ax.plot(t, sol["clutch"][k], color="tab:purple")
    ax.set_ylabel("clutch (0 open .. 1 closed) [-]", color="tab:purple")
    ax.set_ylim(-0.05, 1.05)
    axes[2].set_xlabel("time [s]")
    for a in axes:
        a.grid(alpha=0.3)
        for ts in shifts:
            a.axvline(ts, color="0.8", lw=0.8)
    fig.suptitle("0-100 km/h acceleration (grey: shifts)")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=110, format="png")


@checked(res=ProcedureResult)
def braking_gradient(res: ProcedureResult, free: list[str] | None = None) -> dict:
    """Gradient of `braking`'s ``stopping_distance`` with respect to the vehicle's parameters.

    S = x(t_s) - x(t_0), with t_0 the brake's onset (fixed) and t_s the time the speed falls
    to V_REST: vx(t_s, p) = V_REST. The implicit-function theorem on that crossing gives
    dt_s/dp = -(dvx/dp)(t_s) / a(t_s), with a the run's deceleration there (ax_b: on the
    straight line the body x axis stays along the path), so
    dS/dp = dx/dp(t_s) + vx(t_s) dt_s/dp - dx/dp(t_0). The procedure sets the brake torque
    to m r_w a: with the brake input scaled by b (``drv_brake_gain``, 1 at the run),
    dS/dm and dS/dr_w also hold dS/db / m and dS/db / r_w. Every partial derivative comes
    from one IDAS adjoint sweep through the run (`studies.gradient`).
    """
    from vehicle_eom.runtime.inputs.scenario import Scenario
    from vehicle_eom.runtime.studies.gradient import Result, gradients

    car, sol, t0, ts = res.data["car"], res.runs["braking"], res.data["brake_onset"], res.data["t_stop"]
    loop, inputs = res.data["loop"], res.data["inputs"]
    sim, p = car.simulator(loop)
    names = gradient_parameters(car, free)
    names_all = names + ["drv_brake_gain"]
    sc = Scenario(name="braking", duration=ts, output_step=0.005, initial_speed=res.data["speed"], inputs=inputs)
    results = [Result(f"x_c@{t0:.6f}", "at", "x_c", t0), Result(f"x_c@{ts:.6f}", "at", "x_c", ts),
               Result(f"vx_b@{ts:.6f}", "at", "vx_b", ts)]  # fmt: skip
    g = gradients(sim, sc, p, results, names_all)
    dx0, dxs, dvs = (np.array([g.gradients[r.text][n] for n in names_all]) for r in results)
    a = float(np.interp(ts, sol.t, sol["ax_b"]))
    dts = -dvs / a
    dS = dxs + V_REST * dts - dx0
    kb = names_all.index("drv_brake_gain")
    d = dS[: len(names)].copy()
    for j, n in enumerate(names):  # the brake torque m r_w a is set from them
        if n in ("m", "r_w"):
            d[j] += dS[kb] / car.values[n]
    value = g.values[results[1].text] - g.values[results[0].text]
    not_differentiated = ["mean_fully_developed_deceleration (threshold speeds: differentiable the same way)",
                          "stopped (a yes/no)"]  # fmt: skip
    return kpi_gradient("stopping_distance", value, d, names, car, g.reference,
                        f"IDAS adjoints and the implicit-function theorem on the stop ({g.method})",
                        not_differentiated=not_differentiated)  # fmt: skip
