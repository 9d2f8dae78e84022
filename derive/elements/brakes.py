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

from ..corners import CORNERS, WHEEL_SUFFIX  # noqa: F401  (WHEEL_SUFFIX: re-exported)
from ..parameters import NUMERICAL, Parameter, param
from .base import Element, Input, ModelContext, Output

#: the smoothing of sign(dgamma/dt), shared with rolling resistance (tyre.py)
OMEGA_EPS = param("omega_eps", "rad/s", "smoothing of sign(dgamma/dt) in eq 6", 0.5, NUMERICAL, 0, 100.0, True)

#: the brakes (eq 6)
BRAKE_PARAMETERS: tuple[Parameter, ...] = (
    param("brake_front", "-", "front share of the brake torque", 0.65, "typical brake balance", 0, 1.0),
    param(
        "tau_brake",
        "s",
        "time constant of each wheel's first-order brake actuator (pressure build-up)",
        0.03,
        "hydraulic brake with ABS modulator: pressure rise times of 20-50 ms, Reif (ed.), Brakes, "
        "Brake Control and Driver Assistance Systems (2014)",
        0,
        1.0,
        True,
    ),
    OMEGA_EPS,
)

#: the driver's total brake torque and each wheel's own demand
BRAKE_INPUTS: tuple[Input, ...] = (Input("M_b", "N*m", "total brake torque, split by brake_front"),) + tuple(
    Input(f"M_b_{c.suffix}", "N*m", f"brake torque demand of the {c.axle}-{c.side} wheel, on top of its share of M_b")
    for c in CORNERS
)


class Brakes(Element):
    name = "brakes"
    parameters = BRAKE_PARAMETERS
    inputs = BRAKE_INPUTS

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin, s = ctx.p, ctx.kin, ctx.sym
        loads = []
        for corner in CORNERS:
            i, w = corner.index, kin.wheels[corner.index]
            share = p["brake_front"] / 2 if corner.front else (1 - p["brake_front"]) / 2
            demand = ctx.define(
                f"M_b_demand{i}",
                share * ctx.u["M_b"] + ctx.u[f"M_b_{corner.suffix}"],
                "N*m",
                f"brake demand of wheel {i}: its share of M_b plus M_b_{corner.suffix}",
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

    def outputs(self, ctx: ModelContext) -> list[Output]:
        return [
            Output(
                f"M_brake{c.index}",
                sp.Symbol(f"M_brake{c.index}", real=True),
                "N*m",
                f"brake torque of wheel {c.index} ({c.label}) behind its actuator",
            )  # fmt: skip
            for c in CORNERS
        ]
