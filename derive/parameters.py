"""The parameter table of the vehicle model: name, unit, meaning, default and source.

The paper (Gramenova-Angelova & Ivanova) gives the structure of the model but no
parameter values. The defaults below describe a plausible light diesel passenger car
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
``rear.NAME``, declared in derive/tyre_parameters.py (whose docstring lists the names) and
appended here; their fitted coefficients are regression coefficients too.

The numbers here are plain data; `derive.symbols` turns them into SymPy symbols and
the exporter copies them into generated/manifest.json.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .tyre_parameters import TYRE_PARAMETER_ROWS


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
_CAR = "assumed: typical 1.4 t C-segment diesel car"
_INERTIA = "assumed: typical C-segment car, cf. Heydinger et al., SAE 1999-01-1336"
_GEAR = "assumed: typical five-speed manual gearbox of a 1.9 l diesel car"
_MAPS = (
    "synthetic map built for this project: about 250 N·m peak at 2000 rpm for 50 mg "
    "per stroke (4 cylinders, 42.5 MJ/kg, about 40 % indicated efficiency)"
)
_CALIB = (
    "nominal; the paper scenario overrides it with the value `vehicle-eom calibrate-paper` "
    "fits to the paper's reported speeds (runtime/inputs/scenarios/paper.toml)"
)
_NUM = "numerical regularisation, small against the physical scale"


def _p(name, unit, description, default, source, low=-INF, high=INF, strict_low=False):
    return Parameter(name, unit, description, float(default), source, low, high, strict_low)


#: Every parameter of the model, in a fixed order (the order of the packed vector p).
PARAMETERS: tuple[Parameter, ...] = (
    # --- environment and road (eq 1-3)
    _p("g", "m/s^2", "gravitational acceleration", 9.81, "standard gravity, rounded", 0, 30.0, True),
    _p(
        "alpha_x",
        "rad",
        "longitudinal road slope, positive downhill along N.x (eq 1)",
        0.0,
        "flat road, as in the paper's experiment",
        -0.5,
        0.5,
    ),
    _p(
        "alpha_y",
        "rad",
        "cross slope of the road, positive downhill along N.y (eq 2)",
        0.0,
        "flat road, as in the paper's experiment",
        -0.5,
        0.5,
    ),
    # --- chassis
    _p("m", "kg", "total vehicle mass, sprung and unsprung", 1400.0, _CAR, 0, 100000.0, True),
    _p("I_xx", "kg*m^2", "roll moment of inertia about the centre of mass", 500.0, _INERTIA, 0, 1000000.0, True),
    _p("I_yy", "kg*m^2", "pitch moment of inertia about the centre of mass", 2200.0, _INERTIA, 0, 1000000.0, True),
    _p("I_zz", "kg*m^2", "yaw moment of inertia about the centre of mass", 2400.0, _INERTIA, 0, 1000000.0, True),
    _p("I_xz", "kg*m^2", "product of inertia in body axes", 60.0, _INERTIA, -100000.0, 100000.0),
    _p("a", "m", "centre of mass to front axle", 1.15, _CAR, 0, 10.0, True),
    _p("b", "m", "centre of mass to rear axle", 1.45, _CAR, 0, 10.0, True),
    _p("t_f", "m", "front track width", 1.50, _CAR, 0, 5.0, True),
    _p("t_r", "m", "rear track width", 1.48, _CAR, 0, 5.0, True),
    _p("h", "m", "centre-of-mass height above the road at static equilibrium", 0.55, _CAR, 0, 5.0, True),
    # --- aerodynamics (eq 1-2): F = -w * |v_h| * v_h
    _p(
        "w_x",
        "kg/m",
        "drag coefficient 0.5*rho*c_d*A along N.x (eq 1)",
        0.42,
        "0.5 * 1.2 kg/m^3 * c_d 0.32 * A 2.2 m^2, cf. Gillespie (2021) ch. 4",
        0,
        10.0,
    ),
    _p("w_y", "kg/m", "drag coefficient along N.y (eq 2)", 0.42, "taken equal to w_x", 0, 10.0),
    # --- wheels
    _p("r_w", "m", "wheel (dynamic rolling) radius", 0.31, "205/55 R16 tyre", 0, 2.0, True),
    _p("I_w", "kg*m^2", "wheel spin inertia, with brake disc and half shaft", 1.2, _INERTIA, 0, 100.0, True),
    _p("I_wt", "kg*m^2", "wheel transverse inertia (about a diameter)", 0.6, _INERTIA, 0, 100.0),
    # --- vertical suspension-plus-tyre elements (eq 7)
    _p(
        "c_ok_f",
        "N/m",
        "equivalent vertical stiffness of a front corner (eq 7)",
        26000.0,
        "ride frequency about 1.3 Hz at the front corner load",
        0,
        10000000.0,
        True,
    ),
    _p(
        "c_ok_r",
        "N/m",
        "equivalent vertical stiffness of a rear corner (eq 7)",
        28000.0,
        "ride frequency about 1.5 Hz at the rear corner load",
        0,
        10000000.0,
        True,
    ),
    _p(
        "beta_ok_f",
        "N*s/m",
        "equivalent vertical damping of a front corner (eq 7)",
        2200.0,
        "damping ratio about 0.35",
        0,
        1000000.0,
    ),
    _p(
        "beta_ok_r",
        "N*s/m",
        "equivalent vertical damping of a rear corner (eq 7)",
        2200.0,
        "damping ratio about 0.35",
        0,
        1000000.0,
    ),
    _p("N_eps", "N", "width of the smooth lift-off clamp of N_i", 5.0, _NUM, 0, 1000.0, True),
    # --- anti-roll bars: torque k_arb phi per axle, as -+ k_arb phi / t on the axle's normal loads
    _p(
        "k_arb_f",
        "N*m/rad",
        "front anti-roll bar, roll stiffness per rad of body roll",
        0.0,
        "none on the default car (the paper's model has none); a car's bar is some 10-60 kN*m/rad",
        0,
        1e5,
    ),
    _p(
        "k_arb_r",
        "N*m/rad",
        "rear anti-roll bar, roll stiffness per rad of body roll",
        0.0,
        "none on the default car (the paper's model has none); a car's bar is some 10-60 kN*m/rad",
        0,
        1e5,
    ),
    # --- tyres (eq 8-10)
    _p("mu", "-", "tyre-road friction coefficient (eq 10)", 0.9, "dry asphalt", 0, 3.0, True),
    _p(
        "B_mf",
        "-",
        "Magic Formula stiffness factor B",
        12.0,
        "gives about 15 N/N/rad cornering stiffness with C_mf and mu, cf. Pacejka (2012) ch. 4",
        0,
        1000.0,
        True,
    ),
    _p("C_mf", "-", "Magic Formula shape factor C", 1.4, "Pacejka (2012), passenger-car lateral", 0, 2.0, True),
    _p("E_mf", "-", "Magic Formula curvature factor E", 0.2, "Pacejka (2012), passenger-car range", -10.0, 1.0),
    _p(
        "K_s",
        "1/rad",
        "slip stiffness per unit load of the tanh tyre law",
        15.0,
        "typical cornering stiffness of a passenger-car tyre, cf. Rajamani (2012) ch. 2",
        0,
        1000.0,
        True,
    ),
    _p("v_eps", "m/s", "regularising speed of eq 8-9, max(|v_x|, v_eps) smoothed", 0.2, _NUM, 0, 10.0, True),
    _p("sigma_eps", "-", "regularisation of the combined slip magnitude", 1e-4, _NUM, 0, 0.1, True),
    _p("t_p", "m", "pneumatic trail (self-aligning moment)", 0.03, "typical, Pacejka (2012) ch. 1", 0, 0.5),
    _p("t_c", "m", "caster trail of the front wheels", 0.02, "typical passenger car", 0, 0.5),
    _p("f_r", "-", "rolling-resistance coefficient (eq 6)", 0.012, "radial tyre on asphalt, Gillespie (2021)", 0, 0.1),
    _p("omega_eps", "rad/s", "smoothing of sign(dgamma/dt) in eq 6", 0.5, _NUM, 0, 100.0, True),
    _p("brake_front", "-", "front share of the brake torque", 0.65, "typical brake balance", 0, 1.0),
    _p(
        "tau_brake",
        "s",
        "time constant of each wheel's first-order brake actuator (pressure build-up)",
        0.03,
        "hydraulic brake with ABS modulator: pressure rise times of 20-50 ms, Reif (ed.), Brakes, "
        "Brake Control and Driver Assistance Systems (2014)",
        0,
        1.0,
        True,
    ),
    _p(
        "tau_c",
        "s",
        "time constant of the drift stabilisation of the rolling constraints (variable-DOF variants)",
        0.01,
        "numerical: a fraction of the tyre relaxation time, Baumgarte (1972)",
        0,
        10.0,
        True,
    ),
    # --- steering system (eq 11)
    _p(
        "I_theta",
        "kg*m^2",
        "steering inertia about the kingpins, both sides (eq 11)",
        1.0,
        "assumed: two knuckles with wheels about their kingpins",
        0,
        100.0,
        True,
    ),
    _p(
        "i_s",
        "-",
        "steering ratio, steering-wheel angle to road-wheel angle",
        16.0,
        "typical passenger car",
        0,
        100.0,
        True,
    ),
    _p(
        "k_s",
        "N*m/rad",
        "steering-system torsional stiffness at the road wheels",
        20000.0,
        "typical steering compliance",
        0,
        10000000.0,
        True,
    ),
    _p(
        "c_s", "N*m*s/rad", "steering-system damping at the road wheels", 200.0, "damping ratio about 0.7", 0, 1000000.0
    ),
    # --- driveline (M_c of eq 12)
    _p(
        "I_d",
        "kg*m^2",
        "crank, flywheel and gearbox input inertia (eq 12)",
        0.25,
        "typical 1.9 l diesel with dual-mass flywheel",
        0,
        100.0,
        True,
    ),
    _p("i_0", "-", "final-drive ratio", 3.94, _GEAR, 0, 20.0, True),
    _p("i_g1", "-", "first gear ratio", 3.78, _GEAR, 0, 20.0, True),
    _p("i_g2", "-", "second gear ratio", 2.12, _GEAR, 0, 20.0, True),
    _p("i_g3", "-", "third gear ratio", 1.36, _GEAR, 0, 20.0, True),
    _p("i_g4", "-", "fourth gear ratio", 0.97, _GEAR, 0, 20.0, True),
    _p("i_g5", "-", "fifth gear ratio", 0.76, _GEAR, 0, 20.0, True),
    _p(
        "k_dl",
        "N*m/rad",
        "driveline torsional stiffness at the driven wheels",
        8000.0,
        "gives a 3 to 4 Hz shuffle mode in second gear",
        0,
        10000000.0,
        True,
    ),
    _p(
        "c_dl",
        "N*m*s/rad",
        "driveline torsional damping at the driven wheels",
        200.0,
        "damping ratio about 0.3 of the shuffle mode",
        0,
        1000000.0,
        True,
    ),
    _p(
        "T_cl_max",
        "N*m",
        "clutch torque capacity at the crank, clutch input 1 (fully closed)",
        400.0,
        "1.6 x the engine's peak torque, a usual clutch reserve (Naunheimer et al., Automotive Transmissions, 2011)",
        0,
        100000.0,
        True,
    ),
    _p(
        "M_cl_eps",
        "N*m",
        "smoothing width of the clutch's lock/slip transition, at the crank",
        1.0,
        _NUM,
        0,
        100.0,
        True,
    ),
    # --- engine maps (eq 13-17)
    _p("i_p", "-", "crank to injection-pump shaft ratio (eq 17)", 0.5, "four-stroke in-line pump", 0, 10.0, True),
    _p(
        "i_r",
        "m/rad",
        "pedal angle to fuel-rack position ratio, h = i_r * phi_p",
        0.035,
        "12 mm rack travel over about 20 degrees of pedal",
        0,
        1.0,
        True,
    ),
    _p("a1", "N*m", "eq 15 constant term", -15.0, _MAPS),
    _p("a2", "N*m/kg", "eq 15 coefficient of q", 5.6e6, _MAPS),
    _p("a3", "N*m*s/rad", "eq 15 coefficient of omega_d", -0.02, _MAPS),
    _p("a4", "N*m/kg^2", "eq 15 coefficient of q^2", -1.0e10, _MAPS),
    _p("a5", "N*m*s^2/rad^2", "eq 15 coefficient of omega_d^2", -1.0e-4, _MAPS),
    _p("a6", "N*m*s/(kg*rad)", "eq 15 coefficient of q*omega_d", 1.5e3, _MAPS),
    _p("b1", "kg", "eq 16 constant term (cyclic fuel delivery per stroke)", 3.0e-6, _MAPS),
    _p("b2", "kg*s/rad", "eq 16 coefficient of omega_p", -1.0e-8, _MAPS),
    _p("b3", "kg/m", "eq 16 coefficient of h", 4.6e-3, _MAPS),
    _p("b4", "kg*s^2/rad^2", "eq 16 coefficient of omega_p^2", 0.0, _MAPS),
    _p("b5", "kg/m^2", "eq 16 coefficient of h^2", -0.05, _MAPS),
    _p("b6", "kg*s/(rad*m)", "eq 16 coefficient of omega_p*h", 1.5e-6, _MAPS),
    _p("a_fl1", "N*m", "eq 14 full-load curve, constant (n_d in rpm)", 170.0, _MAPS),
    _p("a_fl2", "N*m*min", "eq 14 full-load curve, coefficient of n_d (rpm)", 0.08, _MAPS),
    _p("a_fl3", "N*m*min^2", "eq 14 full-load curve, coefficient of n_d^2 (rpm)", -2.0e-5, _MAPS),
    _p("M_eps", "N*m", "smoothing width of the full-load cap min(M, M_fl)", 2.0, _NUM, 0, 100.0, True),
    # --- idle governor
    _p("n_idle", "rpm", "idle speed the governor holds", 800.0, "typical passenger-car diesel", 0, 5000.0, True),
    _p(
        "k_gov",
        "rad*s/rad",
        "idle-governor gain: pedal angle added per rad/s below idle",
        0.01,
        "about 20 rpm droop for a 20 N m load at idle on the default maps; 0: no governor",
        0,
        10.0,
    ),
    _p(
        "phi_gov_eps",
        "rad",
        "band of the governor's max(pedal, demand): exact below the pedal and from pedal + band on",
        0.03,
        _NUM,
        0,
        0.1,
        True,
    ),
    _p("k", "N*m*min", "eq 13 slope of the straight partial characteristics (n_d in rpm)", -0.01, _MAPS),
    _p("a_i", "N*m/m", "eq 13 intercept per metre of rack travel, a_i(h) = a_i * h", 2.5e4, _MAPS),
    # --- Approach 2: transient cyclic fuel delivery (eq 18)
    _p("q0", "kg", "eq 18 cyclic fuel delivery at the start of the transient", 1.0e-5, _CALIB, 0, 0.001),
    _p("q1", "kg", "eq 18 rise of the cyclic fuel delivery", 1.0e-5, _CALIB, -INF, INF),
    _p("alpha", "1/s", "eq 18 rate of the fuel-delivery transient", 1.0, _CALIB, 0, 1000.0, True),
    # --- Magic Formula 6.1 / PAC2002 tyres, front.NAME and rear.NAME (derive/tyre_parameters.py)
    *(Parameter(*row) for row in TYRE_PARAMETER_ROWS),
)
