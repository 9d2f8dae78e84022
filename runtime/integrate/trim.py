"""The trimmed initial state of a run (the README's model section, "Initial state").

Given the initial speed, gear and inputs, solve for the positions that make the start
quiet, with Newton's method on the generated DAE residual:

- ride height z_c, pitch theta and roll phi such that z_c'' = theta'' = phi'' = 0
  (static equilibrium under gravity, including the squat from the initial drive torque),
  and in the -hop variants each wheel carrier's travel z_u_i such that z_u_i'' = 0;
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

from vehicle_eom.derive.corners import AXLES, WHEELS
from vehicle_eom.runtime.errors import ParameterError, SimulationError
from vehicle_eom.runtime.integrate.buffered import BufferedCall
from vehicle_eom.runtime.model import Model, symbolic, symbolic_inputs


def n_mechanical(model: Model) -> int:
    """Length of [q, dq/dt] at the head of the state vector; any engine state follows."""
    return 2 * len(model.coordinates)


POSITIONS = ("z_c", "theta", "phi", "delta", "dl_twist", "gamma1_dot", "gamma2_dot", "gamma3_dot", "gamma4_dot")
#: the wheel carriers' travel of the -hop variants, trimmed with z_u_i'' = 0 where the model has them
CARRIER_TRAVEL = tuple(f"z_u{i}" for i in WHEELS)


def positions(model: Model) -> tuple[str, ...]:
    """The trim's position unknowns of ``model``: `POSITIONS`, then the carrier travel it has."""
    return POSITIONS + tuple(n for n in CARRIER_TRAVEL if n in model.coordinates)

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
    for k, n in enumerate(positions(model)):
        x[names.index(n)] = w[k]
    left, right = driven_wheels(model)
    wl, wr = POSITIONS.index(f"gamma{left}_dot"), POSITIONS.index(f"gamma{right}_dot")
    x[names.index("phi_d_dot")] = (1 - idle) * ratio * (w[wl] + w[wr]) / 2 + idle * w[DRIVELINE]
    x[names.index("dl_twist")] = (1 - idle) * w[DRIVELINE]
    for k, n in enumerate(other_extra_states(model)):
        x[names.index(n)] = w[len(positions(model)) + model.nz + k]
    return x


def driven_wheels(model: Model) -> tuple[int, int]:
    return AXLES["front"] if model.spec.get("driven_axle") == "front" else AXLES["rear"]


def trim_residual(model: Model) -> ca.Function:
    """SX Function (w, prm) -> residual of the trim conditions; prm = [p; u0; speed; ratio; t0]
    (MX for a model whose DAE is an MX Function: a model on a road, runtime/road/compose.py).

    The unknowns w are `positions(model)`, the algebraic accelerations and any extra engine state.
    """
    names = model.state_names
    npar, nu = len(model.parameter_names), len(model.input_names)
    extra = other_extra_states(model)
    S = symbolic(model.dae)
    w = S.sym("w", len(positions(model)) + model.nz + len(extra))
    prm = S.sym("prm", npar + nu + 3)
    p, u0, speed, ratio, t0 = prm[:npar], prm[npar : npar + nu], prm[npar + nu], prm[npar + nu + 1], prm[npar + nu + 2]
    r_w = p[model.parameter_names.index("r_w")]
    idle = idling(model, u0)
    x = state_from_unknowns(model, w, speed, ratio, S.zeros(model.nx), idle)
    z = w[len(positions(model)) : len(positions(model)) + model.nz]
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
    cond += [z[zi[f"{n}_ddot"]] for n in positions(model)[len(POSITIONS) :]]
    wheel = [r_w * z[zi[f"gamma{i}_ddot"]] - z[zi["x_c_ddot"]] for i in WHEELS]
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
    w, prm = symbolic_inputs(G)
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
    check_brake_torque(model, P, u0, speed)
    note = engine_speed_note(P, speed, ratio, idle)
    if note:  # beyond the map the engine's torque is a polynomial's extrapolation, not the engine
        raise ParameterError(f"no trimmed start at v0 = {speed:g} m/s in gear {gear:g}: {note}")
    w0 = trim_guess(model, p, speed, ratio, np.zeros(len(positions(model)) + model.nz + len(extra)), idle)
    prm = np.concatenate([p, u0, [speed, ratio, t0]])
    sol = _newton(newton, w0, prm)
    if sol is None:
        out = newton(w=w0, prm=prm)
        residual = np.asarray(out["res"]).ravel()
        record = failure_record(model, w0, residual, speed, gear)
        worst = max(record["residual"].items(), key=lambda kv: abs(kv[1]) if np.isfinite(kv[1]) else np.inf)
        err = SimulationError(
            f"the trimmed initial state could not be found (Newton on ride height, pitch, roll, steer, wheel "
            f"speeds and driveline pre-wind did not converge at v0 = {speed} m/s, gear {gear}; at its initial guess "
            f"the largest residual is {worst[0]}: {worst[1]:.3g}); check the parameters (e.g. stiffnesses, mass, "
            f"geometry) and the initial inputs"
        )
        err.trim = record
        raise err
    x0 = state_from_unknowns(model, sol, speed, ratio, np.zeros(model.nx), idle)
    z0 = sol[len(positions(model)) : len(positions(model)) + model.nz]
    if not np.all(np.isfinite(x0)):
        raise SimulationError("the trimmed initial state is not finite; check the parameters")
    return x0, z0


#: below this speed (m/s) the car starts at rest and the brakes hold it without any tyre force
AT_REST = 0.1


def check_brake_torque(model: Model, P: dict, u0, speed: float) -> None:
    """Refuse a rolling start whose brake torque on an axle exceeds what its tyres carry, mu N r_w
    (mu: the road's, or an mf61 tyre's own mu_x; N: the axle's load with the transfer of the braking
    deceleration): that axle's wheels lock, so there is no trimmed start."""
    if speed < AT_REST:
        return
    u = {n: float(u0[k]) for k, n in enumerate(model.input_names)}
    share = P.get("brake_front", 0.5)
    torque = {"front": share * u.get("M_b", 0.0) + u.get("M_b_fl", 0.0) + u.get("M_b_fr", 0.0),
              "rear": (1 - share) * u.get("M_b", 0.0) + u.get("M_b_rl", 0.0) + u.get("M_b_rr", 0.0)}  # fmt: skip
    if not sum(torque.values()) > 0:
        return
    from vehicle_eom.runtime.driver.chassis import tyre_friction

    mu = float(tyre_friction(P, model.spec.get("tyre", "mf"))[0])
    m, g, r, L, h = P["m"], P["g"], P["r_w"], P["a"] + P["b"], P["h"]
    decel = sum(torque.values()) / (m * r)
    loads = {"front": m * (g * P["b"] + decel * h) / L, "rear": m * (g * P["a"] - decel * h) / L}
    for axle in ("front", "rear"):
        limit = mu * max(loads[axle], 0.0) * r
        if torque[axle] > limit:
            raise ParameterError(
                f"the brake torque on the {axle} axle at the start, {torque[axle]:.5g} N*m (M_b {u.get('M_b', 0):g} "
                f"N*m, brake_front {share:g}), exceeds what its tyres carry at v0 = {speed:g} m/s: mu N r_w = "
                f"{mu:.3g} * {loads[axle]:.5g} N * {r:g} m = {limit:.5g} N*m (N with the load transfer of the "
                f"braking), so its wheels lock and there is no trimmed start; start with less brake torque and "
                f"ramp it up after t = 0, or start at rest"
            )


def full_load_range(P: dict) -> tuple[float, float] | None:
    """(0, n) rpm: where the full-load curve of eq 14, a_fl1 + a_fl2 n + a_fl3 n^2, is positive; None
    without that curve."""
    try:
        a1, a2, a3 = (float(P[k]) for k in ("a_fl1", "a_fl2", "a_fl3"))
    except KeyError:
        return None
    if a3 >= 0:
        return None  # never falls to zero: no upper end
    return 0.0, (-a2 - np.sqrt(a2 * a2 - 4 * a3 * a1)) / (2 * a3)


def engine_speed_note(P: dict, speed: float, ratio: float, idle: float) -> str:
    """The engine speed of a start with the clutch closed against the full-load curve's range
    (`full_load_range`), or "" when it is inside."""
    span = full_load_range(P)
    if idle or span is None:
        return ""
    n = speed / P["r_w"] * ratio * 30 / np.pi
    if n <= span[1]:
        return ""
    return (f"the engine would turn at {n:.0f} rpm (v0 / r_w * i_g * i_0), above its map's range: the full-load "
            f"curve (eq 14) falls to zero at {span[1]:.0f} rpm; choose a higher gear or an initial speed of at most "
            f"{span[1] * np.pi / 30 * P['r_w'] / ratio:.4g} m/s in this gear")


def failure_record(model: Model, w0, residual, speed: float, gear) -> dict:
    """What a failed trim leaves to look at: the start, Newton's initial guess by unknown and the
    residual there by equation (`trim_residual`'s rows)."""
    extra = other_extra_states(model)
    unknowns = [*positions(model), *model.algebraic_names, *extra]
    left, right = driven_wheels(model)
    equations = [f"M z - f, row {n}" for n in model.algebraic_names]
    equations += ["z_c_ddot = 0", "theta_ddot = 0", "phi_ddot = 0", "delta_ddot = 0",
                  f"phi_d_ddot / (i_g i_0) = (gamma{left}_ddot + gamma{right}_ddot) / 2 (or phi_d_ddot = 0 idling)"]
    equations += [f"{n}_ddot = 0" for n in positions(model)[len(POSITIONS) :]]
    equations += [f"r_w gamma{i}_ddot = x_c_ddot" for i in WHEELS]
    equations += [f"steady {n}" for n in extra]
    if len(equations) != len(residual):  # a model whose rows are laid out otherwise: numbered rows
        equations = [f"row {k}" for k in range(len(residual))]
    return {
        "initial_speed": float(speed),
        "gear": float(gear),
        "initial_guess": {n: float(v) for n, v in zip(unknowns, np.asarray(w0, float))},
        "residual": {n: float(v) for n, v in zip(equations, residual)},
    }


def write_failure(err: SimulationError, out) -> object:
    """``out/trim_failure.json`` of a failed trim (``err.trim``), written whole; its path, or None."""
    record = getattr(err, "trim", None)
    if record is None:
        return None
    import json
    from pathlib import Path

    from vehicle_eom.runtime.files import atomic_write_text

    path = Path(out) / "trim_failure.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(record, indent=2, default=str) + "\n")
    return path


def trim_guess(model: Model, p, speed, ratio, w, idle=0.0):
    """Fill ``w`` (zeros, NumPy or CasADi) with Newton's start for the trim unknowns.

    Ride height h, the driveline pre-wind of a moderate torque (50 N m at the crank) or,
    idling, a speed inside the governor's band (`idle_speed_guess`); free rolling, the fuel
    state of Approach 2s at q0 (1e-5 kg if q0 is 0), any other extra state (a driver's) at 0.
    """
    P = dict(zip(model.parameter_names, [p[k] for k in range(len(model.parameter_names))]))
    w[POSITIONS.index("z_c")] = P["h"]
    w[DRIVELINE] = (1 - idle) * 50.0 * ratio / P["k_dl"] + idle * idle_speed_guess(P)
    for i in WHEELS:
        w[POSITIONS.index(f"gamma{i}_dot")] = speed / P["r_w"]
    for k, name in enumerate(other_extra_states(model)):
        if name == "q_fuel":
            q0 = P["q0"]
            start = ca.if_else(q0 != 0, q0, 1e-5) if isinstance(q0, (ca.SX, ca.MX)) else (float(q0) or 1e-5)
            w[len(positions(model)) + model.nz + k] = start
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
    """The trim unknowns (`positions`, z, extra states) of a trimmed state: a Newton start."""
    names = model.state_names
    idle = idling(model, u0)
    slots = [("phi_d_dot" if idle and n == "dl_twist" else n) for n in positions(model)]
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
