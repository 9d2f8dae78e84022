"""Numerical runtime of vehicle-eom: load generated/, simulate with IDAS, fit, sweep.

Never imports SymPy: everything symbolic was done by vehicle_eom.derive.
"""

from vehicle_eom.runtime.errors import (
    DataError,
    FitError,
    ModelFileError,
    ParameterError,
    ScenarioError,
    SimulationError,
    VehicleEOMError,
)
from vehicle_eom.runtime.model import Model, load_model

__all__ = [
    "DataError",
    "FitError",
    "Model",
    "ModelFileError",
    "ParameterError",
    "ScenarioError",
    "SimulationError",
    "VehicleEOMError",
    "load_model",
]
