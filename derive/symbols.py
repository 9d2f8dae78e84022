"""Symbols of the model: coordinates, speeds, inputs, parameters and named quantities.

The coordinates, inputs and parameters are those the variant's elements declare
(derive/elements/base.py), in element order.

The mechanics is built with ``sympy.physics.mechanics`` on dynamicsymbols q(t); the
equations are then moved to plain SymPy symbols (`to_plain`) so that Lagrange's
equations are formed with ordinary partial derivatives, which is much faster than
differentiating functions of time.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.physics.mechanics import dynamicsymbols


class Declared(dict):
    """Symbols by name; a name no element of the model declares is a DerivationError naming it."""

    def __init__(self, kind: str, items):
        super().__init__(items)
        self.kind = kind

    def __missing__(self, name):
        from .errors import DerivationError

        raise DerivationError(
            f"{self.kind} {name!r} is used but declared by no element of the model; declare it in the "
            f"{self.kind}s of the element that owns it (declared: {', '.join(self) or 'none'})"
        )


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
    """All symbols of one model build, created once from the assembled declarations and looked up by name.

    Parameters
    ----------
    assembly : derive.elements.base.Assembly
        The coordinates, parameters and inputs the variant's elements declare.
    """

    def __init__(self, assembly) -> None:
        self.coordinates = assembly.coordinate_names
        if not self.coordinates:
            raise ValueError("the model has no generalised coordinates; its elements must declare some")
        self.t = sp.Symbol("t", real=True)
        self.q_dyn = dynamicsymbols(" ".join(self.coordinates), seq=True)
        # dynamicsymbols are functions of mechanics' own time symbol (its argument)
        self.t_dyn = self.q_dyn[0].args[0]
        self.qd_dyn = [qi.diff(self.t_dyn) for qi in self.q_dyn]
        self.qdd_dyn = [qi.diff(self.t_dyn, 2) for qi in self.q_dyn]
        self.q = [sp.Symbol(n, real=True) for n in self.coordinates]
        self.qd = [sp.Symbol(speed_name(n), real=True) for n in self.coordinates]
        self.qdd = [sp.Symbol(accel_name(n), real=True) for n in self.coordinates]
        self.u = Declared("input", {i.name: sp.Symbol(i.name, real=True) for i in assembly.inputs})
        self.p = Declared("parameter", {par.name: sp.Symbol(par.name, real=True) for par in assembly.parameters})
        self._index = {n: k for k, n in enumerate(self.coordinates)}
        # dynamicsymbols -> plain symbols (second derivatives first, then first, then q)
        self._plain = {}
        for a, b in zip(self.qdd_dyn, self.qdd):
            self._plain[a] = b
        for a, b in zip(self.qd_dyn, self.qd):
            self._plain[a] = b
        for a, b in zip(self.q_dyn, self.q):
            self._plain[a] = b
        self._plain[self.t_dyn] = self.t

    def _at(self, name: str) -> int:
        if name not in self._index:
            from .errors import DerivationError

            raise DerivationError(
                f"coordinate {name!r} is used but declared by no element of the model "
                f"(coordinates: {', '.join(self.coordinates)}); declare it in an element's coordinates"
            )
        return self._index[name]

    def coord(self, name: str):
        """The dynamicsymbol of coordinate ``name``."""
        return self.q_dyn[self._at(name)]

    def speed(self, name: str):
        """The time derivative (dynamicsymbol form) of coordinate ``name``."""
        return self.qd_dyn[self._at(name)]

    def to_plain(self, expr):
        """Replace dynamicsymbols and their derivatives by plain symbols."""
        if isinstance(expr, sp.MatrixBase):
            return expr.applyfunc(self.to_plain)
        # subs handles Derivative(q(t), t) -> symbol correctly; xreplace is enough here
        # because the derivatives appear as exact Derivative objects.
        return sp.sympify(expr).xreplace(self._plain)
