"""Turn a `SymbolicModel` into named CasADi Functions (the content of generated/).

Functions of one variant, all on the packed vectors t, x, z, u, p whose element names
are in the manifest:

- ``dae``: (t, x, z, u, p) -> (ode, alg), the semi-explicit DAE handed to IDAS:
  ode = [q', z, d(extra states)/dt], alg = M(q) z - f(t, q, q', u, p); z = q''.
  (M and f are recovered from alg as d(alg)/dz and -alg at z = 0.)
- ``jac_dae``: the Jacobians of ode and alg with respect to x, z and p.
- ``outputs``: (t, x, z, u, p) -> y, every column of the output vocabulary (README).
- ``energy``: (t, x, z, u, p) -> (E_kin, V_grav, V_el, P_loads), for energy checks:
  d(E_kin)/dt = P_loads, the power of every load (gravity included), and
  d(E_kin + V_grav + V_el)/dt = 0 when every element is conservative.

Variable-DOF variants (rolling constraints) extend this: z = [q''; lambda] with one
multiplier per wheel, u gains the mode inputs mode1..mode4, and alg gains one row per
wheel,

    m_i (d(vs_i)/dt + vs_i / tau_c) + (1 - m_i) lambda_i / LAMBDA_REF = 0,

the rolling constraint vs_i = 0 at acceleration level with drift stabilisation when the
wheel rolls (m_i = 1), lambda_i = 0 when it slips (m_i = 0). d(alg)/dz is then
[[M, -m J^T], [m J, (1 - m) / LAMBDA_REF]] with J = d(vs)/dq', non-singular for every
combination of modes (J has full row rank: row i holds wheel i's own spin), so IDAS
sees an index-1 DAE whatever the modes. One more function:

- ``contact``: (t, x, z, u, p) -> (vs, F, F_max, J): sliding velocities, resultant tyre
  force sqrt(Fx^2 + Fy^2) and friction limit mu mu_i N per wheel (mu_i the road's friction
  factor mu_fl ... under it; the event guards), and J.
"""

from __future__ import annotations

import casadi as ca
import sympy as sp

from .corners import CORNERS
from .model import SymbolicModel
from .shared_trees import SharedPrinter
from .to_casadi import SympyToCasadi
from .variants import MF61_TYRE

#: Force scale of the multipliers in the rows of slipping wheels (N).
LAMBDA_REF = 1000.0


def casadi_functions(model: SymbolicModel, parameters: list[str] | None = None) -> dict[str, ca.Function]:
    """Build the named CasADi Functions of one variant.

    ``parameters``: the names of the packed parameter vector p, the model set's table (a
    superset of the variant's own; default the variant's own table).
    """
    names = list(parameters) if parameters is not None else [par.name for par in model.parameters]
    missing = [par.name for par in model.parameters if par.name not in names]
    if missing:
        raise ValueError(f"the parameter vector lacks {missing} of variant {model.name}")
    sym = model.sym
    nq = len(sym.q)
    nc = len(model.constraints)
    nx = 2 * nq + len(model.states)
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", nx)
    z = ca.SX.sym("z", nq + nc)
    u = ca.SX.sym("u", len(model.input_names))
    p = ca.SX.sym("p", len(names))
    binding = {sym.t: t}
    for k, s in enumerate(sym.q):
        binding[s] = x[k]
    for k, s in enumerate(sym.qd):
        binding[s] = x[nq + k]
    for k, s in enumerate(model.states):
        binding[s.symbol] = x[2 * nq + k]
    for k, s in enumerate(sym.qdd):
        binding[s] = z[k]
    for k, name in enumerate(model.input_names):
        binding[sym.u[name]] = u[k]
    for k, c in enumerate(model.constraints):
        binding[c.multiplier] = z[nq + k]
    for k, name in enumerate(names):
        if name in sym.p:
            binding[sym.p[name]] = p[k]
    tr = SympyToCasadi(binding)
    for q in model.quantities:
        tr.bind(q.symbol, tr(q.expr))

    M = tr(model.mass_matrix)
    f = tr(model.forcing)
    rhs = [tr(s.rhs) for s in model.states]
    qdd = z[:nq]
    ode = ca.vertcat(x[nq : 2 * nq], qdd, *rhs)
    alg = ca.mtimes(M, qdd) - f
    if nc:
        q, qd = x[:nq], x[nq : 2 * nq]
        tau = tr(model.tau_c)
        vs = ca.vertcat(*[tr(c.speed) for c in model.constraints])
        J = ca.jacobian(vs, qd)
        rows = []
        for k, c in enumerate(model.constraints):
            m_k = tr(c.mode)
            vs_dot = ca.jtimes(vs[k], q, qd) + ca.mtimes(J[k, :], qdd)
            rows.append(m_k * (vs_dot + vs[k] / tau) + (1 - m_k) * z[nq + k] / LAMBDA_REF)
        alg = ca.vertcat(alg, *rows)
    ode, alg = ca.cse([ode, alg])
    y = ca.cse(ca.vertcat(*[tr(e) for e in model.outputs.values()]))
    energy = [tr(model.energy[k]) for k in ("E_kin", "V_grav", "V_el", "P_loads")]

    io = ["t", "x", "z", "u", "p"]
    dae = ca.Function("dae", [t, x, z, u, p], [ode, alg], io, ["ode", "alg"])
    jac = ca.Function(
        "jac_dae",
        [t, x, z, u, p],
        _jacobians(ode, alg, x, z, p, joint=model.spec.tyre == MF61_TYRE),
        io,
        ["dode_dx", "dode_dz", "dode_dp", "dalg_dx", "dalg_dz", "dalg_dp"],
    )
    outputs = ca.Function("outputs", [t, x, z, u, p], [y], io, ["y"])
    energy_f = ca.Function("energy", [t, x, z, u, p], energy, io, ["E_kin", "V_grav", "V_el", "P_loads"])
    fns = {"dae": dae, "jac_dae": jac, "outputs": outputs, "energy": energy_f}
    if nc:
        wheels = [c.index for c in CORNERS]
        F = ca.vertcat(*[ca.sqrt(tr(sym_q(model, f"Fx{i}")) ** 2 + tr(sym_q(model, f"Fy{i}")) ** 2) for i in wheels])
        mu = p[names.index("mu")]
        # each wheel's friction limit: mu times the road's friction factor under it (mu_fl ...)
        factor = [u[model.input_names.index(f"mu_{c.suffix}")] for c in CORNERS]
        F_max = ca.vertcat(*[mu * factor[k] * tr(sym_q(model, f"N{i}")) for k, i in enumerate(wheels)])
        outs = ca.cse([vs, F, F_max, J])
        fns["contact"] = ca.Function("contact", [t, x, z, u, p], outs, io, ["vs", "F", "F_max", "J"])
    return fns


def _jacobians(ode, alg, x, z, p, joint: bool) -> list:
    """d(ode)/d(x, z, p) and d(alg)/d(x, z, p), the six blocks of ``jac_dae``.

    ``joint``: one Jacobian of [ode; alg] with respect to [x; z; p], cut into the blocks,
    so the reverse sweeps through the tyre expressions are shared by all three: for the
    Magic Formula 6.1 variants it is 3.0 MB instead of 5.1 MB serialised. The other
    variants build the blocks one by one, which keeps their artefacts bit for bit what
    the paper's calibration was run on.
    """
    if not joint:
        return [ca.jacobian(f, w) for f in (ode, alg) for w in (x, z, p)]
    J = ca.jacobian(ca.vertcat(ode, alg), ca.vertcat(x, z, p))
    rows = (range(ode.numel()), range(ode.numel(), ode.numel() + alg.numel()))
    nx, nz = x.numel(), z.numel()
    cols = (range(nx), range(nx, nx + nz), range(nx + nz, nx + nz + p.numel()))
    return [J[list(r), list(c)] for r in rows for c in cols]


def sym_q(model: SymbolicModel, name: str) -> sp.Symbol:
    """Symbol of the named quantity ``name``."""
    return next(q.symbol for q in model.quantities if q.name == name)


def _text(expr, memo: dict | None = None) -> str:
    """An expression as text, its terms in the order SymPy holds them (sorting costs 3x the time).

    ``memo``: the texts of the objects printed before (`SharedPrinter`), shared by a set's variants.
    """
    return SharedPrinter(memo).doprint(expr)


def _mechanics_markdown(model: SymbolicModel, memo: dict | None = None) -> list[str]:
    """The lines of M, Q and c in equations.md (alike for the variants that share the mechanics)."""
    names = [s.name for s in model.sym.q]
    memo = {} if memo is None else memo
    lines = []
    for i in range(len(names)):
        for j in range(i, len(names)):
            e = model.mass_matrix[i, j]
            if e != 0:
                lines.append(f"M[{names[i]}, {names[j]}] = {_text(e, memo)}")
    lines += ["```", "", "## Generalised forces Q", "", "```"]
    for n, e in zip(names, model.generalized_forces):
        lines.append(f"Q[{n}] = {_text(e, memo)}")
    c = model.generalized_forces - model.forcing
    lines += ["```", "", "## Velocity terms c", "", "```"]
    for n, e in zip(names, c):
        lines.append(f"c[{n}] = {_text(e, memo)}")
    return lines


def render_markdown(model: SymbolicModel, texts: dict | None = None) -> str:
    """A readable rendering of M(q), f and the named quantities, for review.

    ``texts``: a caller-owned memo of the texts of the objects printed before (`SharedPrinter`),
    for the subexpressions that the variants of a set and the rows of c share.
    """
    texts = {} if texts is None else texts
    lines = [
        f"# Equations of variant `{model.name or model.spec.name}`",
        "",
        "Generated by `vehicle-eom derive`; do not edit. M(q) q'' = f with f = Q - c "
        "(generalised forces minus velocity terms).",
        "",
        "## Mass matrix M(q) (non-zero entries of the upper triangle)",
        "",
        "```",
    ]
    lines += model.mechanics.memo("markdown", lambda: _mechanics_markdown(model, texts))
    lines += [
        "```",
        "",
        "## Named quantities (in order of definition)",
        "",
        "| name | unit | meaning | definition |",
        "|---|---|---|---|",
    ]
    for q in model.quantities:
        lines.append(f"| {q.name} | {q.unit} | {q.description} | `{_text(q.expr, texts)}` |")
    if model.constraints:
        lines += [
            "",
            "## Rolling constraints",
            "",
            f"Per wheel: m_i (d(vs_i)/dt + vs_i / tau_c) + (1 - m_i) lambda_i / {LAMBDA_REF:g} = 0, "
            "with Fx_i = m_i lambda_i + (1 - m_i) Fx_slip_i.",
            "",
        ]
        for c in model.constraints:
            lines.append(f"- {c.name}: {c.speed.name} = 0 while {c.mode.name} = 1; multiplier {c.multiplier.name} [N]")
    if model.states:
        lines += ["", "## Extra states", ""]
        for s in model.states:
            lines.append(f"- d({s.symbol.name})/dt = `{_text(s.rhs, texts)}` [{s.unit}]: {s.description}")
    return "\n".join(lines) + "\n"
