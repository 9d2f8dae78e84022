"""The integrator seam: one protocol for integrator backends, and the table of them.

A backend turns a model's functions (runtime/integrate/functions.py) into a CasADi
integrator Function of one segment, (x0, z0, p, u) -> (xf, zf) at the grid's output
times, with ``u`` the inputs' piece coefficients per grid interval (runtime/integrate/
plan.py). Everything else, the segments between breakpoints, the stepwise retry of a
failure, forward sensitivities through CasADi's derivative of that Function, the trim and
the outputs, is the same for every backend (runtime/integrate/segments.py, simulator.py).

Adding a backend is one new module with a class that has ``name``, ``check(model)`` and
``integrator(...)``, and one line in `BACKENDS`; `SolverOptions.backend` names it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from vehicle_eom.runtime.integrate.cvodes import CvodesBackend
from vehicle_eom.runtime.integrate.idas import IdasBackend

if TYPE_CHECKING:
    import casadi as ca

    from vehicle_eom.runtime.integrate.functions import ModelFunctions
    from vehicle_eom.runtime.integrate.options import SolverOptions


class Backend(Protocol):
    """An integrator backend."""

    #: The name `SolverOptions.backend` takes.
    name: str

    def check(self, model) -> None:
        """Raise ParameterError, naming the model and what to use instead, if it cannot integrate ``model``."""

    def integrator(
        self, functions: ModelFunctions, options: SolverOptions, grid, *, differentiable: bool = False,
        calc_ic: bool = True,
    ) -> ca.Function:  # fmt: skip
        """(x0, z0, p, u) -> (xf, zf) at grid[1:], integrated from grid[0].

        ``differentiable``: the Function's forward derivatives will be asked for
        (sensitivities); ``calc_ic``: make the algebraic variables consistent at the start.
        """


#: Backend name -> backend; the first is the default.
BACKENDS: dict[str, Backend] = {
    "idas": IdasBackend(),
    "cvodes": CvodesBackend(),
}
