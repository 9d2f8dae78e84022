"""Elements of the vehicle model, on one public base (`Element`, base.py).

An element declares its coordinates, parameters and inputs, builds its loads, states and
energy in ``to_loads(ctx)`` and gives its output columns in ``outputs(ctx)``. The package's
elements and a user's are written the same way (README, "Changing the model").
"""

from ..parameters import Parameter, param
from .base import (
    Assembly,
    Coordinate,
    Element,
    ExtraState,
    Input,
    ModelContext,
    Output,
    RollingConstraint,
    assemble,
    compact_max,
    smooth_max,
    smooth_max0,
    smooth_min,
)
from .brakes import Brakes
from .chassis import AeroDrag, Body, Gravity
from .driveline import Driveline
from .engine import ENGINES, Engine
from .hop import UnsprungMasses
from .mf61_tyre import MagicFormulaTyres
from .steering import SteeringSystem
from .suspension import Suspension
from .tyre import TYRE_LAWS, TyreLaw, Tyres, WheelTorques
from .wheels import Wheels

__all__ = [
    "AeroDrag",
    "Assembly",
    "Body",
    "Brakes",
    "Coordinate",
    "Driveline",
    "ENGINES",
    "Element",
    "Engine",
    "ExtraState",
    "Gravity",
    "Input",
    "MagicFormulaTyres",
    "ModelContext",
    "Output",
    "Parameter",
    "RollingConstraint",
    "SteeringSystem",
    "Suspension",
    "TYRE_LAWS",
    "TyreLaw",
    "Tyres",
    "UnsprungMasses",
    "WheelTorques",
    "Wheels",
    "assemble",
    "compact_max",
    "param",
    "smooth_max",
    "smooth_max0",
    "smooth_min",
]
