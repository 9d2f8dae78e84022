"""Unsprung masses: a wheel carrier per corner with its suspension and tyre springs (the ``-hop`` variants).

In place of the paper's equivalent suspension-plus-tyre element (eq 7, suspension.py),
each corner i has a wheel carrier that slides along the body's B.z axis through the
corner point C_i. Its coordinate z_u_i is the carrier's travel relative to the body,
positive in bump (towards the body), zero at static equilibrium on a flat road. The
carrier carries the unsprung mass of its corner (m_u_f or m_u_r: the wheel, tyre,
brake, hub and the moving part of the links) at the wheel centre W_i, and the wheel
spins on it (derive/elements/wheels.py; its spin inertia is unchanged).

Masses: ``m`` stays the whole car's mass and a, b, h locate the whole car's centre G
at static equilibrium; the sprung body has the mass m_s = m - 2 m_u_f - 2 m_u_r, its
centre G_s at the point of the body that keeps G where it is with the carriers at the
wheel centres (r_w above the road), and I_xx, I_yy, I_zz, I_xz are its inertias about
G_s. The coordinates x_c, y_c, z_c locate the body point G.

Forces per corner:

- suspension (at the wheel, between body and carrier, along B.z):
  F_s_i = c_s (s0_s + z_u_i) + beta_s z_u_i' + k_arb (z_u_i - z_u_j) / t^2, pushing the
  body up at C_i and the carrier down; s0_s carries the sprung share of the static corner
  load, j is the other wheel of the axle: the anti-roll bar acts on the axle's
  wheel-travel difference, its energy k_arb ((z_u_i - z_u_j) / t)^2 / 2 (on the ground
  with stiff tyres (z_u_r - z_u_l) / t is the body roll phi, so the bar means what it
  means in the 12-DOF variants);
- tyre (between carrier and road, along the road normal at the contact point P_i under
  the carrier): N_i = max(c_t delta_t_i + beta_t delta_t_i', 0), smoothed with width
  N_eps so a wheel can lift off; delta_t_i = s0_t - (height of the carrier's foot point
  C_i + z_u_i B.z - z_road_i), the wheel's penetration into the surface, s0_t carrying
  the whole static corner load. The road height z_road_i under the wheel and its slopes
  are inputs (suspension.py, ``ROAD_INPUTS``: 0 on the plane z = 0): the contact point lies
  on the surface, and the deflection rate adds the road's rise under the moving wheel.

The static loads equal those of the 12-DOF variants, and with the defaults the
suspension and tyre springs in series equal their corner springs c_ok_f, c_ok_r.
"""

from __future__ import annotations

from sympy.physics.mechanics import Force, Point, RigidBody, inertia

from ..corners import AXLES, CORNERS
from ..kinematics import Kinematics
from ..parameters import Parameter, param
from .base import Coordinate, Element, ModelContext, Output, smooth_max0
from .suspension import ROAD_INPUTS, SUSPENSION_PARAMETERS, road_rise_rate

_SHARED = {par.name: par for par in SUSPENSION_PARAMETERS}
# the default tyre's vertical stiffness, and today's corner springs that the series pairs equal
_C_T = 200000.0
_C_OK = {"f": 26000.0, "r": 28000.0}


def _series_partner(axle: str) -> float:
    """Suspension rate at the wheel that, in series with _C_T, gives the corner spring c_ok of ``axle``."""
    return round(_C_OK[axle] * _C_T / (_C_T - _C_OK[axle]), 2)


_SPRING_SOURCE = "with c_t {c_t:g} N/m in series: the 12-DOF corner spring c_ok_{axle} = {c_ok:g} N/m"

#: unsprung masses, suspension and tyre vertical springs and dampers, anti-roll bars, lift-off width
HOP_PARAMETERS: tuple[Parameter, ...] = (
    param(
        "m_u_f",
        "kg",
        "unsprung mass of one front corner (wheel, tyre, brake, hub, moving links)",
        40.0,
        "a compact car's front corner, some 35-50 kg",
        0,
        1000.0,
        True,
    ),
    param(
        "m_u_r",
        "kg",
        "unsprung mass of one rear corner (wheel, tyre, brake, hub, moving links)",
        35.0,
        "a compact car's rear corner, some 30-45 kg",
        0,
        1000.0,
        True,
    ),
    *(
        param(
            f"c_s_{axle}",
            "N/m",
            f"suspension spring rate at the wheel, {label} corner (body to carrier)",
            _series_partner(axle),
            _SPRING_SOURCE.format(c_t=_C_T, axle=axle, c_ok=_C_OK[axle]),
            0,
            10000000.0,
            True,
        )
        for axle, label in (("f", "front"), ("r", "rear"))
    ),
    *(
        param(
            f"beta_s_{axle}",
            "N*s/m",
            f"suspension damping at the wheel, {label} corner (body to carrier)",
            2200.0,
            f"the 12-DOF corner damping beta_ok_{axle}",
            0,
            1000000.0,
        )
        for axle, label in (("f", "front"), ("r", "rear"))
    ),
    *(
        param(
            f"c_t_{axle}",
            "N/m",
            f"tyre vertical stiffness, {label} wheel (carrier to road)",
            _C_T,
            "205/55 R16 tyre at its rated pressure, some 180-250 kN/m",
            0,
            100000000.0,
            True,
        )
        for axle, label in (("f", "front"), ("r", "rear"))
    ),
    *(
        param(
            f"beta_t_{axle}",
            "N*s/m",
            f"tyre vertical damping, {label} wheel (carrier to road)",
            100.0,
            "a rolling tyre's small structural damping, some 50-500 N*s/m",
            0,
            100000.0,
        )
        for axle, label in (("f", "front"), ("r", "rear"))
    ),
    _SHARED["N_eps"],
    _SHARED["k_arb_f"],
    _SHARED["k_arb_r"],
)

#: the carriers' travel relative to the body
HOP_COORDINATES: tuple[Coordinate, ...] = tuple(
    Coordinate(f"z_u{c.index}", "m", f"travel of wheel carrier {c.index} ({c.label}) along B.z, positive in bump")
    for c in CORNERS
)


def sprung_mass(p):
    """m_s = m - 2 m_u_f - 2 m_u_r, kg (symbols or numbers by name)."""
    return p["m"] - 2 * p["m_u_f"] - 2 * p["m_u_r"]


def static_corner_load(p, front: bool):
    """Static load of one corner on a flat road, N: m g b / 2L at the front, m g a / 2L at the rear."""
    return p["m"] * p["g"] * (p["b"] if front else p["a"]) / (2 * (p["a"] + p["b"]))


class UnsprungMasses(Element):
    """Wheel carriers with their unsprung masses, suspension and tyre springs and dampers, anti-roll bars."""

    name = "unsprung"
    coordinates = HOP_COORDINATES
    parameters = HOP_PARAMETERS
    inputs = ROAD_INPUTS

    def extend_kinematics(self, kin: Kinematics) -> None:
        """The sprung body at G_s with m_s; a carrier per corner; the wheels and contact points on the carriers."""
        p, sym, N, B, G = kin.sym.p, kin.sym, kin.N, kin.B, kin.G
        m_u = {"f": p["m_u_f"], "r": p["m_u_r"]}
        m_s = sprung_mass(p)
        # G_s: the sprung body's centre, so that with the carriers at x_i, r_w the whole centre is G
        x_s = 2 * (m_u["r"] * p["b"] - m_u["f"] * p["a"]) / m_s
        z_s = 2 * (m_u["f"] + m_u["r"]) * (p["h"] - p["r_w"]) / m_s
        G_s = G.locatenew("G_s", x_s * B.x + z_s * B.z)
        G_s.v2pt_theory(G, N, B)
        chassis = next(b for b in kin.bodies if b.name == "chassis")
        I_B = chassis.central_inertia
        bodies = [RigidBody("chassis", G_s, B, m_s, (I_B, G_s))]
        by_name = {b.name: b for b in kin.bodies}
        for c in CORNERS:
            i, w = c.index, kin.wheels[c.index]
            z, zd = sym.coord(f"z_u{i}"), sym.speed(f"z_u{i}")
            foot = w.corner.locatenew(f"U{i}", z * B.z)  # the carrier's point on the road at rest
            foot.set_vel(B, zd * B.z)
            foot.v1pt_theory(w.corner, N, B)
            centre = foot.locatenew(f"W{i}u", p["r_w"] * B.z)
            centre.v2pt_theory(foot, N, B)
            # the contact point on the road, z_road_i under the foot point along N.z
            height = foot.pos_from(kin.O).dot(N.z) - sym.u[f"z_road{i}"]
            contact = foot.locatenew(f"P{i}u", -height * N.z)
            contact.v2pt_theory(foot, N, B)  # the carrier's material point at the contact
            contact_k = Point(f"P{i}uk")
            contact_k.set_pos(centre, contact.pos_from(centre))
            contact_k.v2pt_theory(centre, N, w.knuckle)
            bodies.append(RigidBody(f"carrier{i}", centre, B, m_u[c.axle_short], (inertia(B, 0, 0, 0), centre)))
            for name in (f"knuckle{i}", f"wheel{i}"):
                if name in by_name:
                    old = by_name[name]
                    by_name[name] = RigidBody(name, centre, old.frame, old.mass, (old.central_inertia, centre))
            w.foot, w.centre, w.contact_chassis, w.contact_knuckle = foot, centre, contact, contact_k
        kin.bodies[:] = bodies + [
            by_name[b.name] for b in kin.bodies if b.name != "chassis" and not b.name.startswith("carrier")
        ]

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin, sym = ctx.p, ctx.kin, ctx.sym
        N, B, O = kin.N, kin.B, kin.O
        loads = []
        for c in CORNERS:
            i, w, axle = c.index, kin.wheels[c.index], c.axle_short
            z, zd = sym.coord(f"z_u{i}"), sym.speed(f"z_u{i}")
            other = next(j for j in AXLES[c.axle] if j != i)
            z_other = sym.coord(f"z_u{other}")
            track = p[f"t_{axle}"]
            load = static_corner_load(p, c.front)
            s0_s = (load - p[f"m_u_{axle}"] * p["g"]) / p[f"c_s_{axle}"]
            s0_t = load / p[f"c_t_{axle}"]
            bar = p[f"k_arb_{axle}"] * (z - z_other) / track**2
            F_s = ctx.define(
                f"F_s{i}",
                p[f"c_s_{axle}"] * (s0_s + z) + p[f"beta_s_{axle}"] * zd + bar,
                "N",
                f"suspension force at wheel {i}, spring, damper and anti-roll bar (compression positive)",
            )
            height = w.foot.pos_from(O).dot(N.z) - ctx.u[f"z_road{i}"]  # above the road under the foot point
            d = ctx.define(f"delta_t{i}", s0_t - height, "m", f"tyre deflection of wheel {i}")
            rate = -w.foot.vel(N).dot(N.z) + road_rise_rate(ctx.u, i, w.foot, N)
            dd = ctx.define(f"delta_t{i}_dot", rate, "m/s", f"tyre deflection rate of wheel {i}")
            Ni = ctx.define(
                f"N{i}",
                smooth_max0(p[f"c_t_{axle}"] * d + p[f"beta_t_{axle}"] * dd, p["N_eps"]),
                "N",
                f"normal load of wheel {i}, tyre to road (clamped at lift-off)",
            )
            ctx.add_potential(f"suspension{i}", p[f"c_s_{axle}"] * (s0_s + z) ** 2 / 2)
            ctx.add_potential(f"tyre{i}", p[f"c_t_{axle}"] * (s0_t - height) ** 2 / 2)
            loads += [Force(w.corner, F_s * B.z), Force(w.foot, -F_s * B.z), Force(w.contact_chassis, Ni * N.z)]
        for axle, (left, right) in (("f", AXLES["front"]), ("r", AXLES["rear"])):
            dz = sym.coord(f"z_u{left}") - sym.coord(f"z_u{right}")
            ctx.add_potential(f"anti_roll_bar_{axle}", p[f"k_arb_{axle}"] * (dz / p[f"t_{axle}"]) ** 2 / 2)
        return loads

    def outputs(self, ctx: ModelContext) -> list[Output]:
        sym, out = ctx.sym, []
        for c in CORNERS:
            i = c.index
            out.append(Output(f"N{i}", ctx.quantity(f"N{i}"), "N", f"normal load of wheel {i} ({c.label})"))
        for c in CORNERS:
            i = c.index
            out += [
                Output(f"z_u{i}", sym.coord(f"z_u{i}"), "m", f"wheel travel {i} ({c.label}), positive in bump"),
                Output(f"delta_t{i}", ctx.quantity(f"delta_t{i}"), "m", f"tyre deflection of wheel {i} ({c.label})"),
                Output(f"F_s{i}", ctx.quantity(f"F_s{i}"), "N", f"suspension force at wheel {i} ({c.label})"),
            ]
        return out
