"""Text, operation counts and free symbols of shared SymPy trees equal SymPy's own."""

from __future__ import annotations

import numpy as np
import sympy as sp

from vehicle_eom.derive.shared_trees import SharedPrinter, count_ops, distinct_nodes, free_symbols


def _expressions(seed: int = 3) -> list:
    """Random trees over the node kinds of the model: sums, products, powers, functions, Max, Piecewise."""
    rng = np.random.default_rng(seed)
    x, y, z = sp.symbols("x y z", real=True)
    atoms = [x, y, z, sp.Integer(2), sp.Rational(-1, 3), sp.Float(0.5), sp.Integer(-1), sp.Float(1.0), sp.S.One]
    shared = sp.sin(x) * sp.cos(y)  # one object in many places, as in the velocity terms
    exprs = []
    for _ in range(60):
        e = atoms[rng.integers(len(atoms))]
        for _ in range(int(rng.integers(2, 9))):
            other = shared if rng.random() < 0.3 else atoms[rng.integers(len(atoms))]
            op = int(rng.integers(8))
            e = [e + other, e - other, e * other, e / (other + 3), -e * other, sp.sin(e), sp.Max(e, other),
                 sp.exp(e) + sp.sqrt(other**2 + 1)][op]  # fmt: skip
        exprs.append(e)
    exprs.append(sp.Piecewise((x, x > 0), (-y, True)) * shared - 2 * shared**2)
    exprs.append(sp.Float(1.0) * x + sp.Integer(1) * y)  # 1.0 and 1 are equal in SymPy, not as text
    return exprs


def test_shared_text_and_counts_equal_sympys():
    exprs = _expressions()
    texts: dict = {}
    counts: dict = {}
    for e in exprs:
        assert SharedPrinter(texts).doprint(e) == sp.sstr(e, order="none"), e
        assert count_ops(e, counts) == sp.count_ops(e), e
    # the memos hold each object once, however often the trees repeat it
    assert len(texts) < sum(1 for e in exprs for _ in sp.preorder_traversal(e))


def test_free_symbols_and_distinct_nodes():
    exprs = _expressions(5)
    assert free_symbols(exprs) == set().union(*(e.free_symbols for e in exprs))
    x, y, z = sp.symbols("x y z")
    shared = sp.sin(x) + 1
    nodes = list(distinct_nodes([shared * y, shared * z]))
    assert sum(a is shared for a in nodes) == 1
    f = sp.Function("f")(x)
    assert free_symbols([sp.Derivative(f, x) + x]) == {x}  # bound symbols: SymPy's rule
