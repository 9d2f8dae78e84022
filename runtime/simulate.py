"""Integrate a loaded model with SUNDIALS IDAS through CasADi.

The run is cut into segments at every input breakpoint (piece boundaries of the
maneuvers) and at least every ``max_chunk`` seconds. Each segment is one IDAS call on
the output times inside it, restarting from the previous segment's last state with a
consistent initialisation of the algebraic accelerations. Because IDAS raises on failure
and returns nothing of that call, a failing segment is retried one output interval at a
time, so a failure returns everything up to the last output time reached.

The integrators are cached per relative time grid in a bounded cache held by the
`Simulator`; the segment's start time and the inputs' piece coefficients are parameters,
so one integrator serves every segment of the same length.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from .compiled import compile_function
from .errors import ParameterError, SimulationError
from .maneuvers import Constant, Maneuver
from .model import Model
from .solution import Solution
from .trim import state_from_unknowns, trim_solver, trim_state

N_COEF = 5  # c0, c1, A, w, phase of a maneuver piece
NOMINAL_SCALE = {"kg": 1e-5}  # nominal magnitude of states by unit (cyclic fuel delivery)


LINEAR_SOLVERS = ("csparse", "qr", "lapacklu")


@dataclass(frozen=True, kw_only=True)
class SolverOptions:
    """Settings of the IDAS integration (immutable, validated).

    Parameters
    ----------
    rtol, atol : float
        IDAS relative and absolute tolerances.
    max_chunk : float
        Longest IDAS call (s). A failing call is retried one output interval at a
        time, so this only bounds the work lost before the retry.
    compiled : bool
        Use C code generated from the DAE, compiled and loaded with casadi.external.
    max_num_steps : int
        IDAS step limit per call.
    initial_step : float
        First step after each (re)start (s); IDAS's own estimate is often far too
        small after a breakpoint.
    cache_size : int
        Number of integrators kept.
    second_order_correction : bool, optional
        Forward sensitivities: put the second-derivative terms into the Newton matrix of
        the augmented system (IDAS option). Default: on when interpreted; off when
        compiled. On when compiled builds a larger library that carries them.
    linear_solver : str
        CasADi linear solver plugin of IDAS's Newton iteration: "csparse" (sparse LU,
        default), "qr" (sparse QR) or "lapacklu" (dense LU). Forward sensitivities solve
        with it once per direction and Newton iteration; sparse LU was measured fastest.
    """

    rtol: float = 1e-6
    atol: float = 1e-6
    max_chunk: float = 10.0
    compiled: bool = False
    max_num_steps: int = 20000
    initial_step: float = 1e-4
    cache_size: int = 32
    second_order_correction: bool | None = None
    linear_solver: str = "csparse"

    def __post_init__(self):
        for name in ("rtol", "atol", "max_chunk", "initial_step"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"solver option {name} must be a positive number, got {v!r}")
        if self.max_num_steps < 1 or self.cache_size < 1:
            raise ParameterError("solver options max_num_steps and cache_size must be >= 1")
        if self.linear_solver not in LINEAR_SOLVERS:
            raise ParameterError(
                f"solver option linear_solver must be one of {', '.join(LINEAR_SOLVERS)}, got {self.linear_solver!r}"
            )


class BufferedCall:
    """Evaluate a Function into preallocated NumPy arrays (CasADi's FunctionBuffer).

    Converting DM results to NumPy costs about 50 ns per element, a large share of a
    10 s run; a buffer reads and writes NumPy memory directly. Only dense inputs and
    outputs are supported (`ok` is False otherwise, and callers use a plain call).
    Inputs not named stay zero.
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


def output_grid(t0: float, t_end: float, dt: float) -> np.ndarray:
    """Output times t0, t0 + dt, ..., t_end (the last one exact)."""
    if not dt > 0:
        raise ParameterError(f"output step must be > 0 s, got {dt!r}")
    if not t_end > t0:
        raise ParameterError(f"duration must be > 0 s (t_end {t_end} <= t0 {t0})")
    n = int(math.floor((t_end - t0) / dt + 1e-9))
    t = t0 + dt * np.arange(n + 1)
    if t_end - t[-1] > 1e-9 * max(1.0, dt):
        t = np.append(t, t_end)
    t[-1] = t_end
    return t


class Simulator:
    """Run a loaded model; holds the integrator cache and the helper functions.

    IDAS computes consistent algebraic variables at every (re)start (``calc_ic``).

    Parameters
    ----------
    model : Model
        A variant loaded with `load_model`.
    options : SolverOptions, optional
    """

    calc_ic = True

    def __init__(self, model: Model, options: SolverOptions | None = None):
        self.model = model
        self.options = options or SolverOptions()
        self._integrators: OrderedDict = OrderedDict()
        self._seg_dae: dict | None = None
        self._helpers = None
        self._trim = None
        self._mapped: OrderedDict = OrderedDict()
        self._buffers: OrderedDict = OrderedDict()
        self._sensitivity: OrderedDict = OrderedDict()
        self._mf_call = None
        self._twins: dict = {}
        self.compile_message = ""

    # ------------------------------------------------------------------ building
    def segment_dae(self, differentiable: bool = False) -> ca.Function:
        """DAE of one segment: (t=tau, x, z, p=[p; t_seg; piece coefficients]) -> (ode, alg).

        Compiled: the compiled function. Interpreted: the SX function behind an MX wrapper
        that gives IDAS the same Jacobian as the compiled mode (so both modes run
        identically); with ``differentiable`` the SX function itself, whose SX forward
        derivatives (IDAS sensitivities with second-order terms) are several times cheaper
        than going through the full Jacobian.
        """
        if self._seg_dae is None:
            m = self.model
            nu, npar = len(m.input_names), len(m.parameter_names)
            tau = ca.SX.sym("t")
            x = ca.SX.sym("x", m.nx)
            z = ca.SX.sym("z", m.nz)
            pe = ca.SX.sym("p", npar + 1 + N_COEF * nu)
            p, t_seg, c = pe[:npar], pe[npar], pe[npar + 1 :]
            u = [
                c[N_COEF * k]
                + c[N_COEF * k + 1] * tau
                + c[N_COEF * k + 2] * ca.sin(c[N_COEF * k + 3] * tau + c[N_COEF * k + 4])
                for k in range(nu)
            ]
            ode, alg = m.dae(t_seg + tau, x, z, ca.vertcat(*u), p)
            fn = ca.Function(
                "seg_dae",
                [tau, x, z, pe, ca.SX(0, 1)],
                [ode, alg, ca.SX(0, 1), ca.SX(0, 1)],
                ["t", "x", "z", "p", "u"],
                ["ode", "alg", "quad", "zero"],
            )
            if self.options.compiled:
                # with second-order terms requested, the library also carries them
                soc = bool(self.options.second_order_correction)
                tag = "seg_dae_" + m.variant.replace("-", "_") + ("_soc" if soc else "")
                fn, self.compile_message = compile_function(fn, tag, second_order=soc)
                self._seg_dae = {False: fn, True: fn}
            else:
                self._seg_dae = {False: _jacobian_by_full_jacobian(fn), True: fn}
        return self._seg_dae[differentiable]

    def _integrator(self, grid: tuple[float, ...], differentiable: bool = False) -> ca.Function:
        """IDAS on a relative output grid (cached); ``differentiable``: see `segment_dae`."""
        rounded = _grid_key(grid)
        key = ("differentiable", *rounded) if differentiable and not self.options.compiled else rounded
        cache = self._integrators
        if key in cache:
            cache.move_to_end(key)
            return cache[key]
        opts = {
            "abstol": float(self.absolute_tolerances().min()),
            "reltol": self.options.rtol,
            "max_num_steps": self.options.max_num_steps,
            "calc_ic": self.calc_ic,
            "suppress_algebraic": True,
            "step0": self.options.initial_step,
            "linear_solver": self.options.linear_solver,
            "second_order_correction": (
                not self.options.compiled
                if self.options.second_order_correction is None
                else self.options.second_order_correction
            ),
        }
        F = ca.integrator("idas_segment", "idas", self.segment_dae(differentiable), 0.0, list(rounded), opts)
        cache[key] = F
        if len(cache) > self.options.cache_size:
            cache.popitem(last=False)
        return F

    def sensitivity_integrator(self, grid: tuple[float, ...], n_dir: int) -> BufferedCall:
        """IDAS forward sensitivities of a segment integrator in ``n_dir`` directions, buffered.

        Kept here because CasADi holds derivative functions only weakly: built anew for
        every call, the augmented integrator cost more than integrating it.
        """
        key = (_grid_key(grid), n_dir)
        cache = self._sensitivity
        if key in cache:
            cache.move_to_end(key)
            return cache[key]
        F = self._integrator(grid, differentiable=True).forward(n_dir)
        # the nominal outputs are inputs of the forward function only where it uses them
        names = [n for n in ("x0", "z0", "p", "out_xf", "out_zf", "fwd_x0", "fwd_p") if F.sparsity_in(n).nnz() > 0]
        cache[key] = BufferedCall(F, names, ["fwd_xf"])
        if len(cache) > self.options.cache_size:
            cache.popitem(last=False)
        return cache[key]

    def _integrate(self, grid: tuple[float, ...], x0, z0, pe, differentiable=False) -> tuple[np.ndarray, np.ndarray]:
        """Numeric IDAS call on a relative grid: (X, Z), one column per grid time."""
        F = self._integrator(grid, differentiable=True) if differentiable else self._integrator(grid)
        if not isinstance(F, ca.Function):  # a wrapped integrator (tests force failures this way)
            res = F(x0=x0, z0=z0, p=pe)
            return np.array(res["xf"]), np.array(res["zf"])
        key = (grid, differentiable)
        call = self._buffers.get(key)
        if call is None or call.fn is not F:  # one buffer per cached integrator
            call = self._buffers[key] = BufferedCall(F, ["x0", "z0", "p"], ["xf", "zf"])
            if len(self._buffers) > self.options.cache_size:
                self._buffers.popitem(last=False)
        res = call(x0=x0, z0=z0, p=pe)
        return res["xf"], res["zf"]

    def absolute_tolerances(self) -> np.ndarray:
        """atol per state and algebraic variable, scaled by the state's nominal magnitude.

        Every state is of order one in its SI unit except the fuel-delivery state (kg per
        stroke, about 1e-5). IDAS gets the smallest of these as its scalar tolerance (a
        per-component vector would not carry over to the forward-sensitivity system).
        """
        m = self.model
        units = [s["unit"] for s in m.info["states"]] + [a["unit"] for a in m.info["algebraic"]]
        return np.array([self.options.atol * NOMINAL_SCALE.get(u, 1.0) for u in units])

    def helpers(self):
        """(mass_forcing, outputs) Functions of one time point (compiled in compiled mode).

        mass_forcing: (t, x, u, p) -> (M, f), recovered from the DAE residual; the
        consistent accelerations of the outputs are z = M^-1 f, solved in NumPy.
        """
        if self._helpers is None:
            m = self.model
            Mf, out = m.mass_forcing_function, m.outputs
            if self.options.compiled:
                tag = m.variant.replace("-", "_")
                Mf, _ = compile_function(Mf, f"mass_forcing_{tag}", derivatives=False)
                out, _ = compile_function(out, f"outputs_{tag}", derivatives=False)
            self._helpers = (Mf, out)
        return self._helpers

    # ------------------------------------------------------------------ running
    def run(
        self,
        *,
        inputs: dict[str, Maneuver],
        parameters: np.ndarray,
        duration: float,
        output_step: float = 0.05,
        initial_speed: float = 5.0,
        t0: float = 0.0,
        x0: np.ndarray | None = None,
        throw: bool = True,
        progress=None,
    ) -> Solution:
        """Integrate from a trimmed start (or ``x0``) over ``duration`` seconds.

        Parameters
        ----------
        inputs : dict
            Maneuver per input name (delta_sw, phi_p, M_b, gear); missing ones are 0,
            except gear (2) and, in a variable-DOF variant, the modes (1, rolling).
        parameters : ndarray
            Packed parameter vector (`Model.pack_parameters`).
        duration, output_step, t0 : float
            Time span and output step (s).
        initial_speed : float
            Speed of the trimmed start (m/s); ignored when ``x0`` is given.
        throw : bool
            Raise SimulationError on failure (default); else return the partial
            Solution with status -1.
        progress : callable, optional
            Called with the time reached after every segment.
        """
        m = self.model
        p = np.asarray(parameters, dtype=float)
        if p.shape != (len(m.parameter_names),):
            raise ParameterError(f"parameter vector has shape {p.shape}, expected ({len(m.parameter_names)},)")
        man = self.input_list(inputs)
        t_out = output_grid(t0, t0 + duration, output_step)
        t_end = t_out[-1]
        breaks = sorted({b for mv in man for b in mv.breakpoints() if t0 < b < t_end})
        u0 = np.array([mv.piece_at(t0).value(t0) for mv in man])
        if x0 is None:
            gear0 = float(man[m.input_names.index("gear")].piece_at(t0).value(t0))
            x0, _ = self.trim(p, u0, initial_speed, gear0, t0)
        x_cur = np.asarray(x0, dtype=float).copy()
        z_guess = np.zeros(m.nz)

        bounds = self.segment_bounds(t_out, breaks)
        self.segment_dae()  # build (and compile) before the first IDAS call
        xs = [x_cur[:, None].copy()]
        ts = [np.array([t0])]
        # IDAS's z at an output time is consistent, except at input breakpoints (it is the
        # left limit there) and at t0: those are solved again with the new inputs (NaN)
        zs = [np.full((m.nz, 1), np.nan)]
        breaks_arr = np.array(breaks)
        breaks_r = np.round(breaks_arr, 9)
        failure = None
        for a, b in zip(bounds[:-1], bounds[1:]):
            inside = t_out[(t_out > a + 1e-12) & (t_out <= b + 1e-12)]
            grid = [float(t - a) for t in inside]
            n_keep = len(grid)
            if not grid or abs(grid[-1] - (b - a)) > 1e-12:
                grid.append(b - a)
            pe = self._segment_parameters(p, man, a)
            try:
                X, Z = self._integrate(tuple(grid), x_cur, z_guess, pe)
            except RuntimeError as err:
                X, Z, failure = self._retry_stepwise(x_cur, z_guess, pe, grid, a, err)
            k = min(n_keep, X.shape[1])
            xs.append(X[:, :k])
            ts.append(inside[:k])
            Zk = Z[:, :k].copy()
            if len(breaks_arr):
                Zk[:, np.isin(np.round(inside[:k], 9), breaks_r)] = np.nan
            zs.append(Zk)
            if failure is not None:
                break
            x_cur = X[:, -1]
            z_guess = Z[:, -1]
            if progress is not None:
                progress(b)
        sol = self._solution(np.concatenate(ts), np.hstack(xs), man, p, np.hstack(zs))
        sol.meta["segments"] = bounds
        return self._finish(sol, failure, throw)

    def _finish(
        self,
        sol: Solution,
        failure,
        throw: bool,
        what: str = "IDAS failed",
        hint: str = "Try a smaller --output-step near the failure, tighter or looser tolerances, "
        "or check the inputs and parameters",
    ) -> Solution:
        """Mark a partial solution (status -1, message with time and cause); raise if ``throw``."""
        if failure is None:
            return sol
        t_fail, err = failure
        sol.status = -1
        state = self.model.unpack_state(sol.x[:, -1])
        sol.message = (
            f"{what} at t = {t_fail:.6g} s: {_short(err)}. The solution holds the run up to "
            f"t = {sol.t[-1]:.6g} s. {hint}"
        )
        if throw:
            raise SimulationError(sol.message, solution=sol, t_fail=t_fail, state=state) from err
        return sol

    def run_scenario(self, scenario, parameters: np.ndarray, **kwargs) -> Solution:
        """`run` with the inputs, duration, output step and initial speed of a Scenario."""
        return self.run(
            inputs=scenario.inputs,
            parameters=parameters,
            duration=scenario.duration,
            output_step=scenario.output_step,
            initial_speed=scenario.initial_speed,
            **kwargs,
        )

    def input_list(self, inputs: dict[str, Maneuver]) -> list[Maneuver]:
        """Maneuvers in the model's input order; missing inputs are 0 (gear: 2)."""
        names = self.model.input_names
        unknown = sorted(set(inputs) - set(names))
        if unknown:
            raise ParameterError(f"unknown input(s) {unknown}; inputs are {', '.join(names)}")
        return [inputs.get(n, Constant(_default_input(n))) for n in names]

    def segment_bounds(self, t_out: np.ndarray, breaks: list[float]) -> list[float]:
        """Segment boundaries: the input breakpoints, and chunks of at most max_chunk."""
        bounds = [float(t_out[0])]
        for b in [*breaks, float(t_out[-1])]:
            a = bounds[-1]
            n = max(1, int(math.ceil((b - a) / self.options.max_chunk - 1e-9)))
            for k in range(1, n):
                # cut chunks at output times so integrators are shared between chunks
                cut = a + k * (b - a) / n
                j = int(np.argmin(np.abs(t_out - cut)))
                if a < t_out[j] < b:
                    cut = t_out[j]
                if cut > bounds[-1]:
                    bounds.append(float(cut))
            bounds.append(float(b))
        return bounds

    def trim(self, p, u0, speed, gear, t0=0.0):
        """Trimmed (x0, z0); p may be numeric or CasADi MX (for sensitivities)."""
        if self._trim is None:
            self._trim = trim_solver(self.model)
        return trim_state(self.model, p, u0, speed, gear, t0, solver=self._trim)

    def initial_state_function(self, gear: int, n_dir: int = 0) -> ca.Function:
        """(p, w0, u0, speed) -> the trimmed x(0), differentiable in p (implicit function).

        w0 is the Newton start (positions, z, extra states of a numeric trim). With
        ``n_dir`` > 0 its forward derivative in that many directions. Both are kept, so
        sensitivity runs do not rebuild them.
        """
        key = ("initial_state", int(gear), n_dir)
        if key in self._sensitivity:
            return self._sensitivity[key]
        if n_dir:
            fn = self.initial_state_function(gear).forward(n_dir)
        else:
            if self._trim is None:
                self._trim = trim_solver(self.model)
            m = self.model
            names = m.parameter_names
            p = ca.MX.sym("p", len(names))
            w0 = ca.MX.sym("w0", self._trim.size1_in(0))
            u0 = ca.MX.sym("u0", len(m.input_names))
            speed = ca.MX.sym("speed")
            ratio = p[names.index(f"i_g{int(gear)}")] * p[names.index("i_0")]
            w = self._trim(w0, ca.vertcat(p, u0, speed, ratio, 0.0))
            x = state_from_unknowns(m, w, speed, ratio, p[names.index("r_w")], ca.MX.zeros(m.nx))
            fn = ca.Function("initial_state", [p, w0, u0, speed], [x], ["p", "w0", "u0", "speed"], ["x"])
        self._sensitivity[key] = fn
        return fn

    def _segment_parameters(self, p, man, a):
        coefs = []
        for mv in man:
            coefs += list(mv.piece_at(a).rebased(a))
        return np.concatenate([p, [a], coefs])

    def _retry_stepwise(self, x, z, pe, grid, a, err):
        """Integrate the failing segment one output interval at a time."""
        cols_x, cols_z = [], []
        prev = 0.0
        for g in grid:
            pe_k = pe.copy()
            npar = len(self.model.parameter_names)
            pe_k[npar] = a + prev
            # move the piece origin to the interval start
            nu = len(self.model.input_names)
            for k in range(nu):
                c0, c1, A, w, ph = pe[npar + 1 + N_COEF * k : npar + 1 + N_COEF * (k + 1)]
                pe_k[npar + 1 + N_COEF * k : npar + 1 + N_COEF * (k + 1)] = (c0 + c1 * prev, c1, A, w, ph + w * prev)
            try:
                res = self._integrator((g - prev,))(x0=x, z0=z, p=pe_k)
            except RuntimeError as err2:
                X = np.column_stack(cols_x) if cols_x else np.zeros((len(x), 0))
                Z = np.column_stack(cols_z) if cols_z else np.zeros((len(z), 0))
                return X, Z, (a + prev, err2)
            x = np.array(res["xf"]).ravel()
            z = np.array(res["zf"]).ravel()
            cols_x.append(x)
            cols_z.append(z)
            prev = g
        return np.column_stack(cols_x), np.column_stack(cols_z), None

    def twin(self, compiled: bool, **changes) -> Simulator:
        """This simulator if it runs with the requested options, else its (cached) twin that does.

        ``changes``: other SolverOptions fields the twin has instead of this simulator's.
        """
        options = replace(self.options, compiled=compiled, **changes)
        if options == self.options:
            return self
        key = tuple(sorted(vars(options).items()))
        if key not in self._twins:
            self._twins[key] = type(self)(self.model, options)
        return self._twins[key]

    def consistent_z(self, t, x, u, p) -> np.ndarray:
        """Algebraic variables consistent with a state: solve d(alg)/dz z = -alg(z = 0)."""
        if self._mf_call is None:
            self._mf_call = BufferedCall.dense(self.helpers()[0])  # compiled in compiled mode
        c = self._mf_call
        A, f = c(**dict(zip(c.fn.name_in(), (t, x, u, p)))).values()
        return np.linalg.solve(A, f.ravel())

    def _solution(self, t, X, man, p, Z=None) -> Solution:
        m = self.model
        outputs = self.helpers()[1]
        U = np.vstack([mv(t) for mv in man]) if len(t) else np.zeros((len(man), 0))
        n = len(t)
        if n not in self._mapped:
            fmap = outputs.map("outputs_map", "serial", n, [4], [])  # p shared, not repeated
            self._mapped[n] = BufferedCall(fmap, [fmap.name_in(i) for i in range(5)], [fmap.name_out(0)])
            if len(self._mapped) > self.options.cache_size:
                self._mapped.popitem(last=False)
        ymap = self._mapped[n]
        Z = np.full((m.nz, n), np.nan) if Z is None else np.array(Z, dtype=float)
        for k in np.flatnonzero(np.isnan(Z).any(axis=0)):  # consistent accelerations: M z = f
            Z[:, k] = self.consistent_z(t[k], X[:, k], U[:, k], p)
        names_in = [ymap.fn.name_in(i) for i in range(5)]
        Y = next(iter(ymap(**dict(zip(names_in, (t[None, :], X, Z, U, p)))).values()))
        names = m.output_names
        cols = {name: Y[k] for k, name in enumerate(names)}
        units = {o["name"]: o["unit"] for o in m.info["outputs"]}
        return Solution(t, cols, X, m.state_names, units)


def _grid_key(grid) -> tuple[float, ...]:
    """A relative output grid rounded to 1e-12 s, the key of the integrator caches."""
    return tuple(np.round(np.asarray(grid, dtype=float), 12).tolist())


def _jacobian_by_full_jacobian(fn: ca.Function) -> ca.Function:
    """``fn`` called from an MX wrapper whose derivatives use fn's full Jacobian.

    The compiled mode's Jacobian is the compiled ``fn.jacobian()`` (see compiled.py); the
    interpreted mode then evaluates the same SX Jacobian, so both give IDAS the same
    Newton matrix and their runs agree to round-off instead of to the Newton tolerance.
    """
    inner = ca.Function(fn.name(), fn.sx_in(), fn.call(fn.sx_in()), fn.name_in(), fn.name_out(), {"jac_penalty": 0})
    ins = [ca.MX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    return ca.Function(fn.name(), ins, inner.call(ins), fn.name_in(), fn.name_out())


def _default_input(name: str) -> float:
    """Value of an input no maneuver sets: gear 2, every wheel rolling, all else 0."""
    if name == "gear":
        return 2.0
    return 1.0 if name.startswith("mode") else 0.0


def _short(err: Exception) -> str:
    text = str(err).strip().splitlines()
    for line in reversed(text):
        if "IDA" in line or "failed" in line.lower():
            return line.strip()
    return text[-1].strip() if text else repr(err)
