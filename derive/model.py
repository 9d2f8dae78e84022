"""The vehicle model: which force elements it has, and its symbolic equations.

To change the model, edit `elements()` below (the list of force elements) or the
element's own module in derive/elements/, then run ``vehicle-eom derive``. A model
variant is a `ModelSpec` (derive/variants.py); `VARIANTS` lists the ones exported.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from . import elements as el
from .errors import DerivationError
from .kinematics import WHEELS, build_kinematics
from .lagrange import generalized_forces, mass_matrix, velocity_terms
from .parameters import PARAMETERS
from .symbols import COORDINATES, INPUTS, Quantity, SymbolTable, accel_name, speed_name
from .variants import APPROACHES, MF61_TYRE, VARIANTS, ModelSpec

__all__ = ["APPROACHES", "VARIANTS", "ModelSpec", "SymbolicModel", "build_model", "elements"]


def elements(spec: ModelSpec) -> list:
    """The force elements of the model, in the order their quantities are defined."""
    return [
        el.Gravity(),
        el.AeroDrag(),
        el.Suspension(),
        el.MagicFormulaTyres(spec.relaxation)
        if spec.tyre == MF61_TYRE
        else el.Tyres(spec.tyre, rolling_constraints=spec.dof == "variable"),
        el.WheelTorques(rolling_resistance=spec.tyre != MF61_TYRE),
        el.Brakes(),
        el.SteeringSystem(),
        el.Driveline(spec.driven_axle),
        el.Engine(APPROACHES[spec.approach]),
    ]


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

    @property
    def state_names(self) -> list[str]:
        return list(COORDINATES) + [speed_name(c) for c in COORDINATES] + [s.symbol.name for s in self.states]

    @property
    def algebraic_names(self) -> list[str]:
        return [accel_name(c) for c in COORDINATES] + [c.multiplier.name for c in self.constraints]

    @property
    def input_names(self) -> list[str]:
        return [n for n, _, _ in INPUTS] + [c.mode.name for c in self.constraints]

    def used_parameters(self) -> set[str]:
        exprs = [
            *self.mass_matrix,
            *self.forcing,
            *(q.expr for q in self.quantities),
            *(s.rhs for s in self.states),
            *self.outputs.values(),
            *([self.tau_c] if self.constraints else []),
        ]
        names = set()
        for e in exprs:
            names |= {s.name for s in sp.sympify(e).free_symbols}
        return {p.name for p in PARAMETERS} & names


def build_model(spec: ModelSpec, progress=None, cache: dict | None = None) -> SymbolicModel:
    """Derive the equations of motion of one variant.

    Parameters
    ----------
    spec : ModelSpec
    progress : callable, optional
        Called as ``progress(stage_name)`` when a stage starts.
    cache : dict, optional
        Caller-owned cache of the mechanics (M, Q, c). Variants that differ only in
        the laws behind the named quantities (tyre law, engine approach) have the same
        loads and share it.
    """
    say = progress or (lambda stage: None)
    say("kinematics")
    sym = SymbolTable()
    kin = build_kinematics(sym, spec.steering)
    ctx = el.ModelContext(kin)
    say("force elements")
    loads = []
    for element in elements(spec):
        loads += element.to_loads(ctx)
    say("Lagrange's equations")
    key = (spec.steering, str(loads))
    if cache is not None and key in cache:
        M, Q, c = cache[key]
    else:
        M = mass_matrix(kin)
        Q = generalized_forces(kin, loads)
        c = velocity_terms(M, sym.q, sym.qd)
        if cache is not None:
            cache[key] = (M, Q, c)
    f = Q - c
    quantities = [Quantity(q.symbol, sym.to_plain(q.expr), q.unit, q.description) for q in ctx.quantities]
    states = [el.ExtraState(s.symbol, sym.to_plain(s.rhs), s.unit, s.description) for s in ctx.states]
    say("outputs")
    outputs, units = _outputs(kin, ctx)
    qd = sp.Matrix(sym.qd)
    energy = {
        "E_kin": (qd.T * M * qd)[0] / 2,
        "V_grav": sym.to_plain(ctx.potentials.get("gravity", sp.Integer(0))),
        "V_el": sym.to_plain(sum((v for k, v in ctx.potentials.items() if k != "gravity"), sp.Integer(0))),
        "P_loads": (qd.T * Q)[0],
    }
    model = SymbolicModel(spec, sym, M, f, Q, quantities, states, outputs, units, energy, loads, kin)
    model.constraints, model.tau_c = list(ctx.constraints), sym.p["tau_c"]
    validate(model)
    return model


def _outputs(kin, ctx) -> tuple[dict[str, sp.Expr], dict[str, str]]:
    """Expressions of the output vocabulary (the README's model section) (columns of every CSV)."""
    sym = kin.sym
    N, B = kin.N, kin.B
    P = sym.to_plain
    qn = dict(zip(COORDINATES, sym.q))
    qdn = dict(zip(COORDINATES, sym.qd))
    qddn = dict(zip(COORDINATES, sym.qdd))
    v_G = kin.G.vel(N)
    a_G = qddn["x_c"] * N.x + qddn["y_c"] * N.y + qddn["z_c"] * N.z
    Qs = {q.name: q.symbol for q in ctx.quantities}
    vx_b = P(v_G.dot(B.x))
    vy_b = P(v_G.dot(B.y))
    out: dict[str, tuple[sp.Expr, str]] = {
        "t": (sym.t, "s"),
        "x_c": (qn["x_c"], "m"),
        "y_c": (qn["y_c"], "m"),
        "z_c": (qn["z_c"], "m"),
        "psi": (qn["psi"], "rad"),
        "theta": (qn["theta"], "rad"),
        "phi": (qn["phi"], "rad"),
        "v": (Qs["v"], "m/s"),
        "vx_b": (vx_b, "m/s"),
        "vy_b": (vy_b, "m/s"),
        "ax_b": (P(a_G.dot(B.x)), "m/s^2"),
        "ay_b": (P(a_G.dot(B.y)), "m/s^2"),
        "yaw_rate": (P(B.ang_vel_in(N).dot(B.z)), "rad/s"),
        "beta": (sp.atan2(vy_b, vx_b), "rad"),
        "delta": (qn["delta"], "rad"),
    }
    for i in WHEELS:
        out[f"omega_w{i}"] = (qdn[f"gamma{i}"], "rad/s")
    for name in ("N", "Fx", "Fy", "kappa", "alpha"):
        for i in WHEELS:
            unit = {"N": "N", "Fx": "N", "Fy": "N", "kappa": "-", "alpha": "rad"}[name]
            out[f"{name}{i}"] = (Qs[f"{name}{i}"], unit)
    out.update(
        {
            "omega_d": (Qs["omega_d"], "rad/s"),
            "n_d": (Qs["n_d"], "rpm"),
            "M_e": (Qs["M_e"], "N*m"),
            "M_c": (Qs["M_c"], "N*m"),
            "q_c": (Qs["q_c"], "kg"),
            "h": (Qs["h_rack"], "m"),
            "phi_p": (sym.u["phi_p"], "rad"),
            "delta_sw": (sym.u["delta_sw"], "rad"),
            "gear": (sym.u["gear"], "-"),
            "clutch": (sym.u["clutch"], "-"),
            "omega_cl": (Qs["omega_cl"], "rad/s"),
            "P_cl": (Qs["P_cl"], "W"),
        }
    )
    if "incl1" in Qs:  # Magic Formula tyres: inclination and the tyre's moments
        for name, unit in (("incl", "rad"), ("Mx", "N*m"), ("My", "N*m"), ("Mz_tyre", "N*m")):
            for i in WHEELS:
                out[f"{name}{i}"] = (Qs[f"{name}{i}"], unit)
    for st in ctx.states:  # each wheel's brake torque behind its actuator
        if st.symbol.name.startswith("M_brake"):
            out[st.symbol.name] = (st.symbol, "N*m")
    if ctx.constraints:  # variable-DOF variants: modes, number of DOF, sliding velocities
        for c in ctx.constraints:
            out[c.mode.name] = (c.mode, "-")
        out["n_dof"] = (len(COORDINATES) - sum(c.mode for c in ctx.constraints), "-")
        for i in WHEELS:
            out[f"vs{i}"] = (Qs[f"vs{i}"], "m/s")
    return {k: v[0] for k, v in out.items()}, {k: v[1] for k, v in out.items()}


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
    for label, exprs in (
        ("mass matrix", list(model.mass_matrix)),
        ("forcing", list(model.forcing)),
        ("state equations", [s.rhs for s in model.states]),
    ):
        extra = set().union(*(sp.sympify(e).free_symbols for e in exprs)) - known
        if extra:
            problems.append(f"{label} uses undeclared symbols {sorted(s.name for s in extra)}")
    extra = set().union(*(sp.sympify(e).free_symbols for e in model.outputs.values())) - known - set(sym.qdd)
    if extra:
        problems.append(f"outputs use undeclared symbols {sorted(s.name for s in extra)}")
    if any(isinstance(a, sp.Derivative) for e in model.forcing for a in sp.preorder_traversal(e)):
        problems.append("forcing still contains time derivatives; a load was not moved to plain symbols")
    if problems:
        raise DerivationError(f"model {model.spec.name} is not valid:\n  - " + "\n  - ".join(problems))
