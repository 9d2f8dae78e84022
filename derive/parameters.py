"""What a model parameter is: name, unit, meaning, default, source and allowed range.

Each element declares its own parameters (derive/elements/); the parameter table of a
variant is assembled from its elements (`derive.elements.base.assemble`), and a model
set's table, the union over its variants, is written to its manifest.json.

The paper (Gramenova-Angelova & Ivanova) gives the structure of the model but no
parameter values. The package's defaults describe a plausible light diesel passenger car
(about 1.4 t, 1.9 l direct-injection diesel, five-speed manual gearbox, rear-wheel drive
by default). Each value carries the reason it was chosen. Names follow the paper's
symbols where it has one (m, w_x, w_y, c_ok, beta_ok, I_theta, I_d, i_p, a1..a6,
b1..b6, k, a_i, q0, q1, alpha, f_r, mu) and the README's geometry names otherwise.

Everything is in SI units. The only exception is inherited from the paper: the
full-load curve (eq 14) and the straight partial characteristics (eq 13) take the
crank speed in rpm, so their coefficients are per rpm; see ``a_fl1..a_fl3`` and ``k``.

Every physical parameter has a finite allowed range, wide enough for any road vehicle and
narrow enough to catch a slip of units (mu = 1e6, a mass in grams); the coefficients of the
engine maps (a1..a6, b1..b6, a_fl1..a_fl3, k, a_i, q1) are regression coefficients of
either sign and have none.

The tyres of the Magic Formula 6.1 variants add 170 parameters per axle, ``front.NAME`` and
``rear.NAME``, declared in derive/tyre_parameters.py (whose docstring lists the names); their
fitted coefficients are regression coefficients too.

Plain data, SymPy-free; `derive.symbols` turns a table into SymPy symbols.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Parameter:
    """One named model parameter.

    Parameters
    ----------
    name : str
        Identifier used everywhere (symbols, manifest, TOML files, CSV headers).
    unit : str
        SI unit (or the paper's unit where a map is defined per rpm).
    description : str
        What the value means physically.
    default : float
        Default value, in ``unit``.
    source : str
        Where the default comes from.
    low, high : float
        Allowed range, checked when a parameter file is loaded. Bounds are inclusive
        unless ``strict_low`` is set.
    strict_low : bool
        If true the value must be strictly greater than ``low`` (masses, stiffnesses
        that appear in denominators, ...).
    """

    name: str
    unit: str
    description: str
    default: float
    source: str
    low: float = -math.inf
    high: float = math.inf
    strict_low: bool = False


INF = math.inf
#: Sources shared by the elements' declarations.
CAR = "assumed: typical 1.4 t C-segment diesel car"
INERTIA = "assumed: typical C-segment car, cf. Heydinger et al., SAE 1999-01-1336"
NUMERICAL = "numerical regularisation, small against the physical scale"


def param(name, unit, description, default, source, low=-INF, high=INF, strict_low=False) -> Parameter:
    """A `Parameter` with its default as a float (the elements' short form)."""
    return Parameter(name, unit, description, float(default), source, low, high, strict_low)
