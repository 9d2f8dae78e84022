"""Calibrate the paper scenario's transient parameters to the paper's reported speeds.

The paper reports only that the speed rises from about 5 m/s to about 13 m/s
(Approach 1) and about 15 m/s (Approach 2) over the interval. Only the transient
parameters are calibrated; the vehicle and the steady-state engine maps stay at their
defaults. Unknowns: the final pedal angle and the transition time of Approach 1's
staircase (its start pedal and number of steps are fixed), and alpha, q0, q1 of eq 18.
Residuals, solved by least squares (scipy.optimize.least_squares):

- (v_final,1 - 13 m/s) / 0.05 m/s and (v_final,2 - 15 m/s) / 0.05 m/s;
- q0 equals Approach 1's initial cyclic fuel delivery (identical initial conditions),
  scaled by 0.1 mg;
- weak priors that keep the problem square: transition time 4 s (scale 2 s) and
  alpha 1 1/s (scale 0.5 1/s).

``vehicle-eom calibrate-paper`` runs it and rewrites runtime/inputs/scenarios/paper.toml.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from vehicle_eom.runtime.files import atomic_write_text
from vehicle_eom.runtime.inputs.maneuvers import Staircase
from vehicle_eom.runtime.inputs.scenario import BUILTIN_DIR, load_scenario
from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.run import prepare

TARGETS = {"1": 13.0, "2": 15.0}
PEDAL_START = 0.05  # rad, part load
STEPS = 5


def _runs(theta, sims, base):
    pedal_end, duration, alpha, q0, q1 = theta
    out = {}
    for a in ("1", "2"):
        sc = replace(
            base,
            inputs=base.inputs | {"phi_p": Staircase(0.0, duration, PEDAL_START, pedal_end, STEPS)},
            parameters=base.parameters | {"alpha": alpha, "q0": q0, "q1": q1},
        )
        _, _, p, _ = prepare(sc, model=sims[a].model)
        out[a] = sims[a].run_scenario(sc, p)
    return out


def calibrate(verbose: bool = True) -> dict:
    """Return the calibrated values and the achieved speeds."""
    from scipy.optimize import least_squares

    base = load_scenario("paper")
    sims = {}
    for a in ("1", "2"):
        _, model, _, _ = prepare(base, approach=a)
        sims[a] = Simulator(model)
    theta0 = np.array([0.10, 4.0, 1.0, 1.0e-5, 1.0e-5])
    scale = np.array([0.02, 1.0, 0.5, 1e-6, 1e-6])

    def residual(s):
        theta = theta0 + s * scale
        r = _runs(theta, sims, base)
        res = [
            (r["1"]["v"][-1] - TARGETS["1"]) / 0.05,
            (r["2"]["v"][-1] - TARGETS["2"]) / 0.05,
            (theta[3] - r["1"]["q_c"][0]) / 1e-7,
            (theta[1] - 4.0) / 2.0,
            (theta[2] - 1.0) / 0.5,
        ]
        if verbose:
            print(
                f"  pedal_end={theta[0]:.4f} T={theta[1]:.3f} alpha={theta[2]:.3f} q0={theta[3]:.4g} "
                f"q1={theta[4]:.4g} -> v1={r['1']['v'][-1]:.3f} v2={r['2']['v'][-1]:.3f}",
                flush=True,
            )
        return np.array(res)

    fit = least_squares(residual, np.zeros(5), x_scale=1.0, diff_step=1e-3, xtol=1e-8, max_nfev=60)
    theta = theta0 + fit.x * scale
    r = _runs(theta, sims, base)
    return {
        "pedal_start": PEDAL_START,
        "pedal_end": float(theta[0]),
        "duration": float(theta[1]),
        "steps": STEPS,
        "alpha": float(theta[2]),
        "q0": float(theta[3]),
        "q1": float(theta[4]),
        "v_final_1": float(r["1"]["v"][-1]),
        "v_final_2": float(r["2"]["v"][-1]),
        "cost": float(fit.cost),
    }


def write_paper_scenario(values: dict) -> str:
    """Rewrite runtime/inputs/scenarios/paper.toml with calibrated values; returns the path."""
    path = BUILTIN_DIR / "paper.toml"
    text = f"""# The paper's experiment (section 4): identical conditions for both approaches.
# Initial speed 5 m/s in second gear, a steering input that gives stable curvilinear
# motion, and a pedal transient from part load towards full load over 10 s.
# The transient parameters (pedal staircase, and alpha, q0, q1 of eq 18) are
# calibrated to the paper's reported speeds by `vehicle-eom calibrate-paper`
# (runtime/studies/calibration.py), which wrote this file: final speeds
# {values["v_final_1"]:.3f} m/s (Approach 1) and {values["v_final_2"]:.3f} m/s (Approach 2).

[scenario]
name = "paper"
description = "paper's experiment: 5 m/s, steady steer, pedal transient towards full load"
duration = 10.0
output_step = 0.02
initial_speed = 5.0
approach = "1"
tyre = "mf"

[inputs]
gear = 2
M_b = 0.0

[inputs.delta_sw]
kind = "ramp"
t_start = 0.0
t_end = 1.0
start_value = 0.0
end_value = 0.6

[inputs.phi_p]
kind = "staircase"
t_start = 0.0
duration = {values["duration"]!r}
start_value = {values["pedal_start"]!r}
end_value = {values["pedal_end"]!r}
steps = {values["steps"]}

[parameters]
q0 = {values["q0"]!r}
q1 = {values["q1"]!r}
alpha = {values["alpha"]!r}
"""
    atomic_write_text(path, text)
    return str(path)
