"""Tyre forces in the road plane (eq 8-10) and the self-aligning moment.

Slip of wheel i from its centre velocity in its own heading (eq 8-9), with the
max(|v_x|, v_eps) of the paper replaced by the smooth sqrt(v_x^2 + v_eps^2):

    kappa_i = (r_w * dgamma_i/dt - v_x,i) / sqrt(v_x,i^2 + v_eps^2)
    tan(alpha_i) = v_y,i / sqrt(v_x,i^2 + v_eps^2)

Combined slip is isotropic: s = (kappa, tan alpha), sigma = |s| (regularised by
sigma_eps), and the resultant is F = mu_i * N * g(sigma) with a shape function
0 <= g < 1, directed along (kappa, -tan alpha). Hence eq 10, Fx^2 + Fy^2 <= (mu N)^2,
holds for every input, and the resultant is exactly opposite to the slip velocity
(v_x - r_w dgamma/dt, v_y) of the wheel-centre velocity and the rolling radius, so it
opposes sliding. The force acts on the car at the contact point and on the wheel's
spin through the rolling radius r_w (torque -r_w Fx about the axle). Shape functions:

- ``mf``: g = sin(C atan(B sigma - E (B sigma - atan(B sigma)))), Pacejka's
  Magic Formula applied to the combined slip magnitude (similarity method);
- ``tanh``: g = tanh(K_s sigma / mu), a smooth saturating brush-type law whose slope
  at zero is K_s per unit load.

The friction at wheel i is mu_i = mu * mu_fl (mu_fr, mu_rl, mu_rr): the road's mu times
the wheel's friction-factor input (1 by default), so a road can give each wheel its own
friction (split-mu, a wet patch, a mu step). A shape function sees mu_i as its ``mu``.

To add a tyre law, register a `TyreLaw` (the function g(sigma, p) and the parameters it
declares) in ``TYRE_LAWS`` under the short name that variant names use (``a1-NAME``), or
write a model file with a tyre element of your own (README, "Changing the model").

With rolling constraints (the variable-DOF variants), each wheel also has the sliding
velocity of its contact point along its heading,

    vs_i = r_w dgamma_i/dt - heading_i . v(P_i)   (= r_w dgamma_i/dt - v_x,i but for
                                                  terms in the pitch and roll rates)

and a mode input mode_i. Rolling (mode_i = 1): the constraint vs_i = 0 holds and the
longitudinal force is its multiplier lambda_i, applied at the contact point like the tyre
force, so the constraint force does no work (its power is -lambda_i vs_i = 0).
Slipping (mode_i = 0): the slip law above gives Fx_i. The lateral force always comes
from the slip law.

The lateral force acts a pneumatic trail t_p behind the contact point, which gives the
self-aligning moment -t_p * Fy about the road normal; at the front the caster trail t_c
adds to it about the kingpin (the paper's steering stabilising moments, eq 11).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp
from sympy.physics.mechanics import Force, Torque

from ..corners import CORNERS
from ..errors import DerivationError
from ..parameters import NUMERICAL, Parameter, param
from .base import Declared, Element, Input, ModelContext, Output, RollingConstraint
from .brakes import OMEGA_EPS

#: every combined-slip tyre law (eq 8-10)
TYRE_PARAMETERS: tuple[Parameter, ...] = (
    param("mu", "-", "tyre-road friction coefficient (eq 10)", 0.9, "dry asphalt", 0, 3.0, True),
    param("sigma_eps", "-", "regularisation of the combined slip magnitude", 1e-4, NUMERICAL, 0, 0.1, True),
    param("t_p", "m", "pneumatic trail (self-aligning moment)", 0.03, "typical, Pacejka (2012) ch. 1", 0, 0.5),
)

#: the slips of every tyre (eq 8-9) and the caster trail
SLIP_PARAMETERS: tuple[Parameter, ...] = (
    param("v_eps", "m/s", "regularising speed of eq 8-9, max(|v_x|, v_eps) smoothed", 0.2, NUMERICAL, 0, 10.0, True),
    param("t_c", "m", "caster trail of the front wheels", 0.02, "typical passenger car", 0, 0.5),
)

#: the Magic Formula law ``mf``
MF_PARAMETERS: tuple[Parameter, ...] = (
    param(
        "B_mf",
        "-",
        "Magic Formula stiffness factor B",
        12.0,
        "gives about 15 N/N/rad cornering stiffness with C_mf and mu, cf. Pacejka (2012) ch. 4",
        0,
        1000.0,
        True,
    ),
    param("C_mf", "-", "Magic Formula shape factor C", 1.4, "Pacejka (2012), passenger-car lateral", 0, 2.0, True),
    param("E_mf", "-", "Magic Formula curvature factor E", 0.2, "Pacejka (2012), passenger-car range", -10.0, 1.0),
)

#: the tanh law ``tanh``
TANH_PARAMETERS: tuple[Parameter, ...] = (
    param(
        "K_s",
        "1/rad",
        "slip stiffness per unit load of the tanh tyre law",
        15.0,
        "typical cornering stiffness of a passenger-car tyre, cf. Rajamani (2012) ch. 2",
        0,
        1000.0,
        True,
    ),
)

#: the rolling constraints of the variable-DOF variants
CONSTRAINT_PARAMETERS: tuple[Parameter, ...] = (
    param(
        "tau_c",
        "s",
        "time constant of the drift stabilisation of the rolling constraints (variable-DOF variants)",
        0.01,
        "numerical: a fraction of the tyre relaxation time, Baumgarte (1972)",
        0,
        10.0,
        True,
    ),
)

#: rolling resistance (eq 6)
ROLLING_RESISTANCE_PARAMETERS: tuple[Parameter, ...] = (
    param(
        "f_r", "-", "rolling-resistance coefficient (eq 6)", 0.012, "radial tyre on asphalt, Gillespie (2021)", 0, 0.1
    ),
)

#: The road's friction factor under each wheel, read by every tyre element.
ROAD_INPUTS: tuple[Input, ...] = tuple(
    Input(
        f"mu_{c.suffix}",
        "-",
        f"friction factor of the road under the {c.axle}-{c.side} wheel (multiplies mu; default 1)",
    )
    for c in CORNERS
)
#: Inputs of the variable-DOF variants: the mode of each wheel's rolling constraint, set by
#: the runtime's event handling (1 rolling, 0 slipping).
MODE_INPUTS: tuple[Input, ...] = tuple(
    Input(f"mode{c.index}", "-", f"mode of wheel {c.index}: 1 rolling (constraint on), 0 slipping", scenario=False)
    for c in CORNERS
)


def slip_outputs(ctx: ModelContext) -> list[Output]:
    """Fx, Fy, kappa and alpha of every wheel: the output columns every tyre element gives."""
    rows = (
        ("Fx", "N", "longitudinal tyre force of wheel {i} ({w}), in its heading"),
        ("Fy", "N", "lateral tyre force of wheel {i} ({w}), in its heading"),
        ("kappa", "-", "slip ratio of wheel {i} ({w})"),
        ("alpha", "rad", "slip angle of wheel {i} ({w})"),
    )
    return [
        Output(f"{name}{c.index}", ctx.quantity(f"{name}{c.index}"), unit, text.format(i=c.index, w=c.label))
        for name, unit, text in rows
        for c in CORNERS
    ]


def magic_formula(sigma, p):
    Bs = p["B_mf"] * sigma
    return sp.sin(p["C_mf"] * sp.atan(Bs - p["E_mf"] * (Bs - sp.atan(Bs))))


def tanh_law(sigma, p):
    return sp.tanh(p["K_s"] * sigma / p["mu"])


@dataclass(frozen=True)
class TyreLaw:
    """A shape function g(sigma, p) of the combined slip magnitude and the parameters it declares."""

    shape: Callable
    parameters: tuple[Parameter, ...] = ()


#: Shape functions of the combined slip magnitude, by the short name of the variant names
#: (``a1-mf``, ``a2-tanh``). A plain function g(sigma, p) may stand for a `TyreLaw`: it may
#: then use the parameters of the package's laws.
TYRE_LAWS = {"mf": TyreLaw(magic_formula, MF_PARAMETERS), "tanh": TyreLaw(tanh_law, TANH_PARAMETERS)}


def tyre_law(name: str) -> TyreLaw:
    """The registered law ``name`` as a `TyreLaw`."""
    if name not in TYRE_LAWS:
        raise DerivationError(
            f"unknown tyre law {name!r}; registered laws: {', '.join(sorted(TYRE_LAWS))} "
            "(register a TyreLaw(g, parameters) in vehicle_eom.derive.elements.tyre.TYRE_LAWS)"
        )
    law = TYRE_LAWS[name]
    if isinstance(law, TyreLaw):
        return law
    return TyreLaw(law, MF_PARAMETERS + TANH_PARAMETERS)


def wheel_slips(ctx: ModelContext, i: int) -> tuple:
    """(v_x, kappa, tan alpha, alpha) of wheel i, each a named quantity (eq 8-9).

    From the wheel centre's velocity in its own heading and lateral direction, with the
    paper's max(|v_x|, v_eps) replaced by the smooth sqrt(v_x^2 + v_eps^2); every tyre law
    of the model takes its slips from here.
    """
    p, s, w = ctx.p, ctx.sym, ctx.kin.wheels[i]
    v_W = w.centre.vel(ctx.kin.N)
    vx = ctx.define(f"vx_w{i}", v_W.dot(w.heading), "m/s", f"longitudinal velocity of wheel centre {i}")
    vy = ctx.define(f"vy_w{i}", v_W.dot(w.lateral), "m/s", f"lateral velocity of wheel centre {i}")
    vden = sp.sqrt(vx**2 + p["v_eps"] ** 2)  # eq 8-9, smooth max(|v_x|, v_eps)
    kappa = ctx.define(
        f"kappa{i}", (p["r_w"] * s.speed(f"gamma{i}") - vx) / vden, "-", f"longitudinal slip ratio of wheel {i} (eq 8)"
    )
    tan_a = ctx.define(f"tan_alpha{i}", vy / vden, "-", f"tangent of the slip angle of wheel {i} (eq 9)")
    alpha = ctx.define(f"alpha{i}", sp.atan(tan_a), "rad", f"slip angle of wheel {i} (eq 9)")
    return vx, kappa, tan_a, alpha


class Tyres(Element):
    """Combined-slip tyres of one law (module docstring), optionally with rolling constraints."""

    name = "tyres"

    def __init__(self, law: str = "mf", rolling_constraints: bool = False):
        self.law = law
        self._law = tyre_law(law)
        self.rolling_constraints = rolling_constraints

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        extra = CONSTRAINT_PARAMETERS if self.rolling_constraints else ()
        return TYRE_PARAMETERS + SLIP_PARAMETERS + self._law.parameters + extra

    @property
    def inputs(self) -> tuple[Input, ...]:
        return ROAD_INPUTS + (MODE_INPUTS if self.rolling_constraints else ())

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin, s = ctx.p, ctx.kin, ctx.sym
        N = kin.N
        shape = self._law.shape
        loads = []
        for corner in CORNERS:
            i, w = corner.index, kin.wheels[corner.index]
            _, kappa, tan_a, _ = wheel_slips(ctx, i)
            sigma = ctx.define(
                f"sigma{i}",
                sp.sqrt(kappa**2 + tan_a**2 + p["sigma_eps"] ** 2),
                "-",
                f"combined slip magnitude of wheel {i}",
            )
            # the road's friction at this wheel: mu times the wheel's friction factor (split-mu, a patch)
            at_wheel = Declared("parameter", {**p, "mu": p["mu"] * ctx.u[f"mu_{corner.suffix}"]})
            F = ctx.define(
                f"F{i}",
                at_wheel["mu"] * ctx.quantity(f"N{i}") * shape(sigma, at_wheel),
                "N",
                f"resultant tyre force of wheel {i} (eq 10: F <= mu N)",
            )
            if self.rolling_constraints:
                Fx_slip = ctx.define(f"Fx_slip{i}", F * kappa / sigma, "N", f"slip-law longitudinal force of wheel {i}")
                vs = ctx.define(
                    f"vs{i}",
                    p["r_w"] * s.speed(f"gamma{i}") - w.contact_knuckle.vel(N).dot(w.heading),
                    "m/s",
                    f"longitudinal sliding velocity of wheel {i}'s contact point (0 while rolling)",
                )
                mode, lam = ctx.u[f"mode{i}"], sp.Symbol(f"lambda{i}", real=True)
                ctx.constraints.append(RollingConstraint(f"rolling{i}", vs, lam, mode))
                Fx = ctx.define(
                    f"Fx{i}",
                    mode * lam + (1 - mode) * Fx_slip,
                    "N",
                    f"longitudinal tyre force of wheel {i}: the multiplier when rolling, the slip law when slipping",
                )
            else:
                Fx = ctx.define(f"Fx{i}", F * kappa / sigma, "N", f"longitudinal tyre force of wheel {i}")
            Fy = ctx.define(f"Fy{i}", -F * tan_a / sigma, "N", f"lateral tyre force of wheel {i}")
            # the force acts on the car at the contact point and on the wheel's spin with
            # the rolling radius: -r_w Fx about the axle, reacted by the knuckle
            loads.append(Force(w.contact_knuckle, Fx * w.heading + Fy * w.lateral))
            loads.append(Torque(w.frame, -p["r_w"] * Fx * w.knuckle.y))
            loads.append(Torque(w.knuckle, p["r_w"] * Fx * w.knuckle.y))
            trail = p["t_p"] + (p["t_c"] if corner.front else 0)
            about = "the road normal and kingpin" if corner.front else "the road normal"
            Mz = ctx.define(f"Mz{i}", -trail * Fy, "N*m", f"aligning moment of wheel {i} about {about}")
            loads.append(Torque(w.knuckle, Mz * N.z))
        return loads

    def outputs(self, ctx: ModelContext) -> list[Output]:
        out = slip_outputs(ctx)
        if self.rolling_constraints:  # modes, number of DOF, sliding velocities
            labels = {f"mode{c.index}": f"mode of wheel {c.index} ({c.label}): 1 rolling, 0 slipping" for c in CORNERS}
            out += [Output(c.mode.name, c.mode, "-", labels[c.mode.name]) for c in ctx.constraints]
            n_dof = len(ctx.sym.coordinates) - sum(c.mode for c in ctx.constraints)
            out.append(Output("n_dof", n_dof, "-", "number of degrees of freedom"))
            out += [
                Output(
                    f"vs{c.index}",
                    ctx.quantity(f"vs{c.index}"),
                    "m/s",
                    f"sliding velocity of wheel {c.index} ({c.label})",
                )
                for c in CORNERS
            ]
        return out


class WheelTorques(Element):
    """Rolling resistance f_r N_i r_w, opposing spin (eq 6; the brakes are brakes.py's).

    sign(dgamma/dt) is smoothed as tanh(dgamma/dt / omega_eps). Rolling resistance is a
    moment from the road on the wheel. ``rolling_resistance=False`` leaves f_r out, for a
    tyre that has its own rolling-resistance moment (the Magic Formula's My,
    derive/elements/mf61_tyre.py).
    """

    name = "wheel_torques"

    def __init__(self, rolling_resistance: bool = True):
        self.rolling_resistance = rolling_resistance

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        return ROLLING_RESISTANCE_PARAMETERS + (OMEGA_EPS,) if self.rolling_resistance else ()

    def to_loads(self, ctx: ModelContext) -> list:
        if not self.rolling_resistance:
            return []
        p, kin, s = ctx.p, ctx.kin, ctx.sym
        loads = []
        for i in (c.index for c in CORNERS):
            w = kin.wheels[i]
            sgn = sp.tanh(s.speed(f"gamma{i}") / p["omega_eps"])
            M_r = ctx.define(
                f"M_r{i}",
                p["f_r"] * ctx.quantity(f"N{i}") * p["r_w"] * sgn,
                "N*m",
                f"rolling-resistance moment of wheel {i} (eq 6)",
            )
            loads.append(Torque(w.frame, -M_r * w.knuckle.y))
        return loads
