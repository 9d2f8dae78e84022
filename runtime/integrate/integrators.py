"""The integrators of one simulator thread, built by its backend per output grid and kept.

An integrator from grid[0] with outputs at grid[1:] is built once per grid (and per form:
plain or differentiable) and called through a `BufferedCall`; its forward derivatives in
n directions are kept beside it. Both caches are bounded (`SolverOptions.cache_size`).
"""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np

from vehicle_eom.runtime.integrate.buffered import BufferedCall
from vehicle_eom.runtime.integrate.functions import BoundedCache, ModelFunctions
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.integrate.segments import grid_key


class Integrators:
    """One thread's integrators of a model (the backend's, see runtime/integrate/backend.py).

    Parameters
    ----------
    backend
        The backend that builds them (`backend.BACKENDS`).
    functions : ModelFunctions
        This thread's Functions of the model.
    options : SolverOptions
    calc_ic : bool
        Whether the integrator computes consistent algebraic variables at its start.
    """

    def __init__(self, backend, functions: ModelFunctions, options: SolverOptions, calc_ic: bool):
        self.backend = backend
        self.functions = functions
        self.options = options
        self.calc_ic = calc_ic
        self.plain = BoundedCache(options.cache_size)
        self.sensitivity = BoundedCache(options.cache_size)

    def entry(self, grid, differentiable: bool = False, rounded: bool = False) -> SimpleNamespace:
        """The cached integrator of a grid (``F``) and its numeric buffer (``call``, made on first numeric call).

        ``rounded``: ``grid`` is a key already (`grid_key`, e.g. `plan.Segment.key`).
        """
        key = tuple(grid) if rounded else grid_key(grid)
        interp_diff = differentiable and not self.options.compiled

        def build():
            F = self.backend.integrator(
                self.functions, self.options, key, differentiable=interp_diff, calc_ic=self.calc_ic
            )
            return SimpleNamespace(F=F, call=None)

        return self.plain.get((interp_diff, key), build)

    def integrate(
        self, grid, x0, z0, p, U, differentiable: bool = False, rounded: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Numeric integrator call from grid[0]: (X, Z) at grid[1:]; ``U`` the DAE input per interval."""
        entry = self.entry(grid, differentiable, rounded)
        if entry.call is None:
            entry.call = BufferedCall(entry.F, ["x0", "z0", "p", "u"], ["xf", "zf"])
        res = entry.call(x0=x0, z0=z0, p=p, u=U)
        return res["xf"], res["zf"]

    def forward(self, grid, n_dir: int, rounded: bool = False) -> BufferedCall:
        """Forward sensitivities of the differentiable integrator of a grid in ``n_dir`` directions, buffered.

        Kept because CasADi holds derivative functions only weakly: built anew for every
        call, the augmented integrator cost more than integrating it.
        """
        key = tuple(grid) if rounded else grid_key(grid)

        def build():
            F: ca.Function = self.entry(key, differentiable=True, rounded=True).F.forward(n_dir)
            # the nominal outputs are inputs of the forward function only where it uses them
            names = ("x0", "z0", "p", "u", "out_xf", "out_zf", "fwd_x0", "fwd_p")
            return BufferedCall(F, [n for n in names if F.sparsity_in(n).nnz() > 0], ["fwd_xf"])

        return self.sensitivity.get((key, n_dir), build)
