"""The vehicle model: the elements of each variant, and their symbolic equations.

A model is a list of elements (derive/elements/base.py): `elements(spec)` gives the
package's list for a variant `ModelSpec` (derive/variants.py), and a `Model` names a list
of elements under a variant name of its own, e.g. one from a user's model file
(`derive.user`). ``vehicle-eom derive`` (or ``--model FILE``) writes them to a model set.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import sympy as sp
from sympy.physics.mechanics import Force

from . import elements as el
from .errors import DerivationError
from .kinematics import build_kinematics
from .lagrange import generalized_forces, mass_matrix, velocity_terms
from .shared_trees import distinct_nodes, free_symbols
from .symbols import Declared, Quantity, SymbolTable, accel_name, speed_name
from .variants import APPROACHES, MF61_TYRE, VARIANTS, ModelSpec

__all__ = ["APPROACHES", "VARIANTS", "Model", "ModelSpec", "SymbolicModel", "build_model", "elements"]


def elements(spec: ModelSpec | str) -> list:
    """The package's elements of a variant (a `ModelSpec` or its name), in the order they are applied."""
    spec = ModelSpec.from_name(spec) if isinstance(spec, str) else spec
    return [
        el.Body(),
        el.Wheels(),
        el.Gravity(),
        el.AeroDrag(),
        el.UnsprungMasses() if spec.hop else el.Suspension(),
        el.MagicFormulaTyres(spec.relaxation)
        if spec.tyre == MF61_TYRE
        else el.Tyres(spec.tyre, rolling_constraints=spec.dof == "variable"),
        el.WheelTorques(rolling_resistance=spec.tyre != MF61_TYRE),
        el.Brakes(),
        el.SteeringSystem(),
        el.Driveline(spec.driven_axle),
        el.Engine(APPROACHES[spec.approach]),
    ]


@dataclass(frozen=True)
class Model:
    """A named model: a list of elements on the kinematics of a package variant.

    Parameters
    ----------
    name : str
        The variant name of the model (a folder name in the model set; letters, digits,
        ``-``, ``_`` and ``.``).
    elements : sequence of Element
        The elements, in the order they are applied (an element may use the quantities
        of the elements before it).
    base : str
        The package variant whose choices (steering geometry, approach, tyre, DOF) the
        runtime reads from the manifest; ``a1-mf`` by default.
    """

    name: str
    elements: tuple
    base: str = "a1-mf"

    def __post_init__(self):
        import re

        object.__setattr__(self, "elements", tuple(self.elements))
        if not isinstance(self.name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", self.name):
            raise DerivationError(
                f"model name {self.name!r} is not a variant name; "
                "use letters, digits, '-', '_' and '.', e.g. 'a1-mf-lift'"
            )
        object.__setattr__(self, "spec", ModelSpec.from_name(self.base))

    @classmethod
    def of(cls, spec: ModelSpec) -> Model:
        """The package's model of a variant."""
        return cls(spec.name, tuple(elements(spec)), spec.name)


@dataclass(eq=False)
class Mechanics:
    """M(q), Q and c of Lagrange's equations, shared by the variants alike in their loads.

    Variants that differ only in the laws behind the named quantities (tyre law, engine
    approach) have the same loads, hence the same mechanics: `build_model` forms it once
    per caller-owned cache, and what is derived from it alone (its text in equations.md,
    its operation counts, its free symbols) is formed once too, by `memo`.
    """

    mass_matrix: sp.Matrix
    generalized_forces: sp.Matrix
    velocity_terms: sp.Matrix
    _memo: dict = field(default_factory=dict, repr=False)

    def memo(self, key: str, make):
        """``make()``, formed on the first call with ``key`` and kept."""
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    @property
    def forcing(self) -> sp.Matrix:
        """f = Q - c."""
        return self.memo("forcing", lambda: self.generalized_forces - self.velocity_terms)

    def free_symbols(self, part: str) -> set:
        """The free symbols of ``part``: ``"mass_matrix"`` or ``"forcing"``."""
        return self.memo(f"free_symbols {part}", lambda: free_symbols(getattr(self, part)))

    def has_derivatives(self) -> bool:
        """Whether the forcing still holds a time derivative (a load not moved to plain symbols)."""
        return self.memo(
            "derivatives",
            lambda: any(isinstance(a, sp.Derivative) for a in distinct_nodes(self.forcing)),
        )


@dataclass
class SymbolicModel:
    """The equations of one variant in plain SymPy symbols.

    M(q) q'' = f, with f = Q - c; extra first-order states d(s)/dt = rhs; named
    quantities (in definition order) that f, the rhs and the outputs refer to.
    """

    spec: ModelSpec
    sym: SymbolTable
    mass_matrix: sp.Matrix
    forcing: sp.Matrix
    generalized_forces: sp.Matrix
    quantities: list[Quantity]
    states: list[el.ExtraState]
    outputs: dict[str, sp.Expr]
    output_units: dict[str, str]
    energy: dict[str, sp.Expr]
    loads: list = field(repr=False, default_factory=list)
    kinematics: object = field(repr=False, default=None)
    #: rolling constraints (variable-DOF variants), and the time constant of their
    #: drift stabilisation: m_i (ds_i/dt + s_i / tau_c) + (1 - m_i) lambda_i / LAMBDA_REF = 0
    constraints: list = field(default_factory=list)
    tau_c: sp.Expr | None = None
    #: the variant's name, its elements and what they declare (coordinates, parameters, inputs)
    name: str = ""
    elements: tuple = ()
    assembly: el.Assembly | None = None
    output_descriptions: dict[str, str] = field(default_factory=dict)
    #: M, Q, c and what is derived from them alone, shared with the variants alike in their loads
    mechanics: Mechanics | None = field(repr=False, default=None)

    def __post_init__(self):
        if self.mechanics is None:  # a model built by hand, without `build_model`
            c = self.generalized_forces - self.forcing
            self.mechanics = Mechanics(self.mass_matrix, self.generalized_forces, c)

    @property
    def coordinates(self) -> tuple[el.Coordinate, ...]:
        return self.assembly.coordinates

    @property
    def parameters(self) -> tuple:
        """The variant's parameter table (`Parameter`), assembled from its elements."""
        return self.assembly.parameters

    @property
    def inputs(self) -> tuple[el.Input, ...]:
        return self.assembly.inputs

    @property
    def state_names(self) -> list[str]:
        q = list(self.sym.coordinates)
        return q + [speed_name(c) for c in q] + [s.symbol.name for s in self.states]

    @property
    def algebraic_names(self) -> list[str]:
        return [accel_name(c) for c in self.sym.coordinates] + [c.multiplier.name for c in self.constraints]

    @property
    def input_names(self) -> list[str]:
        return [i.name for i in self.inputs]

    def used_parameters(self) -> set[str]:
        names = {s.name for part in ("mass_matrix", "forcing") for s in self.mechanics.free_symbols(part)}
        exprs = [
            *(q.expr for q in self.quantities),
            *(s.rhs for s in self.states),
            *self.outputs.values(),
            *([self.tau_c] if self.constraints else []),
        ]
        for e in exprs:
            names |= {s.name for s in sp.sympify(e).free_symbols}
        return {p.name for p in self.parameters} & names


def input_order(inputs) -> tuple:
    """The inputs in the packed order: a scenario's vocabulary (derive/vocabulary.py) first, in its
    order, then the model's other scenario inputs, then those the runtime sets (the modes)."""
    from .vocabulary import INPUTS

    rank = {name: k for k, (name, _, _) in enumerate(INPUTS)}
    keyed = [(not i.scenario, rank.get(i.name, len(rank)), k, i) for k, i in enumerate(inputs)]
    return tuple(row[-1] for row in sorted(keyed, key=lambda row: row[:3]))


def shared_kinematics(sym: SymbolTable, steering: str, cache: dict | None = None):
    """The kinematics of ``sym`` and ``steering``: built once per ``cache``, a copy of its own per call.

    Building frames and points costs as much as a variant's loads (SymPy's vector algebra);
    a copy costs a fifth of that. Each call gets its own copy, so the elements that add
    bodies or points (``extend_kinematics``) or build on its points change no other variant.
    A built kinematics serves the variants with the same coordinates and steering geometry
    that declare every parameter it reads.
    """
    if cache is None:
        return build_kinematics(sym, steering)
    shelf = cache.setdefault(("kinematics", steering, sym.coordinates), [])
    for template, reads in shelf:
        if reads <= sym.p.keys():
            # the symbol table is the caller's; every symbol it holds equals the template's by name
            return copy.deepcopy(template, {id(template.sym): sym})
    declared = sym.p
    sym.p = _Reads(declared)
    try:
        kin = build_kinematics(sym, steering)
    finally:
        reads, sym.p = set(sym.p.reads), declared
    shelf.append((copy.deepcopy(kin, {id(sym): sym}), reads))
    return kin


class _Reads(Declared):
    """A table of declared symbols that records the names read from it."""

    def __init__(self, table: Declared):
        super().__init__(table.kind, table)
        self.reads: set[str] = set()

    def __getitem__(self, name):
        self.reads.add(name)
        return super().__getitem__(name)


def mechanics_key(model_def: Model, sym: SymbolTable, kin, loads) -> tuple:
    """What M, Q and c are formed from: variants with equal keys share them (`build_model`);
    M and c come from all but the last part (the loads), Q from the whole.

    The steering geometry and coordinates, the elements that extend the kinematics (by
    their class and name), the bodies (name, mass, inertia, where they sit) and the loads
    (kind, where they act, their vector's components per frame). Points and frames are
    named by their names: each variant has a copy of its own (`shared_kinematics`).
    """

    def vector(v) -> tuple:
        return tuple((frame.name, sp.ImmutableMatrix(m)) for m, frame in v.args)

    def dyadic(d) -> tuple:
        return tuple((e, vector(u1), vector(u2)) for e, u1, u2 in d.args)

    extenders = tuple(
        (type(e).__module__, type(e).__qualname__, e.name)
        for e in model_def.elements
        if type(e).extend_kinematics is not el.Element.extend_kinematics
    )
    bodies = tuple((b.name, b.mass, b.masscenter.name, b.frame.name, dyadic(b.central_inertia)) for b in kin.bodies)
    where = tuple(
        (type(load).__name__, load.point.name if isinstance(load, Force) else load.frame.name, vector(load.vector))
        for load in loads
    )
    return (model_def.spec.steering, sym.coordinates, extenders, bodies, where)


def build_model(spec: ModelSpec | Model, progress=None, cache: dict | None = None) -> SymbolicModel:
    """Derive the equations of motion of one variant.

    Parameters
    ----------
    spec : ModelSpec or Model
        A package variant, or a named list of elements.
    progress : callable, optional
        Called as ``progress(stage_name)`` when a stage starts.
    cache : dict, optional
        Caller-owned cache of the kinematics and the mechanics (M, Q, c). Variants
        that differ only in the laws behind the named quantities (tyre law, engine
        approach) have the same loads and share the mechanics; variants with the same
        coordinates, parameters and steering geometry share the kinematics.
    """
    model_def = spec if isinstance(spec, Model) else Model.of(spec)
    spec = model_def.spec
    say = progress or (lambda stage: None)
    say("kinematics")
    assembly = el.assemble(model_def.elements)
    assembly = el.Assembly(assembly.coordinates, assembly.parameters, input_order(assembly.inputs))
    sym = SymbolTable(assembly)
    kin = shared_kinematics(sym, spec.steering, cache)
    for element in model_def.elements:
        element.extend_kinematics(kin)
    ctx = el.ModelContext(kin)
    say("force elements")
    loads = []
    for element in model_def.elements:
        try:
            loads += element.to_loads(ctx)
        except (KeyError, ValueError, TypeError, AttributeError) as err:
            raise DerivationError(f"element {element.name!r} of model {model_def.name}: {err}") from err
    say("Lagrange's equations")
    key = mechanics_key(model_def, sym, kin, loads)
    cache = {} if cache is None else cache
    mech = cache.get(key)
    if mech is None:
        # M and c come from the bodies alone (key[:-1]): variants that differ in their loads share them
        inertia = cache.get(("inertia", key[:-1]))
        if inertia is None:
            M = mass_matrix(kin)
            inertia = cache[("inertia", key[:-1])] = (M, velocity_terms(M, sym.q, sym.qd))
        mech = cache[key] = Mechanics(inertia[0], generalized_forces(kin, loads), inertia[1])
    M, Q, f = mech.mass_matrix, mech.generalized_forces, mech.forcing
    quantities = [Quantity(q.symbol, sym.to_plain(q.expr), q.unit, q.description) for q in ctx.quantities]
    states = [el.ExtraState(s.symbol, sym.to_plain(s.rhs), s.unit, s.description) for s in ctx.states]
    say("outputs")
    outputs, units, descriptions = _outputs(model_def, ctx)
    qd = sp.Matrix(sym.qd)
    energy = {
        "E_kin": mech.memo("E_kin", lambda: (qd.T * M * qd)[0] / 2),
        "V_grav": sym.to_plain(ctx.potentials.get("gravity", sp.Integer(0))),
        "V_el": sym.to_plain(sum((v for k, v in ctx.potentials.items() if k != "gravity"), sp.Integer(0))),
        "P_loads": mech.memo("P_loads", lambda: (qd.T * Q)[0]),
    }
    model = SymbolicModel(spec, sym, M, f, Q, quantities, states, outputs, units, energy, loads, kin, mechanics=mech)
    model.constraints = list(ctx.constraints)
    model.tau_c = sym.p["tau_c"] if ctx.constraints else None
    model.name, model.elements, model.assembly = model_def.name, model_def.elements, assembly
    model.output_descriptions = descriptions
    validate(model)
    return model


def _outputs(model_def: Model, ctx) -> tuple[dict[str, sp.Expr], dict[str, str], dict[str, str]]:
    """The output columns (every CSV's): time and each element's, in the vocabulary's order
    (derive/vocabulary.py), a model's own after them in element order; names must not repeat."""
    out = {"t": el.Output("t", ctx.sym.t, "s", "time")}
    for element in model_def.elements:
        for o in element.outputs(ctx):
            if not isinstance(o, el.Output):
                raise DerivationError(
                    f"element {element.name!r} gives the output {o!r}; return Output(name, expr, unit, description)"
                )
            if o.name in out:
                raise DerivationError(f"output {o.name!r} of element {element.name!r} is given twice; rename one")
            out[o.name] = o
    from .vocabulary import COLUMN_ORDER

    rank = {name: k for k, name in enumerate(COLUMN_ORDER)}
    order = sorted(out, key=lambda name: (rank.get(name, len(rank)), list(out).index(name)))
    out = {name: out[name] for name in order}
    exprs = {k: ctx.sym.to_plain(sp.sympify(o.expr)) for k, o in out.items()}
    return exprs, {k: o.unit for k, o in out.items()}, {k: o.description for k, o in out.items()}


def validate(model: SymbolicModel) -> None:
    """Check that every free symbol is declared, and that quantities are defined in order.

    All problems are collected and raised together in one DerivationError.
    """
    sym = model.sym
    base = {sym.t, *sym.q, *sym.qd, *sym.u.values(), *sym.p.values(), *(s.symbol for s in model.states)}
    base |= {c.multiplier for c in model.constraints}
    problems = []
    base_names = {s.name for s in base}
    for q in model.quantities:
        if q.name in base_names:
            problems.append(f"quantity {q.name!r} has the name of a state, input or parameter; rename it")
    known = set(base)
    for q in model.quantities:
        extra = q.expr.free_symbols - known
        if extra:
            problems.append(
                f"quantity {q.name!r} uses undeclared or later-defined symbols {sorted(s.name for s in extra)}"
            )
        known.add(q.symbol)
    mech = model.mechanics
    for label, free in (
        ("mass matrix", mech.free_symbols("mass_matrix")),
        ("forcing", mech.free_symbols("forcing")),
        ("state equations", set().union(*(sp.sympify(s.rhs).free_symbols for s in model.states))),
    ):
        extra = free - known
        if extra:
            problems.append(f"{label} uses undeclared symbols {sorted(s.name for s in extra)}")
    extra = set().union(*(sp.sympify(e).free_symbols for e in model.outputs.values())) - known - set(sym.qdd)
    if extra:
        problems.append(f"outputs use undeclared symbols {sorted(s.name for s in extra)}")
    if mech.has_derivatives():
        problems.append("forcing still contains time derivatives; a load was not moved to plain symbols")
    if problems:
        raise DerivationError(f"model {model.name or model.spec.name} is not valid:\n  - " + "\n  - ".join(problems))
