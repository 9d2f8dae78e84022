"""Standard vehicle-dynamics test procedures on the closed-loop model (``ve.procedures``).

Each is a function returning a `ProcedureResult` (``.kpis``, ``.save(folder)``); the
command ``vehicle-eom procedure NAME`` runs them by their standard names.
"""

from vehicle_eom.runtime.procedures.avoidance import double_lane_change, sine_with_dwell
from vehicle_eom.runtime.procedures.common import ProcedureResult, SingleTrack, published_vehicle, single_track, vehicle
from vehicle_eom.runtime.procedures.handling import frequency_response, steady_state_circular, step_steer

#: command-line name -> function
PROCEDURES = {
    "steady-state-circular": steady_state_circular,
    "step-steer": step_steer,
    "frequency-response": frequency_response,
    "double-lane-change": double_lane_change,
    "sine-with-dwell": sine_with_dwell,
}

__all__ = [
    "PROCEDURES",
    "ProcedureResult",
    "SingleTrack",
    "double_lane_change",
    "published_vehicle",
    "sine_with_dwell",
    "frequency_response",
    "single_track",
    "steady_state_circular",
    "step_steer",
    "vehicle",
]
