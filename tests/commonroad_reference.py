"""CommonRoad's multibody model (`commonroad-vehicle-models`, vehicle_dynamics_mb) as an independent reference.

The three CommonRoad cars of the vehicle library (runtime/inputs/vehicles/commonroad_*.toml) are
converted from CommonRoad's parameters_vehicle1..3; this module runs CommonRoad's own 29-state
multibody model on those same parameters (its ODE integrated by scipy), for the comparison in the
README's "Vehicles": a steady turn at a speed and a road-wheel steer held until steady, and a
fishhook driven by a road-wheel steer history. CommonRoad's inputs are the steer rate and the
longitudinal acceleration; the speed is held by a proportional law on the acceleration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CARS = {"commonroad_ford_escort": 1, "commonroad_bmw320i": 2, "commonroad_vw_vanagon": 3}
G = 9.81  # CommonRoad's gravity


def parameters(key: str):
    """CommonRoad's parameter set of a car of the library, by the library's name."""
    from vehiclemodels.vehicle_parameters import setup_vehicle_parameters

    return setup_vehicle_parameters(vehicle_id=CARS[key])


def _rhs(p, steer, v_ref, gain):
    from vehiclemodels.init_mb import init_mb  # noqa: F401  (the package's own state layout)
    from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

    def f(t, x):
        x = list(x)
        # the road-wheel steer follows steer(t) by a fast first-order servo on CommonRoad's steer-rate input
        rate = 50.0 * (steer(t) - x[2])
        speed = math.hypot(x[3], x[10])
        return vehicle_dynamics_mb(x, [rate, gain * (v_ref - speed)], p)

    return f


@dataclass(frozen=True)
class Run:
    """A run of CommonRoad's model: time (s) and its sprung roll (rad), yaw rate (rad/s), speed (m/s),
    lateral acceleration v r (m/s^2, steady) and the four vertical tyre forces (N; LF, RF, LR, RR)."""

    t: np.ndarray
    roll: np.ndarray
    yaw_rate: np.ndarray
    speed: np.ndarray
    ay: np.ndarray
    normal_loads: np.ndarray


def _loads(p, x):
    tf, tr = p.T_f, p.T_r
    return np.array([
        (x[16] + p.R_w * (np.cos(x[13]) - 1) - 0.5 * tf * np.sin(x[13])) * p.K_zt,
        (x[16] + p.R_w * (np.cos(x[13]) - 1) + 0.5 * tf * np.sin(x[13])) * p.K_zt,
        (x[21] + p.R_w * (np.cos(x[18]) - 1) - 0.5 * tr * np.sin(x[18])) * p.K_zt,
        (x[21] + p.R_w * (np.cos(x[18]) - 1) + 0.5 * tr * np.sin(x[18])) * p.K_zt,
    ])  # fmt: skip


def simulate(key: str, speed: float, steer, duration: float, dt: float = 0.01, gain: float = 5.0) -> Run:
    """CommonRoad's multibody model of car ``key`` from straight running at ``speed`` (m/s), its
    road-wheel steer following ``steer(t)`` (rad, a callable), the speed held at ``speed``."""
    from scipy.integrate import solve_ivp
    from vehiclemodels.init_mb import init_mb

    p = parameters(key)
    x0 = init_mb([0.0, 0.0, float(steer(0.0)), speed, 0.0, 0.0, 0.0], p)
    t = np.arange(0.0, duration + dt / 2, dt)
    sol = solve_ivp(_rhs(p, steer, speed, gain), (0.0, duration), x0, method="LSODA", t_eval=t,
                    rtol=1e-6, atol=1e-8)  # fmt: skip
    if not sol.success:
        raise RuntimeError(f"CommonRoad's model of {key}: {sol.message}")
    x = sol.y
    v = np.hypot(x[3], x[10])
    return Run(sol.t, x[6], x[5], v, v * x[5], _loads(p, x))


def steady_turn(key: str, speed: float, steer: float, duration: float = 6.0) -> dict[str, float]:
    """The steady yaw rate (rad/s), lateral acceleration (m/s^2) and roll (rad) of CommonRoad's model
    at ``speed`` (m/s) and a road-wheel ``steer`` (rad) held from the start (means of the last second)."""
    run = simulate(key, speed, lambda t: steer, duration)
    k = run.t >= duration - 1.0
    return {"yaw_rate": float(np.mean(run.yaw_rate[k])), "ay": float(np.mean(run.ay[k])),
            "roll": float(np.mean(run.roll[k])), "speed": float(np.mean(run.speed[k]))}  # fmt: skip


def roll_statics(p) -> dict[str, float]:
    """The linear steady roll of CommonRoad's multibody model per unit lateral acceleration (rad per m/s^2).

    Three roll coordinates: the sprung mass phi_s about the roll axis (on the ground,
    HRAF = HRAR = 0) and each axle's unsprung mass phi_f, phi_r on its tyres. Per axle the
    suspension's roll stiffness K_s t^2/2 - K_ts (springs at the wheel and CommonRoad's auxiliary
    torsion stiffness, negative by its sign) acts between sprung and unsprung, the tyres' K_zt t^2/2
    between unsprung and road; the sprung mass loads them with m_s h_s (a_y + g phi_s), each
    unsprung mass its axle's tyres with m_u R_w a_y. Returns phi_s, phi_f, phi_r and the axles'
    tyre roll moments M_f, M_r (N m) per unit a_y.
    """
    k_f = p.K_sf * p.T_f**2 / 2 - p.K_tsf
    k_r = p.K_sr * p.T_r**2 / 2 - p.K_tsr
    kt_f, kt_r = p.K_zt * p.T_f**2 / 2, p.K_zt * p.T_r**2 / 2
    A = np.array([[k_f + k_r - p.m_s * G * p.h_s, -k_f, -k_r], [-k_f, k_f + kt_f, 0.0], [-k_r, 0.0, k_r + kt_r]])
    phi_s, phi_f, phi_r = np.linalg.solve(A, [p.m_s * p.h_s, p.m_uf * p.R_w, p.m_ur * p.R_w])
    return {"phi_s": phi_s, "phi_f": phi_f, "phi_r": phi_r, "M_f": kt_f * phi_f, "M_r": kt_r * phi_r}


def conversion(key: str) -> dict[str, float]:
    """This model's corner springs, bars and unsprung parameters of car ``key`` from CommonRoad's.

    The lumped corner (12 DOF): c_ok the suspension spring in series with the tyre (heave); the
    axle roll stiffnesses c_ok t^2/2 + k_arb such that the whole mass m at h rolls as
    CommonRoad's sprung mass does (`roll_statics`: the same phi_s per a_y) and the axles share the
    load transfer as CommonRoad's tyres do: K_f + K_r = m h (1/phi_s + g), K_f / K_r = M_f / M_r.
    The -hop variants: m_u per corner (CommonRoad's m_uf, m_ur are an axle's), the springs and
    dampers at the wheel, the tyre's vertical rate.
    """
    p = parameters(key)
    st = roll_statics(p)
    c_f = p.K_sf * p.K_zt / (p.K_sf + p.K_zt)
    c_r = p.K_sr * p.K_zt / (p.K_sr + p.K_zt)
    total = p.m * p.h_cg * (1.0 / st["phi_s"] + G)
    share = st["M_f"] / (st["M_f"] + st["M_r"])
    return {
        "c_ok_f": c_f, "c_ok_r": c_r,
        "k_arb_f": share * total - c_f * p.T_f**2 / 2, "k_arb_r": (1 - share) * total - c_r * p.T_r**2 / 2,
        "m_u_f": p.m_uf / 2, "m_u_r": p.m_ur / 2, "c_s_f": p.K_sf, "c_s_r": p.K_sr,
        "beta_s_f": p.K_sdf, "beta_s_r": p.K_sdr, "c_t_f": p.K_zt, "c_t_r": p.K_zt,
    }  # fmt: skip


def fishhook(key: str, speed: float, times, steer) -> dict[str, float]:
    """CommonRoad's model of ``key`` coasting from ``speed`` (m/s) through a road-wheel steer history
    (``times`` s, ``steer`` rad, linear between): whether a side lifted (both its tyres below 1 % of
    their static loads at once; CommonRoad's linear tyre then pulls, so nothing after it is a car's
    motion), when, and the largest roll (deg) up to then. CommonRoad's steer-rate limit (0.4 rad/s,
    a motion planner's bound, not a car's) is lifted so that the steer follows the history."""
    p = parameters(key)
    p.steering.v_max, p.steering.v_min = 10.0, -10.0
    times, steer = np.asarray(times, float), np.asarray(steer, float)
    from scipy.integrate import solve_ivp
    from vehiclemodels.init_mb import init_mb

    x0 = init_mb([0.0, 0.0, 0.0, speed, 0.0, 0.0, 0.0], p)
    t = np.arange(0.0, times[-1], 0.005)
    sol = solve_ivp(_rhs(p, lambda s: float(np.interp(s, times, steer)), speed, 0.0), (0.0, t[-1]), x0,
                    method="LSODA", t_eval=t, rtol=1e-6, atol=1e-8, max_step=0.005)  # fmt: skip
    loads = _loads(p, sol.y)
    static = np.array([p.m_s * G * p.b / (p.a + p.b) + p.m_uf * G, p.m_s * G * p.a / (p.a + p.b) + p.m_ur * G]) / 2
    off = loads < 0.01 * static[[0, 0, 1, 1], None]
    lifted = (off[0] & off[2]) | (off[1] & off[3])
    end = int(np.argmax(lifted)) if lifted.any() else len(sol.t)
    return {"lifted": bool(lifted.any()), "t_lift": float(sol.t[end]) if lifted.any() else math.nan,
            "max_roll_deg": float(np.max(np.abs(sol.y[6][: max(end, 1)]))) * 180 / math.pi}  # fmt: skip
