"""SUNDIALS CVODES through CasADi: the run in ODE form, for smooth variants.

The ODE form is x' = [dq/dt, M(q)^-1 f(t, x, u, p), ...] (`functions.run_ode`), M z = f
solved by CasADi's sparse QR inside every right-hand side, the form the FMU carries.
CVODES (BDF, Newton with the exact Jacobian of that right-hand side) needs no consistent
initialisation and about 0.6 right-hand sides per step where IDAS needs about 2
residuals, but each right-hand side carries a factorisation of M; which backend is faster
depends on that cost (`vehicle-eom bench simulate` runs both).

The accelerations z at the output times, which IDAS returns as its algebraic variables,
are solved from the states afterwards in one mapped call, so the integrator Function has
the same (x0, z0, p, u) -> (xf, zf) signature as IDAS's (z0 is not used). A variable-DOF
variant, whose z holds the rolling constraints' multipliers, runs on IDAS only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from vehicle_eom.runtime.arguments import spelled
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.integrate.idas import absolute_tolerances

if TYPE_CHECKING:
    from vehicle_eom.runtime.integrate.functions import ModelFunctions
    from vehicle_eom.runtime.integrate.options import SolverOptions


def cvodes_options(model, options: SolverOptions) -> dict:
    """The CasADi options of a CVODES integrator (BDF, Newton, the ODE's exact Jacobian)."""
    return {
        "abstol": float(absolute_tolerances(model, options)[: model.nx].min()),
        "reltol": options.rtol,
        "max_num_steps": options.max_num_steps,
        "step0": options.initial_step,
    } | ({} if options.max_step is None else {"max_step_size": float(options.max_step)})


class CvodesBackend:
    """CVODES on the ODE form of a smooth variant."""

    name = "cvodes"

    def check(self, model) -> None:
        """Refuse a variable-DOF variant (its algebraic variables are constraint multipliers)."""
        if model.variable_dof:
            idas = spelled("--backend idas", "SolverOptions(backend='idas')")
            raise ParameterError(
                f"the cvodes backend integrates smooth variants in ODE form; {model.variant} has rolling "
                f"constraints and events, which run on IDAS: use {idas}"
            )

    def integrator(
        self, functions: ModelFunctions, options: SolverOptions, grid, *, differentiable: bool = False,
        calc_ic: bool = True,
    ) -> ca.Function:  # fmt: skip
        """(x0, z0, p, u) -> (xf, zf) at grid[1:] from grid[0]; z0 is not used, zf solved from xf."""
        model = functions.model
        F = ca.integrator("cvodes", "cvodes", functions.ode(), grid[0], list(grid[1:]), cvodes_options(model, options))
        n = len(grid) - 1
        x0, z0 = ca.MX.sym("x0", model.nx), ca.MX.sym("z0", model.nz)
        p, u = ca.MX.sym("p", F.size1_in("p")), ca.MX.sym("u", F.size1_in("u"), n)
        X = F(x0=x0, p=p, u=u)["xf"]
        acc = functions.accelerations().map(n)
        Z = acc(ca.DM(np.asarray(grid[1:], dtype=float)).T, X, ca.repmat(p, 1, n), u)
        return ca.Function("cvodes_run", [x0, z0, p, u], [X, Z], ["x0", "z0", "p", "u"], ["xf", "zf"])
