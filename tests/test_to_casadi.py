"""The SymPy-to-CasADi translator against SymPy's own numeric evaluation."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle_eom.derive.to_casadi import SympyToCasadi

X, Y, Z = sp.symbols("x y z", real=True)
SYMS = (X, Y, Z)

# functions that are defined on all reals (arguments of the others are made safe below)
_TOTAL = [sp.sin, sp.cos, sp.atan, sp.tanh, sp.exp, sp.Abs, sp.sinh, sp.asinh, sp.sign]
_SAFE = [
    lambda e: sp.sqrt(e**2 + 1),
    lambda e: sp.log(e**2 + 1),
    lambda e: sp.asin(sp.tanh(e)),
    lambda e: sp.acos(sp.tanh(e) / 2),
    lambda e: sp.tan(sp.atan(e) / 2),
    lambda e: sp.cosh(sp.tanh(e)),
    lambda e: sp.atanh(sp.tanh(e) / 2),
    lambda e: sp.acosh(e**2 + 2),
    lambda e: 1 / (e**2 + 1),
    lambda e: (e**2 + 1) ** sp.Rational(-1, 2),
    lambda e: (e**2 + 1) ** sp.Rational(3, 2),
]


def _expr_strategy():
    leaves = st.one_of(
        st.sampled_from(SYMS),
        st.integers(-3, 3).map(sp.Integer),
        st.fractions(-3, 3, max_denominator=4).map(lambda f: sp.Rational(f.numerator, f.denominator)),
        st.floats(-2, 2, allow_nan=False).map(sp.Float),
    )

    def extend(children):
        unary = st.tuples(st.sampled_from(_TOTAL + _SAFE), children).map(lambda t: t[0](t[1]))
        binary = st.tuples(
            st.sampled_from(["add", "mul", "pow2", "atan2", "min", "max", "pw"]), children, children
        ).map(_combine)
        return st.one_of(unary, binary)

    return st.recursive(leaves, extend, max_leaves=8)


def _combine(t):
    op, a, b = t
    if op == "add":
        return a + b
    if op == "mul":
        return a * b
    if op == "pow2":
        return a**2 - b**3
    if op == "atan2":
        return sp.atan2(a, b**2 + 1)
    if op == "min":
        return sp.Min(a, b)
    if op == "max":
        return sp.Max(a, b, X)
    return sp.Piecewise((a, b < 0), (b, sp.And(a > 0, b < 1)), (a - b, True))


def _casadi_eval(expr, values):
    xs = ca.SX.sym("v", 3)
    tr = SympyToCasadi({s: xs[k] for k, s in enumerate(SYMS)})
    f = ca.Function("f", [xs], [tr(expr)])
    return float(f(values))


# values are 0 or at least 1e-3 in magnitude: tiny magnitudes underflow in float64 (x**2
# of 2e-308 is 0 there, but not in SymPy's 20-digit evaluation), a property of doubles,
# not of the translation
VALUES = st.one_of(st.just(0.0), st.floats(1e-3, 2.5), st.floats(-2.5, -1e-3))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(_expr_strategy(), st.lists(VALUES, min_size=3, max_size=3))
def test_translation_matches_sympy(expr, values):
    expected = complex(sp.sympify(expr).evalf(20, subs=dict(zip(SYMS, values))))
    if not math.isfinite(expected.real) or abs(expected.imag) > 1e-12 or abs(expected.real) > 1e12:
        return  # outside the real domain of the expression: nothing to compare
    got = _casadi_eval(expr, values)
    assert got == pytest.approx(expected.real, rel=1e-9, abs=1e-9)


def test_shared_subexpressions_translated_once():
    e = sp.sin(X * Y + Z)
    big = sum(e**k for k in range(1, 30))
    memo = {}
    xs = ca.SX.sym("v", 3)
    tr = SympyToCasadi({s: xs[k] for k, s in enumerate(SYMS)}, memo)
    out = tr(big)
    f = ca.Function("f", [xs], [out])
    # one sin in the whole graph: the memo shared it
    assert sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) == ca.OP_SIN) == 1
    assert e in memo


def test_unsupported_node_is_named():
    tr = SympyToCasadi({X: ca.SX.sym("x")})
    with pytest.raises(TypeError, match="gamma"):
        tr(sp.gamma(X))


def test_undeclared_symbol_is_named():
    tr = SympyToCasadi({X: ca.SX.sym("x")})
    with pytest.raises(TypeError, match="'w_q'"):
        tr(X + sp.Symbol("w_q"))


@pytest.mark.slow
def test_deep_tree_does_not_recurse():
    import sys

    e = X
    for k in range(300):
        e = sp.sin(e) if k % 2 else e + 1
    hash(e)  # SymPy caches hashes while it builds; the walker itself must not recurse
    xs = ca.SX.sym("v", 3)
    tr = SympyToCasadi({s: xs[k] for k, s in enumerate(SYMS)})
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(120)
    try:
        out = tr(e)
    finally:
        sys.setrecursionlimit(limit)
    val = ca.Function("f", [xs], [out])([0.1, 0, 0])
    assert np.isfinite(float(val))


def test_compact_max_is_exact_outside_its_band_and_smooth_at_its_edges():
    from vehicle_eom.derive.elements.base import compact_max

    eps = 0.03
    xs = ca.SX.sym("v", 3)
    out = SympyToCasadi({s: xs[k] for k, s in enumerate(SYMS)})(compact_max(X, Y, eps))
    f = ca.Function("f", [xs], [out])
    d1 = ca.Function("d1", [xs], [ca.gradient(out, xs)[1]])
    d2 = ca.Function("d2", [xs], [ca.hessian(out, xs)[0][1, 1]])
    x = 0.0137
    for y in (-1.0, x - 0.5 * eps, x, x + 0.01 * eps):  # at or below the band: exactly x
        assert float(f([x, y, 0])) == x
    for y in (x + 0.99 * eps, x + eps, x + 2.0):  # above it: exactly y
        assert float(f([x, y, 0])) == y
    inside = np.linspace(x, x + eps, 301)
    values = np.array([float(f([x, y, 0])) for y in inside])
    assert np.all(values >= x) and np.all(values <= np.maximum(x, inside) + 1e-15)
    assert np.all(np.diff(values) >= 0)  # monotone in y
    # first and second derivatives finite everywhere, and continuous at the band's edges
    for y in np.concatenate([inside, [x - 1e-9, x + eps + 1e-9]]):
        assert math.isfinite(float(d1([x, y, 0]))) and math.isfinite(float(d2([x, y, 0])))
    assert float(d1([x, x + 0.011 * eps, 0])) == pytest.approx(0.0, abs=1e-12)
    assert float(d1([x, x + 0.989 * eps, 0])) == pytest.approx(1.0, abs=1e-12)
