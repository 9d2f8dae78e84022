"""What a force element is, and the context it builds its loads in.

A force element is a small object with ``to_loads(ctx)``: it may define named
quantities (``ctx.define``), extra states (``ctx.add_state``) and elastic energy
(``ctx.add_potential``), and returns a list of ``sympy.physics.mechanics`` loads
(``Force(point, vector)``, ``Torque(frame, vector)``). The model is the list of its
elements; the Lagrange and Kane formulations just join the lists.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import sympy as sp

from ..kinematics import Kinematics
from ..symbols import Quantity


class ForceElement(Protocol):
    """Protocol of a force element."""

    name: str

    def to_loads(self, ctx: ModelContext) -> list:  # pragma: no cover - protocol
        ...


@dataclass(frozen=True)
class ExtraState:
    """A first-order state beside the mechanics, e.g. the fuel delivery of Approach 2."""

    symbol: sp.Symbol
    rhs: sp.Expr
    unit: str
    description: str


@dataclass(frozen=True)
class RollingConstraint:
    """A velocity constraint s(q, q') = 0 switched on by a mode input, with its multiplier.

    ``speed`` is the constrained velocity (a named quantity), ``multiplier`` the
    algebraic variable that carries the constraint force, ``mode`` the input symbol
    (1: constraint on, 0: off, the multiplier is then set to zero).
    """

    name: str
    speed: sp.Symbol
    multiplier: sp.Symbol
    mode: sp.Symbol


@dataclass
class ModelContext:
    """Shared state while the elements of one model are applied."""

    kin: Kinematics
    quantities: list[Quantity] = field(default_factory=list)
    states: list[ExtraState] = field(default_factory=list)
    potentials: dict[str, sp.Expr] = field(default_factory=dict)
    constraints: list[RollingConstraint] = field(default_factory=list)

    @property
    def sym(self):
        return self.kin.sym

    @property
    def p(self):
        return self.kin.sym.p

    @property
    def u(self):
        return self.kin.sym.u

    @property
    def t(self):
        return self.kin.sym.t_dyn

    def define(self, name: str, expr, unit: str, description: str) -> sp.Symbol:
        """Define the named quantity ``name = expr`` and return its symbol."""
        if any(q.name == name for q in self.quantities):
            raise ValueError(f"quantity {name!r} is defined twice; each element must use its own names")
        if name in self.p or name in self.u or name in {s.name for s in self.sym.q}:
            raise ValueError(
                f"quantity {name!r} would shadow the parameter, input or coordinate of that name; choose another name"
            )
        symbol = sp.Symbol(name, real=True)
        self.quantities.append(Quantity(symbol, sp.sympify(expr), unit, description))
        return symbol

    def quantity(self, name: str) -> sp.Symbol:
        """Symbol of a quantity an earlier element defined."""
        for q in self.quantities:
            if q.name == name:
                return q.symbol
        known = ", ".join(q.name for q in self.quantities) or "none yet"
        raise KeyError(f"quantity {name!r} is not defined (defined so far: {known}); check the element order")

    def add_state(self, name: str, rhs, unit: str, description: str) -> sp.Symbol:
        """Add a first-order state ``d(name)/dt = rhs``; returns the state's symbol."""
        symbol = sp.Symbol(name, real=True)
        self.states.append(ExtraState(symbol, sp.sympify(rhs), unit, description))
        return symbol

    def add_potential(self, name: str, expr) -> None:
        """Record elastic energy of a conservative part of an element (energy checks)."""
        self.potentials[name] = sp.sympify(expr)


def smooth_max0(x, eps):
    """Smooth max(x, 0): 0.5 * (x + sqrt(x^2 + eps^2)); error below eps^2 / (4 |x|)."""
    return (x + sp.sqrt(x**2 + eps**2)) / 2


def smooth_max(x, y, eps):
    """Smooth max(x, y) with width eps."""
    return (x + y + sp.sqrt((x - y) ** 2 + eps**2)) / 2


def compact_max(x, y, eps):
    """max(x, y) blended over a band of width eps above x, exact outside it.

    Returns x while y <= x + 0.01 eps and y from y >= x + 0.99 eps, bit for bit, and in
    between x + (y - x) S(u), u = (y - x)/eps, with the C-infinity step

        S(u) = (1 - tanh((1/u - 1/(1 - u))/2))/2.

    u is clamped to [0.01, 0.99], where S is already exactly 0 and 1 in double precision,
    so the clamp changes no value and keeps 1/u finite in the derivatives. The blend lies
    between x and max(x, y).
    """
    u = sp.Min(sp.Max((y - x) / eps, sp.Rational(1, 100)), sp.Rational(99, 100))
    step = (1 - sp.tanh((1 / u - 1 / (1 - u)) / 2)) / 2
    return x + (y - x) * step


def smooth_min(x, y, eps):
    """Smooth min(x, y) with width eps."""
    return (x + y - sp.sqrt((x - y) ** 2 + eps**2)) / 2
