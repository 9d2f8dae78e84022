"""Errors raised while deriving or exporting the model."""

from ..runtime.errors import VehicleEOMError


class DerivationError(VehicleEOMError):
    """The symbolic model is inconsistent or cannot be exported; the message says why."""
