"""The four wheels: their spin coordinates, radius and inertia, and their spin rates as outputs.

Each wheel spins about its axle by gamma_i (1 front left .. 4 rear right,
derive/corners.py); its rigid body (spin inertia I_w, transverse inertia I_wt, no mass of
its own: the chassis, or in the -hop variants the wheel carrier, carries it) is built in
derive/kinematics.py. The
loads on the wheels come from the tyres, brakes, rolling resistance and driveline.
"""

from __future__ import annotations

from ..corners import CORNERS
from ..parameters import INERTIA, Parameter, param
from .base import Coordinate, Element, ModelContext, Output

#: the wheels
WHEEL_PARAMETERS: tuple[Parameter, ...] = (
    param("r_w", "m", "wheel (dynamic rolling) radius", 0.31, "205/55 R16 tyre", 0, 2.0, True),
    param("I_w", "kg*m^2", "wheel spin inertia, with brake disc and half shaft", 1.2, INERTIA, 0, 100.0, True),
    param("I_wt", "kg*m^2", "wheel transverse inertia (about a diameter)", 0.6, INERTIA, 0, 100.0),
)

#: the spin angle of each wheel
WHEEL_COORDINATES: tuple[Coordinate, ...] = tuple(
    Coordinate(f"gamma{c.index}", "rad", f"spin angle of wheel {c.index} ({c.label})") for c in CORNERS
)


class Wheels(Element):
    """The wheels' spin coordinates and inertia parameters."""

    name = "wheels"
    coordinates = WHEEL_COORDINATES
    parameters = WHEEL_PARAMETERS

    def outputs(self, ctx: ModelContext) -> list[Output]:
        return [
            Output(
                f"omega_w{c.index}",
                ctx.sym.qd[ctx.sym.coordinates.index(f"gamma{c.index}")],
                "rad/s",
                f"spin rate of wheel {c.index} ({c.label})",
            )  # fmt: skip
            for c in CORNERS
        ]
