"""Magic Formula 6.1 / PAC2002 tyres in the model (the variants ``a1-mf61``, ``a2-mf61``, ...).

At each wheel the equations of derive/mf61.py (Pacejka 2012, section 4.3.2) give the
steady combined-slip forces and moments in the model's ISO 8855 axes (``mf61.iso8855``),
evaluated at

- the model's own slips, eq 8-9 regularised at standstill as derive/elements/tyre.py does:
  kappa_i = (r_w dgamma_i/dt - v_x,i) / sqrt(v_x,i^2 + v_eps^2), alpha_i = atan(v_y,i /
  sqrt(v_x,i^2 + v_eps^2)); with relaxation the relaxed slips kappa_r,i and alpha_r,i instead;
- the normal load N_i (eq 7), the axle's inflation pressure INFLPRES and the wheel's
  inclination incl_i, the speed v_x,i of the wheel centre (MF's low-speed fade below VXLOW,
  the slip speed of the friction decay, My's speed terms).

The coefficients are the parameters ``front.NAME`` (wheels 1, 2) and ``rear.NAME`` (3, 4) of
derive/tyre_parameters.py; the road's friction factor under wheel i (the input mu_fl,
mu_fr, mu_rl or mu_rr, default 1) multiplies its LMUX and LMUY. ``side`` says which side
the coefficients describe: a wheel on the other side is the mirror image (the sign of
``mf61.iso8855`` is side on the left wheels and -side on the right ones); ``pac2002`` is
the PAC2002 weight of ``mf61.steady_state``.

Inclination (no suspension kinematics in the model): the wheel leans with the body, and a
static camber and a camber gain per axle add to it,

    incl_i = asin(y_i . n) + camber_gain phi -+ camber       (- left wheels, + right)

with y_i the wheel's spin axis and n the road normal, so incl_i is ISO's inclination (a
rotation about the wheel's x axis, top towards -y); asin(y_i . n) is the body's roll and,
on a steered wheel, the pitch times sin(delta). A negative camber tilts the top inwards.

Loads, each where the existing tyre element puts its own: Fx, Fy at the contact point
(a point of the knuckle), -r_w Fx on the wheel's spin reacted by the knuckle; the aligning
moment Mz_tyre about the road normal on the knuckle, with -t_c Fy of the caster trail at
the front (the steering's stabilising moment, eq 11); the overturning moment Mx on the
knuckle about the wheel's heading (the model has no tyre or suspension roll freedom of
its own, so it goes into the body); the rolling-resistance moment My about the spin axis
on the wheel, in place of f_r N r_w (the element WheelTorques leaves f_r out then).

Relaxation (``relaxation=True``): per wheel two first-order states,

    d(kappa_r)/dt = V (kappa - kappa_r) / sigma_kappa,  d(alpha_r)/dt = V (alpha - alpha_r) / sigma_alpha,

V = sqrt(v_x^2 + v_eps^2) (so the rate stays finite at standstill), sigma from
``mf61.relaxation_lengths`` at the wheel's load (PAC2002's PTX/PTY form, at least 2 cm).
The forces take kappa_t = kappa_r + f (kappa - kappa_r) and the same for alpha, with the
low-speed blend f = 1 - tanh(2 (v_x / VXLOW)^2) (``mf61.low_speed_factor``): 1 at
standstill, where the relaxed tyre would otherwise be an undamped spring that keeps a
stopped car rocking (MF-Tyre damps it below VXLOW for the same reason), and 0 to machine
precision from 3 VXLOW on. The trim starts the states at their steady value
(kappa_r = kappa, alpha_r = alpha).

Building the expressions: the tyre's equations are written once for a generic wheel in
placeholder symbols, reduced by common-subexpression elimination, and each wheel gets the
reduced list with its own symbols, each intermediate a named quantity ``mf<i>_<k>``. So
the derivation is cheap and the CasADi graph and equations.md stay small.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp
from sympy.physics.mechanics import Force, Torque

from .. import mf61
from ..corners import CORNERS
from ..parameters import Parameter
from ..tyre_parameters import TYRE_PARAMETER_ROWS, parameter_name
from .base import Element, ModelContext, Output
from .tyre import ROAD_INPUTS, SLIP_PARAMETERS, slip_outputs, wheel_slips

#: the 170 parameters per axle, front.NAME and rear.NAME (derive/tyre_parameters.py)
MF61_PARAMETERS: tuple[Parameter, ...] = tuple(Parameter(*row) for row in TYRE_PARAMETER_ROWS)

SYMPY = mf61.Math.of(sp)
#: the generic wheel's inputs, in the order ``_generic`` takes them
_INPUTS = ("kappa", "alpha", "Fz", "gamma", "p", "vx", "w", "s")
#: the results each wheel defines as named quantities
_RESULTS = ("Fx", "Fy", "Mz", "Mx", "My")
_COEFF_NAMES = mf61.COEFFICIENTS + mf61.RELAXATION


@lru_cache(maxsize=2)
def _generic(relaxation: bool) -> tuple:
    """(placeholders, replacements, results) of a generic wheel, reduced by ``sympy.cse``.

    The placeholders are one symbol per input of ``_INPUTS`` and per coefficient; the
    results are Fx, Fy, Mz, Mx, My (and sigma_kappa, sigma_alpha with relaxation). Pure in
    its argument, so it is computed once per process.
    """
    x = {n: sp.Symbol(f"_{n}", real=True) for n in _INPUTS}
    c = {n: sp.Symbol(f"_c_{n}", real=True) for n in _COEFF_NAMES}
    out = mf61.iso8855(SYMPY, c, x["kappa"], x["alpha"], x["Fz"], x["gamma"], x["p"], x["vx"], fmt=x["w"], sign=x["s"])
    exprs = [out[k] for k in _RESULTS]
    if relaxation:
        # the lengths are the file's, on the file's side: |gamma| does not change under the mirror
        exprs += list(mf61.relaxation_lengths(SYMPY, c, x["Fz"], x["gamma"]))
    names = (f"_t{k}" for k in range(10**6))
    replacements, reduced = sp.cse(exprs, symbols=(sp.Symbol(n, real=True) for n in names), order="none")
    return x, c, tuple(replacements), tuple(reduced)


class MagicFormulaTyres(Element):
    """The tyres of the mf61 variants: Magic Formula 6.1 / PAC2002 forces and moments (module docstring)."""

    name = "mf61_tyres"
    parameters = SLIP_PARAMETERS + MF61_PARAMETERS
    inputs = ROAD_INPUTS

    def __init__(self, relaxation: bool = False):
        self.relaxation = relaxation

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin, s = ctx.p, ctx.kin, ctx.sym
        N = kin.N
        phi = s.coord("phi")
        x, c, replacements, reduced = _generic(self.relaxation)
        loads = []
        for corner in CORNERS:
            i, w = corner.index, kin.wheels[corner.index]
            axle, left = corner.axle, corner.left
            P = {n: p[parameter_name(axle, n)] for n in (*_COEFF_NAMES, "INFLPRES", "side", "pac2002")}
            # the road's friction factor under this wheel scales its friction coefficients
            road = ctx.u[f"mu_{corner.suffix}"]
            P["LMUX"], P["LMUY"] = P["LMUX"] * road, P["LMUY"] * road
            vx, kappa, _, alpha = wheel_slips(ctx, i)
            camber = p[parameter_name(axle, "camber")]
            incl = ctx.define(
                f"incl{i}",
                sp.asin(w.knuckle.y.dot(N.z))
                + p[parameter_name(axle, "camber_gain")] * phi
                + (-camber if left else camber),
                "rad",
                f"inclination of wheel {i} (ISO: about its x axis, top towards -y)",
            )
            if self.relaxation:
                kappa_r = sp.Symbol(f"kappa_r{i}", real=True)  # the states added below
                alpha_r = sp.Symbol(f"alpha_r{i}", real=True)
                # below VXLOW the relaxed slips blend into the instantaneous ones (no undamped
                # tyre spring at standstill); above 3 VXLOW the blend is 0 to machine precision
                fade = ctx.define(
                    f"relax_fade{i}",
                    1 - mf61.low_speed_factor(SYMPY, vx, P["VXLOW"]),
                    "-",
                    f"low-speed blend of wheel {i}'s relaxed slips into the instantaneous ones",
                )
                kappa_in = ctx.define(
                    f"kappa_t{i}", kappa_r + fade * (kappa - kappa_r), "-", f"slip ratio tyre {i}'s forces use"
                )
                alpha_in = ctx.define(
                    f"alpha_t{i}", alpha_r + fade * (alpha - alpha_r), "rad", f"slip angle tyre {i}'s forces use"
                )
            else:
                kappa_in, alpha_in = kappa, alpha
            bind = {
                x["kappa"]: kappa_in,
                x["alpha"]: alpha_in,
                x["Fz"]: ctx.quantity(f"N{i}"),
                x["gamma"]: incl,
                x["p"]: P["INFLPRES"],
                x["vx"]: vx,
                x["w"]: P["pac2002"],
                x["s"]: P["side"] if left else -P["side"],
            }
            bind.update({c[n]: P[n] for n in _COEFF_NAMES})
            for k, (t, e) in enumerate(replacements):
                bind[t] = ctx.define(f"mf{i}_{k}", e.xreplace(bind), "", f"Magic Formula term {k} of wheel {i}")
            res = [e.xreplace(bind) for e in reduced]
            Fx = ctx.define(f"Fx{i}", res[0], "N", f"longitudinal tyre force of wheel {i} (MF 6.1)")
            Fy = ctx.define(f"Fy{i}", res[1], "N", f"lateral tyre force of wheel {i} (MF 6.1)")
            Mz_t = ctx.define(f"Mz_tyre{i}", res[2], "N*m", f"aligning moment of tyre {i} (MF 6.1)")
            Mx = ctx.define(f"Mx{i}", res[3], "N*m", f"overturning moment of tyre {i} (MF 6.1)")
            My = ctx.define(f"My{i}", res[4], "N*m", f"rolling-resistance moment of tyre {i} (MF 6.1)")
            if self.relaxation:
                V = sp.sqrt(vx**2 + p["v_eps"] ** 2)
                s_k = ctx.define(f"sigma_kappa{i}", res[5], "m", f"longitudinal relaxation length of tyre {i}")
                s_a = ctx.define(f"sigma_alpha{i}", res[6], "m", f"lateral relaxation length of tyre {i}")
                ctx.add_state(
                    kappa_r.name, V * (kappa - kappa_r) / s_k, "-", f"relaxed slip ratio of wheel {i} (first order)"
                )
                ctx.add_state(
                    alpha_r.name, V * (alpha - alpha_r) / s_a, "rad", f"relaxed slip angle of wheel {i} (first order)"
                )
            loads.append(Force(w.contact_knuckle, Fx * w.heading + Fy * w.lateral))
            loads.append(Torque(w.frame, -p["r_w"] * Fx * w.knuckle.y + My * w.knuckle.y))
            loads.append(Torque(w.knuckle, p["r_w"] * Fx * w.knuckle.y))
            Mz = Mz_t - p["t_c"] * Fy if corner.front else Mz_t
            about = "the road normal and kingpin" if corner.front else "the road normal"
            Mz = ctx.define(f"Mz{i}", Mz, "N*m", f"aligning moment of wheel {i} about {about}")
            loads.append(Torque(w.knuckle, Mz * N.z + Mx * w.heading))
        return loads

    def outputs(self, ctx: ModelContext) -> list:
        rows = (
            ("incl", "rad", "inclination of wheel {i} ({w}), ISO: about its heading, top towards -y"),
            ("Mx", "N*m", "overturning moment of tyre {i} ({w}), about its heading"),
            ("My", "N*m", "rolling-resistance moment of tyre {i} ({w}), about its spin axis"),
            ("Mz_tyre", "N*m", "aligning moment of tyre {i} ({w}), about the road normal"),
        )
        return slip_outputs(ctx) + [
            Output(f"{name}{c.index}", ctx.quantity(f"{name}{c.index}"), unit, text.format(i=c.index, w=c.label))
            for name, unit, text in rows
            for c in CORNERS
        ]
