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
- simulator.py: the Simulator that composes them, with per-thread caches.
"""

from __future__ import annotations

from vehicle_eom.runtime.integrate.events import EventOptions, VariableDofSimulator
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.integrate.plan import Plan, make_plan, output_grid
from vehicle_eom.runtime.integrate.simulator import Simulator

__all__ = [
    "EventOptions",
    "Plan",
    "Simulator",
    "SolverOptions",
    "VariableDofSimulator",
    "make_plan",
    "make_simulator",
    "output_grid",
]


def make_simulator(model, options: SolverOptions | None = None, events: EventOptions | None = None) -> Simulator:
    """The simulator a variant needs: `VariableDofSimulator` for a ``-vdof`` variant, else `Simulator`."""
    if model.variable_dof:
        return VariableDofSimulator(model, options, events)
    return Simulator(model, options)
