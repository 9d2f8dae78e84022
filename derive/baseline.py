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
from .parameters import PARAMETERS
from .symbols import INPUTS


def lambdified_rhs(spec: ModelSpec):
    """Return (rhs(t, x, u, p) -> dx/dt, n_states) built with sympy.lambdify."""
    model = build_model(spec)
    sym = model.sym
    subs = {}
    for q in model.quantities:  # inline the named quantities, as a plain SymPy user would
        subs[q.symbol] = q.expr.xreplace(subs)
    M = model.mass_matrix.xreplace(subs)
    f = model.forcing.xreplace(subs)
    rhs_extra = [s.rhs.xreplace(subs) for s in model.states]
    args = [
        sym.t,
        *sym.q,
        *sym.qd,
        *(s.symbol for s in model.states),
        *(sym.u[n] for n, _, _ in INPUTS),
        *(sym.p[p.name] for p in PARAMETERS),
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
