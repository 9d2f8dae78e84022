"""The tables of the .tir reader: sections and their keys, the dimensions of the keys, unit names.

Constants only; the logic is in ``tir.py``. The key lists follow the MF-Tyre 6.1/6.2
property files (TNO/Siemens), MSC Adams' PAC2002 files and the files of Project Chrono and
Modelica's ExternData; a section's keys that the equations do not use are listed too, so
the reader can tell a misplaced or misspelled key from a vendor's extra one.
"""

from __future__ import annotations

import math


def _numbered(prefix: str, n: int, start: int = 1) -> tuple[str, ...]:
    return tuple(f"{prefix}{i}" for i in range(start, n + 1))


#: section -> the keys it may hold
SECTIONS: dict[str, tuple[str, ...]] = {
    "MDI_HEADER": ("FILE_TYPE", "FILE_VERSION", "FILE_FORMAT"),
    "UNITS": ("LENGTH", "FORCE", "ANGLE", "MASS", "TIME", "PRESSURE"),
    "MODEL": (
        "FITTYP",
        "PROPERTY_FILE_FORMAT",
        "USE_MODE",
        "VXLOW",
        "LONGVL",
        "TYRESIDE",
        "MESSAGES",
        "CONTACT_MODEL",
        "FUNCTION_NAME",
        "USER_SUB_ID",
        "N_TIRE_STATES",
        "HMAX",
        "HMAX_LOCAL",
        "SWITCH_INTEG",
        "TIME_SWITCH_INTEG",
        "ROAD_INCREMENT",
        "ROAD_DIRECTION",
        "MF_VERSION",
        "TYPE",
    ),  # fmt: skip
    "DIMENSION": ("UNLOADED_RADIUS", "WIDTH", "ASPECT_RATIO", "RIM_RADIUS", "RIM_WIDTH"),
    "OPERATING_CONDITIONS": ("INFLPRES", "NOMPRES"),
    "TIRE_CONDITIONS": ("IP", "IP_NOM"),
    "INERTIA": ("MASS", "IXX", "IYY", "BELT_MASS", "BELT_IXX", "BELT_IYY", "GRAVITY"),
    "VERTICAL": (
        "FNOMIN",
        "VERTICAL_STIFFNESS",
        "VERTICAL_DAMPING",
        "MC_CONTOUR_A",
        "MC_CONTOUR_B",
        "BREFF",
        "DREFF",
        "FREFF",
        "Q_RE0",
        "Q_V1",
        "Q_V2",
        "Q_FZ2",
        "Q_FCX",
        "Q_FCY",
        "Q_CAM",
        "PFZ1",
        "Q_FCY2",
        "Q_CAM1",
        "Q_CAM2",
        "Q_CAM3",
        "Q_FYS1",
        "Q_FYS2",
        "Q_FYS3",
        "BOTTOM_OFFST",
        "BOTTOM_STIFF",
        "TIRE_MASS",
    ),  # fmt: skip
    "STRUCTURAL": (
        "LONGITUDINAL_STIFFNESS",
        "LATERAL_STIFFNESS",
        "YAW_STIFFNESS",
        "FREQ_LONG",
        "FREQ_LAT",
        "FREQ_YAW",
        "FREQ_WINDUP",
        "DAMP_LONG",
        "DAMP_LAT",
        "DAMP_YAW",
        "DAMP_WINDUP",
        "DAMP_RESIDUAL",
        "DAMP_VLOW",
        "Q_BVX",
        "Q_BVT",
        "PCFX1",
        "PCFX2",
        "PCFX3",
        "PCFY1",
        "PCFY2",
        "PCFY3",
        "PCMZ1",
    ),  # fmt: skip
    "CONTACT_PATCH": (
        "Q_RA1",
        "Q_RA2",
        "Q_RB1",
        "Q_RB2",
        "ELLIPS_SHIFT",
        "ELLIPS_LENGTH",
        "ELLIPS_HEIGHT",
        "ELLIPS_ORDER",
        "ELLIPS_MAX_STEP",
        "ELLIPS_NWIDTH",
        "ELLIPS_NLENGTH",
        "ENV_C1",
        "ENV_C2",
        "Q_A1",
        "Q_A2",
    ),  # fmt: skip
    "INFLATION_PRESSURE_RANGE": ("PRESMIN", "PRESMAX"),
    "VERTICAL_FORCE_RANGE": ("FZMIN", "FZMAX"),
    "LONG_SLIP_RANGE": ("KPUMIN", "KPUMAX"),
    "SLIP_ANGLE_RANGE": ("ALPMIN", "ALPMAX"),
    "INCLINATION_ANGLE_RANGE": ("CAMMIN", "CAMMAX"),
    "SCALING_COEFFICIENTS": (
        "LFZO",
        "LCX",
        "LMUX",
        "LEX",
        "LKX",
        "LHX",
        "LVX",
        "LGAX",
        "LCY",
        "LMUY",
        "LEY",
        "LKY",
        "LKYC",
        "LKZC",
        "LHY",
        "LVY",
        "LGAY",
        "LTR",
        "LRES",
        "LGAZ",
        "LXAL",
        "LYKA",
        "LVYKA",
        "LS",
        "LSGKP",
        "LSGAL",
        "LGYR",
        "LMX",
        "LVMX",
        "LMY",
        "LMP",
        "LMUV",
        "LCZ",
        "LMPHI",
        "LKYG",
    ),  # fmt: skip
    "LONGITUDINAL_COEFFICIENTS": (
        "PCX1",
        "PDX1",
        "PDX2",
        "PDX3",
        "PEX1",
        "PEX2",
        "PEX3",
        "PEX4",
        "PKX1",
        "PKX2",
        "PKX3",
        "PHX1",
        "PHX2",
        "PVX1",
        "PVX2",
        "RBX1",
        "RBX2",
        "RBX3",
        "RCX1",
        "REX1",
        "REX2",
        "RHX1",
        "PPX1",
        "PPX2",
        "PPX3",
        "PPX4",
        "PTX1",
        "PTX2",
        "PTX3",
    ),  # fmt: skip
    "OVERTURNING_COEFFICIENTS": (*_numbered("QSX", 14), "PPMX1"),
    "LATERAL_COEFFICIENTS": (
        "PCY1",
        *_numbered("PDY", 3),
        *_numbered("PEY", 5),
        *_numbered("PKY", 7),
        *_numbered("PHY", 3),
        *_numbered("PVY", 4),
        *_numbered("RBY", 4),
        "RCY1",
        "REY1",
        "REY2",
        "RHY1",
        "RHY2",
        *_numbered("RVY", 6),
        *_numbered("PPY", 5),
        "PTY1",
        "PTY2",
        "PTY3",
    ),  # fmt: skip
    "ROLLING_COEFFICIENTS": _numbered("QSY", 8),
    "ALIGNING_COEFFICIENTS": (
        *_numbered("QBZ", 6),
        "QBZ9",
        "QBZ10",
        "QCZ1",
        *_numbered("QDZ", 4),
        *_numbered("QDZ", 11, 6),
        *_numbered("QEZ", 5),
        *_numbered("QHZ", 4),
        *_numbered("SSZ", 4),
        "PPZ1",
        "PPZ2",
        "QTZ1",
        "MBELT",
    ),  # fmt: skip
    "TURNSLIP_COEFFICIENTS": (
        "PDXP1",
        "PDXP2",
        "PDXP3",
        "PKYP1",
        "PDYP1",
        "PDYP2",
        "PDYP3",
        "PDYP4",
        "PHYP1",
        "PHYP2",
        "PHYP3",
        "PHYP4",
        "PECP1",
        "PECP2",
        "QDTP1",
        "QCRP1",
        "QCRP2",
        "QBRP1",
        "QDRP1",
        "QDRP2",
    ),  # fmt: skip
    "LOADED_RADIUS_COEFFICIENTS": (
        "Q_RE0",
        "QV1",
        "QV2",
        "QFCX",
        "QFCY",
        "QFCG",
        "QFZ1",
        "QFZ2",
        "PFZ1",
        "Q_V1",
        "Q_V2",
        "Q_FZ1",
        "Q_FZ2",
        "Q_FCX",
        "Q_FCY",
        "Q_CAM",
    ),  # fmt: skip
}

#: sections whose content is a table, not KEY = value lines (kept out, with a note)
TABLE_SECTIONS = ("SHAPE", "FZ_ROAD_COEFFICIENTS", "DEFLECTION_LOAD_CURVE", "BOTTOMING_CURVE")

#: sections of coefficients: a key there that no section knows is an error, not a vendor's extra
STRICT_SECTIONS = tuple(s for s in SECTIONS if s.endswith("_COEFFICIENTS") or s.endswith("_RANGE")) + ("UNITS",)

#: key -> its dimension as exponents of (length, force, mass, time, angle); others are dimensionless
DIMENSIONS: dict[str, tuple[int, int, int, int, int]] = {
    **dict.fromkeys(
        (
            "UNLOADED_RADIUS",
            "WIDTH",
            "RIM_RADIUS",
            "RIM_WIDTH",
            "BOTTOM_OFFST",
            "ELLIPS_SHIFT",
            "ELLIPS_LENGTH",
            "ELLIPS_HEIGHT",
            "ELLIPS_MAX_STEP",
        ),
        (1, 0, 0, 0, 0),
    ),  # fmt: skip
    **dict.fromkeys(("FNOMIN", "FZMIN", "FZMAX"), (0, 1, 0, 0, 0)),
    **dict.fromkeys(
        ("VERTICAL_STIFFNESS", "BOTTOM_STIFF", "LONGITUDINAL_STIFFNESS", "LATERAL_STIFFNESS"), (-1, 1, 0, 0, 0)
    ),  # fmt: skip
    "YAW_STIFFNESS": (1, 1, 0, 0, -1),
    "VERTICAL_DAMPING": (-1, 1, 0, 1, 0),
    **dict.fromkeys(("INFLPRES", "NOMPRES", "PRESMIN", "PRESMAX", "IP", "IP_NOM"), (-2, 1, 0, 0, 0)),
    **dict.fromkeys(("VXLOW", "LONGVL"), (1, 0, 0, -1, 0)),
    **dict.fromkeys(("MASS", "BELT_MASS", "MBELT", "TIRE_MASS"), (0, 0, 1, 0, 0)),
    **dict.fromkeys(("IXX", "IYY", "BELT_IXX", "BELT_IYY"), (2, 0, 1, 0, 0)),
    "GRAVITY": (1, 0, 0, -2, 0),
    **dict.fromkeys(("FREQ_LONG", "FREQ_LAT", "FREQ_YAW", "FREQ_WINDUP"), (0, 0, 0, -1, 0)),
    **dict.fromkeys(("ALPMIN", "ALPMAX", "CAMMIN", "CAMMAX"), (0, 0, 0, 0, 1)),
}

#: [UNITS] key -> accepted names (lower case) -> factor to SI
UNIT_NAMES: dict[str, dict[str, float]] = {
    "LENGTH": {
        **dict.fromkeys(("meter", "meters", "metre", "metres", "m"), 1.0),
        **dict.fromkeys(("millimeter", "millimeters", "millimetre", "mm"), 1e-3),
        **dict.fromkeys(("centimeter", "centimeters", "centimetre", "cm"), 1e-2),
        **dict.fromkeys(("kilometer", "kilometers", "kilometre", "km"), 1e3),
        **dict.fromkeys(("inch", "inches", "in"), 0.0254),
        **dict.fromkeys(("foot", "feet", "ft"), 0.3048),
    },
    "FORCE": {
        **dict.fromkeys(("newton", "newtons", "n"), 1.0),
        **dict.fromkeys(("kilonewton", "kilonewtons", "kn"), 1e3),
        **dict.fromkeys(("pound_force", "lbf"), 4.4482216152605),
        **dict.fromkeys(("kilogram_force", "kgf"), 9.80665),
        "dyne": 1e-5,
    },
    "ANGLE": {
        **dict.fromkeys(("radian", "radians", "rad"), 1.0),
        **dict.fromkeys(("degree", "degrees", "deg"), math.pi / 180),
    },
    "MASS": {
        **dict.fromkeys(("kilogram", "kilograms", "kg"), 1.0),
        **dict.fromkeys(("gram", "grams", "g"), 1e-3),
        **dict.fromkeys(("tonne", "tonnes", "megagram"), 1e3),
        **dict.fromkeys(("pound_mass", "lbm"), 0.45359237),
        "slug": 14.59390294,
    },
    "TIME": {
        **dict.fromkeys(("second", "seconds", "sec", "s"), 1.0),
        **dict.fromkeys(("millisecond", "milliseconds", "ms"), 1e-3),
        **dict.fromkeys(("minute", "minutes", "min"), 60.0),
        **dict.fromkeys(("hour", "hours", "hr", "h"), 3600.0),
    },
    "PRESSURE": {
        **dict.fromkeys(("pascal", "pa"), 1.0),
        **dict.fromkeys(("kilopascal", "kpa"), 1e3),
        "bar": 1e5,
        "psi": 6894.757293168,
    },
}

#: the coefficients without which a file is not a tyre: missing ones are an error
REQUIRED = (
    "FNOMIN", "UNLOADED_RADIUS", "LONGVL", "VXLOW", "PCX1", "PDX1", "PEX1", "PKX1", "PCY1", "PDY1", "PEY1", "PKY1",
    "PKY2", "QBZ1", "QCZ1", "QDZ1", "QEZ1",
)  # fmt: skip
REQUIRED_MF61 = ("NOMPRES", "PKY4")

#: defaults of the other coefficients the equations read, when the file has none (listed in the notes)
DEFAULT_ONE = tuple(n for n in SECTIONS["SCALING_COEFFICIENTS"] if n != "LMUV")
#: PAC2002 fixes what MF 6.1 made coefficients: the exponent 2 of K_yalpha, My proportional to Fz
PAC2002_FIXED = {"PKY4": 2.0, "QSY7": 1.0}

#: what the equations of this stage do not use, by what it is (one note each, when the file has it)
UNUSED = {
    "turn slip (every zeta = 1)": SECTIONS["TURNSLIP_COEFFICIENTS"],
    "belt dynamics and structural stiffness (MF-Swift)": SECTIONS["STRUCTURAL"] + ("QTZ1", "MBELT"),
    "relaxation lengths (for the relaxation variant; the steady forces do not use them)": (
        "PTX1",
        "PTX2",
        "PTX3",
        "PTY1",
        "PTY2",
        "PTY3",
        "LSGKP",
        "LSGAL",
    ),  # fmt: skip
    "vertical stiffness and loaded radius (the model's suspension-plus-tyre spring carries the load)": (
        tuple(k for k in SECTIONS["VERTICAL"] if k != "FNOMIN") + SECTIONS["LOADED_RADIUS_COEFFICIENTS"]
    ),  # fmt: skip
    "contact patch and enveloping": SECTIONS["CONTACT_PATCH"],
    "inertia (the model's wheel carries its own)": SECTIONS["INERTIA"],
    "scaling factors of terms not modelled": ("LGYR", "LMP", "LCZ", "LMPHI", "LKYG", "QBZ6"),
}

#: the coefficients the equations divide by (or raise to a power, or that must be a length),
#: with the range a file's value must lie in: key -> (bound, unit, why); bound "> 0", ">= 0" or "!= 0"
VALUE_RANGES = {
    "FNOMIN": ("> 0", "N", "the loads are divided by Fz0' = LFZO FNOMIN (4.E1-4.E2a); give the nominal load"),
    "LFZO": ("> 0", "-", "the loads are divided by Fz0' = LFZO FNOMIN (4.E1-4.E2a); 1 leaves FNOMIN as it is"),
    "NOMPRES": ("> 0", "Pa", "the pressure terms divide by it, dpi = (p - NOMPRES) / NOMPRES (4.E2b)"),
    "INFLPRES": ("> 0", "Pa", "My raises p / NOMPRES to the power QSY8 (4.E70); give the inflation pressure"),
    "LONGVL": ("> 0", "m/s", "the slip speed and My divide the speed by it (4.E7, 4.E70); give the test speed"),
    "VXLOW": ("> 0", "m/s", "the low-speed fade of the shifts divides the speed by it; 1 m/s is usual"),
    "UNLOADED_RADIUS": ("> 0", "m", "the free radius: the trail and every moment scale with it (4.E42, 4.E69)"),
    "LMUX": ("> 0", "-", "a scaling of the friction; B_x divides by the peak C_x D_x (4.E13, 4.E16); 1 is neutral"),
    "LMUY": ("> 0", "-", "a scaling of the friction; B_t and B_r divide by it (4.E40, 4.E45); 1 is neutral"),
    "LMUV": (">= 0", "-", "LMUX and LMUY are divided by 1 + LMUV V_s / LONGVL (4.E7); 0 turns it off"),
    "PCX1": ("> 0", "-", "the shape factor C_x: B_x divides by C_x D_x (4.E11, 4.E16)"),
    "PCY1": ("> 0", "-", "the shape factor C_y: B_y divides by C_y D_y (4.E21, 4.E26)"),
    "LCX": ("> 0", "-", "scales the shape factor C_x, which B_x divides by (4.E11, 4.E16); 1 is neutral"),
    "LCY": ("> 0", "-", "scales the shape factor C_y, which B_y divides by (4.E21, 4.E26); 1 is neutral"),
    "PKY1": ("!= 0", "-", "K_yalpha, which the shifts and the aligning moment divide by, is proportional to it "
             "(4.E25, 4.E27, 4.E38)"),
    "PKY2": ("> 0", "-", "K_yalpha divides the load by PKY2 Fz0' (4.E25)"),
    "PTY2": ("> 0", "-", "the lateral relaxation length divides the load by PTY2 Fz0'"),
}  # fmt: skip

#: the pairs of a file's ranges: (minimum key, maximum key)
RANGE_PAIRS = (("FZMIN", "FZMAX"), ("PRESMIN", "PRESMAX"), ("KPUMIN", "KPUMAX"), ("ALPMIN", "ALPMAX"),
               ("CAMMIN", "CAMMAX"))  # fmt: skip
