"""The output stage of a run: a Solution of the states, with the outputs at the output times.

The outputs Function is mapped over the n output times and called once through a buffer
(one map kept per output selection and n, bounded); where an output needs the
accelerations and IDAS has none consistent (t0, input breakpoints), they are solved from
M(q) z = f. A failed run's partial Solution is marked by `mark_failure`.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from vehicle_eom.runtime.errors import ParameterError, SimulationError
from vehicle_eom.runtime.integrate.buffered import BufferedCall
from vehicle_eom.runtime.integrate.functions import BoundedCache, ModelFunctions, depends_on_z
from vehicle_eom.runtime.integrate.idas import KEY_STATES, short_message
from vehicle_eom.runtime.integrate.plan import Plan
from vehicle_eom.runtime.model import Model
from vehicle_eom.runtime.solution import Solution


class OutputStage:
    """One thread's output evaluation of a model.

    Parameters
    ----------
    model : Model
    functions : ModelFunctions
        This thread's Functions of the model (the outputs and the mass-forcing split).
    cache_size : int
        Most output maps kept.
    """

    def __init__(self, model: Model, functions: ModelFunctions, cache_size: int):
        self.model = model
        self.functions = functions
        self._maps = BoundedCache(cache_size)
        self._mass_forcing: BufferedCall | None = None

    def consistent_z(self, t, x, u, p) -> np.ndarray:
        """Algebraic variables consistent with a state: M(q) z = f."""
        if self._mass_forcing is None:
            self._mass_forcing = BufferedCall.dense(self.functions.mass_forcing())
        c = self._mass_forcing
        A, f = c(**dict(zip(c.fn.name_in(), (t, x, u, p)))).values()
        return np.linalg.solve(A, f.ravel())

    def _output_map(self, names, n: int) -> SimpleNamespace:
        def build():
            fn = self.functions.outputs(names)
            fmap = fn.map("outputs_map", "serial", n, [4], [])  # p shared
            call = BufferedCall(fmap, [fmap.name_in(i) for i in range(5)], [fmap.name_out(0)])
            return SimpleNamespace(call=call, needs_z=depends_on_z(fn))

        return self._maps.get((names, n), build)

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
        ymap = self._output_map(names, n)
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

    def plan_solution(self, plan: Plan, x0, X, Z, p, names=None) -> Solution:
        """The Solution of a plan integrated from x0 (X, Z at the plan's grid, maybe cut short by a failure)."""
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
            names=names,
        )
        sol.meta["breakpoints"] = plan.breaks.tolist()
        return sol


def mark_failure(model: Model, sol: Solution, failure, throw: bool, what: str, hint: str = "") -> Solution:
    """Mark a partial solution (status -1, message with time, cause and state); raise if ``throw``.

    ``failure``: (time reached, the integrator's error), or None (then ``sol`` is returned as is).
    """
    if failure is None:
        return sol
    t_fail, err = failure
    sol.status = -1
    state = model.unpack_state(sol.x[:, -1])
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
