"""Driveline: locked clutch, gearbox, final drive, open differential (M_c of eq 12).

A torsional spring-damper (k_dl, c_dl) sits between the crank angle referred to the
wheels, phi_d / (i_g i_0), and the mean angle of the two driven wheels; this compliance
is what keeps phi_d an independent coordinate. The open differential splits the shaft
torque T_dl equally between the driven wheels; the crank feels M_c = T_dl / (i_g i_0).
Gearbox and differential react on the chassis. The gear ratio i_g is chosen by the
piecewise-constant input ``gear`` from i_g1..i_g5.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics.mechanics import Torque

from .base import ModelContext

DRIVEN = {"rear": (3, 4), "front": (1, 2)}


def gear_ratio(p, gear):
    """i_g of the selected gear (gear rounded to the nearest of 1..5)."""
    return sp.Piecewise(
        (p["i_g1"], gear < 1.5),
        (p["i_g2"], gear < 2.5),
        (p["i_g3"], gear < 3.5),
        (p["i_g4"], gear < 4.5),
        (p["i_g5"], True),
    )


class Driveline:
    name = "driveline"

    def __init__(self, driven_axle: str = "rear"):
        if driven_axle not in DRIVEN:
            raise ValueError(f"unknown driven axle {driven_axle!r}; use 'rear' or 'front'")
        self.driven_axle = driven_axle

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin, s = ctx.p, ctx.kin, ctx.sym
        left, right = DRIVEN[self.driven_axle]
        i_g = ctx.define("i_g", gear_ratio(p, ctx.u["gear"]), "-", "gear ratio of the selected gear")
        ratio = i_g * p["i_0"]
        twist = s.coord("phi_d") / ratio - (s.coord(f"gamma{left}") + s.coord(f"gamma{right}")) / 2
        rate = s.speed("phi_d") / ratio - (s.speed(f"gamma{left}") + s.speed(f"gamma{right}")) / 2
        dl = ctx.define("dl_twist", twist, "rad", "driveline twist at the wheels")
        T = ctx.define("T_dl", p["k_dl"] * dl + p["c_dl"] * rate, "N*m", "driveline shaft torque at the wheels")
        M_c = ctx.define("M_c", T / ratio, "N*m", "load torque of the driveline on the crank (eq 12)")
        ctx.add_potential("driveline", p["k_dl"] * twist**2 / 2)
        B = kin.B
        loads = [Torque(kin.crank, -M_c * B.x), Torque(B, M_c * B.x)]
        for i in (left, right):
            w = kin.wheels[i]
            loads += [Torque(w.frame, T / 2 * w.knuckle.y), Torque(B, -T / 2 * w.knuckle.y)]
        return loads
