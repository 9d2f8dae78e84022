"""The trimmed starts of one simulator thread (runtime/integrate/trim.py), with what they keep.

The numeric trim runs Newton's method through a kept buffer of the trim conditions; the
differentiable start (x(0) as a function of p, through the rootfinder's implicit-function
Jacobian) and its forward derivatives are built once per gear and number of directions,
in a bounded cache.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from vehicle_eom.runtime.integrate.buffered import BufferedCall
from vehicle_eom.runtime.integrate.functions import BoundedCache, ModelFunctions
from vehicle_eom.runtime.integrate.plan import Plan
from vehicle_eom.runtime.integrate.trim import initial_state_function, trim_solver, trim_state, trim_unknowns
from vehicle_eom.runtime.model import Model


class InitialStates:
    """One thread's trimmed starts of a model.

    Parameters
    ----------
    model : Model
    functions : ModelFunctions
        This thread's Functions of the model (the trim conditions, compiled in compiled mode).
    cache_size : int
        Most differentiable starts kept.
    """

    def __init__(self, model: Model, functions: ModelFunctions, cache_size: int):
        self.model = model
        self.functions = functions
        self._solver: ca.Function | None = None
        self._newton: BufferedCall | None = None
        self._differentiable = BoundedCache(cache_size)

    def solver(self) -> ca.Function:
        """The trim's rootfinder (`trim.trim_solver`)."""
        if self._solver is None:
            self._solver = trim_solver(self.model)
        return self._solver

    def trim(self, p, u0, speed, gear, t0=0.0):
        """Trimmed (x0, z0) at ``speed`` (m/s) in ``gear``."""
        if self._newton is None:
            self._newton = BufferedCall(self.functions.trim_newton(), ["w", "prm"], ["res", "jac"])
        return trim_state(self.model, p, u0, speed, gear, t0, newton=self._newton)

    def function(self, gear: int, n_dir: int = 0) -> ca.Function:
        """(p, w0, u0, speed) -> the trimmed x(0), differentiable in p; with ``n_dir`` > 0 its
        forward derivative in that many directions."""

        def build():
            if n_dir == 0:
                return initial_state_function(self.model, self.solver(), int(gear))
            return self.function(gear).forward(n_dir)

        return self._differentiable.get((int(gear), n_dir), build)

    def inputs(self, plan: Plan, p: np.ndarray, speed: float) -> tuple[int, dict, np.ndarray]:
        """(gear, numeric inputs but p of `function`, z(0)) of a plan's trimmed start.

        The Newton iteration of the differentiable trim starts from the numeric trim at ``p``.
        """
        u0 = plan.inputs_at(plan.t0)[:, 0]
        gear = plan.gear0()
        x0, z0 = self.trim(p, u0, speed, gear, plan.t0)
        return gear, {"w0": trim_unknowns(self.model, x0, z0, u0), "u0": u0, "speed": speed}, z0

    def sensitivities(self, plan: Plan, p: np.ndarray, speed: float, free: list[str], seeds: np.ndarray):
        """(x(0), its directional derivatives in ``seeds`` (nx, n_dir), the seeds in all of p) of a
        plan's trimmed start, from the rootfinder's implicit-function Jacobian.

        ``seeds`` (len(free), n_dir): the directions in the ``free`` parameters.
        """
        m = self.model
        idx = [m.parameter_names.index(n) for n in free]
        nd = seeds.shape[1]
        gear0, args0, _ = self.inputs(plan, p, speed)
        S_p = np.zeros((len(p), nd))
        S_p[idx, :] = seeds
        x_dm = self.function(gear0)(p=p, **args0)["x"]
        S0 = np.array(self.function(gear0, nd)(p=p, **args0, out_x=x_dm, fwd_p=S_p)["fwd_x"])
        return np.array(x_dm).ravel(), S0.reshape(m.nx, nd), S_p
