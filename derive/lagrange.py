"""Lagrange's equations of the second kind, formed without time differentiation.

With T = 1/2 q'^T M(q) q' (all velocities are linear in q', no moving constraints),

    d/dt(dT/dq') - dT/dq = Q   becomes   M(q) q'' = Q - c(q, q'),
    c_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) q'_j q'_k.

M is assembled as sum_b J_b^T I_b J_b from each body's velocity Jacobians (the Hessian
of T in the speeds), the velocity terms come from ordinary partial derivatives of M in
plain symbols, and the generalised forces from virtual power:
Q_j = sum F . dv_P/dq'_j + sum T . d(omega)/dq'_j. Gravity is one of the loads, so no
potential appears. This is the same set of equations that
``sympy.physics.mechanics.LagrangesMethod`` forms, at a fraction of its cost, because
nothing is differentiated with respect to time; `derive.kane` checks it against Kane's
method.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics.mechanics import Force, Point, Torque
from sympy.physics.vector import Vector

from .kinematics import Kinematics


def mass_matrix(kin: Kinematics) -> sp.Matrix:
    """M(q) in plain symbols, the Hessian of the kinetic energy in the speeds."""
    sym = kin.sym
    n = len(sym.q)
    M = sp.zeros(n, n)
    qd = sp.Matrix(sym.qd)
    for body in kin.bodies:
        mass = body.mass
        if mass != 0:
            v = sym.to_plain(body.masscenter.vel(kin.N).to_matrix(kin.N))
            Jv = v.jacobian(qd)
            M += mass * (Jv.T * Jv)
        frame = inertia_frame(kin, body)
        w = sym.to_plain(body.frame.ang_vel_in(kin.N).to_matrix(frame))
        Jw = w.jacobian(qd)
        I = sym.to_plain(body.central_inertia.to_matrix(frame))
        M += Jw.T * I * Jw
    return M


def inertia_frame(kin: Kinematics, body) -> object:
    """Frame in which a body's inertia is constant (the knuckle frame for a wheel)."""
    if body.name.startswith("wheel"):
        return kin.wheels[int(body.name[-1])].knuckle
    if body.name == "crank":
        return kin.B
    return body.frame


def velocity_terms(M: sp.Matrix, q, qd) -> sp.Matrix:
    """c(q, q') of Lagrange's equations from partial derivatives of M."""
    n = len(q)
    qd_v = sp.Matrix(qd)
    active = [k for k in range(n) if any(M[i, j].has(q[k]) for i in range(n) for j in range(n))]
    dM = {k: M.diff(q[k]) for k in active}
    c = sp.zeros(n, 1)
    for i in range(n):
        acc = sp.Integer(0)
        for k in active:
            acc += (dM[k][i, :] * qd_v)[0] * qd[k]
        if i in dM:
            acc -= sp.Rational(1, 2) * (qd_v.T * dM[i] * qd_v)[0]
        c[i] = acc
    return c


def generalized_forces(kin: Kinematics, loads) -> sp.Matrix:
    """Q_j = sum of the loads' virtual power per unit q'_j, in plain symbols.

    The partial velocities of each point and frame the loads act on are formed once
    (`partial_velocities`), however many loads act there.
    """
    sym = kin.sym
    Q = sp.zeros(len(sym.q), 1)
    partials: dict = {}
    for load in loads:
        if isinstance(load, Force):
            where = load.point
        elif isinstance(load, Torque):
            where = load.frame
        else:  # pragma: no cover - guarded by model validation
            raise TypeError(f"unsupported load {load!r}")
        if where not in partials:
            partials[where] = partial_velocities(kin, where)
        vec = load.vector
        for j, partial in enumerate(partials[where]):
            if partial == 0:
                continue
            term = vec.dot(partial)
            if term != 0:
                Q[j] += term
    return sym.to_plain(Q)


def partial_velocities(kin: Kinematics, where) -> list:
    """d(v)/dq'_j of a point's velocity (or a frame's angular velocity) in N, one vector per speed.

    Velocities are linear in the speeds and no frame's orientation depends on a speed, so
    each component is differentiated in its own frame, in plain symbols (ordinary partial
    derivatives: differentiating by a Derivative of a function of time costs ten times
    as much). A frame whose orientation does involve a speed is re-expressed in N first.
    """
    sym = kin.sym
    N = kin.N
    vel = where.vel(N) if isinstance(where, Point) else where.ang_vel_in(N)
    speeds = set(sym.qd_dyn)
    parts = []
    for measure, frame in vel.args:
        if frame != N and N.dcm(frame).has(*speeds):
            measure, frame = vel.__class__([(measure, frame)]).express(N).args[0]
        parts.append((sym.to_plain(measure), frame))
    return [Vector([(m.diff(qdj), frame) for m, frame in parts]) for qdj in sym.qd]
