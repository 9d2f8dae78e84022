"""Magic Formula 6.1 (and PAC2002) steady-state tyre forces, written once for any math backend.

The equations of Pacejka, *Tire and Vehicle Dynamics*, 3rd ed., 2012, section 4.3.2
(eq 4.E1-4.E78), without turn slip (every zeta = 1), with the inflation-pressure terms:

- pure slip: Fx0(kappa, Fz, gamma) (4.E9-4.E18), Fy0(alpha, Fz, gamma) (4.E19-4.E30),
  Mz0 from the pneumatic trail t0 and the residual moment Mzr0 (4.E31-4.E47), with load
  sensitivity through dfz = (Fz - Fz0')/Fz0', Fz0' = LFZO FNOMIN (4.E1-4.E2a), and pressure
  through dpi = (p - NOMPRES)/NOMPRES (4.E2b);
- combined slip: G_xalpha (4.E50-4.E57), G_ykappa and S_Vykappa (4.E58-4.E67), and the
  combined aligning moment (4.E71-4.E78);
- overturning moment Mx from QSX1-QSX14 (4.E69 with the QSX12-QSX14 terms of MF-Tyre 6.1.2)
  and rolling-resistance moment My from QSY1-QSY8 (4.E70 in the form of MF-Tyre 6.1.2:
  -R0 Fz0 (...) (Fz/Fz0)^QSY7 (p/p0)^QSY8, negative for forward rolling in ISO axes);
- every scaling coefficient (LFZO, LMUX, LMUY, LKX, LKY, LKYC, LKZC, LCX, LCY, LEX, LEY,
  LHX, LHY, LVX, LVY, LTR, LRES, LXAL, LYKA, LVYKA, LS, LMX, LVMX, LMY, LMUV) is an input.

Where the book and TNO's MF-Tyre 6.1.2 (whose solver the .tir coefficients are fitted
with) differ, the MF-Tyre form is used and marked here: the slip angle and inclination
enter as alpha and gamma, not alpha* = tan(alpha) and gamma* = sin(gamma) (4.E3-4.E4; they
agree within 1.4 % up to 0.2 rad); A_mu = 1 in 4.E8; Dt and Bt with QDZ3 gamma and QBZ4 gamma
(4.E40, 4.E43); My as above. PAC2002 (MSC Adams) uses the same equations with its own
camber terms: gamma scaled by LGAX, LGAY, LGAZ, the lateral shift PHY3 gamma instead of the
camber stiffness PKY6, PKY7, PKY4 = 2, no pressure terms (dpi = 0) and My = -R0 Fz (...)
(the reader supplies QSY7 = 1); ``fmt`` selects them.

One set of equations for both formats. ``fmt`` may also be a number or a symbol w, the
PAC2002 weight (0 MF 6.1, 1 PAC2002): the camber terms of the lateral force are then
w (PAC2002's) + (1 - w) (MF 6.1's), the inclination is always scaled by LGAX, LGAY, LGAZ
and the pressure terms always act. That is each format's equations exactly when the
coefficients the format lacks hold the values its equations amount to: for a PAC2002
file those of ``PAC2002_ABSENT`` (with any NOMPRES > 0), for an MF 6.1 file LGAX = LGAY =
LGAZ = 1 and PHY3 = 0 (``MF61_NEUTRAL``). The derived model (derive/elements/mf61_tyre.py)
uses this form, so one variant serves both formats.

Smoothness. The same code must be differentiable in CasADi and SymPy, so nothing here
branches on a value: sign and abs are smooth (``smooth_sign``, ``smooth_abs``, widths below),
the 4.E77-4.E78 equivalent slips take a smooth sign of alpha_t, and the low-speed
behaviour of MF-Tyre (shifts and residual moments faded out below VXLOW) is the factor
r(vx) = tanh(2 (vx / VXLOW)^2): 0 at standstill, 0.96 at VXLOW, 1 to machine precision
from 3 VXLOW. So a wheel at rest with zero slip carries no force (no creep), and every
force is finite at vx = 0 and kappa = 0 (the slips themselves come regularised from the
model, eq 8-9). The limit checks of MF-Tyre (E <= 1, clipping to the file's ranges) are
not applied: they are not smooth; the reader reports the ranges.

The math namespace. Every function takes ``m``, a ``Math`` of the six elementary functions
(sin, cos, atan, sqrt, exp, tanh); ``Math.of(numpy)``, ``Math.of(sympy)`` and
``Math.of(casadi)`` build one from a module. Coefficients come as a mapping ``c`` from the
.tir names to numbers or symbols, so the derive element can pass symbolic parameters and
the runtime plain floats.

Axes. ``steady_state`` works in the tyre axes of the file: the .tir's convention (TNO's
ISO-W axes: x forward, y left, z up; kappa > 0 driving; alpha = atan(v_y / |v_x|) of the
wheel centre, so a file's PKY1 < 0 gives K_yalpha < 0, Fy opposing the lateral sliding;
gamma a right-handed rotation about x, i.e. top of the wheel towards -y) for a tyre on
the side the file names in [MODEL] TYRESIDE. ``iso8855`` is the one place that maps to
the model's ISO 8855 axes (x forward, y left, z up; wheels 1 FL, 2 FR, 3 RL, 4 RR, each
in its own heading): on the file's own side the axes coincide and nothing changes; on the
other side the tyre is the mirror image in the wheel's x-z plane, so it evaluates the
file at (kappa, -alpha, -gamma) and returns (Fx, -Fy, -Mz, -Mx, My). A left-side file on a
right wheel is mirrored, and so is a right-side file on a left wheel. Cornering and
longitudinal stiffness keep their sign under the mirror; the conicity and ply-steer
shifts (PHY1, PVY1, ...) and the camber terms change side.

This module imports neither SymPy nor CasADi nor NumPy, so runtime/ may use it, as it uses
derive's hashing and variant names.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

MF61 = "MF61"  # FITTYP 61 and 62
PAC2002 = "PAC2002"
FORMATS = (MF61, PAC2002)

#: widths of the smooth sign and abs: slips (-, rad), forces (N), cornering stiffness (N/rad)
EPS_SLIP = 1e-4
EPS_FORCE = 1e-3
EPS_STIFFNESS = 1e-3
#: width of the smooth positive part of the load in My's power law (N)
EPS_LOAD = 1.0

#: coefficients the equations read, by group; the reader supplies each (from the file or a default)
SCALINGS = (
    "LFZO", "LCX", "LMUX", "LEX", "LKX", "LHX", "LVX", "LCY", "LMUY", "LEY", "LKY", "LKYC", "LKZC", "LHY", "LVY",
    "LTR", "LRES", "LXAL", "LYKA", "LVYKA", "LS", "LMX", "LVMX", "LMY", "LMUV", "LGAX", "LGAY", "LGAZ",
)  # fmt: skip
LONGITUDINAL = (
    "PCX1", "PDX1", "PDX2", "PDX3", "PEX1", "PEX2", "PEX3", "PEX4", "PKX1", "PKX2", "PKX3", "PHX1", "PHX2",
    "PVX1", "PVX2", "PPX1", "PPX2", "PPX3", "PPX4", "RBX1", "RBX2", "RBX3", "RCX1", "REX1", "REX2", "RHX1",
)  # fmt: skip
LATERAL = (
    "PCY1", "PDY1", "PDY2", "PDY3", "PEY1", "PEY2", "PEY3", "PEY4", "PEY5", "PKY1", "PKY2", "PKY3", "PKY4",
    "PKY5", "PKY6", "PKY7", "PHY1", "PHY2", "PHY3", "PVY1", "PVY2", "PVY3", "PVY4", "PPY1", "PPY2", "PPY3",
    "PPY4", "PPY5", "RBY1", "RBY2", "RBY3", "RBY4", "RCY1", "REY1", "REY2", "RHY1", "RHY2", "RVY1", "RVY2",
    "RVY3", "RVY4", "RVY5", "RVY6",
)  # fmt: skip
ALIGNING = (
    "QBZ1", "QBZ2", "QBZ3", "QBZ4", "QBZ5", "QBZ9", "QBZ10", "QCZ1", "QDZ1", "QDZ2", "QDZ3", "QDZ4", "QDZ6",
    "QDZ7", "QDZ8", "QDZ9", "QDZ10", "QDZ11", "QEZ1", "QEZ2", "QEZ3", "QEZ4", "QEZ5", "QHZ1", "QHZ2", "QHZ3",
    "QHZ4", "SSZ1", "SSZ2", "SSZ3", "SSZ4", "PPZ1", "PPZ2",
)  # fmt: skip
OVERTURNING = tuple(f"QSX{i}" for i in range(1, 15)) + ("PPMX1",)
ROLLING = tuple(f"QSY{i}" for i in range(1, 9))
OPERATING = ("FNOMIN", "UNLOADED_RADIUS", "NOMPRES", "LONGVL", "VXLOW")
COEFFICIENTS = OPERATING + SCALINGS + LONGITUDINAL + LATERAL + ALIGNING + OVERTURNING + ROLLING

#: what PAC2002 does not have, as the value its equations amount to: no pressure terms, no
#: camber stiffness PKY6-7 or MF 6.1's extra camber terms, no camber scaling of Mz's moments
PAC2002_ABSENT = {
    **dict.fromkeys(("NOMPRES", "PPX1", "PPX2", "PPX3", "PPX4", "PPY1", "PPY2", "PPY3", "PPY4", "PPY5", "PPZ1", "PPZ2",
                     "PPMX1", "QSY8", "PKY5", "PKY6", "PKY7", "PEY5", "RBX3", "RBY4", "QDZ10", "QDZ11"), 0.0),
    "LKYC": 1.0,
    "LKZC": 1.0,
}  # fmt: skip
#: what MF 6.1 does not have: PAC2002's (and MF 5.2's) camber scalings and lateral camber shift
MF61_ABSENT = ("LGAX", "LGAY", "LGAZ", "PHY3")
#: ... as the values MF 6.1's equations amount to
MF61_NEUTRAL = {"LGAX": 1.0, "LGAY": 1.0, "LGAZ": 1.0, "PHY3": 0.0}
#: coefficients of the relaxation lengths in PAC2002's form (``relaxation_lengths``)
RELAXATION = ("PTX1", "PTX2", "PTX3", "PTY1", "PTY2", "LSGKP", "LSGAL")
#: shortest relaxation length the model uses (m), so a wheel off the ground keeps a finite rate
SIGMA_MIN = 0.02


def coefficient_names(fmt: str) -> tuple[str, ...]:
    """The coefficients the equations of ``fmt`` read: what a caller must supply in ``c``."""
    absent = PAC2002_ABSENT if fmt == PAC2002 else MF61_ABSENT
    return tuple(n for n in COEFFICIENTS if n not in absent)


@dataclass(frozen=True)
class Math:
    """The elementary functions the equations use, from one backend (NumPy, SymPy, CasADi, math)."""

    sin: Any
    cos: Any
    atan: Any
    sqrt: Any
    exp: Any
    tanh: Any

    @classmethod
    def of(cls, module) -> Math:
        """The namespace of ``module`` (``numpy`` names atan ``arctan``; the others ``atan``)."""
        atan = getattr(module, "atan", None) or module.arctan
        return cls(module.sin, module.cos, atan, module.sqrt, module.exp, module.tanh)


PYTHON_MATH = Math.of(math)


def smooth_sign(m: Math, x, eps):
    """x / sqrt(x^2 + eps^2): sign(x) away from |x| ~ eps, 0 at 0, smooth everywhere."""
    return x / m.sqrt(x * x + eps * eps)


def smooth_abs(m: Math, x, eps):
    """sqrt(x^2 + eps^2) - eps: |x| within eps, exactly 0 at 0, smooth everywhere."""
    return m.sqrt(x * x + eps * eps) - eps


def low_speed_factor(m: Math, vx, vxlow):
    """r = tanh(2 (vx / VXLOW)^2): fades the shifts and residual moments out at standstill."""
    return m.tanh(2 * (vx / vxlow) ** 2)


def _magic(m: Math, B, C, D, E, x):
    """D sin(C atan(B x - E (B x - atan(B x)))), the Magic Formula (4.E9, 4.E19)."""
    Bx = B * x
    return D * m.sin(C * m.atan(Bx - E * (Bx - m.atan(Bx))))


def _weight(m: Math, B, C, E, x, shift):
    """cos(C atan(B xs - E (B xs - atan(B xs)))), xs = x + shift, divided by its value at x = 0 (4.E51, 4.E59)."""
    Bs = B * shift
    G0 = m.cos(C * m.atan(Bs - E * (Bs - m.atan(Bs))))
    Bx = B * (x + shift)
    return m.cos(C * m.atan(Bx - E * (Bx - m.atan(Bx)))) / G0


@dataclass(frozen=True)
class _Common:
    """Load, pressure and speed terms shared by every force (4.E1-4.E8)."""

    Fz: Any
    Fz0p: Any
    dfz: Any
    dpi: Any
    r: Any  # low-speed factor
    lmux: Any  # LMUX* = LMUX' (A_mu = 1)
    lmuy: Any
    gx: Any  # inclination as the Fx, Fy, Mz equations take it
    gy: Any
    gz: Any


def _common(m: Math, c: Mapping, kappa, alpha, Fz, gamma, p, vx, fmt) -> _Common:
    Fz0p = c["LFZO"] * c["FNOMIN"]  # 4.E1
    dfz = (Fz - Fz0p) / Fz0p  # 4.E2a
    pac = fmt == PAC2002
    dpi = 0 if pac else (p - c["NOMPRES"]) / c["NOMPRES"]  # 4.E2b; PAC2002 has no pressure terms
    weighted = not isinstance(fmt, str)  # a PAC2002 weight: every camber scaling acts (1 in MF 6.1 files)
    # 4.E7: friction falling with the slip speed Vs = |vx| |(kappa, tan alpha)| (smooth at 0)
    Vs = smooth_abs(m, vx * m.sqrt(kappa * kappa + (m.sin(alpha) / m.cos(alpha)) ** 2 + EPS_SLIP**2), EPS_SLIP)
    decay = 1 + c["LMUV"] * Vs / c["LONGVL"]
    if pac or weighted:
        gx, gy, gz = gamma * c["LGAX"], gamma * c["LGAY"], gamma * c["LGAZ"]
    else:
        gx = gy = gz = gamma
    r = low_speed_factor(m, vx, c["VXLOW"])
    return _Common(Fz, Fz0p, dfz, dpi, r, c["LMUX"] / decay, c["LMUY"] / decay, gx, gy, gz)


def _longitudinal(m: Math, c: Mapping, q: _Common, kappa) -> dict:
    """Pure longitudinal slip, 4.E9-4.E18."""
    dfz, dpi = q.dfz, q.dpi
    Cx = c["PCX1"] * c["LCX"]  # 4.E11
    mux = (c["PDX1"] + c["PDX2"] * dfz) * (1 + c["PPX3"] * dpi + c["PPX4"] * dpi**2) * (1 - c["PDX3"] * q.gx**2)
    mux = mux * q.lmux  # 4.E13
    Dx = mux * q.Fz  # 4.E12
    Kxk = q.Fz * (c["PKX1"] + c["PKX2"] * dfz) * m.exp(c["PKX3"] * dfz) * (1 + c["PPX1"] * dpi + c["PPX2"] * dpi**2)
    Kxk = Kxk * c["LKX"]  # 4.E15
    Bx = Kxk / (Cx * Dx + EPS_FORCE)  # 4.E16
    SHx = (c["PHX1"] + c["PHX2"] * dfz) * c["LHX"] * q.r  # 4.E17, faded out at standstill
    SVx = q.Fz * (c["PVX1"] + c["PVX2"] * dfz) * c["LVX"] * q.lmux * q.r  # 4.E18
    kx = kappa + SHx  # 4.E10
    Ex = (c["PEX1"] + c["PEX2"] * dfz + c["PEX3"] * dfz**2) * (1 - c["PEX4"] * smooth_sign(m, kx, EPS_SLIP))
    Ex = Ex * c["LEX"]  # 4.E14
    return {"Fx0": _magic(m, Bx, Cx, Dx, Ex, kx) + SVx, "mux": mux, "Kxk": Kxk, "SHx": SHx, "SVx": SVx}


def _lateral(m: Math, c: Mapping, q: _Common, alpha, gy, fmt) -> dict:
    """Pure lateral slip, 4.E19-4.E30, at inclination ``gy`` (0 for the Mz terms at gamma = 0)."""
    dfz, dpi, Fz = q.dfz, q.dpi, q.Fz
    Kya = c["PKY1"] * q.Fz0p * (1 + c["PPY1"] * dpi) * (1 - c["PKY3"] * smooth_abs(m, gy, EPS_SLIP))
    Kya = Kya * m.sin(c["PKY4"] * m.atan((Fz / q.Fz0p) / ((c["PKY2"] + c["PKY5"] * gy**2) * (1 + c["PPY2"] * dpi))))
    Kya = Kya * c["LKY"]  # 4.E25
    Kya_p = Kya + EPS_STIFFNESS * smooth_sign(m, c["PKY1"], EPS_STIFFNESS)  # 4.E39, away from 0 on K's side
    if fmt == PAC2002:  # camber by a lateral shift and a vertical shift, both scaled by LGAY
        SVyg = Fz * (c["PVY3"] + c["PVY4"] * dfz) * gy * c["LVY"] * q.lmuy
        Kyg0 = c["PHY3"] * Kya + Fz * (c["PVY3"] + c["PVY4"] * dfz)
        SHy = (c["PHY1"] + c["PHY2"] * dfz) * c["LHY"] + c["PHY3"] * gy
    elif fmt == MF61:
        SVyg = Fz * (c["PVY3"] + c["PVY4"] * dfz) * gy * c["LKYC"] * q.lmuy  # 4.E28
        Kyg0 = Fz * (c["PKY6"] + c["PKY7"] * dfz) * (1 + c["PPY5"] * dpi) * c["LKYC"]  # 4.E30
        SHy = (c["PHY1"] + c["PHY2"] * dfz) * c["LHY"] + (Kyg0 * gy - SVyg) / Kya_p  # 4.E27
    else:  # the PAC2002 weight w: w PAC2002's camber terms + (1 - w) MF 6.1's
        w = fmt
        Fzv = Fz * (c["PVY3"] + c["PVY4"] * dfz)
        SVyg = Fzv * gy * q.lmuy * (w * c["LVY"] + (1 - w) * c["LKYC"])
        Kyg_mf = Fz * (c["PKY6"] + c["PKY7"] * dfz) * (1 + c["PPY5"] * dpi) * c["LKYC"]
        Kyg0 = w * (c["PHY3"] * Kya + Fzv) + (1 - w) * Kyg_mf
        SHy = (c["PHY1"] + c["PHY2"] * dfz) * c["LHY"] + w * c["PHY3"] * gy + (1 - w) * (Kyg_mf * gy - SVyg) / Kya_p
    SHy = SHy * q.r
    SVy = (Fz * (c["PVY1"] + c["PVY2"] * dfz) * c["LVY"] * q.lmuy + SVyg) * q.r  # 4.E29
    ay = alpha + SHy  # 4.E20
    Cy = c["PCY1"] * c["LCY"]  # 4.E21
    muy = (c["PDY1"] + c["PDY2"] * dfz) * (1 + c["PPY3"] * dpi + c["PPY4"] * dpi**2) * (1 - c["PDY3"] * gy**2)
    muy = muy * q.lmuy  # 4.E23
    Dy = muy * Fz  # 4.E22
    Ey = (c["PEY1"] + c["PEY2"] * dfz) * (
        1 + c["PEY5"] * gy**2 - (c["PEY3"] + c["PEY4"] * gy) * smooth_sign(m, ay, EPS_SLIP)
    )
    Ey = Ey * c["LEY"]  # 4.E24
    By = Kya / (Cy * Dy + EPS_FORCE)  # 4.E26
    Fy0 = _magic(m, By, Cy, Dy, Ey, ay) + SVy  # 4.E19
    return {
        "Fy0": Fy0,
        "muy": muy,
        "Kya": Kya,
        "Kya_p": Kya_p,
        "Kyg0": Kyg0,
        "SHy": SHy,
        "SVy": SVy,
        "By": By,
        "Cy": Cy,
    }


def _aligning_factors(m: Math, c: Mapping, q: _Common, alpha, lat: dict) -> dict:
    """Trail and residual-moment factors, 4.E34-4.E47 (Dt, Bt as MF-Tyre 6.1.2)."""
    dfz, dpi, Fz, gz = q.dfz, q.dpi, q.Fz, q.gz
    R0 = c["UNLOADED_RADIUS"]
    SHt = c["QHZ1"] + c["QHZ2"] * dfz + (c["QHZ3"] + c["QHZ4"] * dfz) * gz  # 4.E35
    at = alpha + SHt  # 4.E34
    ar = alpha + lat["SHy"] + lat["SVy"] / lat["Kya_p"]  # 4.E37-4.E38
    Dt = Fz * (R0 / q.Fz0p) * (c["QDZ1"] + c["QDZ2"] * dfz) * (1 - c["PPZ1"] * dpi)
    Dt = Dt * (1 + c["QDZ3"] * gz + c["QDZ4"] * gz**2) * c["LTR"]  # 4.E42-4.E43
    Bt = (c["QBZ1"] + c["QBZ2"] * dfz + c["QBZ3"] * dfz**2) * (
        1 + c["QBZ4"] * gz + c["QBZ5"] * smooth_abs(m, gz, EPS_SLIP)
    )
    Bt = Bt * c["LKY"] / q.lmuy  # 4.E40
    Ct = c["QCZ1"]  # 4.E41
    Et = c["QEZ1"] + c["QEZ2"] * dfz + c["QEZ3"] * dfz**2
    Et = Et * (1 + (c["QEZ4"] + c["QEZ5"] * gz) * (2 / math.pi) * m.atan(Bt * Ct * at))  # 4.E44
    Br = c["QBZ9"] * c["LKY"] / q.lmuy + c["QBZ10"] * lat["By"] * lat["Cy"]  # 4.E45
    camber = (c["QDZ8"] + c["QDZ9"] * dfz) * (1 + c["PPZ2"] * dpi) + (c["QDZ10"] + c["QDZ11"] * dfz) * smooth_abs(
        m, gz, EPS_SLIP
    )
    Dr = (
        Fz * R0 * ((c["QDZ6"] + c["QDZ7"] * dfz) * c["LRES"] + camber * gz * c["LKZC"]) * q.lmuy * m.cos(alpha)
    )  # 4.E47
    return {"at": at, "ar": ar, "Dt": Dt, "Bt": Bt, "Ct": Ct, "Et": Et, "Br": Br, "Dr": Dr}


def _trail(m: Math, f: dict, a, alpha):
    """Pneumatic trail t(a), 4.E33 and 4.E73 (cos'alpha = cos alpha in steady state)."""
    B, C, E = f["Bt"], f["Ct"], f["Et"]
    return f["Dt"] * m.cos(C * m.atan(B * a - E * (B * a - m.atan(B * a)))) * m.cos(alpha)


def _equivalent(m: Math, a, extra):
    """sgn(a) sqrt(a^2 + extra^2) of 4.E77-4.E78, smooth: exactly a when extra = 0."""
    return a * m.sqrt(1 + extra**2 / (a * a + EPS_SLIP**2))


def _combined(m: Math, c: Mapping, q: _Common, kappa, alpha, gamma, lon: dict, lat: dict, lat0: dict) -> dict:
    """Combined slip: G_xalpha (4.E50-4.E57), G_ykappa and S_Vykappa (4.E58-4.E67)."""
    dfz, g = q.dfz, q.gy
    Bxa = (c["RBX1"] + c["RBX3"] * g**2) * m.cos(m.atan(c["RBX2"] * kappa)) * c["LXAL"]  # 4.E54
    Gxa = _weight(m, Bxa, c["RCX1"], c["REX1"] + c["REX2"] * dfz, alpha, c["RHX1"])  # 4.E51-4.E53, 4.E55-4.E57
    SHyk, Eyk = c["RHY1"] + c["RHY2"] * dfz, c["REY1"] + c["REY2"] * dfz  # 4.E64-4.E65

    def gyk(gam):
        Byk = (c["RBY1"] + c["RBY4"] * gam**2) * m.cos(m.atan(c["RBY2"] * (alpha - c["RBY3"]))) * c["LYKA"]  # 4.E62
        return _weight(m, Byk, c["RCY1"], Eyk, kappa, SHyk)  # 4.E59-4.E61, 4.E63

    DVyk = lat["muy"] * q.Fz * (c["RVY1"] + c["RVY2"] * dfz + c["RVY3"] * g) * m.cos(m.atan(c["RVY4"] * alpha))
    SVyk = DVyk * m.sin(c["RVY5"] * m.atan(c["RVY6"] * kappa)) * c["LVYKA"] * q.r  # 4.E66-4.E67
    Gyk = gyk(g)
    return {
        "Fx": Gxa * lon["Fx0"],  # 4.E50
        "Fy": Gyk * lat["Fy0"] + SVyk,  # 4.E58
        "Gxa": Gxa,
        "Gyk": Gyk,
        "SVyk": SVyk,
        "Fy_prime": gyk(0) * lat0["Fy0"],  # 4.E74, at gamma = 0
    }


def steady_state(m: Math, c: Mapping, kappa, alpha, Fz, gamma=0, p=None, vx=None, fmt: str = MF61) -> dict:
    """Steady-state forces and moments of the tyre in the file's axes (see the module docstring).

    Parameters
    ----------
    m : Math
        The math namespace (``Math.of(numpy)``, ``Math.of(sympy)``, ...).
    c : Mapping
        Every name of ``coefficient_names(fmt)`` to a number or symbol, in SI units.
    kappa : longitudinal slip ratio (-), > 0 driving.
    alpha : slip angle (rad), the file's convention.
    Fz : normal load (N), >= 0.
    gamma : inclination angle (rad), the file's convention.
    p : inflation pressure (Pa); ignored by PAC2002 (no pressure terms).
    vx : longitudinal speed of the wheel centre (m/s); None: LONGVL, the measurement speed.
    fmt : ``MF61`` or ``PAC2002``, or the PAC2002 weight (a number or symbol, see the
        module docstring; then ``c`` holds every name of ``COEFFICIENTS`` and ``p`` is given).

    Returns
    -------
    dict
        ``Fx``, ``Fy`` (N), ``Mz``, ``Mx``, ``My`` (N*m), and the pure-slip and combined
        terms: ``Fx0``, ``Fy0``, ``Mz0``, ``mux``, ``muy``, ``Kxk`` (N), ``Kya``, ``Kyg0``
        (N/rad), ``Gxa``, ``Gyk``, ``SVyk``, ``SHx``, ``SVx``, ``SHy``, ``SVy``, ``t``, ``Mzr``.
    """
    if isinstance(fmt, str) and fmt not in FORMATS:
        raise ValueError(f"unknown Magic Formula format {fmt!r}; one of {', '.join(FORMATS)} or a PAC2002 weight")
    if fmt == PAC2002:
        c = {**c, **PAC2002_ABSENT}
    vx = c["LONGVL"] if vx is None else vx
    p = c["NOMPRES"] if p is None and fmt == MF61 else p
    q = _common(m, c, kappa, alpha, Fz, gamma, p, vx, fmt)
    lon = _longitudinal(m, c, q, kappa)
    lat = _lateral(m, c, q, alpha, q.gy, fmt)
    lat0 = _lateral(m, c, q, alpha, 0, fmt)  # the Mz terms at gamma = 0 (4.E32, 4.E74)
    f = _aligning_factors(m, c, q, alpha, lat)
    comb = _combined(m, c, q, kappa, alpha, gamma, lon, lat, lat0)
    R0 = c["UNLOADED_RADIUS"]
    # pure slip aligning moment, 4.E31-4.E36
    t0 = _trail(m, f, f["at"], alpha) * q.r
    Mzr0 = f["Dr"] * m.cos(m.atan(f["Br"] * f["ar"])) * q.r
    # combined, 4.E71-4.E78
    ratio = lon["Kxk"] / lat["Kya_p"] * kappa
    t = _trail(m, f, _equivalent(m, f["at"], ratio), alpha) * q.r
    Mzr = f["Dr"] * m.cos(m.atan(f["Br"] * _equivalent(m, f["ar"], ratio))) * q.r
    s = R0 * (c["SSZ1"] + c["SSZ2"] * comb["Fy"] / q.Fz0p + (c["SSZ3"] + c["SSZ4"] * q.dfz) * q.gz) * c["LS"]
    Mz = -t * comb["Fy_prime"] + Mzr + s * comb["Fx"]
    out = {
        "Fx": comb["Fx"],
        "Fy": comb["Fy"],
        "Mz": Mz,
        "Mx": overturning_moment(m, c, Fz, gamma, comb["Fy"], q.dpi),
        "My": rolling_resistance_moment(m, c, Fz, gamma, comb["Fx"], q.dpi, vx),
        "Fx0": lon["Fx0"],
        "Fy0": lat["Fy0"],
        "Mz0": -t0 * lat0["Fy0"] + Mzr0,
        "t": t,
        "Mzr": Mzr,
    }
    out.update({k: lon[k] for k in ("mux", "Kxk", "SHx", "SVx")})
    out.update({k: lat[k] for k in ("muy", "Kya", "Kyg0", "SHy", "SVy")})
    out.update({k: comb[k] for k in ("Gxa", "Gyk", "SVyk")})
    return out


def overturning_moment(m: Math, c: Mapping, Fz, gamma, Fy, dpi):
    """Mx, 4.E69 with the QSX12-QSX14 terms of MF-Tyre 6.1.2 (Fz0 = FNOMIN here)."""
    R0, Fz0 = c["UNLOADED_RADIUS"], c["FNOMIN"]
    fy, fz = Fy / Fz0, Fz / Fz0
    inner = (
        c["QSX1"] * c["LVMX"]
        - c["QSX2"] * gamma * (1 + c["PPMX1"] * dpi)
        - c["QSX12"] * gamma * smooth_abs(m, gamma, EPS_SLIP)
        + c["QSX3"] * fy
        + c["QSX4"] * m.cos(c["QSX5"] * m.atan((c["QSX6"] * fz) ** 2))
        * m.sin(c["QSX7"] * gamma + c["QSX8"] * m.atan(c["QSX9"] * fy))
        + c["QSX10"] * m.atan(c["QSX11"] * fz) * gamma
    )  # fmt: skip
    return R0 * Fz * c["LMX"] * inner + R0 * Fy * c["LMX"] * (c["QSX13"] + c["QSX14"] * smooth_abs(m, gamma, EPS_SLIP))


def rolling_resistance_moment(m: Math, c: Mapping, Fz, gamma, Fx, dpi, vx):
    """My, 4.E70 as MF-Tyre 6.1.2: negative (ISO) for forward rolling, 0 at standstill."""
    R0, Fz0, V0 = c["UNLOADED_RADIUS"], c["FNOMIN"], c["LONGVL"]
    v = vx / V0
    fz_pos = 0.5 * (Fz + m.sqrt(Fz * Fz + EPS_LOAD**2))  # the power law needs a positive base
    inner = (
        c["QSY1"]
        + c["QSY2"] * Fx / Fz0
        + c["QSY3"] * smooth_abs(m, v, EPS_SLIP)
        + c["QSY4"] * v**4
        + (c["QSY5"] + c["QSY6"] * Fz / Fz0) * gamma**2
    )
    direction = m.tanh(2 * vx / c["VXLOW"])  # sign(vx), smooth below VXLOW
    return -R0 * Fz0 * c["LMY"] * inner * (fz_pos / Fz0) ** c["QSY7"] * (1 + dpi) ** c["QSY8"] * direction


def iso8855(
    m: Math, c: Mapping, kappa, alpha, Fz, gamma=0, p=None, vx=None, *, mirrored=False, fmt=MF61, sign=None
) -> dict:
    """The tyre's forces in the model's ISO 8855 axes: the one place the axes are mapped.

    ``mirrored`` is True when the wheel is on the other side than the file's TYRESIDE (a
    left-side file on a right wheel, or the reverse): then the file is evaluated at
    (kappa, -alpha, -gamma) and Fy, Mz, Mx change sign; Fx, My and every stiffness and
    friction coefficient do not. ``sign`` (a number or symbol, +1 on the file's side, -1
    mirrored) may stand for ``mirrored``, so the side can be a parameter. Arguments and
    results as ``steady_state``, with alpha, gamma, Fy, Mz, Mx in the wheel's ISO axes.
    """
    s = (-1 if mirrored else 1) if sign is None else sign
    out = steady_state(m, c, kappa, s * alpha, Fz, s * gamma, p, vx, fmt)
    for k in ("Fy", "Mz", "Mx", "Fy0", "Mz0", "SHy", "SVy", "SVyk"):
        out[k] = s * out[k]
    return out


def relaxation_lengths(m: Math, c: Mapping, Fz, gamma=0):
    """Relaxation lengths (sigma_kappa, sigma_alpha) in m, PAC2002's form (MSC Adams, PAC2002):

        sigma_kappa = Fz (PTX1 + PTX2 dfz) exp(-PTX3 dfz) (R0 / Fz0') LSGKP
        sigma_alpha = PTY1 sin(2 atan(Fz / (PTY2 Fz0'))) (1 - PKY3 |gamma|) R0 LFZO LSGAL

    with Fz0' = LFZO FNOMIN; each kept above ``SIGMA_MIN`` by a smooth max, so a wheel
    that leaves the ground keeps a finite relaxation rate.
    """
    Fz0p = c["LFZO"] * c["FNOMIN"]
    dfz = (Fz - Fz0p) / Fz0p
    R0 = c["UNLOADED_RADIUS"]
    sk = Fz * (c["PTX1"] + c["PTX2"] * dfz) * m.exp(-c["PTX3"] * dfz) * (R0 / Fz0p) * c["LSGKP"]
    sa = c["PTY1"] * m.sin(2 * m.atan(Fz / (c["PTY2"] * Fz0p))) * (1 - c["PKY3"] * smooth_abs(m, gamma, EPS_SLIP))
    sa = sa * R0 * c["LFZO"] * c["LSGAL"]

    def floor(x):
        return 0.5 * (x + SIGMA_MIN + m.sqrt((x - SIGMA_MIN) ** 2 + (0.1 * SIGMA_MIN) ** 2))

    return floor(sk), floor(sa)
