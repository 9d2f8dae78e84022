"""Aerodynamic lift per axle and its pitching moment: a model of one's own, outside the package.

Derive it with ``vehicle-eom derive --model notebooks/aero_lift.py --out lift`` and run from
the set with ``--generated lift --variant a1-mf-lift`` (README, "Changing the model").

The lift of each axle is L = q A C_L with the dynamic pressure q = rho v^2 / 2 of the
car's horizontal speed v (the drag element's quantity ``v``). Both lifts act on the body:
their sum along the body's z axis at the centre of mass, and their moment about it,
M = (b L_r - a L_f) about the body's y axis (front lift raises the nose). Positive C_L
lifts, negative presses down.
"""

from sympy.physics.mechanics import Force, Torque

from vehicle_eom.derive.elements import Element, Output, param
from vehicle_eom.derive.model import Model, elements

SOURCE = "assumed: a saloon's lift, cf. Hucho, Aerodynamics of Road Vehicles (1998)"


class AeroLift(Element):
    """Lift per axle (C_L_f, C_L_r) and the pitching moment it makes about the centre of mass."""

    name = "aero_lift"
    parameters = (
        param("C_L_f", "-", "lift coefficient of the front axle", 0.05, SOURCE, -3.0, 3.0),
        param("C_L_r", "-", "lift coefficient of the rear axle", 0.10, SOURCE, -3.0, 3.0),
        param("rho_air", "kg/m^3", "density of the air", 1.2, "sea level, 20 degC", 0.5, 1.5, True),
        param("A_ref", "m^2", "reference (frontal) area of the lift coefficients", 2.2, SOURCE, 0.5, 10.0, True),
    )

    def to_loads(self, ctx):
        p, kin = ctx.p, ctx.kin
        q = p["rho_air"] * ctx.quantity("v") ** 2 / 2
        L_f = ctx.define("L_f", q * p["A_ref"] * p["C_L_f"], "N", "aerodynamic lift on the front axle")
        L_r = ctx.define("L_r", q * p["A_ref"] * p["C_L_r"], "N", "aerodynamic lift on the rear axle")
        M = ctx.define("M_lift", p["b"] * L_r - p["a"] * L_f, "N*m", "pitching moment of the lift about B.y")
        B = kin.B
        return [Force(kin.G, (L_f + L_r) * B.z), Torque(B, M * B.y)]

    def outputs(self, ctx):
        return [
            Output("L_f", ctx.quantity("L_f"), "N", "aerodynamic lift on the front axle"),
            Output("L_r", ctx.quantity("L_r"), "N", "aerodynamic lift on the rear axle"),
            Output("M_lift", ctx.quantity("M_lift"), "N*m", "pitching moment of the lift about the body's y axis"),
        ]


MODEL = Model("a1-mf-lift", [*elements("a1-mf"), AeroLift()], base="a1-mf")
