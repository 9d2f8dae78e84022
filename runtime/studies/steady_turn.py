"""The model in the heading frame and its trim to a steady turn (the README's "Modal analysis").

In a steady turn the heading psi grows at the yaw rate r = V / R and the velocity of the
centre of mass turns with it, so the inertial state never settles. The heading frame
(horizontal axes turned by psi) makes it settle: the state xi is the model's state with
the inertial velocity (x_c', y_c') replaced by its components in that frame,

    (u_h, v_h) = R(-psi) (x_c', y_c'),
    (u_h, v_h)' = R(-psi) (x_c'', y_c'') + psi' (v_h, -u_h),

and every other state as it is. The cyclic coordinates `CYCLIC` (position in the road
plane, heading, wheel and crank angles) appear in no force, so a steady turn is a state
xi whose derivative vanishes in every other row; linearised there, the rows and columns
of the others do not depend on the cyclic coordinates (their columns of A are zero but
for psi's in the rows of x_c and y_c).

The trim is Newton's method on xi' = 0 (those rows; the other extra states at their steady
value), 0 = M z - f, psi' = r and u_h^2 + v_h^2 = V^2, for the state, the accelerations z,
the steering-wheel angle and the pedal, continued in the yaw rate from the straight run
(runtime/studies/modes.py `cruise_trim`, the trim of runtime/integrate/trim.py).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from vehicle_eom.runtime.errors import ParameterError, SimulationError

#: coordinates that appear in no force: the position in the road plane, the heading, the wheel
#: and crank angles
CYCLIC = ("x_c", "y_c", "psi", "gamma1", "gamma2", "gamma3", "gamma4", "phi_d")
#: the inputs the turn's trim solves for
TRIMMED_INPUTS = ("delta_sw", "phi_p")
#: yaw-rate steps of the continuation from the straight run: at most this lateral acceleration, m/s^2
STEP_AY = 1.0
#: Newton's method: residual tolerance (inf-norm, SI), iterations per continuation step
NEWTON_TOL, NEWTON_MAX_ITER = 1e-9, 40


def check_speed(speed_kmh) -> float:
    """``speed_kmh`` as a float if it is a speed above 1 km/h (slip angles need a rolling car)."""
    if isinstance(speed_kmh, bool) or not (isinstance(speed_kmh, (int, float)) and math.isfinite(speed_kmh)
                                            and 1.0 <= speed_kmh <= 400.0):  # fmt: skip
        raise ParameterError(f"--speed (speed_kmh) must be a speed from 1 to 400 km/h, got {speed_kmh!r}")
    return float(speed_kmh)


def turn_of(speed_kmh, radius, lateral_acceleration) -> tuple[float, float, float]:
    """(V in m/s, R in m, a_y in m/s^2) of a turn from any two of them (the third None); a_y = V^2 / R.

    A straight run (R and a_y both None, or a_y = 0) has R = inf. ParameterError names the
    argument that is missing, negative or inconsistent.
    """
    for name, value in (("radius", radius), ("lateral_acceleration", lateral_acceleration)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not np.isfinite(value) or value < 0):  # fmt: skip
            flag = "--" + name.replace("_", "-")
            raise ParameterError(f"{flag} ({name}) must be a number >= 0 (a left turn; m for the radius, m/s^2 for "
                                 f"the lateral acceleration), got {value!r}")  # fmt: skip
    if radius is not None and radius == 0:
        raise ParameterError("--radius (radius) must be > 0 m, got 0; leave it out for a straight run")
    given = [v is not None for v in (speed_kmh, radius, lateral_acceleration)]
    if sum(given) == 3:
        raise ParameterError("linearise: give two of speed_kmh, radius and lateral_acceleration (a_y = V^2 / R "
                             "sets the third), not all three")  # fmt: skip
    if speed_kmh is None:
        if sum(given) < 2:
            raise ParameterError("linearise: give speed_kmh (--speed), or radius and lateral_acceleration "
                                 "(--radius, --lateral-acceleration) for a steady turn")  # fmt: skip
        speed_kmh = check_speed(3.6 * float(np.sqrt(lateral_acceleration * radius)))
    V = check_speed(speed_kmh) / 3.6
    if radius is not None:
        return V, float(radius), V * V / radius
    if lateral_acceleration:
        return V, V * V / lateral_acceleration, float(lateral_acceleration)
    return V, float("inf"), 0.0


def heading_frame(model, p: np.ndarray):
    """(xi, z, u) -> (xi', 0 = g, y): the model's ode, algebraic rows and outputs in the heading
    frame (module docstring), as SX expressions; returns (xi, z, u, ode, alg, outputs)."""
    names = model.state_names
    ix, iy, ipsi, ir = (names.index(n) for n in ("x_c_dot", "y_c_dot", "psi", "psi_dot"))
    xi, z = ca.SX.sym("xi", model.nx), ca.SX.sym("z", model.nz)
    u = ca.SX.sym("u", len(model.input_names))
    c, s = ca.cos(xi[ipsi]), ca.sin(xi[ipsi])
    x = ca.vertcat(*[xi[k] for k in range(model.nx)])
    x[ix], x[iy] = c * xi[ix] - s * xi[iy], s * xi[ix] + c * xi[iy]
    P = ca.DM(p)
    ode, alg = model.dae(0, x, z, u, P)
    ode_h = ca.vertcat(*[ode[k] for k in range(model.nx)])
    ode_h[ix] = c * ode[ix] + s * ode[iy] + xi[ir] * xi[iy]
    ode_h[iy] = -s * ode[ix] + c * ode[iy] - xi[ir] * xi[ix]
    return xi, z, u, ode_h, alg, model.outputs(0, x, z, u, P)


def to_heading_frame(model, x: np.ndarray) -> np.ndarray:
    """The heading-frame state of an inertial state ``x`` (NumPy)."""
    names = model.state_names
    ix, iy, ipsi = (names.index(n) for n in ("x_c_dot", "y_c_dot", "psi"))
    xi = np.array(x, float)
    c, s = np.cos(x[ipsi]), np.sin(x[ipsi])
    xi[ix], xi[iy] = c * x[ix] + s * x[iy], -s * x[ix] + c * x[iy]
    return xi


def _steady_rows(model, xi, z, u, ode, P):
    """The rows that vanish in a steady turn: xi' of the non-cyclic states, the extra states'
    (after [q, dq/dt]) as the model's own `steady` rows where it has them (as the trim)."""
    from vehicle_eom.runtime.integrate.trim import POSITIONS, n_mechanical

    names = model.state_names
    nm = n_mechanical(model)
    steady = model.steady(0, xi, z, u, P) if model.steady is not None else None
    rows = []
    for k, n in enumerate(names):
        if n in CYCLIC:
            continue
        if steady is not None and k >= nm and n not in POSITIONS:
            rows.append(steady[[j for j in names[nm:] if j not in POSITIONS].index(n)])
        else:
            rows.append(ode[k])
    return rows


def turn_newton(model, p: np.ndarray) -> tuple[ca.Function, list[int], list[int]]:
    """(w, prm) -> (res, d res / d w) of the steady turn, prm = [u0; r; V], w = [xi of the non-cyclic
    states; z; delta_sw; phi_p]; also the indices of w's states in xi and of its inputs in u."""
    names = model.state_names
    free = [k for k, n in enumerate(names) if n not in CYCLIC]
    ins = [model.input_names.index(n) for n in TRIMMED_INPUTS]
    xi, z, u, ode, alg, _ = heading_frame(model, p)
    rows = _steady_rows(model, xi, z, u, ode, ca.DM(p))
    ix, iy, ir = (names.index(n) for n in ("x_c_dot", "y_c_dot", "psi_dot"))
    prm = ca.SX.sym("prm", len(model.input_names) + 2)
    w = ca.vertcat(*[xi[k] for k in free], z, *[u[k] for k in ins])
    res = ca.vertcat(*rows, alg, xi[ir] - prm[-2], xi[ix] ** 2 + xi[iy] ** 2 - prm[-1] ** 2)
    u_full = ca.vertcat(*[u[k] for k in range(u.numel())])
    fixed = [xi[k] for k in range(model.nx) if k not in free]
    # the cyclic coordinates are 0 (heading along x at the instant), the other inputs from prm
    subs_from = ca.vertcat(*fixed, *[u_full[k] for k in range(u.numel()) if k not in ins])
    subs_to = ca.vertcat(ca.SX.zeros(len(fixed)), *[prm[k] for k in range(u.numel()) if k not in ins])
    res = ca.substitute(res, subs_from, subs_to)
    f = ca.Function("turn_trim", [w, prm], [res, ca.densify(ca.jacobian(res, w))], ["w", "prm"], ["res", "jac"])
    return f, free, ins


def turn_trim(model, p: np.ndarray, straight, speed: float, radius: float):
    """(xi0, z0, u0) of the steady left turn of ``radius`` (m) at ``speed`` (m/s), heading along x.

    ``straight``: (x0, z0, u0) of the straight run at that speed (`cruise_trim`), Newton's
    start; the yaw rate r = V / R is reached in steps of at most `STEP_AY` m/s^2. Raises
    SimulationError when Newton's method does not converge (the turn beyond the tyres' grip,
    or the engine's).
    """
    x0, z0, u0 = straight
    f, free, ins = turn_newton(model, p)
    xi = to_heading_frame(model, x0)
    w = np.concatenate([xi[free], z0, u0[ins]])
    a_y = speed * speed / radius
    steps = max(1, int(np.ceil(a_y / STEP_AY)))
    for k in range(1, steps + 1):
        prm = np.concatenate([u0, [speed / radius * k / steps, speed]])
        w = _newton(f, w, prm)
        if w is None:
            raise SimulationError(f"no steady turn of radius {radius:.4g} m at {speed * 3.6:.4g} km/h: Newton's "
                                  f"method on the trim did not converge at {a_y * k / steps:.3g} m/s^2 of the "
                                  f"{a_y:.3g} m/s^2 (beyond the grip of the tyres or the power of the engine?); "
                                  "choose a larger radius or a lower speed")  # fmt: skip
    xi = np.zeros(model.nx)
    xi[free] = w[: len(free)]
    u = np.array(u0, float)
    u[ins] = w[len(free) + model.nz :]
    return xi, w[len(free) : len(free) + model.nz], u


def _newton(f, w, prm):
    for _ in range(NEWTON_MAX_ITER):
        res, jac = (np.array(v) for v in f(w, prm))
        r = res.ravel()
        if not np.all(np.isfinite(r)):
            return None
        if np.max(np.abs(r)) <= NEWTON_TOL:
            return w
        try:
            dw = np.linalg.solve(jac, r)
        except np.linalg.LinAlgError:
            return None
        w = w - dw
        if np.max(np.abs(dw)) <= 1e-12 * max(1.0, float(np.max(np.abs(w)))):
            return w  # converged to rounding
    return None
