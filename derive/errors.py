"""The package's base exception and the errors raised while deriving or exporting the model.

SymPy-free, so the runtime's exceptions derive from the same base without importing SymPy.
"""


class VehicleEOMError(Exception):
    """Base class of every error raised by vehicle-eom."""


class DerivationError(VehicleEOMError):
    """The symbolic model is inconsistent or cannot be exported; the message says why."""
