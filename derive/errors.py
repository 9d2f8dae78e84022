"""Errors raised while deriving or exporting the model."""


class DerivationError(Exception):
    """The symbolic model is inconsistent or cannot be exported; the message says why."""
