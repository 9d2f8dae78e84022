"""Force elements of the vehicle model; each returns loads for the equations of motion."""

from .base import ExtraState, ForceElement, ModelContext, RollingConstraint
from .brakes import Brakes
from .chassis import AeroDrag, Gravity
from .driveline import Driveline
from .engine import ENGINES, Engine
from .mf61_tyre import MagicFormulaTyres
from .steering import SteeringSystem
from .suspension import Suspension
from .tyre import TYRE_LAWS, Tyres, WheelTorques

__all__ = [
    "AeroDrag",
    "Brakes",
    "Driveline",
    "ENGINES",
    "Engine",
    "ExtraState",
    "ForceElement",
    "Gravity",
    "MagicFormulaTyres",
    "ModelContext",
    "RollingConstraint",
    "SteeringSystem",
    "Suspension",
    "TYRE_LAWS",
    "Tyres",
    "WheelTorques",
]
