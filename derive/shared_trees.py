"""Text and operation counts of SymPy trees whose subtrees are shared objects.

The velocity terms c of a -hop variant are trees of 290 000 nodes but only 3 400 distinct
objects (SymPy's constructors return the same object for the same arguments), so walking
each distinct object once instead of every node makes equations.md and the manifest's
operation counts 20 to 50 times cheaper. Both give exactly what SymPy's own functions
give (``sympy.sstr(expr, order="none")`` and ``sympy.count_ops(expr)``): a node's text
and count depend on the node alone. The memo is keyed by object identity (and holds the
object), never by equality: 1 and 1.0 are equal in SymPy but print differently.
"""

from __future__ import annotations

import sympy as sp
from sympy.functions.elementary.miscellaneous import LatticeOp
from sympy.printing.str import StrPrinter
from sympy.simplify.radsimp import fraction


class SharedPrinter(StrPrinter):
    """``sympy.sstr`` with a caller-owned memo of the text of each object printed before.

    Parameters
    ----------
    memo : dict
        id(expr) -> (expr, text), shared by the printers of one model set.
    """

    def __init__(self, memo: dict | None = None, order: str = "none"):
        super().__init__({"order": order})
        self.memo = {} if memo is None else memo

    def _print(self, expr, **kwargs):
        if kwargs or not isinstance(expr, sp.Basic) or not expr.args:
            return super()._print(expr, **kwargs)
        hit = self.memo.get(id(expr))
        if hit is not None and hit[0] is expr:
            return hit[1]
        text = super()._print(expr)
        self.memo[id(expr)] = (expr, text)
        return text


def count_ops(expr, memo: dict | None = None) -> int:
    """``sympy.count_ops(expr)`` (visual=False) of an expression, each distinct object counted once
    and reused by ``memo`` (id(expr) -> (expr, count)).

    The same rules as SymPy's, node by node: a negation, a division, each further term of
    a sum (an addition or a subtraction), each further factor of a product, and one per
    function, power or Min/Max.
    """
    memo = {} if memo is None else memo
    expr = sp.sympify(expr)
    if not isinstance(expr, sp.Expr) or expr.is_Relational:
        return int(sp.count_ops(expr))
    return _count(expr, memo)


def _count(a, memo: dict) -> int:
    hit = memo.get(id(a))
    if hit is not None and hit[0] is a:
        return hit[1]
    own, below = _local(a)
    total = own + sum(_count(b, memo) for b in below)
    memo[id(a)] = (a, total)
    return total


def _negative_coefficient(a) -> bool:
    """Whether ``a`` is a negative number or a product led by one (SymPy's rule for NEG and SUB)."""
    if a.is_Mul:
        a = a.args[0]
    return bool(a.is_Number and a.is_extended_negative)


def _local(a) -> tuple[int, list]:
    """(the operations ``sympy.count_ops`` counts at node ``a``, the nodes it goes on with)."""
    own = 0
    if a.is_Rational:
        if a is not sp.S.One:
            return int(a.p < 0) + int(a.q != 1), []
    elif a.is_Mul:
        if _negative_coefficient(a):
            own += 1
            a = a.as_two_terms()[1] if a.args[0] is sp.S.NegativeOne else -a
        n, d = fraction(a)
        if n.is_Integer:
            return own + 1 + int(bool(n < 0)), [d]
        if d is not sp.S.One:
            return own + 1, ([] if d.is_Integer else [d]) + [n]
    elif a.is_Add:
        terms = list(a.args)
        below = []
        negs = 0
        for ai in terms:
            if _negative_coefficient(ai):
                negs += 1
                below.append(-ai)
            else:
                below.append(ai)
        # each term after the first is an ADD or a SUB; all negative: one NEG more
        return len(terms) - 1 + int(negs == len(terms)), below
    if a.is_Pow and a.exp is sp.S.NegativeOne:
        return own + 1, [a.base]
    if a == sp.S.Exp1:
        return own + 1, []
    if a.is_Pow and a.base == sp.S.Exp1:
        return own + 1, [a.exp]
    if a.is_Mul or isinstance(a, LatticeOp):
        own += len(a.args) - 1
    elif a.args and (a.is_Pow or a.is_Function or isinstance(a, (sp.Derivative, sp.Integral, sp.Sum))):
        own += 1
    return own, ([] if a.is_Symbol else list(a.args))


def distinct_nodes(exprs):
    """Every distinct object of the trees ``exprs`` once (by identity), parents before children."""
    seen: set[int] = set()
    keep = []  # holds the objects, so that no id is reused while walking
    stack = [sp.sympify(e) for e in exprs]
    while stack:
        a = stack.pop()
        if id(a) in seen:
            continue
        seen.add(id(a))
        keep.append(a)
        yield a
        stack.extend(a.args)


def free_symbols(exprs) -> set:
    """The free symbols of ``exprs`` (``expr.free_symbols``), each distinct subtree walked once.

    Trees that bind symbols (derivatives, integrals, lambdas, substitutions) are left to SymPy.
    """
    nodes = list(distinct_nodes(exprs))
    if any(isinstance(a, (sp.Derivative, sp.Integral, sp.Lambda, sp.Subs)) for a in nodes):
        return set().union(*(sp.sympify(e).free_symbols for e in exprs))
    return {a for a in nodes if a.is_Symbol}
