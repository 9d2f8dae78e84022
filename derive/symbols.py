"""Symbols of the model: coordinates, speeds, inputs, parameters and named quantities.

The mechanics is built with ``sympy.physics.mechanics`` on dynamicsymbols q(t); the
equations are then moved to plain SymPy symbols (`to_plain`) so that Lagrange's
equations are formed with ordinary partial derivatives, which is much faster than
differentiating functions of time.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.physics.mechanics import dynamicsymbols

from .parameters import PARAMETERS
from .vocabulary import INPUTS  # SymPy-free, shared with the runtime's scenarios

#: The twelve generalised coordinates in their fixed order (the README's model section).
COORDINATES: tuple[str, ...] = (
    "x_c",
    "y_c",
    "z_c",  # centre of mass in N
    "psi",
    "theta",
    "phi",  # yaw, pitch, roll (ZYX Tait-Bryan)
    "gamma1",
    "gamma2",
    "gamma3",
    "gamma4",  # wheel spin angles, 1 FL, 2 FR, 3 RL, 4 RR
    "delta",  # steer angle about the kingpins (eq 11)
    "phi_d",  # crank angle (eq 12)
)

#: Extra inputs of the variable-DOF variants: the mode of each wheel's rolling
#: constraint, set by the runtime's event handling (1 rolling, 0 slipping).
MODE_INPUTS: tuple[tuple[str, str, str], ...] = tuple(
    (f"mode{i}", "-", f"mode of wheel {i}: 1 rolling (constraint on), 0 slipping") for i in (1, 2, 3, 4)
)

#: Multipliers of the rolling constraints (algebraic variables of the variable-DOF
#: variants): the longitudinal tyre force of a rolling wheel.
MULTIPLIERS: tuple[tuple[str, str, str], ...] = tuple(
    (f"lambda{i}", "N", f"multiplier of wheel {i}'s rolling constraint (its longitudinal force)") for i in (1, 2, 3, 4)
)

#: Coordinate units, for the manifest and CSV documentation.
COORDINATE_UNITS = {
    "x_c": "m",
    "y_c": "m",
    "z_c": "m",
    "psi": "rad",
    "theta": "rad",
    "phi": "rad",
    "gamma1": "rad",
    "gamma2": "rad",
    "gamma3": "rad",
    "gamma4": "rad",
    "delta": "rad",
    "phi_d": "rad",
}


def speed_name(coordinate: str) -> str:
    """Name of the time derivative of a coordinate in packed vectors (``x_c_dot``)."""
    return f"{coordinate}_dot"


def accel_name(coordinate: str) -> str:
    """Name of the second time derivative of a coordinate (``x_c_ddot``)."""
    return f"{coordinate}_ddot"


@dataclass(frozen=True)
class Quantity:
    """A named intermediate quantity: ``symbol = expr``.

    Elements define their forces through such quantities (normal loads, slips, tyre
    forces, engine torque). The equations of motion refer to the symbols, which keeps
    them small and readable; the CasADi translation substitutes the definitions in order.
    """

    symbol: sp.Symbol
    expr: sp.Expr
    unit: str
    description: str

    @property
    def name(self) -> str:
        return self.symbol.name


class SymbolTable:
    """All symbols of one model build, created once and looked up by name."""

    def __init__(self) -> None:
        self.t = sp.Symbol("t", real=True)
        self.q_dyn = dynamicsymbols(" ".join(COORDINATES))
        # dynamicsymbols are functions of mechanics' own time symbol (its argument)
        self.t_dyn = self.q_dyn[0].args[0]
        self.qd_dyn = [qi.diff(self.t_dyn) for qi in self.q_dyn]
        self.qdd_dyn = [qi.diff(self.t_dyn, 2) for qi in self.q_dyn]
        self.q = [sp.Symbol(n, real=True) for n in COORDINATES]
        self.qd = [sp.Symbol(speed_name(n), real=True) for n in COORDINATES]
        self.qdd = [sp.Symbol(accel_name(n), real=True) for n in COORDINATES]
        self.u = {n: sp.Symbol(n, real=True) for n, _, _ in INPUTS + MODE_INPUTS}
        self.lam = [sp.Symbol(n, real=True) for n, _, _ in MULTIPLIERS]
        self.p = {par.name: sp.Symbol(par.name, real=True) for par in PARAMETERS}
        # dynamicsymbols -> plain symbols (second derivatives first, then first, then q)
        self._plain = {}
        for a, b in zip(self.qdd_dyn, self.qdd):
            self._plain[a] = b
        for a, b in zip(self.qd_dyn, self.qd):
            self._plain[a] = b
        for a, b in zip(self.q_dyn, self.q):
            self._plain[a] = b
        self._plain[self.t_dyn] = self.t

    def coord(self, name: str):
        """The dynamicsymbol of coordinate ``name``."""
        return self.q_dyn[COORDINATES.index(name)]

    def speed(self, name: str):
        """The time derivative (dynamicsymbol form) of coordinate ``name``."""
        return self.qd_dyn[COORDINATES.index(name)]

    def to_plain(self, expr):
        """Replace dynamicsymbols and their derivatives by plain symbols."""
        if isinstance(expr, sp.MatrixBase):
            return expr.applyfunc(self.to_plain)
        # subs handles Derivative(q(t), t) -> symbol correctly; xreplace is enough here
        # because the derivatives appear as exact Derivative objects.
        return sp.sympify(expr).xreplace(self._plain)
