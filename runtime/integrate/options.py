"""The settings of a run's integration: `SolverOptions`, immutable and validated.

The options name the integrator backend (runtime/integrate/backend.py: IDAS by default,
CVODES on the ODE form for smooth variants) and its tolerances; the IDAS-specific
settings (linear solver, Newton coefficient, second-order sensitivity terms) are ignored
by a backend that has no such setting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.integrate.backend import BACKENDS

LINEAR_SOLVERS = ("csparse", "qr", "lapacklu")


@dataclass(frozen=True, kw_only=True)
class SolverOptions:
    """Settings of the integration (immutable, validated).

    Parameters
    ----------
    backend : str
        The integrator: "idas" (SUNDIALS IDAS on the DAE M(q) z = f, the default; forward
        sensitivities, adjoints and variable-DOF events run on it) or "cvodes" (SUNDIALS
        CVODES on the ODE form x' = [dq/dt, M(q)^-1 f], for smooth variants).
    rtol, atol : float
        Relative and absolute tolerances.
    max_chunk : float
        Longest segment (s) of a segment-wise integration (sensitivities, fits).
    compiled : bool
        Use C code generated from the DAE, compiled and loaded with casadi.external.
    max_num_steps : int
        Step limit per integrator call.
    initial_step : float
        First step after each (re)start (s); IDAS's own estimate is often far too
        small after a breakpoint.
    cache_size : int
        Number of integrators kept per thread.
    second_order_correction : bool, optional
        IDAS forward sensitivities: put the second-derivative terms into the Newton matrix
        of the augmented system (IDAS option). Default: on when interpreted; off when
        compiled. On when compiled builds a larger library that carries them.
    linear_solver : str
        CasADi linear solver plugin of IDAS's Newton iteration: "csparse" (sparse LU,
        default), "qr" (sparse QR) or "lapacklu" (dense LU). Forward sensitivities solve
        with it once per direction and Newton iteration; sparse LU is the fastest here.
    nonlin_conv_coeff : float
        IDAS's safety factor of the Newton convergence test (its default is 0.33).
    """

    backend: str = "idas"
    rtol: float = 1e-6
    atol: float = 1e-6
    max_chunk: float = 10.0
    compiled: bool = False
    max_num_steps: int = 20000
    initial_step: float = 1e-4
    cache_size: int = 32
    second_order_correction: bool | None = None
    linear_solver: str = "csparse"
    nonlin_conv_coeff: float = 0.33

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise ParameterError(f"solver option backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        for name in ("rtol", "atol", "max_chunk", "initial_step", "nonlin_conv_coeff"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"solver option {name} must be a positive number, got {v!r}")
        for name in ("max_num_steps", "cache_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ParameterError(f"solver option {name} must be a whole number >= 1, got {v!r}")
        if self.linear_solver not in LINEAR_SOLVERS:
            raise ParameterError(
                f"solver option linear_solver must be one of {', '.join(LINEAR_SOLVERS)}, got {self.linear_solver!r}"
            )

    @property
    def uses_second_order(self) -> bool:
        """Whether forward sensitivities put the second-order terms into the Newton matrix."""
        if self.second_order_correction is None:
            return not self.compiled
        return bool(self.second_order_correction)
