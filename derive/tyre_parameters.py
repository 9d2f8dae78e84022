"""The parameters of the Magic Formula 6.1 / PAC2002 tyre in the model (derive/elements/mf61_tyre.py).

Every coefficient is a model parameter per axle, named ``front.NAME`` (wheels 1, 2) and
``rear.NAME`` (wheels 3, 4). The names, in this order for each axle (``TYRE_NAMES``):

- the coefficients of the equations, ``mf61.COEFFICIENTS`` (158 names):
  FNOMIN, UNLOADED_RADIUS, NOMPRES, LONGVL, VXLOW; the scalings LFZO, LCX, LMUX, LEX, LKX,
  LHX, LVX, LCY, LMUY, LEY, LKY, LKYC, LKZC, LHY, LVY, LTR, LRES, LXAL, LYKA, LVYKA, LS,
  LMX, LVMX, LMY, LMUV, LGAX, LGAY, LGAZ; PCX1, PDX1-PDX3, PEX1-PEX4, PKX1-PKX3, PHX1,
  PHX2, PVX1, PVX2, PPX1-PPX4, RBX1-RBX3, RCX1, REX1, REX2, RHX1; PCY1, PDY1-PDY3,
  PEY1-PEY5, PKY1-PKY7, PHY1-PHY3, PVY1-PVY4, PPY1-PPY5, RBY1-RBY4, RCY1, REY1, REY2,
  RHY1, RHY2, RVY1-RVY6; QBZ1-QBZ5, QBZ9, QBZ10, QCZ1, QDZ1-QDZ4, QDZ6-QDZ11, QEZ1-QEZ5,
  QHZ1-QHZ4, SSZ1-SSZ4, PPZ1, PPZ2; QSX1-QSX14, PPMX1; QSY1-QSY8;
- the relaxation coefficients of PAC2002's form, ``mf61.RELAXATION``: PTX1, PTX2, PTX3,
  PTY1, PTY2, LSGKP, LSGAL (used by the relaxation variants only);
- ``INFLPRES`` (Pa), the inflation pressure of the axle's tyres;
- ``side``: +1 if the coefficients describe a left tyre (the file's TYRESIDE = LEFT, as
  read with USE_MODE's mirror), -1 a right tyre; the wheels on the other side are the
  mirror image (``mf61.iso8855``);
- ``pac2002``: the PAC2002 weight of ``mf61.steady_state``, 0 for an MF 6.1/6.2 file,
  1 for a PAC2002 file (whose absent terms then take the values of
  ``mf61.PAC2002_ABSENT``, with NOMPRES > 0; an MF 6.1 file has LGAX = LGAY = LGAZ = 1
  and PHY3 = 0, ``mf61.MF61_NEUTRAL``);
- ``camber``: static camber of the axle's wheels (rad), negative with the top inwards;
- ``camber_gain``: inclination per rad of body roll added to both wheels of the axle (-),
  0 for wheels that lean with the body, -1 for wheels kept upright.

That is 170 names per axle, 340 parameters. The defaults are those of the MF 6.1 sample
file of modelica-3rdparty/ExternData (runtime/inputs/tyres/externdata_sample_225_50R17.tir,
225/50R17, BSD-2) on both axles, with INFLPRES = NOMPRES, side +1, pac2002 0, no camber
and no camber gain; a test compares them with what the reader reads from that file.

Ranges: the Magic Formula's fitted coefficients are regression coefficients of either
sign and have none; the dimensional values, the scalings (>= 0) and the switches do.
"""

from __future__ import annotations

import math

from . import mf61

AXLES = ("front", "rear")
SAMPLE = "ExternData sample.tir (runtime/inputs/tyres/externdata_sample_225_50R17.tir)"
_NEUTRAL = "MF 6.1 has no such term: the value its equations amount to (mf61.MF61_NEUTRAL)"

#: name, default (SI units, the sample file's value), meaning (the file's comment)
_COEFFICIENTS = (
    ("FNOMIN", 4000.0, "Nominal wheel load"),
    ("UNLOADED_RADIUS", 0.3135, "Free tyre radius"),
    ("NOMPRES", 200000.0, "Nominal inflation pressure used in MF equations"),
    ("LONGVL", 16.7, "Measurement speed"),
    ("VXLOW", 1.0, "Lower boundary of slip calculation speed (low-speed fade of the shifts)"),
    ("LFZO", 1.0, "Scale factor of nominal (rated) load"),
    ("LCX", 1.0, "Scale factor of Fx shape factor"),
    ("LMUX", 1.0, "Scale factor of Fx peak friction coefficient"),
    ("LEX", 1.0, "Scale factor of Fx curvature factor"),
    ("LKX", 1.0, "Scale factor of Fx slip stiffness"),
    ("LHX", 1.0, "Scale factor of Fx horizontal shift"),
    ("LVX", 1.0, "Scale factor of Fx vertical shift"),
    ("LCY", 1.0, "Scale factor of Fy shape factor"),
    ("LMUY", 1.0, "Scale factor of Fy peak friction coefficient"),
    ("LEY", 1.0, "Scale factor of Fy curvature factor"),
    ("LKY", 1.0, "Scale factor of Fy cornering stiffness"),
    ("LKYC", 1.0, "Scale factor of camber stiffness"),
    ("LKZC", 1.0, "Scale factor of camber moment stiffness"),
    ("LHY", 1.0, "Scale factor of Fy horizontal shift"),
    ("LVY", 1.0, "Scale factor of Fy vertical shift"),
    ("LTR", 1.0, "Scale factor of peak of pneumatic trail"),
    ("LRES", 1.0, "Scale factor for offset of residual torque"),
    ("LXAL", 1.0, "Scale factor of Fx vertical shift"),
    ("LYKA", 1.0, "Scale factor of alpha influence on Fx"),
    ("LVYKA", 1.0, "Scale factor of kappa induced Fy"),
    ("LS", 1.0, "Scale factor of moment arm of Fx"),
    ("LMX", 1.0, "Scale factor of overturning couple"),
    ("LVMX", 1.0, "Scale factor of Mx vertical shift"),
    ("LMY", 1.0, "Scale factor of rolling resistance torque"),
    ("LMUV", 0.0, "Scale factor of the friction decay with slip speed (not in the file: 0)"),
    ("LGAX", 1.0, "Scale factor of camber for Fx"),
    ("LGAY", 1.0, "Scale factor of camber for Fy"),
    ("LGAZ", 1.0, "Scale factor of camber for Mz"),
    ("PCX1", 1.579, "Shape factor Cfx for longitudinal force"),
    ("PDX1", 1.0422, "Longitudinal friction Mux at Fznom"),
    ("PDX2", -0.08285, "Variation of friction Mux with load"),
    ("PDX3", 0.0, "Variation of friction Mux with camber"),
    ("PEX1", 0.11113, "Longitudinal curvature Efx at Fznom"),
    ("PEX2", 0.3143, "Variation of curvature Efx with load"),
    ("PEX3", -0.0, "Variation of curvature Efx with load squared"),
    ("PEX4", 0.001719, "Factor in curvature Efx while driving"),
    ("PKX1", 21.687, "Longitudinal slip stiffness Kfx/Fz at Fznom"),
    ("PKX2", 13.728, "Variation of slip stiffness Kfx/Fz with load"),
    ("PKX3", -0.4098, "Exponent in slip stiffness Kfx/Fz with load"),
    ("PHX1", 0.00021615, "Horizontal shift Shx at Fznom"),
    ("PHX2", 0.0011598, "Variation of shift Shx with load"),
    ("PVX1", 2.20283e-05, "Vertical shift Svx/Fz at Fznom"),
    ("PVX2", 0.00010568, "Variation of shift Svx/Fz with load"),
    ("PPX1", -0.3485, "Linear pressure effect on slip stiffness"),
    ("PPX2", 0.37824, "Quadratic pressure effect on slip stiffness"),
    ("PPX3", -0.09603, "Linear pressure effect on longitudinal friction"),
    ("PPX4", 0.06518, "Quadratic pressure effect on longitudinal friction"),
    ("RBX1", 13.046, "Slope factor for combined slip Fx reduction"),
    ("RBX2", 9.718, "Variation of slope Fx reduction with kappa"),
    ("RBX3", 0.0, "Influence of camber on stiffness for Fx combined"),
    ("RCX1", 0.9995, "Shape factor for combined slip Fx reduction"),
    ("REX1", -0.4403, "Curvature factor of combined Fx"),
    ("REX2", -0.4663, "Curvature factor of combined Fx with load"),
    ("RHX1", -9.968e-05, "Shift factor for combined slip Fx reduction"),
    ("PCY1", 1.337, "Shape factor Cfy for lateral forces"),
    ("PDY1", 0.8785, "Lateral friction Muy"),
    ("PDY2", -0.06452, "Variation of friction Muy with load"),
    ("PDY3", 0.0, "Variation of friction Muy with squared camber"),
    ("PEY1", -0.8057, "Lateral curvature Efy at Fznom"),
    ("PEY2", -0.6046, "Variation of curvature Efy with load"),
    ("PEY3", 0.09854, "Zero order camber dependency of curvature Efy"),
    ("PEY4", -6.697, "Variation of curvature Efy with camber"),
    ("PEY5", 0.0, "Camber curvature Efc"),
    ("PKY1", -15.324, "Maximum value of stiffness Kfy/Fznom"),
    ("PKY2", 1.715, "Load at which Kfy reaches maximum value"),
    ("PKY3", 0.3695, "Variation of Kfy/Fznom with camber"),
    ("PKY4", 2.0005, "Peak stiffness variation with camber squared"),
    ("PKY5", 0.0, "Lateral stiffness dependency with camber"),
    ("PKY6", -0.8987, "Camber stiffness factor"),
    ("PKY7", -0.23303, "Load dependency of camber stiffness factor"),
    ("PHY1", -0.001806, "Horizontal shift Shy at Fznom"),
    ("PHY2", 0.00352, "Variation of shift Shy with load"),
    ("PHY3", 0.0, "Variation of shift Shy with camber"),
    ("PVY1", -0.00661, "Vertical shift in Svy/Fz at Fznom"),
    ("PVY2", 0.03592, "Variation of shift Svy/Fz with load"),
    ("PVY3", -0.162, "Variation of shift Svy/Fz with camber"),
    ("PVY4", -0.4864, "Variation of shift Svy/Fz with camber and load"),
    ("PPY1", -0.6255, "Pressure effect on cornering stiffness magnitude"),
    ("PPY2", -0.06523, "Pressure effect on location of cornering stiffness peak"),
    ("PPY3", -0.16666, "Linear pressure effect on lateral friction"),
    ("PPY4", -0.2811, "Quadratic pressure effect on lateral friction"),
    ("PPY5", 0.0, "Influence of inflation pressure on camber stiffness"),
    ("RBY1", 10.622, "Slope factor for combined Fy reduction"),
    ("RBY2", 7.82, "Variation of slope Fy reduction with alpha"),
    ("RBY3", 0.002037, "Shift term for alpha in slope Fy reduction"),
    ("RBY4", 0.0, "Influence of camber on stiffness of Fy combined"),
    ("RCY1", 1.0587, "Shape factor for combined Fy reduction"),
    ("REY1", 0.3148, "Curvature factor of combined Fy"),
    ("REY2", 0.004867, "Curvature factor of combined Fy with load"),
    ("RHY1", 0.009472, "Shift factor for combined Fy reduction"),
    ("RHY2", 0.009754, "Shift factor for combined Fy reduction with load"),
    ("RVY1", 0.05187, "Kappa induced side force Svyk/Muy*Fz at Fznom"),
    ("RVY2", 0.0004853, "Variation of Svyk/Muy*Fz with load"),
    ("RVY3", 0.0, "Variation of Svyk/Muy*Fz with camber"),
    ("RVY4", 94.63, "Variation of Svyk/Muy*Fz with alpha"),
    ("RVY5", 1.8914, "Variation of Svyk/Muy*Fz with kappa"),
    ("RVY6", 23.8, "Variation of Svyk/Muy*Fz with atan (kappa)"),
    ("QBZ1", 12.035, "Trail slope factor for trail Bpt at Fznom"),
    ("QBZ2", -1.33, "Variation of slope Bpt with load"),
    ("QBZ3", 0.0, "Variation of slope Bpt with load squared"),
    ("QBZ4", 0.176, "Variation of slope Bpt with camber"),
    ("QBZ5", -0.14853, "Variation of slope Bpt with absolute camber"),
    ("QBZ9", 34.5, "Slope factor Br of residual torque Mzr"),
    ("QBZ10", 0.0, "Slope factor Br of residual torque Mzr"),
    ("QCZ1", 1.2923, "Shape factor Cpt for pneumatic trail"),
    ("QDZ1", 0.09068, "Peak trail Dpt'' = Dpt*(Fz/Fznom*R0)"),
    ("QDZ2", -0.00565, "Variation of peak Dpt with load"),
    ("QDZ3", 0.3778, "Variation of peak Dpt with camber"),
    ("QDZ4", 0.0, "Variation of peak Dpt with camber squared"),
    ("QDZ6", 0.0017015, "Peak residual torque Dmr = Dmr/(Fz*R0)"),
    ("QDZ7", -0.002091, "Variation of peak factor Dmr with load"),
    ("QDZ8", -0.1428, "Variation of peak factor Dmr with camber"),
    ("QDZ9", 0.00915, "Variation of peak factor Dmr with camber and load"),
    ("QDZ10", 0.0, "Variation of peak factor Dmr with camber squared"),
    ("QDZ11", 0.0, "Variation of Dmr with camber squared and load"),
    ("QEZ1", -1.7924, "Trail curvature Ept at Fznom"),
    ("QEZ2", 0.8975, "Variation of curvature Ept with load"),
    ("QEZ3", 0.0, "Variation of curvature Ept with load squared"),
    ("QEZ4", 0.2895, "Variation of curvature Ept with sign of Alpha-t"),
    ("QEZ5", -0.6786, "Variation of Ept with camber and sign Alpha-t"),
    ("QHZ1", 0.0014333, "Trail horizontal shift Sht at Fznom"),
    ("QHZ2", 0.0024087, "Variation of shift Sht with load"),
    ("QHZ3", 0.24973, "Variation of shift Sht with camber"),
    ("QHZ4", -0.21205, "Variation of shift Sht with camber and load"),
    ("SSZ1", 0.00918, "Nominal value of s/R0: effect of Fx on Mz"),
    ("SSZ2", 0.03869, "Variation of distance s/R0 with Fy/Fznom"),
    ("SSZ3", 0.0, "Variation of distance s/R0 with camber"),
    ("SSZ4", 0.0, "Variation of distance s/R0 with load and camber"),
    ("PPZ1", -0.4408, "Linear pressure effect on pneumatic trail"),
    ("PPZ2", 0.0, "Influence of inflation pressure on residual aligning torque"),
    ("QSX1", -0.007764, "Lateral force induced overturning moment"),
    ("QSX2", 1.1915, "Camber induced overturning couple"),
    ("QSX3", 0.013948, "Fy induced overturning couple"),
    ("QSX4", 4.912, "Mixed load, lateral force, and camber on Mx"),
    ("QSX5", 1.02, "Load effect on Mx with lateral force and camber"),
    ("QSX6", 22.83, "B-factor of load with Mx"),
    ("QSX7", 0.7104, "Camber with load on Mx"),
    ("QSX8", -0.023393, "Lateral force with load on Mx"),
    ("QSX9", 0.6581, "B-factor of lateral force with load on Mx"),
    ("QSX10", 0.2824, "Vertical force with camber on Mx"),
    ("QSX11", 5.349, "B-factor of vertical force with camber on Mx"),
    ("QSX12", 0.0, "Camber squared induced overturning moment"),
    ("QSX13", 0.0, "Lateral force induced overturning moment"),
    ("QSX14", 0.0, "Lateral force induced overturning moment with camber"),
    ("PPMX1", 0.0, "Influence of inflation pressure on overturning moment"),
    ("QSY1", 0.00702, "Rolling resistance torque coefficient"),
    ("QSY2", 0.0, "Rolling resistance torque depending on Fx"),
    ("QSY3", 0.001515, "Rolling resistance torque depending on speed"),
    ("QSY4", 8.514e-05, "Rolling resistance torque depending on speed ^4"),
    ("QSY5", 0.0, "Rolling resistance torque depending on camber squared"),
    ("QSY6", 0.0, "Rolling resistance torque depending on load and camber squared"),
    ("QSY7", 0.9008, "Rolling resistance torque coefficient load dependency"),
    ("QSY8", -0.4089, "Rolling resistance torque coefficient pressure dependency"),
    ("PTX1", 1.98, "Relaxation length SigKap0/Fz at Fznom"),
    ("PTX2", 0.0003, "Variation of SigKap0/Fz with load"),
    ("PTX3", -0.31, "Variation of SigKap0/Fz with exponent of load"),
    ("PTY1", 1.8, "Peak value of relaxation length SigAlp0/R0"),
    ("PTY2", 1.8, "Value of Fz/Fznom where SigAlp0 is extreme"),
    ("LSGKP", 1.0, "Scale factor of relaxation length of Fx"),
    ("LSGAL", 1.0, "Scale factor of relaxation length of Fy"),
)

#: unit, low, high, strict_low of the dimensional coefficients; every other one is dimensionless
_DIMENSIONAL = {
    "FNOMIN": ("N", 0.0, 1e6, True),
    "UNLOADED_RADIUS": ("m", 0.0, 5.0, True),
    "NOMPRES": ("Pa", 0.0, 1e7, True),
    "LONGVL": ("m/s", 0.0, 200.0, True),
    "VXLOW": ("m/s", 0.0, 100.0, True),
}

#: the switches and settings after the coefficients: name, unit, meaning, default, source, low, high
_SETTINGS = (
    ("INFLPRES", "Pa", "inflation pressure of the tyres", 200000.0,
     f"{SAMPLE}, [OPERATING_CONDITIONS] INFLPRES", 0.0, 1e7),
    ("side", "-", "side the coefficients describe: +1 left (TYRESIDE = LEFT), -1 right", 1.0,
     f"{SAMPLE}, [MODEL] TYRESIDE = 'Left'", -1.0, 1.0),
    ("pac2002", "-", "PAC2002 weight: 0 MF 6.1 equations, 1 PAC2002's camber terms", 0.0,
     f"{SAMPLE}, FITTYP 61", 0.0, 1.0),
    ("camber", "rad", "static camber of the axle's wheels, negative with the top inwards", 0.0,
     "none on the default car (the paper's model has none); a car's is some -0.03 to 0 rad", -0.2, 0.2),
    ("camber_gain", "-", "inclination per rad of body roll (0: the wheels lean with the body, -1: upright)", 0.0,
     "no suspension kinematics in the model: the wheels lean with the body", -5.0, 5.0),
)  # fmt: skip

#: the names per axle, in order: the coefficients, the relaxation coefficients and the settings
TYRE_NAMES: tuple[str, ...] = tuple(n for n, _, _ in _COEFFICIENTS) + tuple(s[0] for s in _SETTINGS)


def parameter_name(axle: str, name: str) -> str:
    """``front.NAME`` or ``rear.NAME``: the model parameter of coefficient ``name`` on ``axle``."""
    return f"{axle}.{name}"


def _coefficient(axle: str, name: str, default: float, meaning: str) -> tuple:
    unit, low, high, strict = _DIMENSIONAL.get(name, ("-", -math.inf, math.inf, False))
    if name.startswith("L") and name not in _DIMENSIONAL:  # scaling factors
        low, high, strict = 0.0, 100.0, name == "LFZO"
    source = _NEUTRAL if name in mf61.MF61_NEUTRAL else SAMPLE
    if name == "LMUV":
        source = f"{SAMPLE}: not in the file, 0 as MF-Tyre's default"
    return (parameter_name(axle, name), unit, f"{axle} tyres: {meaning}", float(default), source, low, high, strict)


def _setting(axle: str, name, unit, meaning, default, source, low, high) -> tuple:
    return (parameter_name(axle, name), unit, f"{axle} tyres: {meaning}", float(default), source, low, high, False)


def _axle(axle: str) -> tuple[tuple, ...]:
    return tuple(_coefficient(axle, *row) for row in _COEFFICIENTS) + tuple(_setting(axle, *row) for row in _SETTINGS)


#: The tyre parameters of the model, every name of ``TYRE_NAMES`` on each axle, front first, as the
#: fields of ``parameters.Parameter`` (name, unit, description, default, source, low, high,
#: strict_low); the mf61 tyre element declares them (derive/elements/mf61_tyre.py).
TYRE_PARAMETER_ROWS: tuple[tuple, ...] = _axle("front") + _axle("rear")
