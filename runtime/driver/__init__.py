"""A closed-loop driver inside the vehicle's DAE, and the paths it follows (see `closed_loop`)."""

from vehicle_eom.runtime.driver.closed_loop import (
    DRIVER_PARAMETERS,
    ClosedLoop,
    closed_loop_model,
    default_driver_parameters,
    driver_defaults,
    gear_for_speed,
)
from vehicle_eom.runtime.driver.paths import (
    Circle,
    LaneChange,
    ObstacleAvoidance,
    Path,
    Straight,
    Table,
    double_lane_change,
)

__all__ = [
    "DRIVER_PARAMETERS",
    "Circle",
    "ClosedLoop",
    "LaneChange",
    "ObstacleAvoidance",
    "Path",
    "Straight",
    "Table",
    "closed_loop_model",
    "default_driver_parameters",
    "double_lane_change",
    "driver_defaults",
    "gear_for_speed",
]
