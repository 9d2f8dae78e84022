"""Translate SymPy expression trees into CasADi SX.

The walker visits each distinct subtree once: a caller-owned memo maps SymPy
expressions to their SX, so repeated subexpressions become shared SX nodes (CasADi
keeps the graph, which is common-subexpression elimination for free). Dispatch is on
the node type; a node type without a rule raises a TypeError that names it.

The walk is iterative (explicit stack), so deep trees do not hit Python's recursion
limit, and it visits arguments in SymPy's canonical order, so the SX graph, and its
serialisation, is the same in every process whatever PYTHONHASHSEED is.
"""

from __future__ import annotations

import math

import casadi as ca
import sympy as sp

_UNARY = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.asin: ca.asin,
    sp.acos: ca.acos,
    sp.atan: ca.atan,
    sp.sinh: ca.sinh,
    sp.cosh: ca.cosh,
    sp.tanh: ca.tanh,
    sp.asinh: ca.asinh,
    sp.acosh: ca.acosh,
    sp.atanh: ca.atanh,
    sp.exp: ca.exp,
    sp.log: ca.log,
    sp.Abs: ca.fabs,
    sp.sign: ca.sign,
    sp.floor: ca.floor,
    sp.ceiling: ca.ceil,
    sp.erf: ca.erf,
}

_RELATIONAL = {
    sp.StrictLessThan: lambda a, b: a < b,
    sp.LessThan: lambda a, b: a <= b,
    sp.StrictGreaterThan: lambda a, b: a > b,
    sp.GreaterThan: lambda a, b: a >= b,
    sp.Equality: lambda a, b: a == b,
    sp.Unequality: lambda a, b: a != b,
}


def _pow(base, exponent, expr):
    e = expr.exp
    if e.is_Integer:
        n = int(e)
        if n == 2:
            return base * base
        if n == -1:
            return 1 / base
        if n == 1:
            return base
        if n == 0:
            return ca.SX(1)
        return ca.constpow(base, n)
    if e == sp.Rational(1, 2):
        return ca.sqrt(base)
    if e == sp.Rational(-1, 2):
        return 1 / ca.sqrt(base)
    if e.is_Number:
        return ca.constpow(base, float(e))
    return base**exponent


def _piecewise(args, expr):
    # args alternate value, condition; build nested if_else from the last branch back
    pairs = list(zip(args[0::2], args[1::2]))
    result = None
    for (value, cond), (_, sym_cond) in zip(reversed(pairs), reversed(expr.args)):
        if result is None:
            if sym_cond is not sp.true:
                raise TypeError(
                    f"Piecewise without a final True branch cannot be translated: {expr}; add (value, True)"
                )
            result = value
        else:
            result = ca.if_else(cond, value, result)
    return result


def _nary(fn):
    def apply(args, expr):
        out = args[0]
        for a in args[1:]:
            out = fn(out, a)
        return out

    return apply


_add = _nary(lambda a, b: a + b)
_mul = _nary(lambda a, b: a * b)


class SympyToCasadi:
    """Translator with a memo shared across calls.

    Parameters
    ----------
    symbols : dict
        Mapping from SymPy Symbol to CasADi SX (inputs and named quantities).
    memo : dict, optional
        Caller-owned memo of already translated subtrees.
    """

    def __init__(self, symbols: dict, memo: dict | None = None):
        self.memo = {} if memo is None else memo
        for s, x in symbols.items():
            self.memo[s] = x

    def bind(self, symbol: sp.Symbol, value) -> None:
        """Bind a symbol (e.g. a named quantity) to an SX value."""
        self.memo[symbol] = value

    def __call__(self, expr):
        if isinstance(expr, sp.MatrixBase):
            rows = [[self(e) for e in expr.row(i)] for i in range(expr.rows)]
            return ca.vertcat(*[ca.horzcat(*r) for r in rows]) if rows else ca.SX(0, 1)
        return self._walk(sp.sympify(expr))

    def _walk(self, root):
        memo = self.memo
        if root in memo:
            return memo[root]
        stack = [(root, False)]
        while stack:
            node, ready = stack.pop()
            if node in memo:
                continue
            if not ready:
                leaf = self._leaf(node)
                if leaf is not None:
                    memo[node] = leaf
                    continue
                stack.append((node, True))
                for a in reversed(node.args):
                    if a not in memo:
                        stack.append((a, False))
                continue
            memo[node] = self._apply(node, [memo[a] for a in node.args])
        return memo[root]

    def _leaf(self, node):
        if node.is_Symbol:
            raise TypeError(
                f"symbol {node.name!r} has no CasADi value; declare it as a state, input, parameter or quantity"
            )
        if node.is_Number:
            return ca.SX(float(node))
        if node is sp.pi:
            return ca.SX(math.pi)
        if node is sp.E:
            return ca.SX(math.e)
        if node is sp.true:
            return ca.SX(1)
        if node is sp.false:
            return ca.SX(0)
        return None

    def _apply(self, node, args):
        t = type(node)
        if t is sp.Add:
            return _add(args, node)
        if t is sp.Mul:
            return _mul(args, node)
        if t is sp.Pow:
            return _pow(args[0], args[1], node)
        fn = _UNARY.get(t)
        if fn is not None:
            return fn(args[0])
        if t is sp.atan2:
            return ca.atan2(args[0], args[1])
        if t is sp.Min:
            return _nary(ca.fmin)(args, node)
        if t is sp.Max:
            return _nary(ca.fmax)(args, node)
        if t is sp.Piecewise:
            flat = [x for pair in args for x in pair]  # ExprCondPair nodes became tuples
            return _piecewise(flat, node)
        if t is sp.functions.elementary.piecewise.ExprCondPair:
            return (args[0], args[1])
        if t in _RELATIONAL:
            return _RELATIONAL[t](args[0], args[1])
        if t is sp.And:
            return _nary(ca.logic_and)(args, node)
        if t is sp.Or:
            return _nary(ca.logic_or)(args, node)
        if t is sp.Not:
            return ca.logic_not(args[0])
        if t is sp.ITE:
            return ca.if_else(args[0], args[1], args[2])
        if t is sp.Xor:
            return _nary(lambda a, b: ca.logic_and(ca.logic_or(a, b), ca.logic_not(ca.logic_and(a, b))))(args, node)
        if t is sp.Implies:
            return ca.logic_or(ca.logic_not(args[0]), args[1])
        if t is sp.Heaviside:
            return ca.if_else(args[0] > 0, 1, ca.if_else(args[0] < 0, 0, 0.5))
        raise TypeError(
            f"SymPy node {t.__name__} ({node}) has no CasADi translation; add a rule in derive/to_casadi.py"
        )
