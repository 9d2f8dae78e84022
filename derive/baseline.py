"""The benchmark baseline: the same equations through sympy.lambdify to NumPy.

This is how the model would be run without this project: M(q) and f lambdified (with
SymPy's cse), M q'' = f solved with numpy.linalg.solve at every right-hand-side call,
and scipy.integrate.solve_ivp (BDF) on the first-order system. Only `vehicle-eom bench
simulate` uses it; it builds functions and integrates nothing itself.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .model import ModelSpec, build_model


def lambdified_rhs(spec: ModelSpec, parameter_names=None):
    """Return (rhs(t, x, u, p) -> dx/dt, n_states) built with sympy.lambdify.

    ``parameter_names``: the order of p (a model set's table; default the variant's own).
    """
    model = build_model(spec)
    sym = model.sym
    subs = {}
    for q in model.quantities:  # inline the named quantities, as a plain SymPy user would
        subs[q.symbol] = q.expr.xreplace(subs)
    M = model.mass_matrix.xreplace(subs)
    f = model.forcing.xreplace(subs)
    rhs_extra = [s.rhs.xreplace(subs) for s in model.states]
    names = list(parameter_names) if parameter_names is not None else [p.name for p in model.parameters]
    args = [
        sym.t,
        *sym.q,
        *sym.qd,
        *(s.symbol for s in model.states),
        *(sym.u[n] for n in model.input_names),
        *(sym.p[n] if n in sym.p else sp.Symbol(n) for n in names),
    ]
    fM = sp.lambdify(args, M, "numpy", cse=True)
    ff = sp.lambdify(args, f, "numpy", cse=True)
    fe = sp.lambdify(args, rhs_extra, "numpy", cse=True) if rhs_extra else None
    nq = len(sym.q)

    def rhs(t, x, u, p):
        a = (t, *x, *u, *p)
        qdd = np.linalg.solve(np.asarray(fM(*a), dtype=float), np.asarray(ff(*a), dtype=float).ravel())
        extra = np.asarray(fe(*a), dtype=float).ravel() if fe is not None else np.zeros(0)
        return np.concatenate([x[nq : 2 * nq], qdd, extra])

    return rhs, 2 * nq + len(model.states)
