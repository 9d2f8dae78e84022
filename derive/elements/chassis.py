"""The car body, gravity on an inclined road (eq 1-3) and aerodynamic drag (eq 1-2).

`Body` declares the chassis' six coordinates (position of the centre of mass in N, and
the ZYX yaw, pitch and roll angles), its mass, inertia and geometry, and the body's
output columns; its rigid body is built in derive/kinematics.py.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics.mechanics import Force

from ..parameters import CAR, INERTIA, Parameter, param
from .base import Coordinate, Element, ModelContext, Output

#: the car body (chassis): mass, inertia, geometry
BODY_PARAMETERS: tuple[Parameter, ...] = (
    param("m", "kg", "total vehicle mass, sprung and unsprung", 1400.0, CAR, 0, 100000.0, True),
    param(
        "I_xx",
        "kg*m^2",
        "roll moment of inertia about the centre of mass (the sprung body's about its own in the -hop variants)",
        500.0,
        INERTIA,
        0,
        1000000.0,
        True,
    ),
    param(
        "I_yy",
        "kg*m^2",
        "pitch moment of inertia about the centre of mass (the sprung body's about its own in the -hop variants)",
        2200.0,
        INERTIA,
        0,
        1000000.0,
        True,
    ),
    param(
        "I_zz",
        "kg*m^2",
        "yaw moment of inertia about the centre of mass (the sprung body's about its own in the -hop variants)",
        2400.0,
        INERTIA,
        0,
        1000000.0,
        True,
    ),
    param(
        "I_xz",
        "kg*m^2",
        "product of inertia in body axes (the sprung body's in the -hop variants)",
        60.0,
        INERTIA,
        -100000.0,
        100000.0,
    ),
    param("a", "m", "centre of mass to front axle", 1.15, CAR, 0, 10.0, True),
    param("b", "m", "centre of mass to rear axle", 1.45, CAR, 0, 10.0, True),
    param("t_f", "m", "front track width", 1.50, CAR, 0, 5.0, True),
    param("t_r", "m", "rear track width", 1.48, CAR, 0, 5.0, True),
    param("h", "m", "centre-of-mass height above the road at static equilibrium", 0.55, CAR, 0, 5.0, True),
)

#: environment and road (eq 1-3)
GRAVITY_PARAMETERS: tuple[Parameter, ...] = (
    param("g", "m/s^2", "gravitational acceleration", 9.81, "standard gravity, rounded", 0, 30.0, True),
    param(
        "alpha_x",
        "rad",
        "longitudinal road slope, positive downhill along N.x (eq 1)",
        0.0,
        "flat road, as in the paper's experiment",
        -0.5,
        0.5,
    ),
    param(
        "alpha_y",
        "rad",
        "cross slope of the road, positive downhill along N.y (eq 2)",
        0.0,
        "flat road, as in the paper's experiment",
        -0.5,
        0.5,
    ),
)

#: aerodynamic drag (eq 1-2): F = -w * |v_h| * v_h
AERO_PARAMETERS: tuple[Parameter, ...] = (
    param(
        "w_x",
        "kg/m",
        "drag coefficient 0.5*rho*c_d*A along N.x (eq 1)",
        0.42,
        "0.5 * 1.2 kg/m^3 * c_d 0.32 * A 2.2 m^2, cf. Gillespie (2021) ch. 4",
        0,
        10.0,
    ),
    param("w_y", "kg/m", "drag coefficient along N.y (eq 2)", 0.42, "taken equal to w_x", 0, 10.0),
)

#: The body's generalised coordinates (the README's model section).
BODY_COORDINATES: tuple[Coordinate, ...] = (
    Coordinate("x_c", "m", "centre of mass, x in the road frame"),
    Coordinate("y_c", "m", "centre of mass, y in the road frame"),
    Coordinate("z_c", "m", "centre of mass, z in the road frame"),
    Coordinate("psi", "rad", "yaw angle"),
    Coordinate("theta", "rad", "pitch angle"),
    Coordinate("phi", "rad", "roll angle"),
)

# Drag is -w |v_h| v_h; |v_h| is regularised by 1 mm/s so that its derivative exists
# at rest (the force changes by less than w * 1e-6 N).
_V_REG = sp.Rational(1, 1000)


class Body(Element):
    """The chassis: its coordinates, mass, inertia and geometry, and its motion as outputs."""

    name = "body"
    coordinates = BODY_COORDINATES
    parameters = BODY_PARAMETERS

    def outputs(self, ctx: ModelContext) -> list[Output]:
        sym, kin = ctx.sym, ctx.kin
        N, B, P = kin.N, kin.B, sym.to_plain
        q = dict(zip(sym.coordinates, sym.q))
        qdd = dict(zip(sym.coordinates, sym.qdd))
        v_G = kin.G.vel(N)
        a_G = qdd["x_c"] * N.x + qdd["y_c"] * N.y + qdd["z_c"] * N.z
        vx_b, vy_b = P(v_G.dot(B.x)), P(v_G.dot(B.y))
        out = [Output(c.name, q[c.name], c.unit, c.description) for c in BODY_COORDINATES]
        return out + [
            Output("vx_b", vx_b, "m/s", "velocity of the centre of mass along the body x axis"),
            Output("vy_b", vy_b, "m/s", "velocity of the centre of mass along the body y axis"),
            Output("ax_b", P(a_G.dot(B.x)), "m/s^2", "acceleration of the centre of mass along the body x axis"),
            Output("ay_b", P(a_G.dot(B.y)), "m/s^2", "acceleration of the centre of mass along the body y axis"),
            Output("yaw_rate", P(B.ang_vel_in(N).dot(B.z)), "rad/s", "yaw rate about the body z axis"),
            Output("beta", sp.atan2(vy_b, vx_b), "rad", "sideslip angle at the centre of mass"),
        ]


class Gravity(Element):
    """Weight on a road with slopes alpha_x, alpha_y: m*g at the centre of mass (each body's at its own).

    N is aligned with the road plane, so gravity has the components
    g * (sin alpha_x, cos alpha_x sin alpha_y, -cos alpha_x cos alpha_y): the exact form
    of the paper's eq 1-3 (which state them to first order in the slopes).
    """

    name = "gravity"
    parameters = GRAVITY_PARAMETERS

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin = ctx.p, ctx.kin
        N = kin.N
        ax, ay = p["alpha_x"], p["alpha_y"]
        g_vec = p["g"] * (sp.sin(ax) * N.x + sp.cos(ax) * sp.sin(ay) * N.y - sp.cos(ax) * sp.cos(ay) * N.z)
        # on every body that has mass: the chassis alone (mass m at G), or the sprung body and
        # the wheel carriers of the -hop variants (derive/elements/hop.py)
        massive = [b for b in kin.bodies if b.mass != 0]
        ctx.add_potential("gravity", sum((-b.mass * g_vec.dot(b.masscenter.pos_from(kin.O)) for b in massive), 0))
        return [Force(b.masscenter, b.mass * g_vec) for b in massive]


class AeroDrag(Element):
    """Aerodynamic drag on the road-plane velocity of the centre of mass (eq 1-2)."""

    name = "aero"
    parameters = AERO_PARAMETERS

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

    def outputs(self, ctx: ModelContext) -> list[Output]:
        return [Output("v", ctx.quantity("v"), "m/s", "horizontal speed of the centre of mass")]
