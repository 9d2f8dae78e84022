"""Steering system about the kingpins (eq 11).

The driver's steering-wheel angle delta_sw acts through the steering ratio i_s and a
torsional spring-damper (k_s, c_s) on the steer coordinate delta:
M_s = -k_s (delta - delta_sw / i_s) - c_s d(delta)/dt, split equally between the two
knuckles with the reaction on the chassis. The tyres' aligning and caster-trail moments
(tyre.py) and the inertia I_theta of the knuckles and wheels complete eq 11.
"""

from __future__ import annotations

from sympy.physics.mechanics import Torque

from ..kinematics import FRONT
from .base import ModelContext


class SteeringSystem:
    name = "steering"

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin, s = ctx.p, ctx.kin, ctx.sym
        target = ctx.u["delta_sw"] / p["i_s"]
        M_s = ctx.define(
            "M_s",
            -p["k_s"] * (s.coord("delta") - target) - p["c_s"] * s.speed("delta"),
            "N*m",
            "steering-system moment on the steer coordinate (eq 11)",
        )
        ctx.add_potential("steering", p["k_s"] * (s.coord("delta") - target) ** 2 / 2)
        loads = []
        for i in FRONT:
            K = kin.wheels[i].knuckle
            loads += [Torque(K, M_s / 2 * kin.B.z), Torque(kin.B, -M_s / 2 * kin.B.z)]
        return loads
