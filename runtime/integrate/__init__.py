"""The integration core: a plan of a run, the functions IDAS calls, IDAS itself, events, the simulator.

- plan.py: output times, breakpoints and the inputs' piece coefficients of a run;
- functions.py: the DAE, outputs and guards, compiled or interpreted; buffered.py: how they are called;
- compiled.py: C code generation and the compiled-library cache;
- options.py: the solver options (which backend, tolerances);
- backend.py: the integrator seam, one protocol and the table of backends;
- idas.py: IDAS on the DAE (the default backend); cvodes.py: CVODES on the ODE form;
- segments.py: segment-wise runs, the stepwise retry, forward sensitivities, for every backend;
- trim.py: the trimmed initial state;
- integrators.py, initial_state.py, output_stage.py: one thread's integrators, trimmed starts
  and output evaluation, each with its bounded caches;
- events.py: a variable number of DOF (the mode switching, projection); event_location.py: its
  check grid, guards and event location;
- simulator.py: the Simulator that composes them, with per-thread caches; make.py: the simulator
  a variant needs.
"""

from __future__ import annotations

import importlib

#: name -> module of runtime/integrate/ that defines it; imported at first use (PEP 562), so
#: that the backend table (backend.py) and the options are read without the numerics
_EXPORTS = {
    "EventOptions": "events",
    "Plan": "plan",
    "Simulator": "simulator",
    "SolverOptions": "options",
    "VariableDofSimulator": "events",
    "make_plan": "plan",
    "make_simulator": "make",
    "output_grid": "plan",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
