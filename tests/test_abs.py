"""ABS (runtime/driver/chassis.py) on straight and split-friction stops: the slip it holds against
its target, locked wheels, heading and deceleration against mu g, with and without it."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.driver.chassis import peak_slip


@pytest.fixture(scope="module")
def full_demand():
    """Braking from 100 km/h at the demand of mu g (the driver's full brake), without and with ABS."""
    mu_g = 0.9 * 9.81
    return mu_g, {abs_: ve.procedures.braking(deceleration=mu_g, abs=abs_) for abs_ in (False, True)}


@pytest.mark.parametrize("car", [None, "commonroad_bmw320i"])
def test_the_target_slip_is_the_tyres_peak(model, car):
    """The default abs_slip is where the Magic Formula's force peaks: its slope there is zero
    (on the default car and on the BMW 320i, whose tyre peaks earlier: the README's 0.149)."""
    P = {**model.defaults(), **(ve.vehicles()[car].parameters if car else {})}
    s = peak_slip(P, "mf")
    if car:  # the figure the README quotes
        readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
        quoted = re.search(r"0\.192 on the default car, ([0-9.]+) on the BMW 320i", readme)
        assert quoted and f"{s:.3f}" == quoted.group(1)

    def g(x):
        Bs = P["B_mf"] * x
        return np.sin(P["C_mf"] * np.arctan(Bs - P["E_mf"] * (Bs - np.arctan(Bs))))

    assert g(s) == pytest.approx(1.0, abs=1e-12)
    assert g(s) > g(s - 1e-3) and g(s) > g(s + 1e-3)


@pytest.mark.parametrize("sample", ["externdata_sample_225_50R17", "chrono_pac2002_185_80R14"])
def test_the_mf61_target_slip_and_friction_are_the_tyre_files_own(sample):
    """With the mf61 tyre abs_slip is the braking slip of the tyre's largest -Fx at each axle's
    static load (the smaller axle's) and ESC's friction the smaller axle's peak mu_y, here
    against the tyre alone read from its .tir file (ve.Tyre), not the model's parameters."""
    from vehicle_eom.runtime.driver.chassis import chassis_defaults, tyre_friction
    from vehicle_eom.runtime.model import load_model

    tyre = ve.Tyre.sample(sample)
    P = {**load_model("a1-mf61").defaults(), **ve.tyre_parameters(tyre.path)}
    L = P["a"] + P["b"]
    loads = (P["m"] * P["g"] * P["b"] / (2 * L), P["m"] * P["g"] * P["a"] / (2 * L))
    kappa = np.linspace(-1.0, 0.0, 40001)
    by_hand = min(-kappa[np.argmin(tyre.forces(kappa, 0.0, Fz).Fx)] for Fz in loads)
    assert chassis_defaults(P, "mf61")["abs_slip"] == pytest.approx(by_hand, abs=3e-4)
    assert 0.1 < by_hand < 0.17  # below the mf law's 0.192: these tyres peak earlier
    mu_y = min(float(tyre.peak_friction(Fz).mu_y) for Fz in loads)
    assert tyre_friction(P, "mf61")[1] == pytest.approx(mu_y, rel=1e-9)


def test_abs_holds_the_commanded_slip_once_settled():
    """At 12 m/s^2 of demand every wheel reaches the band: a wheel the ABS releases (the rear pair
    by the wheel of larger slip, select-low) stays within 0.02 of abs_slip once settled."""
    res = ve.procedures.braking(deceleration=12.0, abs=True)
    sol = res.runs["braking"]
    target = peak_slip(res.data["car"].values, "mf")
    settled = (sol.t > 1.2) & (sol["v"] > 3.0)
    slip = {i: -sol[f"kappa{i}"][settled] for i in (1, 2, 3, 4)}
    rel = {i: sol[f"abs_release{i}"][settled] for i in (1, 2, 3, 4)}
    governing = {1: slip[1], 2: slip[2], 3: np.maximum(slip[3], slip[4])}
    for key, s in governing.items():
        acting = rel[key] > 0.01
        assert np.mean(acting) > 0.5, key  # the ABS works this wheel most of the stop
        assert np.max(np.abs(s[acting] - target)) <= 0.02, key
    assert res.kpis["locked_wheels"] == []


def test_with_abs_no_wheel_locks_at_full_demand(full_demand):
    mu_g, runs = full_demand
    off, on = runs[False].kpis, runs[True].kpis
    assert off["locked_wheels"] and off["heading_change_deg"] > 5.0  # without it the rear locks and the car yaws
    assert on["locked_wheels"] == [] and on["heading_change_deg"] <= 2.0
    assert on["mean_fully_developed_deceleration"] >= 0.9 * mu_g
    assert on["stopped"] and on["stopping_distance"] < off["stopping_distance"]
    assert set(on) >= {"heading_change_deg", "max_steer_deg", "locked_wheels"}


def test_split_mu_braking_with_and_without_abs():
    res = ve.procedures.split_mu_braking()
    k = res.kpis
    assert k["stopped_abs"] and k["locked_wheels_abs"] == [] and k["yaw_angle_deg_abs"] < 5.0
    assert set(k["locked_wheels_no_abs"]) == {"fl", "fr", "rl", "rr"} and k["yaw_angle_deg_no_abs"] > 45.0
    assert k["max_steer_deg_abs"] < 0.1 * k["max_steer_deg_no_abs"]


def test_the_bmw_with_abs_at_a_panic_demand():
    """The BMW 320i at 12 m/s^2 of demand (beyond its mu g, every wheel under ABS): no lock,
    heading within 2 deg, MFDD at least 90 % of mu g; without ABS three wheels lock."""
    src = ve.procedures.published_vehicle()
    on = ve.procedures.braking(deceleration=12.0, abs=True, params=src)
    off = ve.procedures.braking(deceleration=12.0, params=src)
    mu_g = on.data["car"].values["mu"] * 9.81
    assert on.kpis["locked_wheels"] == [] and on.kpis["heading_change_deg"] <= 2.0
    assert on.kpis["mean_fully_developed_deceleration"] >= 0.9 * mu_g
    assert len(off.kpis["locked_wheels"]) >= 2
