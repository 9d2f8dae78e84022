"""The trimmed initial state of a run (the README's model section, "Initial state").

Given the initial speed, gear and inputs, solve for the positions that make the start
quiet, with Newton's method on the generated DAE residual:

- ride height z_c, pitch theta and roll phi such that z_c'' = theta'' = phi'' = 0
  (static equilibrium under gravity, including the squat from the initial drive torque);
- steer angle delta such that delta'' = 0 (steering system against aligning moments);
- the driveline twist dl_twist (its pre-wind) such that the driveline does not
  accelerate: phi_d'' / (i_g i_0) = mean driven-wheel acceleration;
- wheel speeds gamma_i' such that each wheel keeps rolling with the car,
  r_w gamma_i'' = x_c'': the wheels roll at the initial speed with the small steady slip
  that carries the drive and rolling-resistance torques (free rolling, r_w gamma_i' = v0,
  when there is no torque), so no slip transient starts the run; in a variable-DOF
  variant a rolling wheel instead starts on its constraint (sliding velocity 0);

with the engine turning with the driven wheels, omega_d = i_g i_0 (gamma_l' + gamma_r') / 2
(their steady slip included, so the driveline is not jolted at the start), and the algebraic
accelerations consistent (M z = f).

With the clutch open (clutch input 0) the engine idles instead, at rest or rolling: the
crank speed is the unknown, with phi_d'' = 0 (the governor's idle), and the twist is 0.
Any other extra state (the fuel state of Approach 2s, a driver's) starts at its steady value.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from vehicle_eom.runtime.errors import SimulationError
from vehicle_eom.runtime.integrate.buffered import BufferedCall
from vehicle_eom.runtime.model import Model


def n_mechanical(model: Model) -> int:
    """Length of [q, dq/dt] at the head of the state vector; any engine state follows."""
    return 2 * len(model.coordinates)


POSITIONS = ("z_c", "theta", "phi", "delta", "dl_twist", "gamma1_dot", "gamma2_dot", "gamma3_dot", "gamma4_dot")
#: the unknown that is the twist of a rolling start and the crank speed of an idling one
DRIVELINE = POSITIONS.index("dl_twist")


def other_extra_states(model: Model) -> list[str]:
    """The extra states after [q, dq/dt] that are not trim positions (engine fuel, driver)."""
    return [n for n in model.state_names[n_mechanical(model) :] if n not in POSITIONS]


def idling(model: Model, u0):
    """1 for a start with the clutch open (the engine idles), else 0 (number or CasADi)."""
    clutch = u0[model.input_names.index("clutch")]
    if isinstance(clutch, (ca.SX, ca.MX)):
        return clutch == 0
    return float(clutch == 0)


def state_from_unknowns(model: Model, w, speed, ratio, x, idle=0.0):
    """Fill ``x`` (zeros, NumPy or CasADi) with the trimmed state from the trim unknowns ``w``.

    The speed is set; the positions and wheel speeds come from w, the engine speed is
    i_g i_0 times the mean driven-wheel speed (``idle``: the driveline unknown, with no
    twist), then come the algebraic variables (not part of x) and the other extra states.
    """
    names = model.state_names
    x[names.index("x_c_dot")] = speed
    for k, n in enumerate(POSITIONS):
        x[names.index(n)] = w[k]
    left, right = driven_wheels(model)
    wl, wr = POSITIONS.index(f"gamma{left}_dot"), POSITIONS.index(f"gamma{right}_dot")
    x[names.index("phi_d_dot")] = (1 - idle) * ratio * (w[wl] + w[wr]) / 2 + idle * w[DRIVELINE]
    x[names.index("dl_twist")] = (1 - idle) * w[DRIVELINE]
    for k, n in enumerate(other_extra_states(model)):
        x[names.index(n)] = w[len(POSITIONS) + model.nz + k]
    return x


def driven_wheels(model: Model) -> tuple[int, int]:
    return (1, 2) if model.spec.get("driven_axle") == "front" else (3, 4)


def trim_residual(model: Model) -> ca.Function:
    """SX Function (w, prm) -> residual of the trim conditions; prm = [p; u0; speed; ratio; t0].

    The unknowns w are `POSITIONS`, the algebraic accelerations and any extra engine state.
    """
    names = model.state_names
    npar, nu = len(model.parameter_names), len(model.input_names)
    extra = other_extra_states(model)
    w = ca.SX.sym("w", len(POSITIONS) + model.nz + len(extra))
    prm = ca.SX.sym("prm", npar + nu + 3)
    p, u0, speed, ratio, t0 = prm[:npar], prm[npar : npar + nu], prm[npar + nu], prm[npar + nu + 1], prm[npar + nu + 2]
    r_w = p[model.parameter_names.index("r_w")]
    idle = idling(model, u0)
    x = state_from_unknowns(model, w, speed, ratio, ca.SX.zeros(model.nx), idle)
    z = w[len(POSITIONS) : len(POSITIONS) + model.nz]
    ode, alg = model.dae(t0, x, z, u0, p)
    zi = {n: k for k, n in enumerate(model.algebraic_names)}
    left, right = driven_wheels(model)
    cond = [
        z[zi["z_c_ddot"]],
        z[zi["theta_ddot"]],
        z[zi["phi_ddot"]],
        z[zi["delta_ddot"]],
        (1 - idle) * (z[zi["phi_d_ddot"]] / ratio - (z[zi[f"gamma{left}_ddot"]] + z[zi[f"gamma{right}_ddot"]]) / 2)
        + idle * z[zi["phi_d_ddot"]],
    ]
    wheel = [r_w * z[zi[f"gamma{i}_ddot"]] - z[zi["x_c_ddot"]] for i in (1, 2, 3, 4)]
    if model.variable_dof:
        # a rolling wheel (mode 1) starts on its constraint, sliding velocity vs_i = 0
        vs = model.contact(t0, x, z, u0, p)[0]
        ui = {n: k for k, n in enumerate(model.input_names)}
        for k in range(4):
            m_k = u0[ui[f"mode{k + 1}"]]
            wheel[k] = m_k * vs[k] + (1 - m_k) * wheel[k]
    cond += wheel
    # extra states at their steady value (a model may say what steady means for its own states)
    steady = model.steady(t0, x, z, u0, p) if model.steady is not None else ode[n_mechanical(model) :]
    rows = [k for k, n in enumerate(names[n_mechanical(model) :]) if n not in POSITIONS]
    res = ca.vertcat(alg, *cond, *[steady[k] for k in rows])
    return ca.Function("trim_residual", [w, prm], [res], ["w", "prm"], ["res"])


#: Newton's method on the trim conditions: residual tolerance (inf-norm), step tolerance, iterations.
NEWTON_ABSTOL, NEWTON_STEPTOL, NEWTON_MAX_ITER = 1e-9, 1e-12, 50


def trim_solver(model: Model) -> ca.Function:
    """CasADi Newton rootfinder of the trim conditions (w0, prm) -> w, differentiable in prm.

    Used for the differentiable initial state (`initial_state_function`); the numeric trim
    runs the same iteration on `trim_newton_function`.
    """
    opts = {"abstol": NEWTON_ABSTOL, "abstolStep": NEWTON_STEPTOL, "max_iter": NEWTON_MAX_ITER, "error_on_fail": True}
    return ca.rootfinder("trim", "newton", trim_residual(model), opts)


def trim_newton_function(model: Model) -> ca.Function:
    """SX Function (w, prm) -> (res, d res / d w, dense): one Newton step's ingredients."""
    G = trim_residual(model)
    w, prm = G.sx_in()
    res = G(w, prm)
    return ca.Function("trim_newton", [w, prm], [res, ca.densify(ca.jacobian(res, w))], ["w", "prm"], ["res", "jac"])


def _newton(call, w, prm) -> np.ndarray | None:
    """Newton's method on a buffered (w, prm) -> (res, jac); None if it does not converge."""
    for _ in range(NEWTON_MAX_ITER):
        out = call(w=w, prm=prm)
        r = out["res"].ravel()
        if not np.all(np.isfinite(r)):
            return None
        if np.max(np.abs(r)) <= NEWTON_ABSTOL:
            return w
        try:
            dw = np.linalg.solve(out["jac"], r)
        except np.linalg.LinAlgError:
            return None
        w = w - dw
        if np.max(np.abs(dw)) <= NEWTON_STEPTOL:
            return w
    return None


def trim_state(
    model: Model,
    p: np.ndarray,
    u0: np.ndarray,
    speed: float,
    gear: float,
    t0: float = 0.0,
    newton=None,
):
    """Return (x0, z0) of a trimmed start at ``speed`` (m/s) in ``gear``.

    ``newton``: a buffered call of `trim_newton_function` (compiled in compiled mode; the
    Simulator keeps one); built here if not given. Raises SimulationError if Newton's
    method does not converge (e.g. a parameter set for which the car has no static
    equilibrium).
    """
    P = dict(zip(model.parameter_names, p))
    extra = other_extra_states(model)
    ratio = P[f"i_g{int(round(gear))}"] * P["i_0"]
    idle = idling(model, u0)
    if newton is None:
        newton = BufferedCall(trim_newton_function(model), ["w", "prm"], ["res", "jac"])
    w0 = trim_guess(model, p, speed, ratio, np.zeros(len(POSITIONS) + model.nz + len(extra)), idle)
    prm = np.concatenate([p, u0, [speed, ratio, t0]])
    sol = _newton(newton, w0, prm)
    if sol is None:
        raise SimulationError(
            f"the trimmed initial state could not be found (Newton on ride height, pitch, roll, steer, wheel "
            f"speeds and driveline pre-wind did not converge at v0 = {speed} m/s, gear {gear}); check the "
            f"parameters (e.g. stiffnesses, mass, geometry) and the initial inputs"
        )
    x0 = state_from_unknowns(model, sol, speed, ratio, np.zeros(model.nx), idle)
    z0 = sol[len(POSITIONS) : len(POSITIONS) + model.nz]
    if not np.all(np.isfinite(x0)):
        raise SimulationError("the trimmed initial state is not finite; check the parameters")
    return x0, z0


def trim_guess(model: Model, p, speed, ratio, w, idle=0.0):
    """Fill ``w`` (zeros, NumPy or CasADi) with Newton's start for the trim unknowns.

    Ride height h, the driveline pre-wind of a moderate torque (50 N m at the crank) or,
    idling, a speed inside the governor's band (`idle_speed_guess`); free rolling, the fuel
    state of Approach 2s at q0 (1e-5 kg if q0 is 0), any other extra state (a driver's) at 0.
    """
    P = dict(zip(model.parameter_names, [p[k] for k in range(len(model.parameter_names))]))
    w[POSITIONS.index("z_c")] = P["h"]
    w[DRIVELINE] = (1 - idle) * 50.0 * ratio / P["k_dl"] + idle * idle_speed_guess(P)
    for i in (1, 2, 3, 4):
        w[POSITIONS.index(f"gamma{i}_dot")] = speed / P["r_w"]
    for k, name in enumerate(other_extra_states(model)):
        if name == "q_fuel":
            q0 = P["q0"]
            start = ca.if_else(q0 != 0, q0, 1e-5) if isinstance(q0, (ca.SX, ca.MX)) else (float(q0) or 1e-5)
            w[len(POSITIONS) + model.nz + k] = start
    return w


def idle_speed_guess(P) -> float:
    """Newton's start for the idle speed, rad/s: inside the governor's band.

    Half the band (phi_gov_eps) below the pedal-free demand k_gov (omega_idle - omega_d):
    at omega_idle itself the governor adds nothing and the torque is flat in the speed,
    so Newton would start where its Jacobian gives no direction. With no governor
    (k_gov = 0) it is omega_idle. Numbers or CasADi expressions.
    """
    w_idle = np.pi * P["n_idle"] / 30
    k_gov, eps = P["k_gov"], P["phi_gov_eps"]
    if isinstance(k_gov, (ca.SX, ca.MX)) or isinstance(eps, (ca.SX, ca.MX)):
        return w_idle - ca.if_else(k_gov > 0, eps / 2 / ca.fmax(k_gov, 1e-12), 0)
    return w_idle - (eps / 2 / k_gov if k_gov > 0 else 0.0)


def trim_unknowns(model: Model, x0: np.ndarray, z0: np.ndarray, u0: np.ndarray) -> np.ndarray:
    """The trim unknowns (`POSITIONS`, z, extra states) of a trimmed state: a Newton start."""
    names = model.state_names
    idle = idling(model, u0)
    slots = [("phi_d_dot" if idle and n == "dl_twist" else n) for n in POSITIONS]
    return np.concatenate(
        [[x0[names.index(n)] for n in slots], z0, [x0[names.index(n)] for n in other_extra_states(model)]]
    )


def initial_state_function(model: Model, solver: ca.Function, gear: int) -> ca.Function:
    """(p, w0, u0, speed) -> the trimmed x(0) in ``gear``, differentiable in p.

    w0 is the Newton start (`trim_unknowns` of a numeric trim); the derivatives come from
    the rootfinder's implicit-function Jacobian.
    """
    names = model.parameter_names
    p = ca.MX.sym("p", len(names))
    w0 = ca.MX.sym("w0", solver.size1_in(0))
    u0 = ca.MX.sym("u0", len(model.input_names))
    speed = ca.MX.sym("speed")
    ratio = p[names.index(f"i_g{int(gear)}")] * p[names.index("i_0")]
    w = solver(w0, ca.vertcat(p, u0, speed, ratio, 0.0))
    x = state_from_unknowns(model, w, speed, ratio, ca.MX.zeros(model.nx), idling(model, u0))
    return ca.Function("initial_state", [p, w0, u0, speed], [x], ["p", "w0", "u0", "speed"], ["x"])
