"""The simulator: a model, solver options and the per-thread caches of the integration core.

`Simulator.run` builds the plan of a run (runtime/integrate/plan.py), trims the start
(runtime/integrate/trim.py), integrates the plan segment by segment
(runtime/integrate/segments.py) with the backend its options name (runtime/integrate/
backend.py: IDAS by default) and evaluates the outputs. Integrators, buffers and compiled functions are kept per
thread: a Simulator used from several threads (a Dask worker with several threads)
gives every thread its own, so results do not depend on how many threads share it.
"""

from __future__ import annotations

import threading
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np

from vehicle_eom.runtime.errors import ParameterError, SimulationError
from vehicle_eom.runtime.inputs.maneuvers import Maneuver
from vehicle_eom.runtime.integrate.backend import BACKENDS
from vehicle_eom.runtime.integrate.functions import BoundedCache, BufferedCall, ModelFunctions, depends_on_z
from vehicle_eom.runtime.integrate.idas import KEY_STATES, absolute_tolerances, short_message
from vehicle_eom.runtime.integrate.interrupts import interruptible
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.integrate.plan import Plan, check_input_ranges, input_list, make_plan
from vehicle_eom.runtime.integrate.segments import forward_sensitivities, grid_key, integrate_plan
from vehicle_eom.runtime.integrate.trim import initial_state_function, trim_solver, trim_state, trim_unknowns
from vehicle_eom.runtime.model import Model
from vehicle_eom.runtime.solution import Solution

__all__ = ["Simulator", "SolverOptions"]


def _describe(piece) -> str:
    if piece.c1 or piece.A:
        return "not constant (it ramps or oscillates)"
    return f"{piece.c0:g}"


class Simulator:
    """Run a loaded model; holds the caches of the integration core, one set per thread.

    The backend (``options.backend``) builds the integrators; IDAS computes consistent
    algebraic variables at every (re)start (``calc_ic``).

    Parameters
    ----------
    model : Model
        A variant loaded with `load_model`.
    options : SolverOptions, optional
    """

    calc_ic = True

    def __init__(self, model: Model, options: SolverOptions | None = None):
        if not isinstance(model, Model):
            raise ParameterError(
                f"Simulator takes a loaded model, got {model!r}: write Simulator(load_model({model!r}))"
                if isinstance(model, str)
                else f"Simulator takes a loaded model (load_model(...)), got {type(model).__name__}"
            )
        if options is not None and not isinstance(options, SolverOptions):
            raise ParameterError(f"options must be a SolverOptions, got {type(options).__name__}")
        self.model = model
        self.options = options or SolverOptions()
        self.backend = BACKENDS[self.options.backend]
        self.backend.check(model)
        self._local = threading.local()
        self._twins: dict = {}
        self._lock = threading.Lock()

    # ------------------------------------------------------------------ per-thread state
    @property
    def thread_state(self) -> SimpleNamespace:
        """This thread's caches (functions, integrators, buffers, plans); a subclass adds its own."""
        st = getattr(self._local, "state", None)
        if st is None:
            size = self.options.cache_size
            st = self._local.state = SimpleNamespace(
                functions=ModelFunctions(
                    self.model, self.options.compiled, self.options.compiled and self.options.uses_second_order
                ),
                integrators=BoundedCache(size),
                sensitivity=BoundedCache(size),
                outputs=BoundedCache(size),
                plans=BoundedCache(size),
                studies=BoundedCache(size),
                initial_state={},
                trim=None,
                trim_newton=None,
                mass_forcing=None,
            )
        return st

    @property
    def functions(self) -> ModelFunctions:
        """The model's Functions in this simulator's mode (this thread's copy)."""
        return self.thread_state.functions

    @property
    def compile_message(self) -> str:
        return self.thread_state.functions.compile_message

    def kept(self, key, build):
        """What a study builds on this simulator (e.g. a gradient's Functions), kept per thread
        (at most ``options.cache_size`` entries): ``build()`` on first use of ``key``."""
        return self.thread_state.studies.get(key, build)

    def absolute_tolerances(self) -> np.ndarray:
        """atol per state and algebraic variable (`idas.absolute_tolerances`)."""
        return absolute_tolerances(self.model, self.options)

    # ------------------------------------------------------------------ integrators
    def integrator(self, grid: tuple[float, ...], differentiable: bool = False, rounded: bool = False) -> ca.Function:
        """The backend's integrator from grid[0] with outputs at grid[1:] (cached per thread).

        ``differentiable``: its forward derivatives will be asked for (for IDAS, the
        interpreted DAE without the full-Jacobian wrapper, whose forward derivatives are
        cheaper, `ModelFunctions.dae`; the same as the plain one when compiled).
        """
        return self._integrator_entry(grid, differentiable, rounded).F

    def _integrator_entry(self, grid, differentiable: bool, rounded: bool) -> SimpleNamespace:
        """The cached integrator of a grid and its numeric buffer (made on first numeric call).

        ``rounded``: ``grid`` is a key already (`grid_key`, e.g. `plan.Segment.key`).
        """
        key = tuple(grid) if rounded else grid_key(grid)
        interp_diff = differentiable and not self.options.compiled

        def build():
            F = self.backend.integrator(
                self.functions, self.options, key, differentiable=interp_diff, calc_ic=self.calc_ic
            )
            return SimpleNamespace(F=F, call=None)

        return self.thread_state.integrators.get((interp_diff, key), build)

    def integrate(
        self, grid, x0, z0, p, U, differentiable: bool = False, rounded: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Numeric integrator call from grid[0]: (X, Z) at grid[1:]; ``U`` the DAE input per interval."""
        entry = self._integrator_entry(grid, differentiable, rounded)
        if entry.call is None:
            entry.call = BufferedCall(entry.F, ["x0", "z0", "p", "u"], ["xf", "zf"])
        res = entry.call(x0=x0, z0=z0, p=p, u=U)
        return res["xf"], res["zf"]

    def sensitivity_integrator(self, grid: tuple[float, ...], n_dir: int, rounded: bool = False) -> BufferedCall:
        """Forward sensitivities of an integrator in ``n_dir`` directions, buffered.

        Kept here because CasADi holds derivative functions only weakly: built anew for
        every call, the augmented integrator cost more than integrating it.
        """

        def build():
            F = self.integrator(key, differentiable=True, rounded=True).forward(n_dir)
            # the nominal outputs are inputs of the forward function only where it uses them
            names = ("x0", "z0", "p", "u", "out_xf", "out_zf", "fwd_x0", "fwd_p")
            return BufferedCall(F, [n for n in names if F.sparsity_in(n).nnz() > 0], ["fwd_xf"])

        key = tuple(grid) if rounded else grid_key(grid)
        return self.thread_state.sensitivity.get((key, n_dir), build)

    # ------------------------------------------------------------------ initial state
    def trim_solver(self) -> ca.Function:
        st = self.thread_state
        if st.trim is None:
            st.trim = trim_solver(self.model)
        return st.trim

    def trim(self, p, u0, speed, gear, t0=0.0):
        """Trimmed (x0, z0) at ``speed`` (m/s) in ``gear`` (runtime/integrate/trim.py)."""
        st = self.thread_state
        if st.trim_newton is None:
            st.trim_newton = BufferedCall(self.functions.trim_newton(), ["w", "prm"], ["res", "jac"])
        return trim_state(self.model, p, u0, speed, gear, t0, newton=st.trim_newton)

    def initial_state_function(self, gear: int, n_dir: int = 0) -> ca.Function:
        """(p, w0, u0, speed) -> the trimmed x(0), differentiable in p (implicit function).

        With ``n_dir`` > 0 its forward derivative in that many directions (kept).
        """
        cache = self.thread_state.initial_state
        key = (int(gear), n_dir)
        if key not in cache:
            base = initial_state_function(self.model, self.trim_solver(), int(gear)) if n_dir == 0 else None
            cache[key] = base if n_dir == 0 else self.initial_state_function(gear).forward(n_dir)
        return cache[key]

    def initial_state_inputs(self, plan: Plan, p: np.ndarray, speed: float) -> tuple[int, dict, np.ndarray]:
        """(gear, numeric inputs but p of `initial_state_function`, z(0)) of a plan's trimmed start.

        The Newton iteration of the differentiable trim starts from the numeric trim at ``p``.
        """
        u0 = plan.inputs_at(plan.t0)[:, 0]
        gear = plan.gear0()
        x0, z0 = self.trim(p, u0, speed, gear, plan.t0)
        return gear, {"w0": trim_unknowns(self.model, x0, z0, u0), "u0": u0, "speed": speed}, z0

    def state_sensitivities(self, plan: Plan, p: np.ndarray, speed: float, free: list[str], seeds: np.ndarray):
        """States at the plan's output times and their directional derivatives in ``seeds``.

        Returns (X (nx, n_t), dX (nx, n_dir, n_t)) with dX[:, d] = sum_j dX/dp_j seeds[j, d]
        over the ``free`` parameters: the trimmed start's derivatives from its
        implicit-function Jacobian, then IDAS forward sensitivities through every segment.
        """
        m = self.model
        idx = [m.parameter_names.index(n) for n in free]
        nd = seeds.shape[1]
        gear0, args0, _ = self.initial_state_inputs(plan, p, speed)
        S_p = np.zeros((len(p), nd))
        S_p[idx, :] = seeds
        x_dm = self.initial_state_function(gear0)(p=p, **args0)["x"]
        S0 = np.array(self.initial_state_function(gear0, nd)(p=p, **args0, out_x=x_dm, fwd_p=S_p)["fwd_x"])
        return forward_sensitivities(self, plan, p, np.array(x_dm).ravel(), S0.reshape(m.nx, nd), S_p)

    def consistent_z(self, t, x, u, p) -> np.ndarray:
        """Algebraic variables consistent with a state: M(q) z = f."""
        st = self.thread_state
        if st.mass_forcing is None:
            st.mass_forcing = BufferedCall.dense(self.functions.mass_forcing())
        c = st.mass_forcing
        A, f = c(**dict(zip(c.fn.name_in(), (t, x, u, p)))).values()
        return np.linalg.solve(A, f.ravel())

    # ------------------------------------------------------------------ running
    def plan(
        self, inputs: dict[str, Maneuver], duration: float, output_step: float = 0.05, t0: float = 0.0, times=None
    ) -> Plan:
        """The plan of a run of this model (`plan.make_plan`; ``times`` instead of a regular grid).

        Plans are kept (per thread): repeated runs of one scenario share theirs.
        """
        try:
            key = (tuple(sorted(inputs.items())), duration, output_step, t0, None if times is None else tuple(times))
            hash(key)
        except TypeError:  # a maneuver that cannot be hashed: no caching
            return make_plan(self.model.input_names, inputs, t0, duration, output_step, times=times)
        return self.thread_state.plans.get(
            key, lambda: make_plan(self.model.input_names, inputs, t0, duration, output_step, times=times)
        )

    def input_list(self, inputs: dict[str, Maneuver]) -> list[Maneuver]:
        """Maneuvers in the model's input order (`plan.input_list`)."""
        return input_list(self.model.input_names, inputs)

    def check_parameters(self, parameters) -> np.ndarray:
        p = np.asarray(parameters, dtype=float)
        n = len(self.model.parameter_names)
        if p.shape != (n,):
            raise ParameterError(
                f"parameter vector has shape {p.shape}, expected ({n},); build it with Model.pack_parameters"
            )
        return p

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
        outputs=None,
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
            Called with the time reached at the end.
        outputs : list of str, optional
            Only these columns (default every one of the vocabulary): a sweep needs few.
        """
        p = self.check_parameters(parameters)
        plan = self.plan(inputs, duration, output_step, t0)
        self.check_plan(plan, inputs)
        if x0 is None:
            x0, _ = self.trim(p, self.start_inputs(plan), initial_speed, plan.gear0(), t0)
        with interruptible():
            sol, failure, notes = self.integrate_run(plan, p, np.asarray(x0, dtype=float), outputs, progress)
        if progress is not None:
            progress(float(sol.t[-1]))
        return self.finish(sol, failure, throw, **notes)

    # the steps of `run` a simulator of another kind (events.VariableDofSimulator) replaces
    def check_plan(self, plan: Plan, inputs: dict) -> None:
        """Refuse inputs this simulator cannot run: each input in its range over the run (`check_input_ranges`),
        a gear a whole number of the gearbox."""
        check_input_ranges(plan)
        gears = sorted(int(n[3:]) for n in self.model.parameter_names if n.startswith("i_g") and n[3:].isdigit())
        k = plan.input_names.index("gear")
        for piece in plan.maneuvers[k].pieces():
            if piece.start > plan.t_end:
                break
            value = piece.c0
            if piece.c1 or piece.A or value != int(value) or int(value) not in gears:
                where = f" from t = {piece.start:g} s" if piece.start > plan.t0 else ""
                raise ParameterError(
                    f"input gear{where} is {_describe(piece)}; a gear is a whole number of the gearbox "
                    f"({gears[0]}..{gears[-1]}), held constant between steps (use a step, staircase or table "
                    "of whole numbers)"
                )

    def start_inputs(self, plan: Plan) -> np.ndarray:
        """The inputs at t0 the start is trimmed with."""
        return plan.inputs_out[:, 0]

    def integrate_run(self, plan: Plan, p, x0, outputs=None, progress=None) -> tuple[Solution, object, dict]:
        """Integrate a plan from x0: (Solution, failure or None, texts for `finish`)."""
        X, Z, failure = integrate_plan(self, plan, x0, p)
        cols = plan.output_columns
        cols = cols[cols < X.shape[1]]
        nz = self.model.nz
        t = plan.t_out[: len(cols) + 1]
        Zo = Z[:, cols].copy()
        # IDAS's z at an output time is consistent, except at input breakpoints (the left
        # limit) and at t0: those are solved again with the new inputs (NaN)
        Zo[:, plan.output_at_break[: len(cols)]] = np.nan
        sol = self.solution(
            t,
            np.hstack([x0[:, None], X[:, cols]]),
            plan.maneuvers,
            p,
            np.hstack([np.full((nz, 1), np.nan), Zo]),
            U=plan.inputs_out[:, : len(t)],
            names=outputs,
        )
        sol.meta["breakpoints"] = plan.breaks.tolist()
        return sol, failure, {}

    def run_scenario(self, scenario, parameters: np.ndarray | None = None, **kwargs) -> Solution:
        """`run` with the inputs, duration, output step and initial speed of a Scenario.

        ``scenario``: a Scenario, a built-in name or a TOML path; ``parameters``: a packed
        vector (default: the model's defaults; the scenario's own [parameters] are not applied
        here, use ve.simulate for that).
        """
        if isinstance(scenario, (str, Path)):
            from vehicle_eom.runtime.inputs.scenario import load_scenario

            scenario = load_scenario(scenario)
        if parameters is None:
            parameters = self.model.pack_parameters({})
        return self.run(
            inputs=scenario.inputs,
            parameters=parameters,
            duration=scenario.duration,
            output_step=scenario.output_step,
            initial_speed=scenario.initial_speed,
            **kwargs,
        )

    def finish(
        self,
        sol: Solution,
        failure,
        throw: bool,
        what: str | None = None,
        hint: str = "",
    ) -> Solution:
        """Mark a partial solution (status -1, message with time, cause and state); raise if ``throw``."""
        if failure is None:
            return sol
        t_fail, err = failure
        what = what or f"{self.options.backend.upper()} failed"
        sol.status = -1
        state = self.model.unpack_state(sol.x[:, -1])
        shown = ", ".join(f"{n} = {state[n]:.6g}" for n in KEY_STATES if n in state)
        sol.message = (
            f"{what} at t = {t_fail:.6g} s: {short_message(err)}. The solution holds the run up to "
            f"t = {sol.t[-1]:.6g} s, last state {shown} (all states in the summary's failure_state)."
            + (f" {hint}" if hint else "")
        )
        sol.meta["failure_state"] = state
        if throw:
            raise SimulationError(sol.message, solution=sol, t_fail=t_fail, state=state) from err
        return sol

    def solution(self, t, X, maneuvers, p, Z=None, U=None, names=None) -> Solution:
        """A Solution of states X (and z, NaN where unknown) at times t, with its outputs.

        ``U``: the inputs at t, if known (else evaluated from the maneuvers); ``names``: the
        output columns (default all; t is always one).
        """
        m = self.model
        if U is None:
            U = np.vstack([mv(t) for mv in maneuvers]) if len(t) else np.zeros((len(maneuvers), 0))
        n = len(t)
        if names is not None:
            unknown = sorted(set(names) - set(m.output_names))
            if unknown:
                raise ParameterError(f"unknown output(s) {unknown}; outputs are {', '.join(m.output_names)}")
            names = tuple(dict.fromkeys(["t", *names]))
        key = (names, n)

        def build():
            fn = self.functions.outputs(names)
            fmap = fn.map("outputs_map", "serial", n, [4], [])  # p shared
            call = BufferedCall(fmap, [fmap.name_in(i) for i in range(5)], [fmap.name_out(0)])
            return SimpleNamespace(call=call, needs_z=depends_on_z(fn))

        ymap = self.thread_state.outputs.get(key, build)
        Z = np.full((m.nz, n), np.nan) if Z is None else np.array(Z, dtype=float)
        if ymap.needs_z:
            for k in np.flatnonzero(np.isnan(Z).any(axis=0)):  # consistent accelerations: M z = f
                Z[:, k] = self.consistent_z(t[k], X[:, k], U[:, k], p)
        else:
            Z = np.nan_to_num(Z)
        call = ymap.call
        names_in = [call.fn.name_in(i) for i in range(5)]
        Y = next(iter(call(**dict(zip(names_in, (np.asarray(t)[None, :], X, Z, U, p)))).values()))
        cols = {name: Y[k] for k, name in enumerate(names or m.output_names)}
        units = {o["name"]: o["unit"] for o in m.info["outputs"] if o["name"] in cols}
        descriptions = {o["name"]: o.get("description", "") for o in m.info["outputs"] if o["name"] in cols}
        meta = {"variant": m.variant}
        return Solution(np.asarray(t, dtype=float), cols, X, m.state_names, units, meta=meta, descriptions=descriptions)

    def twin(self, compiled: bool, **changes) -> Simulator:
        """This simulator if it runs with the requested options, else its (cached) twin that does.

        ``changes``: other SolverOptions fields the twin has instead of this simulator's.
        """
        options = replace(self.options, compiled=compiled, **changes)
        if options == self.options:
            return self
        key = tuple(sorted(vars(options).items()))
        with self._lock:
            if key not in self._twins:
                self._twins[key] = type(self)(self.model, options)
            return self._twins[key]
