"""Steering system about the kingpins (eq 11).

The driver's steering-wheel angle delta_sw acts through the steering ratio i_s and a
torsional spring-damper (k_s, c_s) on the steer coordinate delta:
M_s = -k_s (delta - delta_sw / i_s) - c_s d(delta)/dt, split equally between the two
knuckles with the reaction on the chassis. The tyres' aligning and caster-trail moments
(tyre.py) and the inertia I_theta of the knuckles and wheels complete eq 11.
"""

from __future__ import annotations

from sympy.physics.mechanics import Torque

from ..corners import FRONT
from ..parameters import Parameter, param
from .base import Coordinate, Element, Input, ModelContext, Output

#: the steering system (eq 11)
STEERING_PARAMETERS: tuple[Parameter, ...] = (
    param(
        "I_theta",
        "kg*m^2",
        "steering inertia about the kingpins, both sides (eq 11)",
        1.0,
        "assumed: two knuckles with wheels about their kingpins",
        0,
        100.0,
        True,
    ),
    param(
        "i_s",
        "-",
        "steering ratio, steering-wheel angle to road-wheel angle",
        16.0,
        "typical passenger car",
        0,
        100.0,
        True,
    ),
    param(
        "k_s",
        "N*m/rad",
        "steering-system torsional stiffness at the road wheels",
        20000.0,
        "typical steering compliance",
        0,
        10000000.0,
        True,
    ),
    param(
        "c_s", "N*m*s/rad", "steering-system damping at the road wheels", 200.0, "damping ratio about 0.7", 0, 1000000.0
    ),
)


class SteeringSystem(Element):
    name = "steering"
    coordinates = (Coordinate("delta", "rad", "steer angle about the kingpins (eq 11)"),)
    parameters = STEERING_PARAMETERS
    inputs = (Input("delta_sw", "rad", "steering-wheel angle"),)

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

    def outputs(self, ctx: ModelContext) -> list[Output]:
        delta = ctx.sym.q[ctx.sym.coordinates.index("delta")]
        return [
            Output("delta", delta, "rad", "steer angle of the front wheels"),
            Output("delta_sw", ctx.u["delta_sw"], "rad", "steering-wheel angle"),
        ]
