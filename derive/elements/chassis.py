"""Gravity on an inclined road (eq 1-3) and aerodynamic drag (eq 1-2)."""

from __future__ import annotations

import sympy as sp
from sympy.physics.mechanics import Force

from .base import ModelContext

# Drag is -w |v_h| v_h; |v_h| is regularised by 1 mm/s so that its derivative exists
# at rest (the force changes by less than w * 1e-6 N).
_V_REG = sp.Rational(1, 1000)


class Gravity:
    """Weight m*g at the centre of mass on a road with slopes alpha_x, alpha_y.

    N is aligned with the road plane, so gravity has the components
    g * (sin alpha_x, cos alpha_x sin alpha_y, -cos alpha_x cos alpha_y): the exact form
    of the paper's eq 1-3 (which state them to first order in the slopes).
    """

    name = "gravity"

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin = ctx.p, ctx.kin
        N = kin.N
        ax, ay = p["alpha_x"], p["alpha_y"]
        g_vec = p["g"] * (sp.sin(ax) * N.x + sp.cos(ax) * sp.sin(ay) * N.y - sp.cos(ax) * sp.cos(ay) * N.z)
        ctx.add_potential("gravity", -p["m"] * g_vec.dot(kin.G.pos_from(kin.O)))
        return [Force(kin.G, p["m"] * g_vec)]


class AeroDrag:
    """Aerodynamic drag on the road-plane velocity of the centre of mass (eq 1-2)."""

    name = "aero"

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin, s = ctx.p, ctx.kin, ctx.sym
        N = kin.N
        vx, vy = s.speed("x_c"), s.speed("y_c")
        v = ctx.define(
            "v",
            sp.sqrt(vx**2 + vy**2 + _V_REG**2),
            "m/s",
            "speed of the centre of mass in the road plane (regularised by 1 mm/s)",
        )
        return [Force(kin.G, -v * (p["w_x"] * vx * N.x + p["w_y"] * vy * N.y))]
