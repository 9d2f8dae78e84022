"""Obstacle-avoidance and stability tests (the README's "Driver and test procedures").

- `double_lane_change`: ISO 3888-1, the driver follows the lane centres of the standard's
  cone layout for the car's width at the entry speed, pedal released at the entry;
  `max_passed_speed_kmh` by bisection on the entry speed;
- `sine_with_dwell`: FMVSS 126 / UN R140, the steering-wheel angle for 0.3 g from a slowly
  increasing steer, then 0.7 Hz sines with a 500 ms dwell at rising amplitudes, coasting.

The body outline for the cones is a rectangle of the car's width and length; width and
overhangs are settings (defaults: the larger track + 0.25 m; 0.85 m in front of the front
axle, 0.95 m behind the rear one).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from vehicle_eom.derive.corners import WHEELS
from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.driver import ClosedLoop, gear_for_speed
from vehicle_eom.runtime.driver.gates import gate_path
from vehicle_eom.runtime.driver.paths import LaneChange
from vehicle_eom.runtime.driver.paths import Path as DriverPath
from vehicle_eom.runtime.errors import ParameterError, SimulationError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Ramp, SineWithDwell, Step
from vehicle_eom.runtime.procedures.common import (
    DEG,
    G,
    ProcedureResult,
    check_range,
    kpi_gradient,
    run,
    vehicle,
)
from vehicle_eom.runtime.procedures.record import PROCEDURES, gradient_parameters

OVERHANG_FRONT, OVERHANG_REAR = 0.85, 0.95


def _outline(x, y, psi, front, rear, width):
    """Corners (4, 2, n) of the body rectangle at each sample."""
    c, s = np.cos(psi), np.sin(psi)
    pts = []
    for lx, ly in ((front, width / 2), (front, -width / 2), (-rear, -width / 2), (-rear, width / 2)):
        pts.append((x + lx * c - ly * s, y + lx * s + ly * c))
    return np.array(pts)


def cone_clearance(sol, path: LaneChange, front: float, rear: float, width: float) -> tuple[float, list]:
    """(least clearance in m between the body outline and the cone lines, where it occurs).

    At each sample where the body spans a cone pair's x, the outline's y-extent there must lie
    between the pair; the clearance is the smaller distance to the two cones (negative: touched).
    """
    x, y, psi = sol.state("x_c"), sol.state("y_c"), sol.state("psi")
    P = _outline(x, y, psi, front, rear, width)  # (4, 2, n)
    worst, where = math.inf, []
    for xc, y_left, y_right in path.cones():
        ys = []
        for k in range(4):
            a, b = P[k], P[(k + 1) % 4]
            lo, hi = np.minimum(a[0], b[0]), np.maximum(a[0], b[0])
            hit = (lo <= xc) & (xc <= hi) & (hi > lo)
            f = np.where(hit, (xc - a[0]) / np.where(hi > lo, b[0] - a[0], 1.0), np.nan)
            ys.append(np.where(hit, a[1] + f * (b[1] - a[1]), np.nan))
        ys = np.array(ys)
        spans = np.isfinite(ys).any(axis=0)
        if not spans.any():
            continue  # the car never reached this cone (a run that ended early)
        top, bottom = np.nanmax(ys[:, spans], axis=0), np.nanmin(ys[:, spans], axis=0)
        clear = min(float(np.min(y_left - top)), float(np.min(bottom - y_right)))
        if clear < worst:
            worst, where = clear, [xc, y_left, y_right]
    return worst, where


#: the driver's paths through a lane-change course: `driver_path`'s ``path`` argument
PATHS = ("centre", "gates")

#: least distance (m) the gates path leaves between the body and a cone line
GATE_CLEARANCE = 0.1


#: the driver's gains on the gates path (a test driver: short preview, quick hands, who steers
#: for the car's understeer: the feedforward is its steady-state steer), under the car's own drv_* settings
GATE_DRIVER = {"drv_T_p": 0.3, "drv_zeta": 1.0, "drv_tau_n": 0.05, "drv_ff_us": 1.0}


def driver_path(course: LaneChange, path: str, width: float, front: float, rear: float) -> DriverPath:
    """The path the driver follows through ``course``: its lane centres (``"centre"``) or the
    smoothest path inside its cones for this body (``"gates"``, `driver.gates.gate_path`)."""
    if check_path(path) == "centre":
        return course
    return gate_path(course, width, front, rear, clearance=GATE_CLEARANCE)


def check_path(path) -> str:
    """``path`` if it names one of `PATHS`, else a ParameterError naming the choices."""
    if path not in PATHS:
        raise ParameterError(f"path must be one of {', '.join(map(repr, PATHS))}, got {path!r}; "
                             "'gates' drives the smoothest path inside the cones")  # fmt: skip
    return path


def path_driver(car, path: str):
    """``car`` with the driver's gains for ``path`` (`GATE_DRIVER` on the gates path)."""
    return replace(car, driver={**GATE_DRIVER, **car.driver}) if path == "gates" else car


def lane_change_run(car, v, gear, course, front, rear, width, dt=0.01, path=None):
    """One run through ``course`` (its cones) at ``v`` (m/s), the driver following ``path``
    (None: the course's lane centres): (solution, least cone clearance in m, where)."""
    loop = ClosedLoop(path=course if path is None else path, speed_control=True)
    x_end = course.sections["lane5"][1] + 10.0
    t_entry = course.lead / v
    inputs = {"gear": Constant(gear), "v_ref": Constant(v), "drive_release": Step(t_entry, 0.0, 1.0)}
    sol = run(car, loop, inputs, 1.6 * x_end / v + 2.0, v, dt=dt, throw=False)  # time to coast through
    clearance, where = cone_clearance(sol, course, front, rear, width)
    reached = sol.state("x_c")[-1] >= course.sections["lane5"][1]
    return sol, clearance if reached else -math.inf, where


@checked()
def double_lane_change(
    *,
    speed_kmh: float = 80.0,
    width: float | None = None,
    out: Path | None = None,
    bisection: tuple[float, float] = (40.0, 140.0),
    tolerance_kmh: float = 1.0,
    path: str = "centre",
    **model,
) -> ProcedureResult:
    """ISO 3888-1 double lane change at ``speed_kmh`` and the highest entry speed that passes.

    ``path``: the driver follows the lane centres (``"centre"``) or the smoothest path inside
    the cones for this car (``"gates"``, `driver.gates.gate_path`, with `GATE_DRIVER`'s gains).

    KPIs: passed (no cone touched by the body outline at ``speed_kmh``), max_passed_speed_kmh
    (bisection on the entry speed within ``bisection`` km/h to ``tolerance_kmh``; a search,
    not differentiable), peak_lateral_acceleration (m/s^2, at ``speed_kmh``), min_cone_clearance
    (m, negative when a cone is touched).
    """
    speed_kmh = check_range("speed_kmh", speed_kmh, 20.0, 200.0, "km/h")
    check_path(path)
    car = vehicle(**model)
    P = car.values
    width = max(P["t_f"], P["t_r"]) + 0.25 if width is None else check_range("width", width, 1.0, 3.0, "m")
    front, rear = P["a"] + OVERHANG_FRONT, P["b"] + OVERHANG_REAR
    course = LaneChange(width=width)
    driven = driver_path(course, path, width, front, rear)
    car = path_driver(car, path)

    def attempt(kmh):
        v = kmh / 3.6
        return lane_change_run(car, v, gear_for_speed(P, v), course, front, rear, width, path=driven)

    sol, clearance, where = attempt(speed_kmh)
    lo, hi = bisection
    ok_lo = attempt(lo)[1] >= 0
    if not ok_lo:
        best = float("nan")
    else:
        while hi - lo > tolerance_kmh:
            mid = 0.5 * (lo + hi)
            if attempt(mid)[1] >= 0:
                lo = mid
            else:
                hi = mid
        best = lo
    ay = sol["ay_b"]
    kpis = {
        "passed": bool(clearance >= 0),
        "max_passed_speed_kmh": best,
        "peak_lateral_acceleration": float(np.max(np.abs(ay))),
        "min_cone_clearance": float(clearance),
    }
    res = ProcedureResult(
        "double-lane-change",
        PROCEDURES["double-lane-change"].standard,
        {
            "speed_kmh": speed_kmh,
            "vehicle_width_m": width,
            "body_length_m": front + rear,
            "pedal": "released at the entry of lane 1",
            "path": path,
            "bisection_kmh": list(bisection),
            "variant": car.model.variant,
        },  # fmt: skip
        kpis,
        runs={"lane_change": sol},
    )
    res.notes.append("max_passed_speed_kmh comes from a bisection (a search over runs): it has no derivative")
    if not ok_lo:
        res.notes.append(f"the car does not pass even at {bisection[0]} km/h")
    res.data.update(path=course, driven=driven, front=front, rear=rear, width=width, where=where)
    res.charts["double_lane_change.png"] = lambda p: _dlc_chart(p, sol, course, front, rear, width, speed_kmh, driven)
    if out is not None:
        res.save(out)
    return res


def _dlc_chart(target, sol, path, front, rear, width, kmh, driven=None):
    from matplotlib.patches import Polygon

    from vehicle_eom.runtime.reports.plots import subplots

    fig, axes = subplots(2, 1, figsize=(11, 6.5), sharex=True, height_ratios=(2, 1))
    ax = axes[0]
    x_end = path.sections["lane5"][1] + 10
    xs, ys = (path if driven is None else driven).centre_line(x_end)
    ax.plot(xs, ys, "--", color="0.5", lw=1, label="driver's path")
    ax.plot(sol.state("x_c"), sol.state("y_c"), color="tab:blue", label="centre of mass")
    P = _outline(sol.state("x_c"), sol.state("y_c"), sol.state("psi"), front, rear, width)
    for k in np.linspace(0, len(sol.t) - 1, 14).astype(int):
        ax.add_patch(Polygon(P[:, :, k], closed=True, fill=False, ec="tab:blue", lw=0.6, alpha=0.6))
    cones = np.array(path.cones())
    ax.plot(cones[:, 0], cones[:, 1], "^", color="tab:orange", label="cones")
    ax.plot(cones[:, 0], cones[:, 2], "^", color="tab:orange")
    ax.set_ylabel("y [m] (scale stretched)")
    ax.set_ylim(
        min(cones[:, 2].min(), sol.state("y_c").min()) - 1.5, max(cones[:, 1].max(), sol.state("y_c").max()) + 1.5
    )
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=3, frameon=False)
    axes[1].plot(sol.state("x_c"), sol["ay_b"], color="tab:red")
    axes[1].set_ylabel("lateral acceleration [m/s²]")
    axes[1].set_xlabel("x [m]")
    for a in axes:
        a.grid(alpha=0.3)
    fig.suptitle(f"ISO 3888-1 double lane change, entry at {kmh:g} km/h")
    fig.tight_layout()
    fig.savefig(target, dpi=110, format="png")


def steer_for_0_3g(car, v, gear, a_target=0.3 * G, rate=13.5 / DEG):
    """FMVSS 126 slowly increasing steer at ``rate`` (rad/s) to 0.5 g, speed held: the
    steering-wheel angle at ``a_target`` from a linear fit of delta_sw on a_y in 0.1 g .. 0.375 g."""
    neutral = 0.5 * G * car.values["i_s"] * car.wheelbase / v**2  # the angle for 0.5 g without understeer
    t_end = min(max(1.0 + 1.5 * neutral / rate, 5.0), 40.0)
    loop = ClosedLoop(path=None, speed_control=True)
    inputs = {"gear": Constant(gear), "v_ref": Constant(v), "delta_sw": Ramp(1.0, t_end, 0.0, rate * (t_end - 1.0))}
    sol = run(car, loop, inputs, t_end, v, dt=0.02)
    ay = sol["ay_b"]
    k = (ay >= 0.1 * G) & (ay <= 0.375 * G)
    if k.sum() < 5:
        raise SimulationError("sine with dwell: the slowly increasing steer did not reach 0.375 g")
    A = np.polyfit(ay[k], sol["delta_sw"][k], 1)
    return float(np.polyval(A, a_target)), sol


@checked()
def sine_with_dwell(
    *,
    speed_kmh: float = 80.0,
    out: Path | None = None,
    max_factor: float = 6.5,
    steering_angle_0_3g_deg: float | None = None,
    compare: bool = True,
    **model,
) -> ProcedureResult:
    """FMVSS 126 / UN R140 sine with dwell at ``speed_kmh``, coasting in gear.

    With ``esc=True`` (the model choice) and ``compare`` the series also runs without ESC (the
    ``*_without_esc`` KPIs and a second chart).

    ``steering_angle_0_3g_deg`` gives A instead of the slowly increasing steer (the series of
    another car's A, or of this car's at other parameters).

    A is the steering-wheel angle for 0.3 g (slowly increasing steer); the series runs 1.5 A,
    2 A, ... up to ``max_factor`` A (at most 270 deg), each from a trimmed start with the pedal
    released. KPIs: yaw_rate_ratio_1s and yaw_rate_ratio_1_75s (yaw rate 1.0 s and 1.75 s after
    the completion of steer over the first yaw-rate peak after the steering reversal; worst
    over the series), lateral_displacement_1_07s (lateral displacement of the centre of mass
    1.07 s after the beginning of steer; least over the amplitudes of 5 A and more), passed
    (at most 35 %, 20 %, and at least 1.83 m).
    """
    speed_kmh = check_range("speed_kmh", speed_kmh, 40.0, 160.0, "km/h")
    car = vehicle(**model)
    v = speed_kmh / 3.6
    gear = gear_for_speed(car.values, v)
    if steering_angle_0_3g_deg is None:
        A, sis = steer_for_0_3g(car.without("esc"), v, gear)
    else:
        A, sis = check_range("steering_angle_0_3g_deg", steering_angle_0_3g_deg, 0.5, 180.0, "deg") / DEG, None
    f, dwell, t0 = 0.7, 0.5, 1.0
    t_cos = t0 + 1 / f + dwell
    factors = [x for x in np.arange(1.5, max_factor + 1e-9, 0.5) if x * A * DEG <= 270.0 + 1e-9]
    rows, runs = _swd_series(car, A, gear, v, factors, f, dwell, t0)
    kpis = _swd_kpis(rows, A)
    compare = compare and car.choice.esc
    off = kpis  # without ESC the series is the one without ESC
    if compare:  # the same series without ESC, for the report
        rows_off, runs_off = _swd_series(car.without("esc"), A, gear, v, factors, f, dwell, t0)
        off = _swd_kpis(rows_off, A)
    elif car.choice.esc:
        off = {"yaw_rate_ratio_1s": math.nan, "yaw_rate_ratio_1_75s": math.nan, "lateral_displacement_1_07s": math.nan,
               "passed": None}  # fmt: skip
    kpis.update({f"{k}_without_esc": off[k] for k in _COMPARED})
    res = ProcedureResult(
        "sine-with-dwell",
        PROCEDURES["sine-with-dwell"].standard,
        {
            "speed_kmh": speed_kmh,
            "gear": gear,
            "frequency_hz": f,
            "dwell_s": dwell,
            "amplitudes": [f"{x:g} A" for x in factors],
            "direction": "left first",
            "pedal": "released",
            "variant": car.model.variant,
        },  # fmt: skip
        kpis,
        runs={**({"slowly_increasing_steer": sis} if sis is not None else {}), **runs},
    )
    res.notes.append("one steering direction (left first); the standard runs both")
    res.data.update(rows=rows, A=A, t_cos=t_cos, t0=t0, f=f, dwell=dwell, gear=gear, speed=v, car=car)
    res.charts["sine_with_dwell.png"] = lambda p: _swd_chart(p, runs, t0, t_cos, rows)
    if not car.choice.esc:
        res.unshown = {f"{k}_without_esc": f"ESC is off: they repeat {', '.join(_COMPARED)}" for k in _COMPARED}
    if compare:
        res.settings["esc"] = "on; the series without ESC in the *_without_esc KPIs and the second chart"
        res.runs.update({f"{k} without ESC": sol for k, sol in runs_off.items()})
        res.data.update(rows_without_esc=rows_off)
        res.charts["sine_with_dwell_esc.png"] = lambda p: _swd_esc_chart(p, runs, runs_off, t0, t_cos)
    if out is not None:
        res.save(out)
    return res


#: the KPIs of the series that sine_with_dwell also gives without ESC (``*_without_esc``)
_COMPARED = ("yaw_rate_ratio_1s", "yaw_rate_ratio_1_75s", "lateral_displacement_1_07s", "passed")


def _swd_series(car, A, gear, v, factors, f, dwell, t0):
    """The runs of the series 1.5 A, 2 A, ...: rows (factor, ratio at 1 s, at 1.75 s, displacement), runs."""
    t_cos = t0 + 1 / f + dwell
    rows, runs = [], {}
    for fac in factors:
        inputs = {"gear": Constant(gear), "phi_p": Constant(0.0), "M_b": Constant(0.0),
                  "delta_sw": SineWithDwell(amplitude=fac * A, frequency=f, t_start=t0, dwell=dwell)}  # fmt: skip
        sol = run(car, ClosedLoop(path=None, speed_control=False), inputs, t_cos + 2.5, v, dt=0.005, throw=False)
        runs[f"{fac:g}A"] = sol
        t, r = sol.t, sol["yaw_rate"]
        after = t >= t0 + 0.75 / f  # from the steering reversal on
        if t[-1] < t_cos + 1.75:
            rows.append((fac, math.inf, math.inf, float("nan")))
            continue
        k_peak = np.flatnonzero(after)[int(np.argmax(np.abs(r[after])))]
        peak = r[k_peak]
        r1 = float(np.interp(t_cos + 1.0, t, r)) / peak
        r175 = float(np.interp(t_cos + 1.75, t, r)) / peak
        y = sol.state("y_c")
        disp = float(np.interp(t0 + 1.07, t, y) - np.interp(t0, t, y))
        rows.append((fac, r1, r175, disp))
    return rows, runs


def _swd_kpis(rows, A) -> dict:
    worst1 = max(r[1] for r in rows)
    worst175 = max(r[2] for r in rows)
    big = [r[3] for r in rows if r[0] >= 5.0 - 1e-9]
    disp = min(big) if big else float("nan")
    return {
        "yaw_rate_ratio_1s": float(worst1),
        "yaw_rate_ratio_1_75s": float(worst175),
        "lateral_displacement_1_07s": disp,
        "passed": bool(worst1 <= 0.35 and worst175 <= 0.20 and (not big or disp >= 1.83)),
        "steering_angle_0_3g_deg": A * DEG,
    }


def _swd_esc_chart(target, runs, runs_off, t0, t_cos):
    """Yaw rate and lateral displacement of the largest amplitude, with and without ESC."""
    from vehicle_eom.runtime.reports.plots import WHEEL_COLOURS, WHEEL_LABELS, subplots

    name = list(runs)[-1]
    fig, axes = subplots(3, 1, figsize=(9, 8.5), sharex=True)
    for sol, label, style in ((runs[name], "with ESC", dict(color="tab:blue")),
                              (runs_off[name], "without ESC", dict(color="tab:red", ls="--"))):  # fmt: skip
        axes[0].plot(sol.t - t0, sol["yaw_rate"] * DEG, label=label, **style)
        axes[1].plot(sol.t - t0, sol.state("y_c") - sol.state("y_c")[0], label=label, **style)
        if "M_b_ctrl1" in sol.columns:
            for i, ls in zip(WHEELS, ("-", "--", "-.", ":")):
                axes[2].plot(sol.t - t0, sol[f"M_b_ctrl{i}"], ls=ls, color=WHEEL_COLOURS[i], label=WHEEL_LABELS[i])
    for ax in axes[:2]:
        for tm in (t_cos + 1.0, t_cos + 1.75):
            ax.axvline(tm - t0, color="0.6", ls=":", lw=1)
    axes[0].set_ylabel("yaw rate [deg/s]")
    axes[1].set_ylabel("lateral displacement [m]")
    axes[2].set_ylabel("ESC brake torque [N·m]")
    axes[2].set_xlabel("time after the beginning of steer [s] (dotted: COS + 1 s, COS + 1.75 s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"FMVSS 126 sine with dwell at {name}, with and without ESC")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(target, dpi=110, format="png")


def _swd_chart(target, runs, t0, t_cos, rows):
    from vehicle_eom.runtime.reports.plots import subplots

    fig, axes = subplots(3, 1, figsize=(9, 8.5), sharex=True)
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    for i, (name, sol) in enumerate(runs.items()):
        c = cmap(i / max(len(runs) - 1, 1))
        axes[0].plot(sol.t - t0, sol["delta_sw"] * DEG, color=c, label=name)
        axes[1].plot(sol.t - t0, sol["yaw_rate"] * DEG, color=c)
        axes[2].plot(sol.t - t0, sol.state("y_c") - sol.state("y_c")[0], color=c)
    for ax in axes:
        for tm in (t_cos + 1.0, t_cos + 1.75):
            ax.axvline(tm - t0, color="0.6", ls=":", lw=1)
        ax.grid(alpha=0.3)
    axes[2].axvline(1.07, color="tab:red", ls=":", lw=1)
    axes[0].set_ylabel("steering-wheel angle [deg]")
    axes[1].set_ylabel("yaw rate [deg/s]")
    axes[2].set_ylabel("lateral displacement [m]")
    axes[2].set_xlabel("time after the beginning of steer [s] (dotted: COS + 1 s, COS + 1.75 s, 1.07 s)")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=min(len(runs), 6), frameon=False)
    fig.suptitle("FMVSS 126 sine with dwell, 0.7 Hz, 500 ms dwell")
    fig.tight_layout(rect=(0, 0.07, 1, 0.96))
    fig.savefig(target, dpi=110, format="png")


@checked(res=ProcedureResult)
def sine_with_dwell_gradient(res: ProcedureResult, free: list[str] | None = None) -> dict:
    """Gradient of `sine_with_dwell`'s ``yaw_rate_ratio_1s`` with respect to the vehicle's parameters.

    The KPI is the worst run's r(t_COS + 1 s) / r_peak. Differentiated in that run (which
    run is worst is a choice, not differentiated): r_peak is the largest |r| sample after
    the steering reversal, whose time does not move the value to first order (at a maximum
    dr/dt = 0), so d(ratio)/dp = (dr(t_1)/dp - ratio dr(t_peak)/dp) / r_peak, both from one
    IDAS adjoint sweep. The steering amplitude A is held at the run's (the standard sets A
    per car from its own slowly increasing steer; ``steering_angle_0_3g_deg`` of the
    procedure holds it the same way).
    """
    from vehicle_eom.runtime.inputs.scenario import Scenario
    from vehicle_eom.runtime.studies.gradient import Result, gradients

    car, rows = res.data["car"], res.data["rows"]
    k = int(np.argmax([r[1] for r in rows]))
    fac = rows[k][0]
    sol = res.runs[f"{fac:g}A"]
    t0, t_cos, f = res.data["t0"], res.data["t_cos"], res.data["f"]
    t, r = sol.t, sol["yaw_rate"]
    after = t >= t0 + 0.75 / f
    t_peak = float(t[np.flatnonzero(after)[int(np.argmax(np.abs(r[after])))]])
    t1 = t_cos + 1.0
    loop = ClosedLoop(path=None, speed_control=False)
    sim, p = car.simulator(loop)
    inputs = {"gear": Constant(res.data["gear"]), "phi_p": Constant(0.0), "M_b": Constant(0.0),
              "delta_sw": SineWithDwell(amplitude=fac * res.data["A"], frequency=f, t_start=t0,
                                        dwell=res.data["dwell"])}  # fmt: skip
    sc = Scenario(name="sine-with-dwell", duration=t1, output_step=0.005, initial_speed=res.data["speed"],
                  inputs=inputs)  # fmt: skip
    names = gradient_parameters(car, free)
    results = [Result(f"yaw_rate@{t_peak:.6f}", "at", "yaw_rate", t_peak),
               Result(f"yaw_rate@{t1:.6f}", "at", "yaw_rate", t1)]  # fmt: skip
    g = gradients(sim, sc, p, results, names)
    peak, r1 = (g.values[x.text] for x in results)
    value = r1 / peak
    dpeak, dr1 = (np.array([g.gradients[x.text][n] for n in names]) for x in results)
    dg = (dr1 - value * dpeak) / peak
    not_differentiated = ["yaw_rate_ratio_1_75s (the same way at COS + 1.75 s)", "lateral_displacement_1_07s",
                          "passed (a yes/no)"]  # fmt: skip
    return kpi_gradient("yaw_rate_ratio_1s", value, dg, names, car, g.reference,
                        f"IDAS adjoints in the worst run, A held ({g.method})", run=f"{fac:g}A",
                        not_differentiated=not_differentiated)  # fmt: skip
