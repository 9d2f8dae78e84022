"""Handling test procedures on the closed-loop model (the README's "Driver and test procedures").

- `steady_state_circular`: ISO 4138, constant radius, speed raised slowly;
- `step_steer`: ISO 7401 step steer at a speed, to a steady lateral acceleration;
- `frequency_response`: ISO 7401 frequency response, by stepped sines.

Each returns a `ProcedureResult` (KPIs, settings, runs, charts); ``out`` writes kpis.json,
report.md and the charts. Speeds are held by the driver's speed control; the gear is the
one nearest 2500 rpm at the test speed (`gear_for_speed`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.driver import Circle, ClosedLoop, gear_for_speed
from vehicle_eom.runtime.errors import ParameterError, SimulationError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Maneuver, Piece, Ramp
from vehicle_eom.runtime.procedures.common import (
    DEG,
    G,
    ProcedureResult,
    check_range,
    kpi_gradient,
    response_times,
    run,
    single_track,
    steady_state_values,
    vehicle,
)
from vehicle_eom.runtime.procedures.record import PROCEDURES, gradient_parameters

LINEAR_RANGE = (0.5, 2.0)  # m/s^2: where the steady-state circular curves are straight (within 3 %)


def _slope(x, y) -> float:
    A = np.vstack([x, np.ones_like(x)]).T
    return float(np.linalg.lstsq(A, y, rcond=None)[0][0])


def _max_steady(t, y, mask, window: float = 1.0) -> float:
    """The largest 1 s moving mean of ``y`` where ``mask`` holds."""
    dt = float(np.median(np.diff(t)))
    n = max(int(round(window / dt)), 1)
    ym = np.convolve(np.where(mask, y, np.nan), np.ones(n) / n, mode="valid")
    return float(np.nanmax(ym)) if np.isfinite(ym).any() else float("nan")


@checked()
def steady_state_circular(
    *,
    radius: float = 100.0,
    accel: float = 0.1,
    gear: int | None = None,
    out: Path | None = None,
    **model,
) -> ProcedureResult:
    """ISO 4138 constant radius: the driver follows a circle of ``radius`` m while the target
    speed rises by ``accel`` m/s^2 from a_y = 0.3 m/s^2 until the car leaves the circle.

    KPIs: understeer_gradient_deg_per_g (d(delta_sw / i_s - L r / v) / d a_y over the linear
    range 0.5..2 m/s^2, L r / v being the Ackermann angle of the path actually driven),
    sideslip_gradient_deg_per_g, roll_gradient_deg_per_g (outward roll positive),
    max_lateral_acceleration (m/s^2, the largest 1 s mean of the body's lateral acceleration:
    where the tyres saturate the car drifts off the circle). The linear range is read while
    the car is within 2 m of the circle.
    """
    radius = check_range("radius", radius, 20.0, 1000.0, "m")
    accel = check_range("accel", accel, 0.01, 1.0, "m/s^2")
    car = vehicle(**model)
    P = car.values
    v0 = max(math.sqrt(0.3 * radius), 5.0)
    v_end = math.sqrt(1.1 * P["mu"] * P["g"] * radius)
    settle = 10.0
    duration = settle + (v_end - v0) / accel
    # the gear for the upper part of the range, where the engine has to carry the cornering drag
    gear = gear_for_speed(P, math.sqrt(0.6 * P["mu"] * P["g"] * radius), 3000.0) if gear is None else int(gear)
    loop = ClosedLoop(path=Circle(radius), speed_control=True)
    inputs = {"gear": Constant(gear), "v_ref": Ramp(settle, duration, v0, v_end)}
    sol = run(car, loop, inputs, duration, v0, dt=0.05, throw=False)
    t, v, r = sol.t, sol["v"], sol["yaw_rate"]
    ay = v * r
    on = (t >= settle) & (np.abs(sol["e_path"]) < 2.0)
    # the part of the run before the car first leaves the circle
    first_off = np.flatnonzero((t >= settle) & ~on)
    if len(first_off):
        on &= t < t[first_off[0]]
    lin = on & (ay >= LINEAR_RANGE[0]) & (ay <= LINEAR_RANGE[1])
    if lin.sum() < 10:
        raise SimulationError(
            f"steady-state circular: too few points in the linear range {LINEAR_RANGE} m/s^2 "
            f"({lin.sum()}); the run ended at t = {t[-1]:.1f} s: {sol.message or 'completed'}"
        )
    L = car.wheelbase
    steer = sol["delta_sw"] / P["i_s"] - L * r / v
    K = _slope(ay[lin], steer[lin])
    beta_grad = _slope(ay[lin], sol["beta"][lin])
    roll = sol.state("phi")
    roll_grad = _slope(ay[lin], roll[lin])
    kpis = {
        "understeer_gradient_deg_per_g": K * DEG * G,
        "sideslip_gradient_deg_per_g": beta_grad * DEG * G,
        "roll_gradient_deg_per_g": roll_grad * DEG * G,  # phi > 0 rolls right: outward in this left turn
        "max_lateral_acceleration": _max_steady(t, sol["ay_b"], t >= settle),
    }
    res = ProcedureResult(
        "steady-state-circular",
        PROCEDURES["steady-state-circular"].standard,
        {
            "radius_m": radius,
            "speed_rise_m_per_s2": accel,
            "gear": gear,
            "variant": car.model.variant,
            "start_speed_m_per_s": v0,
            "linear_range_m_per_s2": list(LINEAR_RANGE),
        },  # fmt: skip
        kpis,
        runs={"circle": sol},
    )
    res.notes.append(
        "lateral acceleration is v r (steady); the understeer gradient subtracts the Ackermann angle L r / v of "
        "the path driven, so the driver's small path offset does not enter it"
    )
    res.data.update(car=car, on=on, linear=lin, a_y=ay, inputs=inputs, duration=duration, speed=v0, loop=loop)
    res.charts["steady_state_circular.png"] = lambda path: _ssc_chart(path, ay, sol, on, lin, P, L, K, beta_grad)
    if out is not None:
        res.save(out)
    return res


def _ssc_chart(path, ay, sol, on, lin, P, L, K, beta_grad):
    from vehicle_eom.runtime.reports.plots import subplots

    fig, axes = subplots(1, 3, figsize=(13, 4.2))
    sw = sol["delta_sw"] * DEG
    after = sol.t >= sol.t[on][0] if on.any() else sol.t >= 0
    off = after & ~on
    for ax, y in zip(axes, (sw, sol["beta"] * DEG, sol.state("phi") * DEG)):
        ax.plot(ay[off], y[off], ".", ms=2, color="tab:gray", label="run, more than 2 m off the circle")
    axes[0].plot(ay[on], sw[on], color="tab:blue", label="run")
    x = np.linspace(0, LINEAR_RANGE[1], 20)
    r_over_v = np.interp(x, ay[on], (sol["yaw_rate"] / sol["v"])[on])
    axes[0].plot(x, (L * r_over_v + K * x) * P["i_s"] * DEG, "--", color="tab:orange", label="linear fit")
    axes[0].set_ylabel("steering-wheel angle δ_sw [deg]")
    axes[1].plot(ay[on], sol["beta"][on] * DEG, color="tab:blue", label="run")
    axes[1].plot(x, beta_grad * x * DEG + np.mean((sol["beta"] - beta_grad * ay)[lin]) * DEG, "--",
                 color="tab:orange", label="linear fit")  # fmt: skip
    axes[1].set_ylabel("sideslip angle β [deg]")
    axes[2].plot(ay[on], sol.state("phi")[on] * DEG, color="tab:blue", label="run")
    roll_fit = np.polyfit(ay[lin], sol.state("phi")[lin], 1)
    axes[2].plot(x, np.polyval(roll_fit, x) * DEG, "--", color="tab:orange", label="linear fit")
    axes[2].set_ylabel("roll angle φ [deg]")
    for ax in axes:
        ax.set_xlabel("lateral acceleration a_y = v r [m/s²]")
        ax.axvspan(*LINEAR_RANGE, color="0.92", zorder=0)
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    from matplotlib.patches import Patch

    handles.append(Patch(color="0.92", label="linear range"))
    fig.legend(handles=handles, loc="lower center", ncol=4, frameon=False)
    fig.suptitle("ISO 4138 steady-state circular, constant radius")
    fig.tight_layout(rect=(0, 0.08, 1, 0.95))
    fig.savefig(path, dpi=110, format="png")


def _steer_step(amplitude: float, t_step: float, rate: float = 400.0 / DEG) -> Ramp:
    return Ramp(t_step, t_step + max(abs(amplitude) / rate, 0.02), 0.0, amplitude)


def _step_run(car, v, gear, amplitude, t_step=1.0, hold=4.0, dt=0.005):
    loop = ClosedLoop(path=None, speed_control=True)
    inputs = {"gear": Constant(gear), "v_ref": Constant(v), "delta_sw": _steer_step(amplitude, t_step)}
    return run(car, loop, inputs, t_step + hold, v, dt=dt)


def _amplitude_for(car, v, gear, a_y: float, t_step=1.0, hold=4.0, tolerance: float = 1e-6):
    """The steering-wheel step that gives a steady v r = ``a_y`` to ``tolerance`` (relative), and
    its run: a secant on the steady lateral acceleration, from the neutral-steer guess."""
    P = car.values
    amp = P["i_s"] * car.wheelbase * a_y / v**2
    prev = None
    for _ in range(10):
        sol = _step_run(car, v, gear, amp, t_step, hold)
        st = steady_state_values(sol, t_step + hold - 1.0)
        got = st["v"] * st["r"]
        if abs(got / a_y - 1) < tolerance:
            break
        if prev is None or prev[1] == got:
            nxt = amp * a_y / got
        else:
            nxt = amp + (a_y - got) * (amp - prev[0]) / (got - prev[1])
        prev, amp = (amp, got), nxt
    return amp, sol, st


@checked()
def step_steer(
    *,
    speed_kmh: float = 80.0,
    lateral_acceleration: float = 4.0,
    out: Path | None = None,
    steering_angle_deg: float | None = None,
    **model,
) -> ProcedureResult:
    """ISO 7401 step steer at ``speed_kmh`` to a steady ``lateral_acceleration`` (m/s^2).

    ``steering_angle_deg`` gives the step's amplitude instead of the search for the lateral
    acceleration (e.g. another parameter set at the same steering).

    The steering wheel turns at 400 deg/s to the amplitude that gives the steady lateral
    acceleration (found by a secant on the run's own gain); the driver holds the speed.
    KPIs: yaw_rate_response_time_s and lateral_acceleration_response_time_s (50 % of the
    steering input to 90 % of the steady response), yaw_rate_peak_time_s, yaw_rate_overshoot
    (peak over steady minus 1), yaw_rate_gain (steady yaw rate over steering-wheel angle, 1/s).
    """
    speed_kmh = check_range("speed_kmh", speed_kmh, 20.0, 200.0, "km/h")
    lateral_acceleration = check_range("lateral_acceleration", lateral_acceleration, 0.5, 8.0, "m/s^2")
    car = vehicle(**model)
    v = speed_kmh / 3.6
    gear = gear_for_speed(car.values, v)
    t_step = 1.0
    if steering_angle_deg is None:
        amp, sol, st = _amplitude_for(car, v, gear, lateral_acceleration, t_step)
    else:
        amp = check_range("steering_angle_deg", steering_angle_deg, 0.1, 360.0, "deg") / DEG
        sol = _step_run(car, v, gear, amp, t_step)
        st = steady_state_values(sol, t_step + 4.0 - 1.0)
    k = sol.t >= t_step - 0.5
    t, sw = sol.t[k], sol["delta_sw"][k]
    tr, tp, over = response_times(t, sw, sol["yaw_rate"][k], t_step)
    ta, _, _ = response_times(t, sw, sol["ay_b"][k], t_step)
    kpis = {
        "yaw_rate_response_time_s": tr,
        "yaw_rate_peak_time_s": tp,
        "yaw_rate_overshoot": over,
        "lateral_acceleration_response_time_s": ta,
        "yaw_rate_gain": st["r"] / amp,
        "steering_wheel_angle_deg": amp * DEG,
    }
    res = ProcedureResult(
        "step-steer",
        PROCEDURES["step-steer"].standard,
        {
            "speed_kmh": speed_kmh,
            "steady_lateral_acceleration_m_per_s2": lateral_acceleration,
            "gear": gear,
            "steering_rate_deg_per_s": 400.0,
            "variant": car.model.variant,
        },  # fmt: skip
        kpis,
        runs={"step": sol},
    )
    res.notes.append("the driver's speed control holds the speed through the step (the standard holds the throttle)")
    track = single_track(car, st)
    res.data.update(single_track=track, speed=v, amplitude=amp, t_step=t_step, car=car, run=sol)
    res.charts["step_steer.png"] = lambda path: _step_chart(path, sol, t_step, v, track)
    if out is not None:
        res.save(out)
    return res


def _step_chart(path, sol, t_step, v, track):
    from vehicle_eom.runtime.reports.plots import subplots

    t = sol.t - t_step
    r_lin, ay_lin = track.step(v, sol.t, sol["delta_sw"])
    fig, axes = subplots(3, 1, figsize=(8, 8), sharex=True)
    axes[0].plot(t, sol["delta_sw"] * DEG, color="tab:blue")
    axes[0].set_ylabel("steering-wheel angle [deg]")
    axes[1].plot(t, sol["yaw_rate"] * DEG, color="tab:blue", label="vehicle-eom")
    axes[1].plot(t, r_lin * DEG, "--", color="tab:orange", label="linear single-track (run's own stiffnesses)")
    axes[1].set_ylabel("yaw rate [deg/s]")
    axes[2].plot(t, sol["ay_b"], color="tab:blue")
    axes[2].plot(t, ay_lin, "--", color="tab:orange")
    axes[2].set_ylabel("lateral acceleration [m/s²]")
    axes[2].set_xlabel("time after the step [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.legend(*axes[1].get_legend_handles_labels(), loc="lower center", ncol=2, frameon=False)
    fig.suptitle("ISO 7401 step steer")
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    fig.savefig(path, dpi=110, format="png")


@dataclass(frozen=True)
class SteppedSine(Maneuver):
    """Sines of the given frequencies one after the other, each a whole number of cycles from 0."""

    starts: tuple
    amplitude: float
    freqs: tuple
    end: float
    kind = "stepped_sine"

    def _pieces(self):
        ps = [Piece(0.0, 0.0)]
        for t0, f in zip(self.starts, self.freqs):
            ps.append(Piece(float(t0), 0.0, 0.0, float(self.amplitude), 2 * math.pi * float(f), 0.0))
        ps.append(Piece(float(self.end), 0.0))
        return ps


FREQUENCIES = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0)
FIT_PER_CYCLE = 25  # samples per cycle of the frequency response's sine fit


def _sine_inputs(v, gear, amp, f):
    """(inputs, fit times) of a frequency-response run at ``f`` Hz (see `frequency_response`)."""
    t0 = math.ceil(f * 1.0) / f  # at least 1 s straight, a whole number of cycles
    settle = math.ceil(max(1.0, 1.0 / f) * f) / f
    a = t0 + settle
    times = a + np.arange(2 * FIT_PER_CYCLE) / (FIT_PER_CYCLE * f)
    end = a + 2.0 / f
    inputs = {"gear": Constant(gear), "v_ref": Constant(v), "delta_sw": SteppedSine((t0,), amp, (f,), end)}
    return inputs, times, end, t0


def _sine_run(car, v, gear, amp, f):
    """A frequency-response run at ``f`` Hz: (solution, fit times, on its output grid)."""
    inputs, times, end, _ = _sine_inputs(v, gear, amp, f)
    m = max(1, math.ceil(1.0 / (FIT_PER_CYCLE * f) / 0.01))  # output step <= 10 ms, the fit times on the grid
    return run(car, ClosedLoop(path=None, speed_control=True), inputs, end, v, dt=1.0 / (FIT_PER_CYCLE * f * m)), times


def _fourier(f, times, y, t0=0.0):
    """The complex amplitude s + i c of y ~ s sin(2 pi f t) + c cos(2 pi f t) + const at samples
    spread evenly over whole cycles (least squares = the discrete Fourier coefficient)."""
    w = 2 * math.pi * f * (np.asarray(times) - t0)
    n = len(times)
    return complex(2.0 / n * np.sum(y * np.sin(w)), 2.0 / n * np.sum(y * np.cos(w)))


@checked()
def frequency_response(
    *,
    speed_kmh: float = 80.0,
    lateral_acceleration: float = 2.0,
    frequencies=FREQUENCIES,
    out: Path | None = None,
    steering_angle_deg: float | None = None,
    **model,
) -> ProcedureResult:
    """ISO 7401 frequency response by sines of the steering wheel (0.1 to 3 Hz), one run each.

    The amplitude gives a steady ``lateral_acceleration`` (``steering_angle_deg`` gives it
    instead). Each frequency f is a run from a trimmed straight start: a whole number of
    cycles of at least 1 s straight, the sine for at least 1 s and one cycle to settle, then
    two cycles whose yaw rate and lateral acceleration are fitted by a sine of f at 25
    equally spaced samples per cycle (least squares, a discrete Fourier coefficient). KPIs:
    yaw_rate_gain_1hz_ratio (gain at 1 Hz over the steady gain) and yaw_rate_phase_1hz_deg
    (negative: the yaw rate lags). The chart shows the linear single-track model built from
    the run's own stiffnesses.
    """
    speed_kmh = check_range("speed_kmh", speed_kmh, 20.0, 200.0, "km/h")
    freqs = tuple(float(f) for f in frequencies)
    if not freqs or any(not (0.01 <= f <= 10.0) for f in freqs):
        raise ParameterError(f"frequencies must lie between 0.01 and 10 Hz, got {frequencies!r}")
    if 1.0 not in freqs:
        freqs = tuple(sorted(set(freqs) | {1.0}))
    car = vehicle(**model)
    v = speed_kmh / 3.6
    gear = gear_for_speed(car.values, v)
    if steering_angle_deg is None:
        amp, step, st = _amplitude_for(car, v, gear, lateral_acceleration)
    else:
        amp = check_range("steering_angle_deg", steering_angle_deg, 0.1, 360.0, "deg") / DEG
        step = _step_run(car, v, gear, amp)
        st = steady_state_values(step, 1.0 + 4.0 - 1.0)
    steady_gain_r = st["r"] / amp
    steady_gain_ay = st["v"] * st["r"] / amp
    rows, sines = [], {}
    for f in freqs:
        sol, times = _sine_run(car, v, gear, amp, f)
        sines[f"{f:g}Hz"] = sol
        k = np.searchsorted(sol.t, times - 1e-9)
        gr, ga = (_fourier(f, times, sol[o][k]) for o in ("yaw_rate", "ay_b"))
        rows.append((f, gr / amp, ga / amp))
    f = np.array([r[0] for r in rows])
    Hr = np.array([r[1] for r in rows])
    Ha = np.array([r[2] for r in rows])
    k1 = int(np.argmin(np.abs(f - 1.0)))
    track = single_track(car, st)
    kpis = {
        "yaw_rate_gain_1hz_ratio": float(abs(Hr[k1]) / steady_gain_r),
        "yaw_rate_phase_1hz_deg": float(np.angle(Hr[k1]) * DEG),
        "lateral_acceleration_gain_1hz_ratio": float(abs(Ha[k1]) / steady_gain_ay),
        "lateral_acceleration_phase_1hz_deg": float(np.angle(Ha[k1]) * DEG),
        "yaw_rate_steady_gain": steady_gain_r,
    }
    res = ProcedureResult(
        "frequency-response",
        PROCEDURES["frequency-response"].standard,
        {
            "speed_kmh": speed_kmh,
            "lateral_acceleration_m_per_s2": lateral_acceleration,
            "gear": gear,
            "steering_wheel_amplitude_deg": amp * DEG,
            "frequencies_hz": list(freqs),
            "variant": car.model.variant,
        },  # fmt: skip
        kpis,
        runs={**sines, "steady": step},
    )
    res.data.update(f=f, yaw_rate=Hr, lateral_acceleration=Ha, single_track=track, speed=v, car=car, amplitude=amp,
                    gear=gear)  # fmt: skip
    res.charts["frequency_response.png"] = lambda path: _fr_chart(path, f, Hr, Ha, steady_gain_r, steady_gain_ay,
                                                                  track, v)  # fmt: skip
    if out is not None:
        res.save(out)
    return res


def _fr_chart(path, f, Hr, Ha, g_r, g_a, track, v):
    from vehicle_eom.runtime.reports.plots import subplots

    fl = np.logspace(np.log10(0.1), np.log10(3.0), 100)
    Lr, La = track.response(v, fl)
    r0, a0 = track.response(v, np.array([1e-4]))
    fig, axes = subplots(2, 1, figsize=(8, 7), sharex=True)
    axes[0].semilogx(f, np.abs(Hr) / g_r, "o-", color="tab:blue", label="yaw rate, vehicle-eom")
    axes[0].semilogx(fl, np.abs(Lr) / abs(r0[0]), "--", color="tab:blue", label="yaw rate, linear single-track")
    axes[0].semilogx(f, np.abs(Ha) / g_a, "s-", color="tab:red", label="lateral acceleration, vehicle-eom")
    axes[0].semilogx(fl, np.abs(La) / abs(a0[0]), "--", color="tab:red",
                     label="lateral acceleration, linear single-track")  # fmt: skip
    axes[0].set_ylabel("gain / steady gain [-]")
    axes[1].semilogx(f, np.angle(Hr) * DEG, "o-", color="tab:blue")
    axes[1].semilogx(fl, np.angle(Lr) * DEG, "--", color="tab:blue")
    axes[1].semilogx(f, np.angle(Ha) * DEG, "s-", color="tab:red")
    axes[1].semilogx(fl, np.angle(La) * DEG, "--", color="tab:red")
    axes[1].set_ylabel("phase [deg]")
    axes[1].set_xlabel("steering frequency [Hz]")
    ticks = [0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0]
    axes[1].set_xticks(ticks)
    axes[1].set_xticklabels([f"{t:g}" for t in ticks])
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=2, frameon=False)
    fig.suptitle("ISO 7401 frequency response (steering-wheel input)")
    fig.tight_layout(rect=(0, 0.1, 1, 0.96))
    fig.savefig(path, dpi=110, format="png")


@checked(res=ProcedureResult)
def step_steer_gradient(res: ProcedureResult, free: list[str] | None = None, samples: int = 11) -> dict:
    """Gradient of the step steer's ``yaw_rate_gain`` with respect to the vehicle's parameters.

    The KPI is g = R / A with R the steady yaw rate (mean over the last second, here of
    ``samples`` equally spaced values) and A the amplitude that makes the steady v r equal
    the target. A depends on the parameters through that condition; with the steering input
    scaled by s (``drv_steer_gain``, 1 at the run), the implicit-function theorem on
    Phi(p, s) = mean(v r) - a_target = 0 gives ds/dp = -Phi_p / Phi_s, and
    dg/dp = (R_p + R_s ds/dp) / A - (R / A) ds/dp. Every partial derivative comes from one
    IDAS adjoint sweep (`studies.gradient`). The response, peak and overshoot times are
    threshold crossings and the maximum of a sampled signal; they are not differentiated here.

    Returns {"kpi", "value", "gradient": {p: dg/dp}, "normalised": {p: (p/g) dg/dp}, "method"}.
    """
    from vehicle_eom.runtime.inputs.scenario import Scenario
    from vehicle_eom.runtime.studies.gradient import Result, gradients

    car, v, amp, t_step = res.data["car"], res.data["speed"], res.data["amplitude"], res.data["t_step"]
    gear = res.settings["gear"]
    hold = 4.0
    loop = ClosedLoop(path=None, speed_control=True)
    sim, p = car.simulator(loop)
    inputs = {"gear": Constant(gear), "v_ref": Constant(v), "delta_sw": _steer_step(amp, t_step)}
    sc = Scenario(name="step-steer", duration=t_step + hold, output_step=0.005, initial_speed=v, inputs=inputs)
    names = gradient_parameters(car, free) + ["drv_steer_gain"]
    t_end = t_step + hold
    times = np.linspace(t_end - 1.0, t_end, samples)
    results = [Result(f"{o}@{t:.6f}", "at", o, float(t)) for o in ("yaw_rate", "v") for t in times]
    g = gradients(sim, sc, p, results, names)
    r = np.array([g.values[f"yaw_rate@{t:.6f}"] for t in times])
    vv = np.array([g.values[f"v@{t:.6f}"] for t in times])
    dr = np.array([[g.gradients[f"yaw_rate@{t:.6f}"][n] for n in names] for t in times])
    dv = np.array([[g.gradients[f"v@{t:.6f}"][n] for n in names] for t in times])
    R = r.mean()
    dR = dr.mean(axis=0)
    dPhi = (vv[:, None] * dr + r[:, None] * dv).mean(axis=0)
    ks = names.index("drv_steer_gain")
    ds = -dPhi / dPhi[ks]
    dg = (dR + dR[ks] * ds) / amp - (R / amp) * ds
    vehicle = [n for n in names if n != "drv_steer_gain"]
    return kpi_gradient("yaw_rate_gain", R / amp, [dg[names.index(n)] for n in vehicle], vehicle, car, g.reference,
                        f"IDAS adjoints and the implicit-function theorem on the amplitude ({g.method})",
                        not_differentiated=["yaw_rate_peak_time_s (a sampled maximum's time)"])  # fmt: skip


@checked(res=ProcedureResult)
def steady_state_circular_gradient(res: ProcedureResult, free: list[str] | None = None, samples: int = 40) -> dict:
    """Gradient of the understeer gradient of `steady_state_circular` (deg/g) with respect to the
    vehicle's parameters.

    The KPI is the least-squares slope of s = delta_sw / i_s - L r / v against a_y = v r over
    the linear range. Here it is taken over ``samples`` equally spaced output times of that
    range (fixed at the run: which samples lie in the range is a threshold, not differentiated),
    so its value is within a few 1e-3 of the KPI of all samples. Its gradient: the slope's
    derivative in every sample (chain rule) times the samples' gradients from one IDAS adjoint
    sweep, plus the explicit dependence of s on i_s, a and b.
    """
    from vehicle_eom.runtime.inputs.scenario import Scenario
    from vehicle_eom.runtime.studies.gradient import Result, gradients

    car, sol, lin = res.data["car"], res.runs["circle"], res.data["linear"]
    sim, p = car.simulator(res.data["loop"])
    idx = np.flatnonzero(lin)
    pick = idx[np.unique(np.linspace(0, len(idx) - 1, min(samples, len(idx))).round().astype(int))]
    times = sol.t[pick]
    sc = Scenario(name="steady-state-circular", duration=float(times[-1]), output_step=0.05,
                  initial_speed=res.data["speed"], inputs=res.data["inputs"])  # fmt: skip
    names = gradient_parameters(car, free)
    outs = ("delta_sw", "yaw_rate", "v")
    results = [Result(f"{o}@{t:.6f}", "at", o, float(t)) for o in outs for t in times]
    g = gradients(sim, sc, p, results, names)
    Y = {o: np.array([g.values[f"{o}@{t:.6f}"] for t in times]) for o in outs}
    dY = {o: np.array([[g.gradients[f"{o}@{t:.6f}"][n] for n in names] for t in times]) for o in outs}
    P = car.values
    L = P["a"] + P["b"]
    d, r, v = Y["delta_sw"], Y["yaw_rate"], Y["v"]
    a = v * r
    s = d / P["i_s"] - L * r / v
    da = v[:, None] * dY["yaw_rate"] + r[:, None] * dY["v"]
    ds = dY["delta_sw"] / P["i_s"] - L * (dY["yaw_rate"] / v[:, None] - (r / v**2)[:, None] * dY["v"])
    for j, n in enumerate(names):  # explicit dependence of s on the parameters
        if n == "i_s":
            ds[:, j] += -d / P["i_s"] ** 2
        if n in ("a", "b"):
            ds[:, j] += -r / v
    am, sm = a.mean(), s.mean()
    Saa = np.sum((a - am) ** 2)
    K = np.sum((a - am) * (s - sm)) / Saa
    # dK = sum_i [(s_i - sm) - 2 K (a_i - am)] da_i / Saa + sum_i (a_i - am) ds_i / Saa
    dK = (((s - sm) - 2 * K * (a - am))[:, None] * da).sum(axis=0) / Saa + ((a - am)[:, None] * ds).sum(axis=0) / Saa
    unit = DEG * G
    return kpi_gradient(
        "understeer_gradient_deg_per_g", K * unit, dK * unit, names, car, g.reference,
        f"IDAS adjoints of {len(times)} samples of the linear range and the slope's chain rule ({g.method})",
        samples=[float(t) for t in times],
        not_differentiated=["sideslip_gradient_deg_per_g", "roll_gradient_deg_per_g", "max_lateral_acceleration"],
    )  # fmt: skip


def _crossing_gradient(h, rel_a, rel_b, drel_a, drel_b, level=0.9):
    """Derivative of t = t_a + h (level - rel_a) / (rel_b - rel_a), the linear interpolation
    of a threshold crossing between two samples, from the samples' derivatives."""
    d = rel_b - rel_a
    return h * (-drel_a * d - (level - rel_a) * (drel_b - drel_a)) / d**2


def _relative(y, dy, y0, dy0, span, dspan):
    """rel = (y - y0) / span and its derivative from those of y, y0 and span."""
    return (y - y0) / span, ((dy - dy0) * span - (y - y0) * dspan) / span**2


@checked(res=ProcedureResult)
def step_steer_time_gradients(res: ProcedureResult, free: list[str] | None = None) -> dict:
    """Gradients of the step steer's threshold-crossing KPIs with respect to the vehicle's parameters.

    ``yaw_rate_response_time_s`` and ``lateral_acceleration_response_time_s`` are t90 - t50:
    t50 the time the steering input reaches half its amplitude, t90 the time the response
    y crosses 90 % of its steady value, rel = (y - y_0) / (y_ss - y_0) = 0.9, found by linear
    interpolation between the two samples around it (y_0 the first sample of the window,
    y_ss the mean of the last 20). By the implicit-function theorem on that crossing, t90's
    derivative follows from the derivatives of the two samples, of y_0 and of y_ss
    (`_crossing_gradient`), all from one IDAS adjoint sweep. ``yaw_rate_overshoot``,
    rel - 1 at the peak sample, follows from that sample's derivative. The steering input
    (amplitude and rate) is held at the run's, so t50 does not move (``steering_angle_deg``
    of the procedure holds it the same way). ``yaw_rate_peak_time_s`` is the time of a
    sampled maximum, piecewise constant in the parameters: not differentiated.

    Returns {kpi: {"value", "gradient", "normalised", ...}} for the three KPIs.
    """
    from vehicle_eom.runtime.inputs.scenario import Scenario
    from vehicle_eom.runtime.studies.gradient import Result, gradients

    car, sol, v, amp, t_step = (res.data[k] for k in ("car", "run", "speed", "amplitude", "t_step"))
    gear = res.settings["gear"]
    hold = 4.0
    loop = ClosedLoop(path=None, speed_control=True)
    sim, p = car.simulator(loop)
    inputs = {"gear": Constant(gear), "v_ref": Constant(v), "delta_sw": _steer_step(amp, t_step)}
    sc = Scenario(name="step-steer", duration=t_step + hold, output_step=0.005, initial_speed=v, inputs=inputs)
    names = gradient_parameters(car, free)
    k = sol.t >= t_step - 0.5
    t = sol.t[k]
    h = float(t[1] - t[0])
    plan = {}  # output -> (times of y_0, the bracket, the peak, the last 20)
    for out in ("yaw_rate", "ay_b"):
        y = sol[out][k]
        rel = (y - y[0]) / (np.mean(y[-20:]) - y[0])
        k90 = int(np.argmax(rel >= 0.9))
        kp = int(np.argmax(np.where(t >= t_step, rel, -np.inf)))
        plan[out] = (t[0], t[k90 - 1], t[k90], t[kp], t[-20:])
    results, seen = [], set()
    for out, (t0, ta, tb, tp, tss) in plan.items():
        for tt in (t0, ta, tb, tp, *tss):
            text = f"{out}@{tt:.6f}"
            if text not in seen:
                seen.add(text)
                results.append(Result(text, "at", out, float(tt)))
    g = gradients(sim, sc, p, results, names)

    def val(out, tt):
        return g.values[f"{out}@{tt:.6f}"]

    def der(out, tt):
        return np.array([g.gradients[f"{out}@{tt:.6f}"][n] for n in names])

    grads = {}
    for out, key in (("yaw_rate", "yaw_rate_response_time_s"), ("ay_b", "lateral_acceleration_response_time_s")):
        t0, ta, tb, tp, tss = plan[out]
        y0, ya, yb, yp = (val(out, x) for x in (t0, ta, tb, tp))
        dy0, dya, dyb, dyp = (der(out, x) for x in (t0, ta, tb, tp))
        yss = np.mean([val(out, x) for x in tss])
        dyss = np.mean([der(out, x) for x in tss], axis=0)
        span, dspan = yss - y0, dyss - dy0

        ra, dra = _relative(ya, dya, y0, dy0, span, dspan)
        rb, drb = _relative(yb, dyb, y0, dy0, span, dspan)
        # the KPI is t90 - t50 with t50 held: its value is the procedure's, its derivative t90's
        entries = [(key, res.kpis[key], _crossing_gradient(h, ra, rb, dra, drb))]
        if out == "yaw_rate":
            rp, drp = _relative(yp, dyp, y0, dy0, span, dspan)
            entries.append(("yaw_rate_overshoot", rp - 1.0, drp))
        for name, value, d in entries:
            grads[name] = kpi_gradient(name, value, d, names, car, g.reference,
                                       f"IDAS adjoints, the implicit-function theorem on the crossing, steering held "
                                       f"({g.method})")  # fmt: skip
    return grads


@checked(res=ProcedureResult)
def step_steer_gradients(res: ProcedureResult, free: list[str] | None = None, kpis=None) -> dict:
    """{kpi: gradient} of the step steer: yaw_rate_gain (`step_steer_gradient`) and the threshold
    crossings and overshoot (`step_steer_time_gradients`); ``kpis`` picks some (default: all four)."""
    want = set(kpis or PROCEDURES["step-steer"].differentiated)
    out = {"yaw_rate_gain": step_steer_gradient(res, free)} if "yaw_rate_gain" in want else {}
    if want - {"yaw_rate_gain"}:
        out.update({k: g for k, g in step_steer_time_gradients(res, free).items() if k in want})
    return out


@checked(res=ProcedureResult)
def frequency_response_gradients(res: ProcedureResult, free: list[str] | None = None, samples: int = 11) -> dict:
    """Gradients of the frequency response's ``yaw_rate_gain_1hz_ratio`` and ``yaw_rate_phase_1hz_deg``.

    At 1 Hz the fit is the discrete Fourier coefficient c = s + i c' of the yaw rate's 50
    samples over two cycles, a linear function of them; the steady gain is the step run's
    mean yaw rate over its last second, here of ``samples`` equally spaced values. With the
    steering amplitude held at the run's (``steering_angle_deg`` of the procedure holds it the
    same way), ratio = |c| / R and phase = arg c, whose derivatives follow by the chain rule
    from the samples' gradients: one IDAS adjoint sweep of the 1 Hz run and one of the step run.

    Returns {kpi: gradient} for the two KPIs.
    """
    from vehicle_eom.runtime.inputs.scenario import Scenario
    from vehicle_eom.runtime.studies.gradient import Result, gradients

    car, v, amp, gear = (res.data[k] for k in ("car", "speed", "amplitude", "gear"))
    names = gradient_parameters(car, free)
    sim, p = car.simulator(ClosedLoop(path=None, speed_control=True))
    inputs, times, end, _ = _sine_inputs(v, gear, amp, 1.0)
    sc = Scenario(name="frequency-response", duration=end, output_step=0.01, initial_speed=v, inputs=inputs)
    g1 = gradients(sim, sc, p, [Result(f"yaw_rate@{t:.6f}", "at", "yaw_rate", float(t)) for t in times], names)
    y = np.array([g1.values[f"yaw_rate@{t:.6f}"] for t in times])
    dy = np.array([[g1.gradients[f"yaw_rate@{t:.6f}"][n] for n in names] for t in times])
    w = 2 * math.pi * times
    ws, wc = 2.0 / len(times) * np.sin(w), 2.0 / len(times) * np.cos(w)
    s, c = ws @ y, wc @ y
    ds, dc = ws @ dy, wc @ dy
    t_step, hold = 1.0, 4.0
    steady_inputs = {"gear": Constant(gear), "v_ref": Constant(v), "delta_sw": _steer_step(amp, t_step)}
    sc2 = Scenario(name="step", duration=t_step + hold, output_step=0.005, initial_speed=v, inputs=steady_inputs)
    ts = np.linspace(t_step + hold - 1.0, t_step + hold, samples)
    g2 = gradients(sim, sc2, p, [Result(f"yaw_rate@{t:.6f}", "at", "yaw_rate", float(t)) for t in ts], names)
    R = np.mean([g2.values[f"yaw_rate@{t:.6f}"] for t in ts])
    dR = np.mean([[g2.gradients[f"yaw_rate@{t:.6f}"][n] for n in names] for t in ts], axis=0)
    mag = math.hypot(s, c)
    ratio = mag / R
    d_ratio = (s * ds + c * dc) / mag / R - mag * dR / R**2
    phase = math.atan2(c, s) * DEG
    d_phase = (s * dc - c * ds) / (s * s + c * c) * DEG
    method = f"IDAS adjoints of the 1 Hz fit samples and the steady samples, amplitude held ({g1.method})"
    return {key: kpi_gradient(key, value, d, names, car, g1.reference, method)
            for key, value, d in (("yaw_rate_gain_1hz_ratio", ratio, d_ratio),
                                  ("yaw_rate_phase_1hz_deg", phase, d_phase))}  # fmt: skip
