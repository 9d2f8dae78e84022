"""The simulator a variant needs (`make_simulator`): one place that picks the smooth or the variable-DOF one."""

from __future__ import annotations

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.integrate.events import EventOptions, VariableDofSimulator
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.integrate.simulator import Simulator


@checked(options=(SolverOptions, None), events=(EventOptions, None))
def make_simulator(model, options: SolverOptions | None = None, events: EventOptions | None = None) -> Simulator:
    """The simulator a variant needs: `VariableDofSimulator` for a ``-vdof`` variant, else `Simulator`."""
    if model.variable_dof:
        return VariableDofSimulator(model, options, events)
    return Simulator(model, options)
