"""Vertical suspension-plus-tyre elements at the four corners (eq 7).

The compression of corner i is delta_ok_i = s0_i - height(C_i), where C_i is the body
point that touches the road at static equilibrium and s0_i the static compression that
carries the static corner load on a flat road (so the centre of mass rests at height h
with zero pitch and roll). The load N_i = c_ok * delta_ok + beta_ok * d(delta_ok)/dt
acts along the road normal at P_i, the point of the road under C_i, and never pulls:
the clamp at zero is smoothed with width N_eps so a wheel can lift off. (The paper's
eq 7 prints a minus before the damping term; a damper opposes the compression rate, so
the sign here is +.) Load transfer in pitch and roll follows from where N_i acts.

Anti-roll bars: a torsion bar per axle (k_arb_f, k_arb_r, N*m/rad of body roll phi)
shares the torque k_arb phi between the axle's wheels as -+ k_arb phi / t on their
normal loads (t the axle's track; left wheel minus, right wheel plus: a positive roll
about the forward x axis lowers the right side). The pair adds no vertical force and no
pitch moment, only the restoring roll moment k_arb phi, so the vertical rate is
unchanged and only the roll-stiffness split moves; inside the lift-off clamp, a bar can
lift an inner wheel. Its elastic energy, k_arb phi^2 / 2 (to first order in the attitude: the
loads act along the road normal), enters the energy output. A bar of
0 (the default car) leaves the model as it was.
"""

from __future__ import annotations

from sympy.physics.mechanics import Force

from ..kinematics import FRONT, WHEELS
from .base import ModelContext, smooth_max0


class Suspension:
    name = "suspension"

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin = ctx.p, ctx.kin
        N, O = kin.N, kin.O
        L = p["a"] + p["b"]
        phi = ctx.sym.coord("phi")
        loads = []
        for i in WHEELS:
            w = kin.wheels[i]
            axle = "f" if i in FRONT else "r"
            c, beta = p[f"c_ok_{axle}"], p[f"beta_ok_{axle}"]
            k_arb, track = p[f"k_arb_{axle}"], p[f"t_{axle}"]
            side = -1 if i in (1, 3) else 1  # wheels 1, 3 left; 2, 4 right
            static_load = p["m"] * p["g"] * (p["b"] if i in FRONT else p["a"]) / (2 * L)
            s0 = static_load / c
            height = w.corner.pos_from(O).dot(N.z)
            d = ctx.define(f"delta_ok{i}", s0 - height, "m", f"compression of corner {i} (eq 7)")
            dd = ctx.define(f"delta_ok{i}_dot", -w.corner.vel(N).dot(N.z), "m/s", f"compression rate of corner {i}")
            Ni = ctx.define(
                f"N{i}",
                smooth_max0(c * d + beta * dd + side * k_arb * phi / track, p["N_eps"]),
                "N",
                f"normal load of wheel {i} (eq 7, clamped at lift-off)",
            )
            ctx.add_potential(f"corner{i}", c * (s0 - height) ** 2 / 2)
            loads.append(Force(w.contact_chassis, Ni * N.z))
        for axle in ("f", "r"):
            ctx.add_potential(f"anti_roll_bar_{axle}", p[f"k_arb_{axle}"] * phi**2 / 2)
        return loads
