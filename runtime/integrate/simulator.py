"""The simulator: a model, solver options and the per-thread caches of the integration core.

`Simulator.run` builds the plan of a run (runtime/integrate/plan.py), trims the start
(runtime/integrate/trim.py), integrates the plan segment by segment
(runtime/integrate/segments.py) with the backend its options name (runtime/integrate/
backend.py: IDAS by default) and evaluates the outputs. Integrators, buffers and compiled functions are kept per
thread, each by the object that uses them (`integrators.Integrators`, `initial_state.InitialStates`,
`output_stage.OutputStage`): a Simulator used from several threads (a Dask worker with several threads)
gives every thread its own, so results do not depend on how many threads share it.
"""

from __future__ import annotations

import threading
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.errors import ArgumentTypeError, ParameterError
from vehicle_eom.runtime.inputs.maneuvers import Maneuver
from vehicle_eom.runtime.integrate.buffered import BufferedCall
from vehicle_eom.runtime.integrate.functions import BoundedCache, ModelFunctions
from vehicle_eom.runtime.integrate.idas import absolute_tolerances
from vehicle_eom.runtime.integrate.initial_state import InitialStates
from vehicle_eom.runtime.integrate.integrators import Integrators
from vehicle_eom.runtime.integrate.interrupts import interruptible
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.integrate.output_stage import OutputStage, mark_failure
from vehicle_eom.runtime.integrate.plan import Plan, check_gears, check_input_ranges, input_list, make_plan
from vehicle_eom.runtime.integrate.segments import forward_sensitivities, integrate_plan
from vehicle_eom.runtime.model import Model
from vehicle_eom.runtime.solution import Solution

__all__ = ["Simulator", "SolverOptions"]


def _check_arguments(model, options) -> None:
    if not isinstance(model, Model):
        raise ArgumentTypeError(
            f"Simulator: model must be a loaded model, got {model!r}: write Simulator(load_model({model!r}))"
            if isinstance(model, str)
            else f"Simulator: model must be a loaded model (load_model(...)), got {type(model).__name__}"
        )
    if options is not None and not isinstance(options, SolverOptions):
        raise ArgumentTypeError(f"Simulator: options must be a SolverOptions, got {type(options).__name__}")


def _packed_parameters(model: Model, parameters) -> np.ndarray:
    p = np.asarray(parameters, dtype=float)
    n = len(model.parameter_names)
    if p.shape != (n,):
        raise ParameterError(
            f"parameter vector has shape {p.shape}, expected ({n},); build it with Model.pack_parameters"
        )
    return p


def refuse_unresolved(model: Model, scenario, packed: bool) -> None:
    """A ParameterError for what of ``scenario`` a run of ``model`` would drop: its [road] when the model
    carries none, and without ``packed`` parameters its [parameters], vehicle and [tyres] (one line, naming
    ve.simulate, which resolves them all)."""
    name = getattr(scenario, "name", "")
    road = getattr(scenario, "road", None)
    if road is not None and "road" not in model.spec:
        raise ParameterError(f"scenario {name!r} has a [road] ({road.kind}), which the simulator's model "
                             f"{model.variant} does not carry; run it with ve.simulate(scenario), which composes "
                             f"the road (or simulate the model of ve.ModelChoice().resolve(scenario))")  # fmt: skip
    given = [what for what, there in (("[parameters]", getattr(scenario, "parameters", None)),
                                      ("vehicle", getattr(scenario, "vehicle", None)),
                                      ("[tyres]", getattr(scenario, "tyres", None))) if there]  # fmt: skip
    if given and not packed:
        raise ParameterError(f"scenario {name!r} gives {' and '.join(given)}, which Simulator.run_scenario does not "
                             f"resolve; run it with ve.simulate(scenario), or pass the packed parameters of its "
                             f"resolution: run_scenario(scenario, ve.ModelChoice(variant=...).resolve(scenario)"
                             f".parameters)")  # fmt: skip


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
        _check_arguments(model, options)
        self.model = model
        self.options = options or SolverOptions()
        if self.options.compiled is None:  # a Simulator made directly interprets unless told
            self.options = replace(self.options, compiled=False)
        self.backend = self.options.integrator_backend
        self.backend.check(model)
        self._local = threading.local()
        self._twins: dict = {}
        self._lock = threading.Lock()

    # ------------------------------------------------------------------ per-thread state
    @property
    def thread_state(self) -> SimpleNamespace:
        """This thread's caches (functions, integrators, starts, outputs, plans, studies' builds), made on first use."""
        st = getattr(self._local, "state", None)
        if st is None:
            st = self._local.state = self.new_thread_state()
        return st

    def new_thread_state(self) -> SimpleNamespace:
        """A thread's caches, each owned by the object that uses it; a subclass adds its own."""
        o = self.options
        functions = ModelFunctions(self.model, o.compiled, o.compiled and o.uses_second_order)
        return SimpleNamespace(
            functions=functions,
            integrators=Integrators(self.backend, functions, o, self.calc_ic),
            start=InitialStates(self.model, functions, o.cache_size),
            outputs=OutputStage(self.model, functions, o.cache_size),
            plans=BoundedCache(o.cache_size),
            studies=BoundedCache(o.cache_size),
        )

    @property
    def functions(self) -> ModelFunctions:
        """The model's Functions in this simulator's mode (this thread's copy)."""
        return self.thread_state.functions

    @property
    def compile_message(self) -> str:
        return self.thread_state.functions.compile_message

    def kept(self, key, build):
        """What a study builds here (a gradient's Functions), kept per thread: ``build()`` on first use of ``key``."""
        return self.thread_state.studies.get(key, build)

    def absolute_tolerances(self) -> np.ndarray:
        """atol per state and algebraic variable (`idas.absolute_tolerances`)."""
        return absolute_tolerances(self.model, self.options)

    # ------------------------------------------------------------------ integrators (`Integrators`)
    def integrator(self, grid: tuple[float, ...], differentiable: bool = False, rounded: bool = False) -> ca.Function:
        """The backend's integrator from grid[0] with outputs at grid[1:] (cached per thread).

        ``differentiable``: its forward derivatives will be asked for (for IDAS, the
        interpreted DAE without the full-Jacobian wrapper, whose forward derivatives are
        cheaper, `ModelFunctions.dae`; the same as the plain one when compiled).
        """
        return self.thread_state.integrators.entry(grid, differentiable, rounded).F

    def integrate(
        self, grid, x0, z0, p, U, differentiable: bool = False, rounded: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Numeric integrator call from grid[0]: (X, Z) at grid[1:]; ``U`` the DAE input per interval."""
        return self.thread_state.integrators.integrate(grid, x0, z0, p, U, differentiable, rounded)

    def sensitivity_integrator(self, grid: tuple[float, ...], n_dir: int, rounded: bool = False) -> BufferedCall:
        """Forward sensitivities of an integrator in ``n_dir`` directions, buffered (`Integrators.forward`)."""
        return self.thread_state.integrators.forward(grid, n_dir, rounded)

    # ------------------------------------------------------------------ initial state (`InitialStates`)
    def trim_solver(self) -> ca.Function:
        return self.thread_state.start.solver()

    def trim(self, p, u0, speed, gear, t0=0.0):
        """Trimmed (x0, z0) at ``speed`` (m/s) in ``gear`` (runtime/integrate/trim.py)."""
        return self.thread_state.start.trim(p, u0, speed, gear, t0)

    def initial_state_function(self, gear: int, n_dir: int = 0) -> ca.Function:
        """(p, w0, u0, speed) -> the trimmed x(0), differentiable in p (implicit function).

        With ``n_dir`` > 0 its forward derivative in that many directions (kept).
        """
        return self.thread_state.start.function(gear, n_dir)

    def initial_state_inputs(self, plan: Plan, p: np.ndarray, speed: float) -> tuple[int, dict, np.ndarray]:
        """(gear, numeric inputs but p of `initial_state_function`, z(0)) of a plan's trimmed start."""
        return self.thread_state.start.inputs(plan, p, speed)

    def state_sensitivities(self, plan: Plan, p: np.ndarray, speed: float, free: list[str], seeds: np.ndarray):
        """States at the plan's output times and their directional derivatives in ``seeds``.

        Returns (X (nx, n_t), dX (nx, n_dir, n_t)) with dX[:, d] = sum_j dX/dp_j seeds[j, d]
        over the ``free`` parameters: the trimmed start's derivatives from its
        implicit-function Jacobian, then IDAS forward sensitivities through every segment.
        """
        x0, S0, S_p = self.thread_state.start.sensitivities(plan, p, speed, free, seeds)
        return forward_sensitivities(self, plan, p, x0, S0, S_p)

    def consistent_z(self, t, x, u, p) -> np.ndarray:
        """Algebraic variables consistent with a state: M(q) z = f."""
        return self.thread_state.outputs.consistent_z(t, x, u, p)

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
        """``parameters`` as a float vector, if it has one value per parameter of the model."""
        return _packed_parameters(self.model, parameters)

    @checked(inputs="mapping", progress=("callable", None))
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
        """Refuse inputs this simulator cannot run: an input out of its range, a gear not of the gearbox."""
        check_input_ranges(plan)
        check_gears(plan, self.model.parameter_names)

    def start_inputs(self, plan: Plan) -> np.ndarray:
        """The inputs at t0 the start is trimmed with."""
        return plan.inputs_out[:, 0]

    def integrate_run(self, plan: Plan, p, x0, outputs=None, progress=None) -> tuple[Solution, object, dict]:
        """Integrate a plan from x0: (Solution, failure or None, texts for `finish`)."""
        X, Z, failure = integrate_plan(self, plan, x0, p)
        return self.thread_state.outputs.plan_solution(plan, x0, X, Z, p, outputs), failure, {}

    def run_scenario(self, scenario, parameters: np.ndarray | None = None, **kwargs) -> Solution:
        """`run` with the inputs, duration, output step and initial speed of a Scenario.

        ``scenario``: a Scenario, a built-in name or a TOML path; ``parameters``: a packed vector
        (``ve.ModelChoice(...).resolve(scenario).parameters``), else the defaults: what it cannot
        take from the scenario is an error (`refuse_unresolved`)."""
        if isinstance(scenario, (str, Path)):
            from vehicle_eom.runtime.inputs.scenario import load_scenario

            scenario = load_scenario(scenario)
        refuse_unresolved(self.model, scenario, parameters is not None)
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

    def finish(self, sol: Solution, failure, throw: bool, what: str | None = None, hint: str = "") -> Solution:
        """Mark a partial solution (status -1, message with time, cause and state); raise if ``throw``."""
        return mark_failure(self.model, sol, failure, throw, what or f"{self.backend.name.upper()} failed", hint)

    def solution(self, t, X, maneuvers, p, Z=None, U=None, names=None) -> Solution:
        """A Solution of states X (and z, NaN where unknown) at times t, with its outputs.

        ``U``: the inputs at t, if known (else evaluated from the maneuvers); ``names``: the
        output columns (default all; t is always one).
        """
        return self.thread_state.outputs.solution(t, X, maneuvers, p, Z, U, names)

    def twin(self, compiled: bool, **changes) -> Simulator:
        """This simulator if it runs with ``compiled`` and the SolverOptions ``changes``, else its cached twin."""
        options = replace(self.options, compiled=compiled, **changes)
        if options == self.options:
            return self
        key = tuple(sorted(vars(options).items()))
        with self._lock:
            if key not in self._twins:
                self._twins[key] = type(self)(self.model, options)
            return self._twins[key]
