"""Brakes: one first-order actuator per wheel, and the brake torque opposing spin (eq 6).

Each wheel's brake demand is the driver's total torque M_b split by brake_front (half of
the front share to each front wheel, half of the rest to each rear one) plus the wheel's
own input M_b_fl, M_b_fr, M_b_rl or M_b_rr (an open-loop scenario, or a chassis
controller, runtime/driver/chassis.py, adds or removes torque there):

    D_i = share_i M_b + M_b_i.

The torque the brake applies builds up through a first-order actuator, the state
M_brake_i (the brake's pressure, expressed as the torque it gives),

    dM_brake_i/dt = (D_i - M_brake_i) / tau_brake,

so a controller acts on pressure and never makes the torque jump. With no demand the
state stays exactly 0. The brake torque M_brake_i sign(dgamma_i/dt) acts between the
wheel and its knuckle (front) or the chassis (rear), the sign smoothed as
tanh(dgamma_i/dt / omega_eps) as for rolling resistance.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics.mechanics import Torque

from ..kinematics import FRONT, WHEELS
from .base import ModelContext

#: the suffix of each wheel's inputs (M_b_fl, mu_fl, ...): 1 front left .. 4 rear right
WHEEL_SUFFIX = {1: "fl", 2: "fr", 3: "rl", 4: "rr"}


class Brakes:
    name = "brakes"

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin, s = ctx.p, ctx.kin, ctx.sym
        loads = []
        for i in WHEELS:
            w = kin.wheels[i]
            share = p["brake_front"] / 2 if i in FRONT else (1 - p["brake_front"]) / 2
            demand = ctx.define(
                f"M_b_demand{i}",
                share * ctx.u["M_b"] + ctx.u[f"M_b_{WHEEL_SUFFIX[i]}"],
                "N*m",
                f"brake demand of wheel {i}: its share of M_b plus M_b_{WHEEL_SUFFIX[i]}",
            )
            state = sp.Symbol(f"M_brake{i}", real=True)
            ctx.add_state(
                f"M_brake{i}",
                (demand - state) / p["tau_brake"],
                "N*m",
                f"brake torque of wheel {i} behind its actuator (first-order lag tau_brake)",
            )
            sgn = sp.tanh(s.speed(f"gamma{i}") / p["omega_eps"])
            M_bi = ctx.define(f"M_b{i}", state * sgn, "N*m", f"brake torque of wheel {i} (eq 6)")
            axle = w.knuckle.y
            loads.append(Torque(w.frame, -M_bi * axle))
            loads.append(Torque(w.knuckle, M_bi * axle))
        return loads
