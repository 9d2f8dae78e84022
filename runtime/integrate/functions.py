"""The functions the integrators and the output stage call, compiled or interpreted.

- `run_dae`: the DAE of a run, (t, x, z, p, u) -> (ode, alg), with the inputs evaluated
  from their piece coefficients in ``u`` (runtime/integrate/plan.py); `run_ode` the same
  run in ODE form (z = M^-1 f solved inside, for CVODES), `run_accelerations` that z;
- `ModelFunctions`: the DAE, the outputs, the mass-forcing split and the variable-DOF
  guards of one model, built on first use, compiled in compiled mode.
- `BoundedCache`: the small LRU cache every cache of the core uses.
"""

from __future__ import annotations

from collections import OrderedDict

import casadi as ca

from vehicle_eom.runtime.integrate.compiled import compile_function
from vehicle_eom.runtime.integrate.plan import COEFFICIENTS, u_names
from vehicle_eom.runtime.integrate.trim import trim_newton_function
from vehicle_eom.runtime.model import Model, symbolic, symbolic_inputs


class BoundedCache:
    """A least-recently-used cache of at most ``size`` entries."""

    def __init__(self, size: int):
        self.size = int(size)
        self._d: OrderedDict = OrderedDict()

    def get(self, key, build):
        """The entry of ``key``, built by ``build()`` if missing."""
        d = self._d
        if key in d:
            d.move_to_end(key)
            return d[key]
        value = d[key] = build()
        if len(d) > self.size:
            d.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._d)


def input_values(u, t, n_inputs: int):
    """The inputs' values at ``t`` from their piece coefficients ``u`` (`plan.u_names`).

    Input k is c0 + c1 s + A sin(w s + phase) at s = u[t_offset] + t.
    """
    s = u[0] + t
    n = len(COEFFICIENTS)
    values = [
        u[1 + n * k] + u[2 + n * k] * s + u[3 + n * k] * ca.sin(u[4 + n * k] * s + u[5 + n * k])
        for k in range(n_inputs)
    ]
    return s, ca.vertcat(*values)


def run_dae(model: Model) -> ca.Function:
    """Function (t, x, z, p, u) -> (ode, alg, quad, zero) of a run; ``u`` as `plan.u_names`.

    SX, or MX when the model's DAE is an MX Function (`symbolic`)."""
    S = symbolic(model.dae)
    t = S.sym("t")
    x = S.sym("x", model.nx)
    z = S.sym("z", model.nz)
    p = S.sym("p", len(model.parameter_names))
    u = S.sym("u", len(u_names(model.input_names)))
    s, values = input_values(u, t, len(model.input_names))
    mx = S is ca.MX
    # MX: the model's graph inlined, and derivatives in forward mode, so that no derivative seeds
    # or sums the whole parameter vector (a road's data, read but not differentiated)
    ode, alg = model.dae.call([s, x, z, values, p], mx, False)
    return ca.Function(
        "run_dae", [t, x, z, p, u], [ode, alg, S(0, 1), S(0, 1)], ["t", "x", "z", "p", "u"],
        ["ode", "alg", "quad", "zero"], {"ad_weight": 0, "ad_weight_sp": 0} if mx else {},
    )  # fmt: skip


def run_accelerations(model: Model) -> ca.Function:
    """MX Function (t, x, p, u) -> z of a run: the accelerations solving M(q) z = f.

    M is factorised numerically by CasADi's sparse QR at every call (as in the FMU); it is
    never inverted symbolically.
    """
    t, x = ca.MX.sym("t"), ca.MX.sym("x", model.nx)
    p, u = ca.MX.sym("p", len(model.parameter_names)), ca.MX.sym("u", len(u_names(model.input_names)))
    s, values = input_values(u, t, len(model.input_names))
    M, f = model.mass_forcing_function(s, x, values, p)
    return ca.Function("run_accelerations", [t, x, p, u], [ca.solve(M, f, "qr")], ["t", "x", "p", "u"], ["z"])


def run_ode(model: Model) -> ca.Function:
    """MX Function (t, x, z, p, u) -> (ode, alg, quad, zero) of a run in ODE form (z empty).

    x' = [dq/dt, M(q)^-1 f, ...]: the DAE's ode with z from `run_accelerations`, the form
    the FMU carries and CVODES integrates.
    """
    t, x = ca.MX.sym("t"), ca.MX.sym("x", model.nx)
    p, u = ca.MX.sym("p", len(model.parameter_names)), ca.MX.sym("u", len(u_names(model.input_names)))
    z = run_accelerations(model)(t, x, p, u)
    s, values = input_values(u, t, len(model.input_names))
    ode = model.dae(s, x, z, values, p)[0]
    empty = ca.MX(0, 1)
    return ca.Function(
        "run_ode", [t, x, ca.MX.sym("z", 0), p, u], [ode, empty, empty, empty], ["t", "x", "z", "p", "u"],
        ["ode", "alg", "quad", "zero"],
    )  # fmt: skip


def full_jacobian_wrapper(fn: ca.Function) -> ca.Function:
    """``fn`` called from an MX wrapper whose derivatives use fn's full Jacobian.

    The compiled mode's Jacobian is the compiled ``fn.jacobian()`` (runtime/integrate/compiled.py);
    the interpreted mode then evaluates the same SX Jacobian, so both give IDAS the same
    Newton matrix and their runs agree to round-off instead of to the Newton tolerance.
    """
    ins = symbolic_inputs(fn)
    inner = ca.Function(fn.name(), ins, fn.call(ins), fn.name_in(), fn.name_out(), {"jac_penalty": 0})
    ins = [ca.MX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    return ca.Function(fn.name(), ins, inner.call(ins), fn.name_in(), fn.name_out())


class ModelFunctions:
    """The Functions of one model in one mode (compiled or interpreted), built on first use.

    Parameters
    ----------
    model : Model
    compiled : bool
        Generate C code, compile it and load it with casadi.external (cached on disk).
    second_order : bool
        Compiled: the DAE's library also carries the forward derivative of its Jacobian
        (IDAS forward sensitivities with second-order terms).
    """

    def __init__(self, model: Model, compiled: bool = False, second_order: bool = False):
        self.model = model
        self.compiled = compiled
        self.second_order = second_order
        self.compile_message = ""
        self._built: dict = {}

    def _tag(self, what: str) -> str:
        name = "".join(c if c.isalnum() else "_" for c in self.model.variant)
        while "__" in name:  # CasADi's code generator refuses a double underscore ("+road(...)+driver(...)")
            name = name.replace("__", "_")
        return f"{what}_{name}"

    def _get(self, key, build):
        if key not in self._built:
            self._built[key] = build()
        return self._built[key]

    def dae(self, differentiable: bool = False) -> ca.Function:
        """The run DAE IDAS integrates.

        Compiled: the compiled function. Interpreted: the SX function behind an MX wrapper
        that gives IDAS the same Jacobian as the compiled mode (so both modes run
        identically); with ``differentiable`` the SX function itself, whose SX forward
        derivatives (IDAS sensitivities with second-order terms) are several times cheaper
        than going through the full Jacobian.
        """
        if self.compiled:
            return self._get("dae", self._compiled_dae)
        key = "dae_sx" if differentiable else "dae"
        return self._get(
            key, lambda: run_dae(self.model) if differentiable else full_jacobian_wrapper(run_dae(self.model))
        )

    def _compiled_dae(self) -> ca.Function:
        tag = self._tag("run_dae") + ("_soc" if self.second_order else "")
        fn, self.compile_message = compile_function(run_dae(self.model), tag, second_order=self.second_order)
        return fn

    def ode(self) -> ca.Function:
        """The run's ODE form (`run_ode`), compiled with its derivatives in compiled mode."""

        def build():
            fn = run_ode(self.model)
            if self.compiled:
                fn, self.compile_message = compile_function(fn, self._tag("run_ode"))
            return fn

        return self._get("ode", build)

    def accelerations(self) -> ca.Function:
        """(t, x, p, u) -> z, the accelerations of a state (`run_accelerations`)."""
        return self._helper("accelerations", lambda: run_accelerations(self.model))

    def _helper(self, key: str, fn_of_model) -> ca.Function:
        def build():
            fn = fn_of_model()
            if self.compiled:
                fn, _ = compile_function(fn, self._tag(key), derivatives=False)
            return fn

        return self._get(key, build)

    def trim_newton(self) -> ca.Function:
        """(w, prm) -> (res, jac) of the trim conditions (runtime/integrate/trim.py)."""
        return self._helper("trim_newton", lambda: trim_newton_function(self.model))

    def mass_forcing(self) -> ca.Function:
        """(t, x, u, p) -> (M, f) at one time point, recovered from the residual alg = M z - f."""
        return self._helper("mass_forcing", lambda: self.model.mass_forcing_function)

    def outputs(self, names: tuple[str, ...] | None = None) -> ca.Function:
        """(t, x, z, u, p) -> the outputs ``names`` (default every one of the vocabulary) at one time point."""
        if names is None:
            return self._helper("outputs", lambda: self.model.outputs)
        return self._helper(f"outputs_{_digest(names)}", lambda: selected_outputs(self.model, names))

    def contact(self) -> ca.Function:
        """(t, x, z, u, p) -> (vs, F, F_max, J) of a variable-DOF variant."""
        return self._helper("contact", lambda: self.model.contact)

    def guards(self) -> ca.Function:
        """(t, x, z, u, p) -> (vs, mu N - |F|): the variable-DOF guard ingredients, without J."""

        def build():
            m = self.model
            S = symbolic(m.contact)
            t, x, z = S.sym("t"), S.sym("x", m.nx), S.sym("z", m.nz)
            u, p = S.sym("u", len(m.input_names)), S.sym("p", len(m.parameter_names))
            vs, F, Fm, _ = m.contact(t, x, z, u, p)
            return ca.Function("guards", [t, x, z, u, p], [vs, Fm - F])

        return self._helper("guards", build)


def selected_outputs(model: Model, names) -> ca.Function:
    """Function (t, x, z, u, p) -> the named outputs: only their operations are kept (SX; MX for
    an MX model, `symbolic`, where the composed outputs are evaluated whole)."""
    sel = [model.output_names.index(n) for n in names]
    ins = symbolic_inputs(model.outputs)
    y = model.outputs(*ins)
    return ca.Function("outputs_" + _digest(names), ins, [y[sel]], model.outputs.name_in(), ["y"])


def depends_on_z(fn: ca.Function) -> bool:
    """Whether output 0 of an (t, x, z, u, p) Function depends on z."""
    return fn.sparsity_jac(2, 0).nnz() > 0


def _digest(names) -> str:
    import hashlib

    return hashlib.sha256(",".join(names).encode()).hexdigest()[:10]


def signals_function(model: Model, sel: list[int]) -> ca.Function:
    """(t, x, u, p) -> the outputs of indices ``sel``, with the consistent z = M^-1 f solved inside.

    One SX function of the model's own expressions: differentiable also when the DAE runs
    compiled, and only the selected outputs' operations are kept (v, y_c, yaw_rate need few,
    the accelerations the symbolic solve). An MX graph would evaluate every output and the
    solve, with their derivatives in every direction, at every time point.
    """
    S = symbolic(model.outputs)  # an MX model (a road's): its MX graph, `symbolic`
    t, x = S.sym("t"), S.sym("x", model.nx)
    u, p = S.sym("u", len(model.input_names)), S.sym("p", len(model.parameter_names))
    M, f = model.mass_forcing_function(t, x, u, p)
    y = model.outputs(t, x, ca.solve(M, f) if S is ca.SX else ca.solve(M, f, "qr"), u, p)
    return ca.Function("signals", [t, x, u, p], [y[sel]])
