"""The settings of a run's integration: `SolverOptions`, immutable and validated.

The options name the integrator backend (runtime/integrate/backend.py: IDAS by default,
CVODES on the ODE form for smooth variants) and its tolerances; the IDAS-specific
settings (linear solver, Newton coefficient, second-order sensitivity terms) are ignored
by a backend that has no such setting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicle_eom.runtime.arguments import annotated_kinds, check_fields
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.integrate.backend import Backend, resolve_backend

LINEAR_SOLVERS = ("csparse", "qr", "lapacklu")


@dataclass(frozen=True, kw_only=True)
class SolverOptions:
    """Settings of the integration (immutable, validated).

    Parameters
    ----------
    backend : str or Backend
        The integrator: "idas" (SUNDIALS IDAS on the DAE M(q) z = f, the default; forward
        sensitivities, adjoints and variable-DOF events run on it) or "cvodes" (SUNDIALS
        CVODES on the ODE form x' = [dq/dt, M(q)^-1 f], for smooth variants); or a backend
        object of one's own, or its class (runtime/integrate/backend.py: `Backend`).
    rtol, atol : float
        Relative and absolute tolerances.
    max_chunk : float
        Longest segment (s) of a segment-wise integration (sensitivities, fits).
    compiled : bool, optional
        Use C code generated from the DAE, compiled and loaded with casadi.external. Not
        given (None): the model choice's mode in the public functions (compiled unless
        ``compiled=False``), interpreted in a `Simulator` made directly.
    max_num_steps : int
        Step limit per integrator call.
    initial_step : float
        First step after each (re)start (s); IDAS's own estimate is often far too
        small after a breakpoint.
    max_step : float, optional
        Longest step of the integrator (s); None: no limit. A road with a short obstacle
        needs one shorter than the time a wheel takes to cross it, or a step may pass over
        it unseen (the obstacle is in space, so no breakpoint of the inputs marks it).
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

    backend: str | Backend = "idas"
    rtol: float = 1e-6
    atol: float = 1e-6
    max_chunk: float = 10.0
    compiled: bool | None = None
    max_num_steps: int = 20000
    initial_step: float = 1e-4
    max_step: float | None = None
    cache_size: int = 32
    second_order_correction: bool | None = None
    linear_solver: str = "csparse"
    nonlin_conv_coeff: float = 0.33

    def __post_init__(self):
        check_fields(self, annotated_kinds(SolverOptions))
        backend = resolve_backend(self.backend)  # a name of BACKENDS is kept as the name
        if not isinstance(self.backend, str):  # a class is made once, here: its simulators share the object
            object.__setattr__(self, "backend", backend)
        for name in ("rtol", "atol", "max_chunk", "initial_step", "nonlin_conv_coeff"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"solver option {name} must be a positive number, got {v!r}")
        v = self.max_step
        if v is not None and (isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0)):
            raise ParameterError(f"solver option max_step must be a positive number of seconds or None, got {v!r}")
        for name in ("max_num_steps", "cache_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ParameterError(f"solver option {name} must be a whole number >= 1, got {v!r}")
        if self.linear_solver not in LINEAR_SOLVERS:
            raise ParameterError(
                f"solver option linear_solver must be one of {', '.join(LINEAR_SOLVERS)}, got {self.linear_solver!r}"
            )

    @property
    def integrator_backend(self) -> Backend:
        """The backend object the options name."""
        return resolve_backend(self.backend)

    @property
    def backend_name(self) -> str:
        """The backend's name (``"idas"``, ``"cvodes"`` or a backend's own)."""
        return self.integrator_backend.name

    @property
    def uses_second_order(self) -> bool:
        """Whether forward sensitivities put the second-order terms into the Newton matrix."""
        if self.second_order_correction is None:
            return not self.compiled
        return bool(self.second_order_correction)
