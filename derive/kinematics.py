"""Frames, points and bodies of the 12-DOF vehicle (the README's model section, paper section 2).

Conventions (ISO 8855): N is fixed to the road plane, N.x forward, N.y left, N.z along
the road normal, so the road is z = 0 in N and gravity is tilted by the slopes (eq 1-3).
The chassis frame B follows N by the ZYX (Tait-Bryan) angles psi, theta, phi, a
deliberate change from the paper's eq 4, whose ZXZ angles are singular at the level
attitude. Wheels: 1 front left, 2 front right, 3 rear left, 4 rear right.

Geometry: the corner point C_i sits in body axes at (x_i, y_i, -h) from the centre of
mass G, i.e. on the road at static equilibrium; the wheel centre W_i is r_w above it
along B.z; the contact point P_i is the projection of C_i onto the road along N.z.
Tyre forces act at P_i (as a point of the knuckle, so the chassis feels them where the
road applies them) and turn the wheel with the rolling radius r_w: the distance from
W_i to P_i also holds the deflection of the equivalent suspension-plus-tyre spring,
which is no change of the rolling radius.
Front knuckles turn about a kingpin through W_i parallel to B.z.

Bodies: the chassis carries the whole mass m (sprung and unsprung, as the paper's
equivalent suspension-plus-tyre element implies). The wheels, knuckles and crank add
rotational inertia only: their mass is already in m. In the -hop variants the element
of derive/elements/hop.py (`extend_kinematics`) splits m into the sprung body and four
wheel carriers, and puts the wheels and contact points on the carriers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp
from sympy.physics.mechanics import Point, ReferenceFrame, RigidBody, inertia

from .corners import CORNERS, FRONT, REAR, WHEELS, corner  # noqa: F401  (FRONT, REAR, WHEELS: re-exported)
from .symbols import SymbolTable


@dataclass
class Wheel:
    """Kinematics of one corner."""

    index: int
    knuckle: ReferenceFrame  # carries the axle; B for rear wheels
    frame: ReferenceFrame  # spins with gamma_i
    centre: Point  # W_i
    corner: Point  # C_i, chassis point
    contact_chassis: Point  # P_i as a point of the chassis (normal load acts here)
    contact_knuckle: Point  # P_i as a point of the knuckle (tyre forces act here)
    steer_angle: sp.Expr  # road-wheel angle about the kingpin
    heading: object  # unit vector, wheel's longitudinal direction in the road plane
    lateral: object  # unit vector, road-plane normal x heading
    foot: Point | None = None  # the wheel carrier's point on the road at rest (-hop variants)


@dataclass
class Kinematics:
    """Frames, points and bodies of one model build."""

    sym: SymbolTable
    N: ReferenceFrame
    B: ReferenceFrame
    crank: ReferenceFrame
    O: Point
    G: Point
    wheels: dict[int, Wheel]
    bodies: list[RigidBody] = field(default_factory=list)


def corner_offset(p, i: int):
    """Body-axis position (x_i, y_i) of corner i relative to the centre of mass."""
    c = corner(i)
    x = p["a"] if c.front else -p["b"]
    t = p["t_f"] if c.front else p["t_r"]
    return x, c.y_sign * t / 2


def steer_angles(p, delta, geometry: str):
    """Road-wheel angles (left, right) of the front wheels for the steer coordinate.

    ``parallel``: both wheels at delta. ``ackermann``: delta is the angle of the
    equivalent single-track wheel and each side follows cot(d_out) - cot(d_in) = t_f / L.
    """
    if geometry == "parallel":
        return delta, delta
    if geometry == "ackermann":
        L = p["a"] + p["b"]
        tan_d = sp.tan(delta)
        left = sp.atan(L * tan_d / (L - p["t_f"] / 2 * tan_d))
        right = sp.atan(L * tan_d / (L + p["t_f"] / 2 * tan_d))
        return left, right
    raise ValueError(f"unknown steering geometry {geometry!r}; use 'parallel' or 'ackermann'")


def build_kinematics(sym: SymbolTable, steering: str = "parallel") -> Kinematics:
    """Create frames, points and rigid bodies for the vehicle."""
    p = sym.p
    c = sym.coord
    N = ReferenceFrame("N")
    B = ReferenceFrame("B")
    B.orient_body_fixed(N, (c("psi"), c("theta"), c("phi")), "zyx")
    O = Point("O")
    O.set_vel(N, 0)
    G = Point("G")
    G.set_pos(O, c("x_c") * N.x + c("y_c") * N.y + c("z_c") * N.z)
    G.set_vel(N, sym.speed("x_c") * N.x + sym.speed("y_c") * N.y + sym.speed("z_c") * N.z)

    I_B = inertia(B, p["I_xx"], p["I_yy"], p["I_zz"], 0, 0, -p["I_xz"])
    bodies = [RigidBody("chassis", G, B, p["m"], (I_B, G))]

    crank = ReferenceFrame("D")
    crank.orient_axis(B, B.x, c("phi_d"))  # longitudinal engine
    bodies.append(RigidBody("crank", G, crank, 0, (inertia(B, p["I_d"], 0, 0), G)))

    left, right = steer_angles(p, c("delta"), steering)
    wheels: dict[int, Wheel] = {}
    for wheel in CORNERS:
        i = wheel.index
        x_i, y_i = corner_offset(p, i)
        C = G.locatenew(f"C{i}", x_i * B.x + y_i * B.y - p["h"] * B.z)
        C.v2pt_theory(G, N, B)
        W = C.locatenew(f"W{i}", p["r_w"] * B.z)
        W.v2pt_theory(G, N, B)
        if wheel.front:
            K = ReferenceFrame(f"K{i}")
            angle = left if wheel.left else right
            K.orient_axis(B, B.z, angle)
            # half the steering inertia on each knuckle, about its kingpin (eq 11)
            bodies.append(RigidBody(f"knuckle{i}", W, K, 0, (inertia(K, 0, 0, p["I_theta"] / 2), W)))
        else:
            K = B
            angle = sp.Integer(0)
        Wf = ReferenceFrame(f"Wh{i}")
        Wf.orient_axis(K, K.y, c(f"gamma{i}"))
        # axisymmetric wheel: the tensor is the same in K and in the spinning frame
        bodies.append(RigidBody(f"wheel{i}", W, Wf, 0, (inertia(K, p["I_wt"], p["I_w"], p["I_wt"]), W)))
        height = C.pos_from(O).dot(N.z)
        P_B = C.locatenew(f"P{i}", -height * N.z)
        P_B.v2pt_theory(G, N, B)
        P_K = Point(f"P{i}k")
        P_K.set_pos(W, P_B.pos_from(W))
        P_K.v2pt_theory(W, N, K)
        axle = K.y
        fwd = axle.cross(N.z)
        norm = sp.sqrt(fwd.dot(N.x) ** 2 + fwd.dot(N.y) ** 2)
        heading = fwd / norm
        lateral = N.z.cross(heading)
        wheels[i] = Wheel(i, K, Wf, W, C, P_B, P_K, angle, heading, lateral)
    return Kinematics(sym, N, B, crank, O, G, wheels, bodies)
