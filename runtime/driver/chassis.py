"""Chassis controllers inside the DAE: ABS, ESC and traction control (the README's "Chassis control").

Each is a law of the state, composed with a vehicle variant like the driver
(`closed_loop.closed_loop_model`, switched on by `ClosedLoop.abs`, ``esc``, ``tcs``). They
act on the wheels' brake demands (the inputs M_b_fl..M_b_rr on top of each wheel's share of
M_b, so through the brake actuators of derive/elements/brakes.py) and on the pedal. Every
law is smooth (C1) and exactly inactive below its threshold: a run in which no controller
acts is the run without them, and every KPI stays differentiable.

- **ESC**: yaw-rate reference r_ref = v delta / (L + K_us v^2), delta = delta_sw / i_s, the
  steady yaw rate of the car's own linear single-track model, saturated (smoothly) at
  mu g / v. K_us = m / L' (b' (1/C_f + t_f / k_s) - a' / C_r) from the car's own parameters:
  the axle cornering stiffnesses of the tyre law at the static loads (mf: mu N B C per
  wheel, tanh: N K_s), the steering compliance k_s against the front trail t_f = t_p + t_c,
  and the lateral forces acting t_f behind the front and t_p behind the rear axle
  (a' = a - t_f, b' = b + t_p, L' = a' + b'); another tyre law's axle stiffnesses are read from
  the model's lateral forces at the static loads (`probe_stiffness`). The yaw-moment request (as a brake torque)
  u = -k_yaw db(r - r_ref, d_r) + k_beta db(beta, beta_max), db a dead band (C1, its yaw-rate
  corner smoothed over 0.03 rad/s: sharper corners cost integrator steps), goes to the
  left wheels when positive and to the right ones when negative; to the front wheel when
  it opposes the yaw rate (oversteer: the outer front) and to the rear when it adds to it
  (understeer: the inner rear, weighted by k_under); capped at T_max, faded in from
  v_min / 2 to v_min; the pedal is cut by esc_cut smoothstep(u^2 / T_cut^2).
- **ABS**: per wheel the release r_i = r_max smoothstep((s_i - s* + w) / 2w) of the wheel's
  demand D_i, s_i = -kappa_i its braking slip, s* the target slip (default the tyre's peak
  slip), w the half band, r_max < 1 (never a full release), faded out below v_fade; at
  the rear the wheel that needs more release sets it for both (select-low, a smooth max
  that is 0 when both are); at the front each wheel's torque is held within
  k_front times the other's plus T_front (against split-mu yaw).
- **Traction control**: each driven wheel spinning beyond s_low gets brake torque
  T_max smoothstep((kappa_i - s_low) / (s_high - s_low)), and the pedal is cut by
  tcs_cut smoothstep of the larger driven slip over the same band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from vehicle_eom.derive.corners import FRONT, LEFT, WHEEL_SUFFIX, WHEELS  # noqa: F401  (SymPy-free; re-exported)
from vehicle_eom.runtime.errors import ParameterError


@dataclass(frozen=True)
class ControllerParameter:
    name: str
    unit: str
    description: str
    low: float
    high: float
    source: str


_TUNED = "chosen so that the default car passes FMVSS 126 (the README's chassis-control section)"
ABS_PARAMETERS = (
    ControllerParameter("abs_slip", "-", "ABS: target braking slip ratio", 0.02, 0.5,
                        "the tyre's peak slip (Magic Formula: C atan(B s - E (B s - atan B s)) = pi/2)"),
    ControllerParameter("abs_band", "-", "ABS: half width of the release band around abs_slip", 0.002, 0.2,
                        "+-0.02, about the slip range of a wheel cycle of a hydraulic ABS, Reif (2014)"),
    ControllerParameter("abs_release_max", "-", "ABS: largest release of a wheel's demand", 0.1, 0.999,
                        "0.95: a wheel is never released fully (pressure kept above the wheel's return)"),
    ControllerParameter("abs_v_fade", "m/s", "ABS: below this speed the release fades out (to stop)", 0.05, 5.0,
                        "0.5 m/s: the slip ratio has no meaning at rest (eq 8's regularisation)"),
    ControllerParameter("abs_front_ratio", "-", "ABS: a front wheel's torque at most this times the other's",
                        1.0, 10.0, "1.4: yaw-moment build-up delay on split mu, Burckhardt (1993)"),
    ControllerParameter("abs_front_offset", "N*m", "ABS: plus this torque (front limiter)", 0.0, 5000.0,
                        "100 N*m: the limiter stays out of a straight stop's small differences"),
)  # fmt: skip
ESC_PARAMETERS = (
    ControllerParameter("esc_k_yaw", "N*m*s/rad", "ESC: brake torque per rad/s of yaw-rate error", 0.0, 1e6, _TUNED),
    ControllerParameter("esc_deadband", "rad/s", "ESC: yaw-rate error that gives no intervention", 0.0, 1.0,
                        "0.02 rad/s: above a yaw-rate sensor's noise (the README's chassis-control section)"),
    ControllerParameter("esc_beta_max", "rad", "ESC: sideslip beyond which it intervenes", 0.005, 0.5,
                        "4 deg: the sideslip a driver still controls, van Zanten (2000)"),
    ControllerParameter("esc_k_beta", "N*m/rad", "ESC: brake torque per rad of sideslip beyond esc_beta_max",
                        0.0, 1e6, _TUNED),
    ControllerParameter("esc_k_under", "-", "ESC: weight of the understeer (inner rear) intervention", 0.0, 2.0,
                        "0.5: the rear carries less brake torque before it locks"),
    ControllerParameter("esc_T_max", "N*m", "ESC: largest brake torque of an intervention", 10.0, 1e4,
                        "3000 N*m: about a wheel's locking torque on dry asphalt"),
    ControllerParameter("esc_v_min", "m/s", "ESC: speed from which it acts fully (faded in from half of it)",
                        0.5, 30.0, "5 m/s: below it a car does not spin; FMVSS 126 tests at 80 km/h"),
    ControllerParameter("esc_T_cut", "N*m", "ESC: intervention torque at which the pedal is cut by esc_cut",
                        1.0, 1e4, "500 N*m: an intervention of that size takes the drive away"),
    ControllerParameter("esc_cut", "-", "ESC: largest engine-torque cut (of the pedal)", 0.0, 1.0,
                        "1: the whole pedal, as an ESC asks the engine for idle torque"),
)  # fmt: skip
TCS_PARAMETERS = (
    ControllerParameter("tcs_slip_low", "-", "TCS: driven-wheel slip ratio where it starts to act", 0.005, 0.5,
                        "0.06: below the tyre's peak slip, so the target holds with margin"),
    ControllerParameter("tcs_slip_high", "-", "TCS: slip ratio of its full intervention (the target)", 0.01, 1.0,
                        "0.1: the slip the driver's traction control holds (drv_kappa_max)"),
    ControllerParameter("tcs_T_max", "N*m", "TCS: brake torque on a spinning driven wheel at full intervention",
                        0.0, 1e4, "2000 N*m: a first-gear drive torque at the wheel"),
    ControllerParameter("tcs_cut", "-", "TCS: largest pedal cut", 0.0, 1.0,
                        "0.8: most of the drive is taken away, some left to move off"),
)  # fmt: skip


def controller_parameters(abs_: bool, esc: bool, tcs: bool) -> tuple[ControllerParameter, ...]:
    """The parameters of the controllers switched on, in the composed model's order."""
    return (ABS_PARAMETERS if abs_ else ()) + (ESC_PARAMETERS if esc else ()) + (TCS_PARAMETERS if tcs else ())


def _static_axle_loads(P: dict) -> dict:
    """Each axle's static load per wheel, N: m g b / 2L at the front, m g a / 2L at the rear."""
    L = P["a"] + P["b"]
    return {"front": P["m"] * P["g"] * P["b"] / (2 * L), "rear": P["m"] * P["g"] * P["a"] / (2 * L)}


def _mf61_at_static_load(P: dict, axle: str, kappa, m):
    """``mf61.steady_state`` of ``axle``'s tyre (the car's ``front.*`` or ``rear.*`` values) at its
    static load, upright, slip angle 0, at slip ratio ``kappa``, in the math namespace ``m``."""
    from vehicle_eom.derive import mf61

    c = {n: P[f"{axle}.{n}"] for n in mf61.COEFFICIENTS}
    return mf61.steady_state(m, c, kappa, 0.0, _static_axle_loads(P)[axle], 0.0, P[f"{axle}.INFLPRES"], None,
                             fmt=P[f"{axle}.pac2002"])  # fmt: skip


def tyre_friction(P: dict, tyre: str) -> tuple:
    """(mu_x, mu_y), the friction coefficients of the car's tyres on the road (numbers or CasADi).

    ``mu`` for the mf and tanh laws; for mf61 the smaller over the axles of the peak pure-slip
    coefficients mu_x, mu_y of each axle's tyre at its static load (4.E13, 4.E23), which the
    tyre's coefficients (PDX1, PDY1, LMUX, LMUY, ...) set and ``mu`` does not enter.
    """
    if tyre != "mf61":
        return P["mu"], P["mu"]
    from vehicle_eom.derive import mf61

    symbolic = any(isinstance(v, (ca.SX, ca.MX)) for v in (P["m"], P["front.PDX1"], P["front.PDY1"]))
    m = mf61.Math.of(ca) if symbolic else mf61.PYTHON_MATH
    low = ca.fmin if symbolic else min
    t = {axle: _mf61_at_static_load(P, axle, 0.0, m) for axle in ("front", "rear")}
    return tuple(low(abs(t["front"][k]), abs(t["rear"][k])) for k in ("mux", "muy"))


def peak_slip(P: dict, tyre: str) -> float:
    """The slip magnitude of the tyre law's largest force.

    The Magic Formula's C atan(x) = pi/2, x = (1 - E) B s + E atan(B s), solved by Newton's
    method in B s; for mf61 the braking slip of the largest -Fx of each axle's tyre at its
    static load (`_mf61_at_static_load` on a grid of 4001 slips from -1 to 0), the smaller of
    the axles; the tanh law saturates (no peak) and takes the Magic Formula's default
    shape's 0.192.
    """
    if tyre == "mf61":
        import numpy as np

        from vehicle_eom.derive import mf61

        kappa = np.linspace(-1.0, 0.0, 4001)
        numpy = mf61.Math.of(np)
        return min(float(-kappa[np.argmin(_mf61_at_static_load(P, axle, kappa, numpy)["Fx"])])
                   for axle in ("front", "rear"))  # fmt: skip
    B, C, E = P["B_mf"], P["C_mf"], P["E_mf"]
    if tyre != "mf" or C <= 1.0:
        B, C, E = 12.0, 1.4, 0.2
    X = math.tan(math.pi / (2 * C))
    y = X
    for _ in range(50):
        f, df = (1 - E) * y + E * math.atan(y) - X, (1 - E) + E / (1 + y * y)
        y -= f / df
    return y / B


def chassis_defaults(P: dict, tyre: str) -> dict[str, float]:
    """Every controller parameter's default for the car of the parameter values ``P``."""
    return {
        "abs_slip": peak_slip(P, tyre), "abs_band": 0.02, "abs_release_max": 0.95, "abs_v_fade": 0.5,
        "abs_front_ratio": 1.4, "abs_front_offset": 100.0,
        "esc_k_yaw": 12000.0, "esc_deadband": 0.02, "esc_beta_max": math.radians(4.0), "esc_k_beta": 100000.0,
        "esc_k_under": 0.5, "esc_T_max": 3000.0, "esc_v_min": 5.0, "esc_T_cut": 500.0, "esc_cut": 1.0,
        "tcs_slip_low": 0.06, "tcs_slip_high": 0.1, "tcs_T_max": 2000.0, "tcs_cut": 0.8,
    }  # fmt: skip


def smoothstep(x):
    """0 for x <= 0, 1 for x >= 1, 3x^2 - 2x^3 between: C1, exactly 0 and 1 outside."""
    c = ca.fmin(ca.fmax(x, 0), 1)
    return c * c * (3 - 2 * c)


def ramp(x, w):
    """Smooth max(x, 0): exactly 0 for x <= 0, x^2 / 2w up to w, x - w/2 beyond (C1)."""
    return ca.if_else(x <= 0, 0, ca.if_else(x < w, x * x / (2 * w), x - w / 2))


def dead_band(x, d, w):
    """0 for |x| <= d, odd and C1, x -+ (d + w/2) beyond d + w."""
    return ramp(x - d, w) - ramp(-x - d, w)


def understeer_gradient(P: dict, tyre: str, stiffness: tuple | None = None):
    """K_us (rad s^2/m) of the car's own linear single-track model (module docstring); P: numbers or
    symbols. ``stiffness``: the axle cornering stiffnesses (C_f, C_r) in N/rad, for a tyre law whose
    stiffness this function does not know (`probe_stiffness` reads them from the model)."""
    m, a, b, g = P["m"], P["a"], P["b"], P["g"]
    L = a + b
    N_f, N_r = m * g * b / (2 * L), m * g * a / (2 * L)
    if stiffness is not None:
        C_f, C_r = stiffness
    elif tyre in ("mf", "tanh"):
        per_load = P["mu"] * P["B_mf"] * P["C_mf"] if tyre == "mf" else P["K_s"]
        C_f, C_r = 2 * N_f * per_load, 2 * N_r * per_load
    else:
        raise ParameterError(f"the tyre law {tyre!r} needs its axle stiffnesses (probe_stiffness) for K_us")
    t_f = P["t_p"] + P["t_c"]
    a_, b_ = a - t_f, b + P["t_p"]
    return m / (a_ + b_) * (b_ * (1 / C_f + t_f / P["k_s"]) - a_ / C_r)


PROBE_SPEED, PROBE_SLIP = 20.0, 1e-3  # m/s, rad


def probe_stiffness(model, p) -> tuple:
    """(C_f, C_r) in N/rad of the model's own tyres at the static loads: its lateral forces at a
    state at rest on the springs (ride height h, level), rolling straight at 20 m/s with a slip
    angle of 1e-3 rad at every wheel, divided by that slip angle (``p``: the packed parameters,
    numbers or symbols). Any tyre law, load sensitivity included."""
    from vehicle_eom.runtime.integrate.plan import default_input

    sn, pn, on = model.state_names, model.parameter_names, model.output_names
    x = [0 * p[0]] * len(sn)
    x[sn.index("z_c")] = p[pn.index("h")]
    x[sn.index("x_c_dot")] = PROBE_SPEED + 0 * p[0]
    x[sn.index("y_c_dot")] = PROBE_SPEED * PROBE_SLIP + 0 * p[0]
    for i in WHEELS:
        x[sn.index(f"gamma{i}_dot")] = PROBE_SPEED / p[pn.index("r_w")]
    u = ca.DM([default_input(n) for n in model.input_names])
    y = model.outputs(0, ca.vertcat(*x), ca.DM.zeros(model.nz), u, p)
    F = {i: y[on.index(f"Fy{i}")] for i in WHEELS}
    alpha = {i: y[on.index(f"alpha{i}")] for i in WHEELS}
    # Fy opposes the slip angle: C = -Fy / alpha
    return -(F[1] + F[2]) / alpha[1], -(F[3] + F[4]) / alpha[3]


def yaw_rate_reference(P: dict, K_us, v, delta_sw, mu_y=None):
    """r_ref = v delta / (L + K_us v^2), delta = delta_sw / i_s, saturated smoothly at mu_y g / v
    (``mu_y`` default ``P["mu"]``; `tyre_friction` gives the tyre's)."""
    L = P["a"] + P["b"]
    r_lin = v * delta_sw / P["i_s"] / (L + K_us * v * v)
    cap = (P["mu"] if mu_y is None else mu_y) * P["g"] / v
    e = 0.02 * cap
    return (ca.sqrt((r_lin + cap) ** 2 + e * e) - ca.sqrt((r_lin - cap) ** 2 + e * e)) / 2


@dataclass
class ChassisLaws:
    """What the controllers add: each wheel's change of brake demand, the pedal's factor, outputs."""

    brake: dict  # wheel -> N*m added (negative: released)
    pedal: object  # factor on the pedal
    outputs: dict  # name -> expression


def chassis_laws(loop, K_us, P: dict, C: dict, Y: dict, U: dict, v, demand: dict, driven: tuple,
                 mu_y=None) -> ChassisLaws:  # fmt: skip
    """The laws of the module docstring.

    ``K_us`` the car's understeer gradient (`understeer_gradient`) and ``mu_y`` its lateral
    friction (`tyre_friction`; default ``P["mu"]``), for ESC's reference;
    ``P`` vehicle and ``C`` controller parameters by name, ``Y`` the vehicle's outputs (slips,
    yaw rate, sideslip) by name, ``U`` the vehicle inputs as the driver sets them, ``v`` the
    speed, ``demand`` each wheel's brake demand before the controllers, ``driven`` the driven wheels.
    """
    add = {i: 0.0 for i in WHEELS}
    pedal = 1.0
    out = {}
    if loop.esc:
        r_ref = yaw_rate_reference(P, K_us, v, U["delta_sw"], mu_y)
        r, beta = Y["yaw_rate"], Y["beta"]
        u = -C["esc_k_yaw"] * dead_band(r - r_ref, C["esc_deadband"], 0.03) + C["esc_k_beta"] * dead_band(
            beta, C["esc_beta_max"], 0.01
        )
        u = u * smoothstep((v - C["esc_v_min"] / 2) / (C["esc_v_min"] / 2))
        # to the front wheel when u opposes the yaw rate (oversteer), to the rear when it adds to it
        rear = 0.5 * (1 + ca.tanh(u * r / 10.0))
        T_left = C["esc_T_max"] * ca.tanh(ramp(u, 10.0) / C["esc_T_max"])
        T_right = C["esc_T_max"] * ca.tanh(ramp(-u, 10.0) / C["esc_T_max"])
        for i in WHEELS:
            side = T_left if i in LEFT else T_right
            add[i] = add[i] + side * ((1 - rear) if i in FRONT else rear * C["esc_k_under"])
        pedal = pedal * (1 - C["esc_cut"] * smoothstep(u * u / C["esc_T_cut"] ** 2))
        out.update(yaw_rate_ref=r_ref, esc_request=u, K_us=K_us + 0 * v)
    if loop.tcs:
        band = C["tcs_slip_high"] - C["tcs_slip_low"]
        spin = {i: smoothstep((Y[f"kappa{i}"] - C["tcs_slip_low"]) / band) for i in driven}
        for i in driven:
            add[i] = add[i] + C["tcs_T_max"] * spin[i]
        worst = ca.fmax(Y[f"kappa{driven[0]}"], Y[f"kappa{driven[1]}"])
        pedal = pedal * (1 - C["tcs_cut"] * smoothstep((worst - C["tcs_slip_low"]) / band))
    if loop.abs:
        D = {i: demand[i] + add[i] for i in WHEELS}
        fade = smoothstep(v / C["abs_v_fade"])
        s_lo, w = C["abs_slip"] - C["abs_band"], 2 * C["abs_band"]
        rel = {i: C["abs_release_max"] * fade * smoothstep((-Y[f"kappa{i}"] - s_lo) / w) for i in WHEELS}
        eps = 0.01
        low = (rel[3] + rel[4] + ca.sqrt((rel[3] - rel[4]) ** 2 + eps * eps) - eps) / 2  # select-low, 0 at (0, 0)
        rel[3] = rel[4] = low
        T = {i: D[i] * (1 - rel[i]) for i in WHEELS}
        cut = {
            1: ramp(T[1] - (C["abs_front_ratio"] * T[2] + C["abs_front_offset"]), 20.0),
            2: ramp(T[2] - (C["abs_front_ratio"] * T[1] + C["abs_front_offset"]), 20.0),
        }
        for i in WHEELS:
            add[i] = add[i] - rel[i] * D[i] - cut.get(i, 0.0)
            out[f"abs_release{i}"] = rel[i] + 0 * v
    for i in WHEELS:
        out[f"M_b_ctrl{i}"] = add[i] + 0 * v
    return ChassisLaws(add, pedal, out)


OUTPUT_INFO = {
    "yaw_rate_ref": ("rad/s", "ESC: yaw-rate reference of the car's single-track model, limited by mu g / v"),
    "esc_request": ("N*m", "ESC: signed brake-torque request (> 0 brakes the left wheels)"),
    "K_us": ("rad*s^2/m", "ESC: understeer gradient of the car's single-track model"),
    **{f"abs_release{i}": ("-", f"ABS: release of wheel {i}'s brake demand") for i in WHEELS},
    **{f"M_b_ctrl{i}": ("N*m", f"brake demand the controllers add at wheel {i} (negative: released)")
       for i in WHEELS},
}  # fmt: skip
