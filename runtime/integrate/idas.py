"""SUNDIALS IDAS through CasADi, the default backend: the DAE M(q) z = f as it is exported.

`IdasBackend` builds CasADi's IDAS integrator of a run's DAE (runtime/integrate/functions.py)
on a grid, with the options of `idas_options`; IDAS computes consistent algebraic
variables at every (re)start. The failure codes of IDAS in words (`short_message`) serve
every backend's failure messages.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

if TYPE_CHECKING:
    from vehicle_eom.runtime.integrate.functions import ModelFunctions
    from vehicle_eom.runtime.integrate.options import SolverOptions

#: Nominal magnitude of states by unit (the cyclic fuel delivery, kg per stroke).
NOMINAL_SCALE = {"kg": 1e-5}


def absolute_tolerances(model, options: SolverOptions) -> np.ndarray:
    """atol per state and algebraic variable, scaled by the state's nominal magnitude.

    Every state is of order one in its SI unit except the fuel-delivery state (kg per
    stroke, about 1e-5). IDAS gets the smallest of these as its scalar tolerance (a
    per-component vector does not carry over to the forward-sensitivity system).
    """
    units = [s["unit"] for s in model.info["states"]] + [a["unit"] for a in model.info["algebraic"]]
    return np.array([options.atol * NOMINAL_SCALE.get(u, 1.0) for u in units])


def idas_options(model, options: SolverOptions, calc_ic: bool = True, step0: float | None = None) -> dict:
    """The CasADi options of an IDAS integrator."""
    return {
        "abstol": float(absolute_tolerances(model, options).min()),
        "reltol": options.rtol,
        "max_num_steps": options.max_num_steps,
        "calc_ic": calc_ic,
        "suppress_algebraic": True,
        "step0": options.initial_step if step0 is None else step0,
        "linear_solver": options.linear_solver,
        "second_order_correction": options.uses_second_order,
        "nonlin_conv_coeff": options.nonlin_conv_coeff,
    } | ({} if options.max_step is None else {"max_step_size": float(options.max_step)})


def idas_integrator(name: str, dae: ca.Function, grid, opts: dict) -> ca.Function:
    """CasADi's IDAS integrator of a DAE Function (t, x, z, p, u) -> (ode, alg, quad, zero)."""
    return ca.integrator(name, "idas", dae, grid[0], list(grid[1:]), opts)


class IdasBackend:
    """IDAS on the run DAE: every variant, forward sensitivities, adjoints, variable-DOF events."""

    name = "idas"

    def check(self, model) -> None:
        """Every variant runs on IDAS."""

    def integrator(
        self, functions: ModelFunctions, options: SolverOptions, grid, *, differentiable: bool = False,
        calc_ic: bool = True,
    ) -> ca.Function:  # fmt: skip
        """(x0, z0, p, u) -> (xf, zf) at grid[1:], from grid[0].

        ``differentiable``: the interpreted DAE without the full-Jacobian wrapper, whose
        forward derivatives are cheaper (`ModelFunctions.dae`); the same as the plain one
        when compiled.
        """
        dae = functions.dae(differentiable and not options.compiled)
        return idas_integrator("idas", dae, grid, idas_options(functions.model, options, calc_ic=calc_ic))


#: IDAS return codes in words, with what to try.
IDAS_FAILURES = {
    "IDA_TOO_MUCH_WORK": "IDAS took its step limit without reaching the next output time; raise the limit "
    "(--max-steps, SolverOptions.max_num_steps) or check for a stiff or chattering input",
    "IDA_CONV_FAIL": "IDAS's Newton iteration did not converge even with tiny steps; check the inputs and "
    "parameters, or tighten --rtol/--atol",
    "IDA_ERR_FAIL": "IDAS's error test failed repeatedly down to the smallest step; check the inputs and "
    "parameters near that time, or loosen --rtol/--atol",
    "IDA_RES_FAIL": "the model could not be evaluated (not finite: a state far out of range); check the "
    "parameters and inputs",
    "IDA_LSETUP_FAIL": "the Newton matrix could not be factorised (singular); check the parameters (masses, "
    "inertias, stiffnesses)",
    "IDA_LSOLVE_FAIL": "the Newton system could not be solved; check the parameters",
    "CV_TOO_MUCH_WORK": "CVODES took its step limit without reaching the next output time; raise the limit "
    "(SolverOptions.max_num_steps) or check for a stiff or chattering input",
    "CV_CONV_FAIL": "CVODES's Newton iteration did not converge even with tiny steps; check the inputs and "
    "parameters, or tighten the tolerances",
    "CV_ERR_FAILURE": "CVODES's error test failed repeatedly down to the smallest step; check the inputs and "
    "parameters near that time",
    "CV_RHSFUNC_FAIL": "the model could not be evaluated (not finite: a state far out of range); check the "
    "parameters and inputs",
}
#: States named in a failure message (the rest are in the error's ``state``).
KEY_STATES = ("x_c", "y_c", "z_c", "x_c_dot", "y_c_dot", "psi_dot", "delta", "phi_d_dot")


def short_message(err: BaseException) -> str:
    """The failure of a CasADi integrator error in words (the SUNDIALS code and what to try)."""
    text = str(err)
    for code, words in IDAS_FAILURES.items():
        if code in text:
            return f"{code}: {words}"
    lines = text.strip().splitlines()
    for line in reversed(lines):
        if "IDA" in line or "CV" in line or "failed" in line.lower():
            return line.strip()
    return lines[-1].strip() if lines else repr(err)
