"""The element base: what an element declares and brings, and the context it builds its loads in.

An element (a subclass of `Element`, the package's and a user's alike) declares

- ``coordinates``: generalised coordinates it adds (`Coordinate`: name, unit, description);
- ``parameters``: its parameters (`Parameter`: name, unit, description, default, source,
  allowed range);
- ``inputs``: the inputs u(t) it reads (`Input`: name, unit, description);

and in ``to_loads(ctx)`` it may define named quantities (``ctx.define``), extra
first-order states (``ctx.add_state``) and elastic energy (``ctx.add_potential``), and
returns a list of ``sympy.physics.mechanics`` loads (``Force(point, vector)``,
``Torque(frame, vector)``). ``outputs(ctx)`` returns its output columns (`Output`: name,
expression, unit, description), called once every element has built its loads.

A model is a list of elements: the coordinate vector, the parameter table, the inputs and
the outputs of a variant are assembled from its elements (`assemble`) in their order, and
the Lagrange and Kane formulations just join the lists of loads. An element may use what
another element of the model declares (the body's ``m``, a wheel's ``r_w``); a name that
no element declares is an error naming it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..errors import DerivationError
from ..kinematics import Kinematics
from ..parameters import Parameter
from ..symbols import Declared, Quantity  # noqa: F401  (Declared: re-exported)


@dataclass(frozen=True)
class Coordinate:
    """A generalised coordinate an element adds (its speed ``NAME_dot`` comes with it)."""

    name: str
    unit: str
    description: str


@dataclass(frozen=True)
class Input:
    """An input u(t) an element reads, set by a scenario, a driver or a controller.

    ``scenario=False`` marks an input the runtime sets itself (the modes of the rolling
    constraints), which a scenario may not give.
    """

    name: str
    unit: str
    description: str
    scenario: bool = True


@dataclass(frozen=True)
class Output:
    """An output column: its expression in the model's symbols, unit and description."""

    name: str
    expr: object
    unit: str
    description: str


class Element:
    """Base of every element of the model (the package's and a user's).

    Subclasses set ``name`` and override what they bring; ``coordinates``,
    ``parameters`` and ``inputs`` may be class attributes or properties (when they depend
    on the element's options).
    """

    name: str = "element"
    coordinates: tuple[Coordinate, ...] = ()
    parameters: tuple[Parameter, ...] = ()
    inputs: tuple[Input, ...] = ()

    def extend_kinematics(self, kin: Kinematics) -> None:
        """Add bodies or points to the vehicle's kinematics before any loads are built (default: none)."""

    def to_loads(self, ctx: ModelContext) -> list:
        """The element's loads (default: none)."""
        return []

    def outputs(self, ctx: ModelContext) -> list[Output]:
        """The element's output columns (default: none)."""
        return []

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


@dataclass(frozen=True)
class Assembly:
    """What the elements of one variant declare, merged in element order."""

    coordinates: tuple[Coordinate, ...]
    parameters: tuple[Parameter, ...]
    inputs: tuple[Input, ...]

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.coordinates)


def assemble(elements) -> Assembly:
    """Merge the declarations of ``elements``; the same name twice must be the same declaration.

    Every problem is collected and raised once, naming the elements and the name.
    """
    problems = []
    merged: dict[str, dict] = {"coordinate": {}, "parameter": {}, "input": {}}
    owner: dict[tuple[str, str], str] = {}
    names = []
    for element in elements:
        if not isinstance(element, Element):
            problems.append(
                f"{element!r} is not an element; subclass vehicle_eom.derive.elements.Element and give it a name"
            )
            continue
        names.append(element.name)
        for kind, items, cls in (
            ("coordinate", element.coordinates, Coordinate),
            ("parameter", element.parameters, Parameter),
            ("input", element.inputs, Input),
        ):
            for item in items:
                if not isinstance(item, cls):
                    problems.append(f"element {element.name!r} declares {item!r} as a {kind}; use {cls.__name__}(...)")
                    continue
                table = merged[kind]
                if item.name in table and (kind == "coordinate" or table[item.name] != item):
                    problems.append(
                        f"{kind} {item.name!r} is declared by both {owner[kind, item.name]!r} and {element.name!r}"
                        + ("" if kind == "coordinate" else " with different values")
                        + "; declare it once (import the other element's declaration) or rename one"
                    )
                    continue
                table.setdefault(item.name, item)
                owner.setdefault((kind, item.name), element.name)
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        problems.append(f"two elements share the name(s) {dup}; give each element of a model its own name")
    if problems:
        raise DerivationError("the elements do not fit together:\n  - " + "\n  - ".join(problems))
    return Assembly(
        tuple(merged["coordinate"].values()), tuple(merged["parameter"].values()), tuple(merged["input"].values())
    )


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
