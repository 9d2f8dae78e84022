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

from .base import ModelContext, compact_max, smooth_min

ENGINES = ("quasi_steady", "quasi_steady_linear", "transient_fuel", "fuel_state")


def cyclic_fuel_delivery(p, omega_p, h):
    """Eq 16, kg per stroke."""
    return p["b1"] + p["b2"] * omega_p + p["b3"] * h + p["b4"] * omega_p**2 + p["b5"] * h**2 + p["b6"] * omega_p * h


def effective_torque(p, q, omega_d):
    """Eq 15, N*m, from q (kg per stroke) and omega_d (rad/s)."""
    return p["a1"] + p["a2"] * q + p["a3"] * omega_d + p["a4"] * q**2 + p["a5"] * omega_d**2 + p["a6"] * q * omega_d


def full_load_torque(p, n_d):
    """Eq 14, N*m, n_d in rpm (the paper's unit for this map)."""
    return p["a_fl1"] + p["a_fl2"] * n_d + p["a_fl3"] * n_d**2


class Engine:
    name = "engine"

    def __init__(self, approach: str = "quasi_steady"):
        if approach not in ENGINES:
            raise ValueError(f"unknown engine approach {approach!r}; choose one of {ENGINES}")
        self.approach = approach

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
        q_ss = cyclic_fuel_delivery(p, w_p, h)
        if self.approach in ("quasi_steady", "quasi_steady_linear"):
            q_c = ctx.define("q_c", q_ss, "kg", "cyclic fuel delivery (eq 16)")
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
                p["alpha"] * (q_ss - sp.Symbol("q_fuel", real=True)),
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
