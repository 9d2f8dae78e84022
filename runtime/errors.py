"""Exceptions of vehicle-eom: one base class and one subclass per kind of failure."""

from __future__ import annotations

from vehicle_eom.derive.errors import VehicleEOMError  # the one base class, SymPy-free

__all__ = ["VehicleEOMError"]


class ModelFileError(VehicleEOMError):
    """generated/ (or a model set given by --generated) is missing, stale or unreadable."""


class ParameterError(VehicleEOMError, ValueError):
    """A parameter value or parameter file is invalid; the message names the parameter."""


class ArgumentTypeError(ParameterError, TypeError):
    """An argument of a public function has the wrong type; the message names the function and the
    argument and says what it takes. A TypeError too, so ``except TypeError`` catches it."""


class ScenarioError(VehicleEOMError, ValueError):
    """A scenario or maneuver definition is invalid; the message names the field."""


class DataError(VehicleEOMError, ValueError):
    """Measured data is invalid; the message names the file, column and row."""


class TyreFileError(DataError):
    """A tyre property file (.tir) is invalid; the message names the file, the line and the key."""


class SimulationError(VehicleEOMError):
    """The integrator failed. ``solution`` holds what was computed up to ``t_fail``.

    Attributes
    ----------
    solution : Solution
        The solution up to the last output time reached.
    t_fail : float
        Time (s) at which the integrator failed (start of the failing output interval).
    state : dict
        The last state reached, by name.
    """

    def __init__(self, message: str, solution=None, t_fail: float | None = None, state: dict | None = None):
        super().__init__(message)
        self.solution = solution
        self.t_fail = t_fail
        self.state = state or {}


class CompileCacheError(VehicleEOMError):
    """The compile cache (its folder, a library or a record in it) cannot be used safely; the message
    names the cache and the fix."""


class FitError(VehicleEOMError):
    """A parameter fit could not be set up or did not converge."""
