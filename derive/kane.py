"""An independent derivation of the same equations with Kane's method.

``sympy.physics.mechanics.KanesMethod`` works from accelerations of points and bodies
(generalised inertia forces), not from the kinetic energy, so agreement with
`derive.lagrange` at random states checks the Lagrange formation, the mass matrix and
the velocity terms. The generalised speeds are u = q' so both mass matrices coincide.
"""

from __future__ import annotations

from sympy.physics.mechanics import KanesMethod, dynamicsymbols

from .kinematics import Kinematics


def kane_equations(kin: Kinematics, loads):
    """Return (M, f) of Kane's method with u = q', in the plain symbols of the model."""
    sym = kin.sym
    u = dynamicsymbols(" ".join(f"u_{n.name}" for n in sym.q))
    kd = [qd - ui for qd, ui in zip(sym.qd_dyn, u)]
    km = KanesMethod(kin.N, q_ind=sym.q_dyn, u_ind=u, kd_eqs=kd)
    km.kanes_equations(kin.bodies, loads)
    back = dict(zip(u, sym.qd_dyn))  # u = q' (the mass matrix and forcing hold no u')
    M = km.mass_matrix.xreplace(back)
    f = km.forcing.xreplace(back)
    return sym.to_plain(M), sym.to_plain(f)
