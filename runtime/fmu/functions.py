"""The CasADi Functions an FMU carries as C code (the README's section on FMUs).

- ``ode`` (t, x, u, p) -> (xdot, y): the ODE form x = [q, dq/dt] (+ an extra engine
  state), xdot = [dq/dt, M(q)^-1 f(t, x, u, p), ...], with M z = f solved by CasADi's
  sparse QR in the generated code (M is never inverted), and every output of the
  vocabulary at the same point;
- ``ode_fwd``: its forward derivative, one direction (the FMU's directional derivatives);
- ``trim_start`` (prm) -> w0, ``trim_step`` (w, prm) -> (res, dw) and ``trim_x``
  (w, prm) -> x(0): the trim of the README's "Initial state", Newton's method with the
  same start, residual and assembly as `vehicle_eom.runtime.integrate.trim`;
  prm = [p; u; v0; i_g i_0; t0].
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from vehicle_eom.runtime.integrate import trim
from vehicle_eom.runtime.model import Model


def ode_function(model: Model, name: str = "ode") -> ca.Function:
    """(t, x, u, p) -> (xdot, y), MX, with the sparse QR solve of M z = f."""
    t, x = ca.MX.sym("t"), ca.MX.sym("x", model.nx)
    u, p = ca.MX.sym("u", len(model.input_names)), ca.MX.sym("p", len(model.parameter_names))
    M, f = model.mass_forcing_function(t, x, u, p)
    z = ca.solve(M, f, "qr")
    xdot = model.dae(t, x, z, u, p)[0]
    y = model.outputs(t, x, z, u, p)
    return ca.Function(name, [t, x, u, p], [xdot, y], ["t", "x", "u", "p"], ["xdot", "y"])


def trim_functions(model: Model, prefix: str) -> list[ca.Function]:
    """[trim_start, trim_step, trim_x] for the FMU's own trim at initialisation."""
    npar, nu = len(model.parameter_names), len(model.input_names)
    G = trim.trim_residual(model)
    nw = G.size1_in(0)
    w, prm = ca.MX.sym("w", nw), ca.MX.sym("prm", npar + nu + 3)
    p, u0, speed, ratio = prm[:npar], prm[npar : npar + nu], prm[npar + nu], prm[npar + nu + 1]
    idle = trim.idling(model, u0)
    res = G(w, prm)
    jac = ca.jacobian(res, w)
    start = trim.trim_guess(model, p, speed, ratio, ca.MX.zeros(nw), idle)
    x = trim.state_from_unknowns(model, w, speed, ratio, ca.MX.zeros(model.nx), idle)
    return [
        ca.Function(f"{prefix}_trim_start", [prm], [start], ["prm"], ["w0"]),
        ca.Function(f"{prefix}_trim_step", [w, prm], [res, ca.solve(jac, res, "qr")], ["w", "prm"], ["res", "dw"]),
        ca.Function(f"{prefix}_trim_x", [w, prm], [x], ["w", "prm"], ["x"]),
    ]


def fmu_functions(model: Model, prefix: str) -> list[ca.Function]:
    """Every Function the FMU's C code calls, named ``{prefix}_...``."""
    ode = ode_function(model, f"{prefix}_ode")
    fwd = ode.forward(1)
    fwd = ca.Function(f"{prefix}_ode_fwd", fwd.mx_in(), fwd.call(fwd.mx_in()), fwd.name_in(), fwd.name_out())
    return [ode, fwd, *trim_functions(model, prefix)]


def dependencies(model: Model, ode: ca.Function) -> tuple[np.ndarray, np.ndarray]:
    """Structural Jacobians of (xdot, y) with respect to [x; u]: two boolean arrays."""
    t, x, u, p = ode.mx_in()
    xdot, y = ode(t, x, u, p)
    known = ca.vertcat(x, u)
    jx = ca.jacobian_sparsity(xdot, known)
    jy = ca.jacobian_sparsity(y, known)
    return _dense(jx), _dense(jy)


def _dense(sp: ca.Sparsity) -> np.ndarray:
    out = np.zeros((sp.size1(), sp.size2()), dtype=bool)
    rows, cols = sp.get_triplet()
    out[rows, cols] = True
    return out
