"""Driveline: friction clutch, gearbox, final drive, open differential (M_c of eq 12).

Between the crank and the driven wheels sit, in series, a friction clutch and the
driveline's torsional spring-damper (k_dl, c_dl, referred to the wheels). The gearbox
side of the clutch is massless (its inertia is lumped into the crank's I_d and the
wheels'), so the state of the driveline is the twist z of the spring (``dl_twist``,
rad at the wheels), with the relative speed of crank and wheels

    v = omega_d / (i_g i_0) - (gamma_l' + gamma_r') / 2.

The torque the locked clutch would carry is T_lock = k_dl z + c_dl v. The clutch carries
it while it stays within the capacity C = i_g i_0 T_cl_max clutch (the clutch input, 0
open .. 1 closed, sets the capacity at the crank, referred here to the wheels), and slips
at C otherwise:

    T = sat(T_lock, C),   dz/dt = (T - k_dl z) / c_dl,

so dz/dt = v while locked and the twist relaxes under a torque C while slipping. sat is
smooth, sat(x, C) = (sqrt((x + C)^2 + e^2) - sqrt((x - C)^2 + e^2)) / 2 with
e = i_g i_0 M_cl_eps: odd, 0 for an open clutch, x (1 - e^2 / 2C^2) well inside the capacity.
The clutch slips at i_g i_0 (v - dz/dt) (at the crank, ``omega_cl``) and dissipates
P_cl = T (v - dz/dt) >= 0; the damper dissipates c_dl (dz/dt)^2.

The open differential splits T equally between the driven wheels; the crank feels
M_c = T / (i_g i_0). Gearbox and differential react on the chassis. The gear ratio i_g
is chosen by the piecewise-constant input ``gear`` from i_g1..i_g5; a shift changes the
clutch's slip, never the twist. The crank angle phi_d itself appears in no force (it is
cyclic): the twist carries the driveline's elastic energy.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics.mechanics import Torque

from ..corners import AXLES
from ..parameters import NUMERICAL, Parameter, param
from .base import Element, Input, ModelContext, Output

#: the wheels of each axle that can be driven
DRIVEN = AXLES
_GEAR = "assumed: typical five-speed manual gearbox of a 1.9 l diesel car"

#: the driveline (M_c of eq 12)
DRIVELINE_PARAMETERS: tuple[Parameter, ...] = (
    param("i_0", "-", "final-drive ratio", 3.94, _GEAR, 0, 20.0, True),
    param("i_g1", "-", "first gear ratio", 3.78, _GEAR, 0, 20.0, True),
    param("i_g2", "-", "second gear ratio", 2.12, _GEAR, 0, 20.0, True),
    param("i_g3", "-", "third gear ratio", 1.36, _GEAR, 0, 20.0, True),
    param("i_g4", "-", "fourth gear ratio", 0.97, _GEAR, 0, 20.0, True),
    param("i_g5", "-", "fifth gear ratio", 0.76, _GEAR, 0, 20.0, True),
    param(
        "k_dl",
        "N*m/rad",
        "driveline torsional stiffness at the driven wheels",
        8000.0,
        "gives a 3 to 4 Hz shuffle mode in second gear",
        0,
        10000000.0,
        True,
    ),
    param(
        "c_dl",
        "N*m*s/rad",
        "driveline torsional damping at the driven wheels",
        200.0,
        "damping ratio about 0.3 of the shuffle mode",
        0,
        1000000.0,
        True,
    ),
    param(
        "T_cl_max",
        "N*m",
        "clutch torque capacity at the crank, clutch input 1 (fully closed)",
        400.0,
        "1.6 x the engine's peak torque, a usual clutch reserve (Naunheimer et al., Automotive Transmissions, 2011)",
        0,
        100000.0,
        True,
    ),
    param(
        "M_cl_eps",
        "N*m",
        "smoothing width of the clutch's lock/slip transition, at the crank",
        1.0,
        NUMERICAL,
        0,
        100.0,
        True,
    ),
)


def gear_ratio(p, gear):
    """i_g of the selected gear (gear rounded to the nearest of 1..5)."""
    return sp.Piecewise(
        (p["i_g1"], gear < 1.5),
        (p["i_g2"], gear < 2.5),
        (p["i_g3"], gear < 3.5),
        (p["i_g4"], gear < 4.5),
        (p["i_g5"], True),
    )


def smooth_saturation(x, c, eps):
    """Smooth clip of x to [-c, c]: odd in x, exactly 0 for c = 0, x (1 - eps^2 / 2c^2) for |x| << c."""
    return (sp.sqrt((x + c) ** 2 + eps**2) - sp.sqrt((x - c) ** 2 + eps**2)) / 2


class Driveline(Element):
    name = "driveline"
    parameters = DRIVELINE_PARAMETERS
    inputs = (
        Input("gear", "-", "selected gear, 1..5 (piecewise constant)"),
        Input("clutch", "-", "clutch command, 0 open .. 1 closed (sets the clutch capacity)"),
    )

    def __init__(self, driven_axle: str = "rear"):
        if driven_axle not in DRIVEN:
            raise ValueError(f"unknown driven axle {driven_axle!r}; use 'rear' or 'front'")
        self.driven_axle = driven_axle

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin, s = ctx.p, ctx.kin, ctx.sym
        left, right = DRIVEN[self.driven_axle]
        i_g = ctx.define("i_g", gear_ratio(p, ctx.u["gear"]), "-", "gear ratio of the selected gear")
        ratio = i_g * p["i_0"]
        z = sp.Symbol("dl_twist", real=True)
        rate = ctx.define(
            "dl_rate",
            s.speed("phi_d") / ratio - (s.speed(f"gamma{left}") + s.speed(f"gamma{right}")) / 2,
            "rad/s",
            "speed of the crank referred to the wheels less the mean driven-wheel speed",
        )
        capacity = ctx.define(
            "C_cl", ratio * p["T_cl_max"] * ctx.u["clutch"], "N*m", "clutch capacity referred to the wheels"
        )
        T_lock = p["k_dl"] * z + p["c_dl"] * rate
        T = ctx.define(
            "T_dl",
            smooth_saturation(T_lock, capacity, ratio * p["M_cl_eps"]),
            "N*m",
            "driveline shaft torque at the wheels (the clutch's torque referred to them)",
        )
        twist_rate = ctx.define("dl_twist_rate", (T - p["k_dl"] * z) / p["c_dl"], "rad/s", "rate of the twist")
        ctx.add_state("dl_twist", twist_rate, "rad", "twist of the driveline spring, at the wheels")
        ctx.define("omega_cl", ratio * (rate - twist_rate), "rad/s", "clutch slip speed, crank side")
        ctx.define("P_cl", T * (rate - twist_rate), "W", "power dissipated by clutch slip")
        M_c = ctx.define("M_c", T / ratio, "N*m", "load torque of the driveline on the crank (eq 12)")
        ctx.add_potential("driveline", p["k_dl"] * z**2 / 2)
        B = kin.B
        loads = [Torque(kin.crank, -M_c * B.x), Torque(B, M_c * B.x)]
        for i in (left, right):
            w = kin.wheels[i]
            loads += [Torque(w.frame, T / 2 * w.knuckle.y), Torque(B, -T / 2 * w.knuckle.y)]
        return loads

    def outputs(self, ctx: ModelContext) -> list[Output]:
        q = ctx.quantity
        return [
            Output("M_c", q("M_c"), "N*m", "torque of the driveline at the crank"),
            Output("gear", ctx.u["gear"], "-", "selected gear"),
            Output("clutch", ctx.u["clutch"], "-", "clutch command, 0 open .. 1 closed"),
            Output("omega_cl", q("omega_cl"), "rad/s", "clutch slip speed, crank side"),
            Output("P_cl", q("P_cl"), "W", "power dissipated by clutch slip"),
        ]
