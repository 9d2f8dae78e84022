"""Vertical suspension-plus-tyre elements at the four corners (eq 7).

The compression of corner i is delta_ok_i = s0_i - height(C_i), where C_i is the body
point that touches the road at static equilibrium and s0_i the static compression that
carries the static corner load on a flat road (so the centre of mass rests at height h
with zero pitch and roll). The load N_i = c_ok * delta_ok + beta_ok * d(delta_ok)/dt
acts along the road normal at P_i, the point of the road under C_i, and never pulls:
the clamp at zero is smoothed with width N_eps so a wheel can lift off. (The paper's
eq 7 prints a minus before the damping term; a damper opposes the compression rate, so
the sign here is +.) Load transfer in pitch and roll follows from where N_i acts.

Road height: the road under wheel i is at height z_road_i along N.z (inputs ``z_road1..4``,
with its slopes ``sx_road1..4`` = dz/dx and ``sy_road1..4`` = dz/dy in N), set at run time
by a road composed into the DAE (runtime/road/compose.py; 0 without a road, the plane
z = 0). The contact point P_i lies on the surface, z_road_i under C_i along N.z, so the
tyre forces act at the road's height; the compression is delta_ok_i = s0_i - (height(C_i)
- z_road_i) and its rate adds the road's rise under the moving corner, sx v_x + sy v_y
with v the velocity of C_i in N. The normal load keeps the direction N.z (the road's
slopes under a car are a few per cent; the slope under the whole car is the plane's
alpha_x, alpha_y).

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

from sympy.physics.mechanics import Force, Point

from ..corners import CORNERS
from ..parameters import NUMERICAL, Parameter, param
from .base import Element, Input, ModelContext, Output, smooth_max0

#: the road under each wheel, set by a road composed into the DAE (0: the plane z = 0)
ROAD_INPUTS: tuple[Input, ...] = tuple(
    item
    for c in CORNERS
    for item in (
        Input(f"z_road{c.index}", "m", f"road height under wheel {c.index} ({c.label}), along N.z", scenario=False),
        Input(f"sx_road{c.index}", "-", f"road slope dz/dx under wheel {c.index} ({c.label})", scenario=False),
        Input(f"sy_road{c.index}", "-", f"road slope dz/dy under wheel {c.index} ({c.label})", scenario=False),
    )
)


def road_rise_rate(u, i: int, point, N):
    """Rate at which the road rises under ``point`` moving over it, m/s: sx v_x + sy v_y of corner i."""
    v = point.vel(N)
    return u[f"sx_road{i}"] * v.dot(N.x) + u[f"sy_road{i}"] * v.dot(N.y)


#: vertical suspension-plus-tyre elements (eq 7) and anti-roll bars
SUSPENSION_PARAMETERS: tuple[Parameter, ...] = (
    param(
        "c_ok_f",
        "N/m",
        "equivalent vertical stiffness of a front corner (eq 7)",
        26000.0,
        "ride frequency about 1.3 Hz at the front corner load",
        0,
        10000000.0,
        True,
    ),
    param(
        "c_ok_r",
        "N/m",
        "equivalent vertical stiffness of a rear corner (eq 7)",
        28000.0,
        "ride frequency about 1.5 Hz at the rear corner load",
        0,
        10000000.0,
        True,
    ),
    param(
        "beta_ok_f",
        "N*s/m",
        "equivalent vertical damping of a front corner (eq 7)",
        2200.0,
        "damping ratio about 0.35",
        0,
        1000000.0,
    ),
    param(
        "beta_ok_r",
        "N*s/m",
        "equivalent vertical damping of a rear corner (eq 7)",
        2200.0,
        "damping ratio about 0.35",
        0,
        1000000.0,
    ),
    param("N_eps", "N", "width of the smooth lift-off clamp of N_i", 5.0, NUMERICAL, 0, 1000.0, True),
    param(
        "k_arb_f",
        "N*m/rad",
        "front anti-roll bar, roll stiffness per rad of body roll",
        0.0,
        "none on the default car (the paper's model has none); a car's bar is some 10-60 kN*m/rad",
        0,
        1e5,
    ),
    param(
        "k_arb_r",
        "N*m/rad",
        "rear anti-roll bar, roll stiffness per rad of body roll",
        0.0,
        "none on the default car (the paper's model has none); a car's bar is some 10-60 kN*m/rad",
        0,
        1e5,
    ),
)


class Suspension(Element):
    name = "suspension"
    parameters = SUSPENSION_PARAMETERS
    inputs = ROAD_INPUTS

    def extend_kinematics(self, kin) -> None:
        """The contact points P_i on the road, z_road_i under C_i (a point of the chassis, one of the knuckle)."""
        N, O = kin.N, kin.O
        for c in CORNERS:
            i, w = c.index, kin.wheels[c.index]
            drop = w.corner.pos_from(O).dot(N.z) - kin.sym.u[f"z_road{i}"]
            P_B = w.corner.locatenew(f"P{i}", -drop * N.z)
            P_B.v2pt_theory(kin.G, N, kin.B)
            P_K = Point(f"P{i}k")
            P_K.set_pos(w.centre, P_B.pos_from(w.centre))
            P_K.v2pt_theory(w.centre, N, w.knuckle)
            w.contact_chassis, w.contact_knuckle = P_B, P_K

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin = ctx.p, ctx.kin
        N, O = kin.N, kin.O
        L = p["a"] + p["b"]
        phi = ctx.sym.coord("phi")
        loads = []
        for corner in CORNERS:
            i, w = corner.index, kin.wheels[corner.index]
            axle = corner.axle_short
            c, beta = p[f"c_ok_{axle}"], p[f"beta_ok_{axle}"]
            k_arb, track = p[f"k_arb_{axle}"], p[f"t_{axle}"]
            side = -corner.y_sign  # left wheel minus, right wheel plus (module docstring)
            static_load = p["m"] * p["g"] * (p["b"] if corner.front else p["a"]) / (2 * L)
            s0 = static_load / c
            height = w.corner.pos_from(O).dot(N.z) - ctx.u[f"z_road{i}"]  # above the road under C_i
            d = ctx.define(f"delta_ok{i}", s0 - height, "m", f"compression of corner {i} (eq 7)")
            rate = -w.corner.vel(N).dot(N.z) + road_rise_rate(ctx.u, i, w.corner, N)
            dd = ctx.define(f"delta_ok{i}_dot", rate, "m/s", f"compression rate of corner {i}")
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

    def outputs(self, ctx: ModelContext) -> list[Output]:
        return [
            Output(f"N{c.index}", ctx.quantity(f"N{c.index}"), "N", f"normal load of wheel {c.index} ({c.label})")
            for c in CORNERS
        ]
