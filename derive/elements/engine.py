"""Engine torque on the crank (eq 12-18), in the paper's two approaches.

Shared steady-state maps (paper's names):

- pump speed omega_p = i_p * omega_d (eq 17); rack position h = i_r * phi_e, with phi_e
  the pedal angle phi_p or, below idle, the idle governor's demand, whichever is larger:
  phi_e = max(phi_p, k_gov (omega_idle - omega_d)), omega_idle = pi n_idle / 30, so the
  engine holds idle with a proportional droop when the clutch opens. The max is
  ``compact_max`` with the band phi_gov_eps: phi_e is exactly phi_p while the demand is
  at or below the pedal (the governor adds no fuel above idle) and exactly the demand
  from phi_p + phi_gov_eps on, blended C-infinity in between;
- cyclic fuel delivery q_c = b1 + b2 w_p + b3 h + b4 w_p^2 + b5 h^2 + b6 w_p h (eq 16);
- effective torque M = a1 + a2 q + a3 w_d + a4 q^2 + a5 w_d^2 + a6 q w_d (eq 15);
- external speed characteristic (full load), with n_d in rpm as in the paper:
  M_fl = a_fl1 + a_fl2 n_d + a_fl3 n_d^2 (eq 14), which caps the torque (smooth min).

Approaches (``ENGINES``):

- ``quasi_steady`` (Approach 1): q_c from eq 16 at the current rack position; the
  pedal staircase is an input (runtime/maneuvers.py) whose steps are integrator breakpoints.
- ``quasi_steady_linear`` (Approach 1 with eq 13): straight partial characteristics
  M = k n_d + a_i h (n_d in rpm, intercept proportional to rack travel), capped by eq 14.
- ``transient_fuel`` (Approach 2): q_c(t) = q0 + q1 (1 - exp(-alpha t)) (eq 18) in eq 15.
- ``fuel_state`` (Approach 2, general form): a fuel-delivery state with
  dq_c/dt = alpha (q_ss - q_c), q_ss from eq 16; equal to eq 18 for a rack step.

The torque acts between crank and chassis (the chassis takes the reaction). In Approach 2
by eq 18 the fuel delivery is a function of time alone, so neither pedal nor governor
reaches it; Approach 2s (the state form) follows both.
"""

from __future__ import annotations

import sympy as sp
from sympy.physics.mechanics import Torque

from ..parameters import INF, NUMERICAL, Parameter, param
from .base import Coordinate, Element, Input, ModelContext, Output, compact_max, smooth_min

ENGINES = ("quasi_steady", "quasi_steady_linear", "transient_fuel", "fuel_state")
MAPS = (
    "synthetic map built for this project: about 250 N·m peak at 2000 rpm for 50 mg "
    "per stroke (4 cylinders, 42.5 MJ/kg, about 40 % indicated efficiency)"
)
CALIBRATED = (
    "nominal; the paper scenario overrides it with the value `vehicle-eom calibrate-paper` "
    "fits to the paper's reported speeds (runtime/inputs/scenarios/paper.toml)"
)

#: the crank, pump, rack, full-load curve (eq 14) and idle governor of every approach
CRANK_PARAMETERS: tuple[Parameter, ...] = (
    param(
        "I_d",
        "kg*m^2",
        "crank, flywheel and gearbox input inertia (eq 12)",
        0.25,
        "typical 1.9 l diesel with dual-mass flywheel",
        0,
        100.0,
        True,
    ),
    param("i_p", "-", "crank to injection-pump shaft ratio (eq 17)", 0.5, "four-stroke in-line pump", 0, 10.0, True),
    param(
        "i_r",
        "m/rad",
        "pedal angle to fuel-rack position ratio, h = i_r * phi_p",
        0.035,
        "12 mm rack travel over about 20 degrees of pedal",
        0,
        1.0,
        True,
    ),
    param("a_fl1", "N*m", "eq 14 full-load curve, constant (n_d in rpm)", 170.0, MAPS),
    param("a_fl2", "N*m*min", "eq 14 full-load curve, coefficient of n_d (rpm)", 0.08, MAPS),
    param("a_fl3", "N*m*min^2", "eq 14 full-load curve, coefficient of n_d^2 (rpm)", -2.0e-5, MAPS),
    param("M_eps", "N*m", "smoothing width of the full-load cap min(M, M_fl)", 2.0, NUMERICAL, 0, 100.0, True),
    param("n_idle", "rpm", "idle speed the governor holds", 800.0, "typical passenger-car diesel", 0, 5000.0, True),
    param(
        "k_gov",
        "rad*s/rad",
        "idle-governor gain: pedal angle added per rad/s below idle",
        0.01,
        "about 20 rpm droop for a 20 N m load at idle on the default maps; 0: no governor",
        0,
        10.0,
    ),
    param(
        "phi_gov_eps",
        "rad",
        "band of the governor's max(pedal, demand): exact below the pedal and from pedal + band on",
        0.03,
        NUMERICAL,
        0,
        0.1,
        True,
    ),
)

#: eq 16, the cyclic fuel delivery map
FUEL_MAP_PARAMETERS: tuple[Parameter, ...] = (
    param("b1", "kg", "eq 16 constant term (cyclic fuel delivery per stroke)", 3.0e-6, MAPS),
    param("b2", "kg*s/rad", "eq 16 coefficient of omega_p", -1.0e-8, MAPS),
    param("b3", "kg/m", "eq 16 coefficient of h", 4.6e-3, MAPS),
    param("b4", "kg*s^2/rad^2", "eq 16 coefficient of omega_p^2", 0.0, MAPS),
    param("b5", "kg/m^2", "eq 16 coefficient of h^2", -0.05, MAPS),
    param("b6", "kg*s/(rad*m)", "eq 16 coefficient of omega_p*h", 1.5e-6, MAPS),
)

#: eq 15, the effective torque map
TORQUE_MAP_PARAMETERS: tuple[Parameter, ...] = (
    param("a1", "N*m", "eq 15 constant term", -15.0, MAPS),
    param("a2", "N*m/kg", "eq 15 coefficient of q", 5.6e6, MAPS),
    param("a3", "N*m*s/rad", "eq 15 coefficient of omega_d", -0.02, MAPS),
    param("a4", "N*m/kg^2", "eq 15 coefficient of q^2", -1.0e10, MAPS),
    param("a5", "N*m*s^2/rad^2", "eq 15 coefficient of omega_d^2", -1.0e-4, MAPS),
    param("a6", "N*m*s/(kg*rad)", "eq 15 coefficient of q*omega_d", 1.5e3, MAPS),
)

#: eq 13, the straight partial characteristics (Approach 1l)
LINEAR_PARAMETERS: tuple[Parameter, ...] = (
    param("k", "N*m*min", "eq 13 slope of the straight partial characteristics (n_d in rpm)", -0.01, MAPS),
    param("a_i", "N*m/m", "eq 13 intercept per metre of rack travel, a_i(h) = a_i * h", 2.5e4, MAPS),
)

#: eq 18, the transient of Approach 2
TRANSIENT_PARAMETERS: tuple[Parameter, ...] = (
    param("q0", "kg", "eq 18 cyclic fuel delivery at the start of the transient", 1.0e-5, CALIBRATED, 0, 0.001),
    param("q1", "kg", "eq 18 rise of the cyclic fuel delivery", 1.0e-5, CALIBRATED, -INF, INF),
)

#: eq 18, the rate of Approach 2 and of its state form
RATE_PARAMETERS: tuple[Parameter, ...] = (
    param("alpha", "1/s", "eq 18 rate of the fuel-delivery transient", 1.0, CALIBRATED, 0, 1000.0, True),
)

#: the maps each approach reads, beside CRANK_PARAMETERS
APPROACH_PARAMETERS: dict[str, tuple[Parameter, ...]] = {
    "quasi_steady": FUEL_MAP_PARAMETERS + TORQUE_MAP_PARAMETERS,
    "quasi_steady_linear": FUEL_MAP_PARAMETERS + LINEAR_PARAMETERS,
    "transient_fuel": TORQUE_MAP_PARAMETERS + TRANSIENT_PARAMETERS + RATE_PARAMETERS,
    "fuel_state": FUEL_MAP_PARAMETERS + TORQUE_MAP_PARAMETERS + RATE_PARAMETERS,
}


def cyclic_fuel_delivery(p, omega_p, h):
    """Eq 16, kg per stroke."""
    return p["b1"] + p["b2"] * omega_p + p["b3"] * h + p["b4"] * omega_p**2 + p["b5"] * h**2 + p["b6"] * omega_p * h


def effective_torque(p, q, omega_d):
    """Eq 15, N*m, from q (kg per stroke) and omega_d (rad/s)."""
    return p["a1"] + p["a2"] * q + p["a3"] * omega_d + p["a4"] * q**2 + p["a5"] * omega_d**2 + p["a6"] * q * omega_d


def full_load_torque(p, n_d):
    """Eq 14, N*m, n_d in rpm (the paper's unit for this map)."""
    return p["a_fl1"] + p["a_fl2"] * n_d + p["a_fl3"] * n_d**2


class Engine(Element):
    """The engine on the crank (module docstring); the crank's coordinate phi_d is the engine's."""

    name = "engine"
    coordinates = (Coordinate("phi_d", "rad", "crank angle (eq 12)"),)
    inputs = (Input("phi_p", "rad", "fuel-control pedal angle"),)

    def __init__(self, approach: str = "quasi_steady"):
        if approach not in ENGINES:
            raise ValueError(f"unknown engine approach {approach!r}; choose one of {ENGINES}")
        self.approach = approach

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        return CRANK_PARAMETERS + APPROACH_PARAMETERS[self.approach]

    def to_loads(self, ctx: ModelContext) -> list:
        p, kin, s = ctx.p, ctx.kin, ctx.sym
        w_d = ctx.define("omega_d", s.speed("phi_d"), "rad/s", "crank speed (eq 12)")
        n_d = ctx.define("n_d", 30 * w_d / sp.pi, "rpm", "crank speed in rpm (eq 13-14 only)")
        # the paper's h; named h_rack here because h is also the centre-of-mass height
        eps = p["phi_gov_eps"]
        w_idle = sp.pi * p["n_idle"] / 30
        phi_gov = ctx.define(
            "phi_gov", p["k_gov"] * (w_idle - w_d), "rad", "idle governor's demand (negative above idle)"
        )
        phi_e = ctx.define("phi_e", compact_max(ctx.u["phi_p"], phi_gov, eps), "rad", "effective pedal angle")
        h = ctx.define("h_rack", p["i_r"] * phi_e, "m", "fuel-rack position h = i_r phi_e")
        w_p = ctx.define("omega_p", p["i_p"] * w_d, "rad/s", "injection-pump speed (eq 17)")
        if self.approach in ("quasi_steady", "quasi_steady_linear"):
            q_c = ctx.define("q_c", cyclic_fuel_delivery(p, w_p, h), "kg", "cyclic fuel delivery (eq 16)")
        elif self.approach == "transient_fuel":
            q_c = ctx.define(
                "q_c",
                p["q0"] + p["q1"] * (1 - sp.exp(-p["alpha"] * ctx.t)),
                "kg",
                "cyclic fuel delivery of the transient (eq 18)",
            )
        else:
            state = ctx.add_state(
                "q_fuel",
                p["alpha"] * (cyclic_fuel_delivery(p, w_p, h) - sp.Symbol("q_fuel", real=True)),
                "kg",
                "fuel-delivery state, dq/dt = alpha (q_ss - q) (general eq 18)",
            )
            q_c = ctx.define("q_c", state, "kg", "cyclic fuel delivery (state)")
        if self.approach == "quasi_steady_linear":
            M_part = p["k"] * n_d + p["a_i"] * h  # eq 13
        else:
            M_part = effective_torque(p, q_c, w_d)  # eq 15
        M_fl = ctx.define("M_fl", full_load_torque(p, n_d), "N*m", "full-load torque (eq 14)")
        M_e = ctx.define("M_e", smooth_min(M_part, M_fl, p["M_eps"]), "N*m", "effective engine torque")
        B = kin.B
        return [Torque(kin.crank, M_e * B.x), Torque(B, -M_e * B.x)]

    def outputs(self, ctx: ModelContext) -> list[Output]:
        q = ctx.quantity
        return [
            Output("omega_d", q("omega_d"), "rad/s", "crankshaft speed"),
            Output("n_d", q("n_d"), "rpm", "crankshaft speed in rpm"),
            Output("M_e", q("M_e"), "N*m", "effective engine torque"),
            Output("q_c", q("q_c"), "kg", "cyclic fuel delivery"),
            Output("h", q("h_rack"), "m", "fuel-pump rack position"),
            Output("phi_p", ctx.u["phi_p"], "rad", "fuel-control pedal angle"),
        ]
