"""`BufferedCall`: a CasADi Function evaluated into preallocated NumPy arrays (how the core calls its Functions)."""

from __future__ import annotations

import casadi as ca
import numpy as np


class BufferedCall:
    """Evaluate a Function into preallocated NumPy arrays (CasADi's FunctionBuffer).

    Converting DM results to NumPy costs about 50 ns per element, a large share of a
    10 s run; a buffer reads and writes NumPy memory directly. Only dense inputs and
    outputs are supported (`ok` is False otherwise, and calls go through DM). Inputs not
    named stay zero. One buffer serves one thread.
    """

    def __init__(self, fn: ca.Function, inputs: list[str], outputs: list[str]):
        self.fn = fn
        self.inputs = list(inputs)
        self.ok = all(fn.sparsity_in(fn.index_in(n)).is_dense() for n in inputs) and all(
            fn.sparsity_out(fn.index_out(n)).is_dense() for n in outputs
        )
        self._in, self._out = {}, {}
        if not self.ok:
            return
        self.buf, self._trigger = fn.buffer()
        for name in inputs:
            i = fn.index_in(name)
            a = np.zeros((fn.size2_in(i), fn.size1_in(i)))  # C order (c, r) = column-major (r, c)
            self.buf.set_arg(i, memoryview(a))
            self._in[name] = a
        for name in outputs:
            j = fn.index_out(name)
            a = np.zeros((fn.size2_out(j), fn.size1_out(j)))
            self.buf.set_res(j, memoryview(a))
            self._out[name] = a

    @classmethod
    def dense(cls, fn: ca.Function) -> BufferedCall:
        """A buffered call of ``fn`` with every input and output made dense (MX wrapper)."""
        ins = [ca.MX.sym(fn.name_in(i), fn.size_in(i)) for i in range(fn.n_in())]
        outs = [ca.densify(o) for o in fn.call(ins)]
        names_out = [fn.name_out(j) for j in range(fn.n_out())]
        wrapped = ca.Function(fn.name() + "_dense", ins, outs, [fn.name_in(i) for i in range(fn.n_in())], names_out)
        return cls(wrapped, wrapped.name_in(), names_out)

    def __call__(self, **args) -> dict[str, np.ndarray]:
        if not self.ok:
            res = self.fn(**args)
            return {k: np.array(v) for k, v in res.items()}
        for name, value in args.items():
            a = self._in[name]
            a[...] = np.asarray(value, dtype=float).reshape(a.shape[::-1]).T
        self._trigger()
        return {k: a.T.copy() for k, a in self._out.items()}
