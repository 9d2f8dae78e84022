"""The Magic Formula 6.1 tyre in the model (derive/elements/mf61_tyre.py): parameters, the
element's wiring against the tyre alone, relaxation, and the handling balance it gives.

Independent answers: the .tir reader (defaults), ``ve.Tyre`` evaluated in NumPy at the run's
own slips, loads and inclinations (forces), the inclination rebuilt from the body's attitude,
a first-order lag rebuilt from the file's PTY keys and the run's speeds (relaxation), and a
linear single-track model on the tyre's cornering stiffness at the run's wheel loads
(understeer gradient).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.derive import mf61
from vehicle_eom.derive.elements import assemble
from vehicle_eom.derive.model import elements
from vehicle_eom.derive.tyre_parameters import AXLES, TYRE_NAMES
from vehicle_eom.runtime.inputs.tir import read_tir
from vehicle_eom.runtime.procedures import handling
from vehicle_eom.runtime.tyre import SAMPLE_DIR, Tyre

SAMPLE = SAMPLE_DIR / "externdata_sample_225_50R17.tir"
PARAMETERS = assemble(elements("a1-mf61")).parameters  # the variant's table, assembled from its elements
DEFAULTS = {p.name: p.default for p in PARAMETERS}
SIDE = {1: "left", 2: "right", 3: "left", 4: "right"}
AXLE = {1: "front", 2: "front", 3: "rear", 4: "rear"}


def test_the_tyre_parameters_are_named_per_axle_with_the_sample_files_values():
    assert TYRE_NAMES[: len(mf61.COEFFICIENTS)] == mf61.COEFFICIENTS
    assert TYRE_NAMES[len(mf61.COEFFICIENTS) :] == (*mf61.RELAXATION, "INFLPRES", "side", "pac2002", "camber",
                                                     "camber_gain")  # fmt: skip
    tir = read_tir(SAMPLE)
    expected = {**tir.coefficients, **mf61.MF61_NEUTRAL, **{k: tir.values[k] for k in mf61.RELAXATION}}
    expected.update(INFLPRES=tir.inflation_pressure, side=1.0 if tir.side == "left" else -1.0, pac2002=0.0,
                    camber=0.0, camber_gain=0.0)  # fmt: skip
    assert set(expected) == set(TYRE_NAMES)
    declared = {p.name: p for p in PARAMETERS}
    for axle in AXLES:
        for name in TYRE_NAMES:
            p = declared[f"{axle}.{name}"]
            assert p.default == expected[name], p.name
            assert p.unit and p.source and p.low <= p.default <= p.high, p.name


@pytest.fixture(scope="module")
def cornering():
    """The paper's run on a1-mf61 with a static camber and a camber gain on each axle."""
    params = {"front.camber": -0.02, "rear.camber": -0.01, "front.camber_gain": -0.3, "rear.camber_gain": 0.2,
              "front.INFLPRES": 2.2e5}  # fmt: skip
    return ve.simulate("paper", variant="a1-mf61", params=params), {**DEFAULTS, **params}


def _wheel_speed(sol, i, P):
    """v_x of wheel centre i from the slip ratio and the spin (eq 8 solved for v_x by Newton)."""
    rw, eps = P["r_w"], P["v_eps"]
    s, kappa = rw * sol[f"omega_w{i}"], sol[f"kappa{i}"]
    vx = s.copy()
    for _ in range(30):
        den = np.sqrt(vx**2 + eps**2)
        vx = vx - (kappa * den + vx - s) / (kappa * vx / den + 1)
    return vx


def test_the_models_tyre_forces_are_the_tyre_alone_at_the_models_slips_loads_and_inclinations(cornering):
    sol, P = cornering
    tyre = Tyre.sample()
    k = slice(20, None, 25)
    theta, phi, delta = sol["theta"][k], sol["phi"][k], sol["delta"][k]
    for i in (1, 2, 3, 4):
        axle = AXLE[i]
        # the spin axis in the road frame: steered about the body's z axis at the front (ZYX angles)
        lean = np.arcsin(np.cos(delta) * np.cos(theta) * np.sin(phi) + np.sin(delta) * np.sin(theta)) if i < 3 else (
            np.arcsin(np.cos(theta) * np.sin(phi)))  # fmt: skip
        sign = -1 if SIDE[i] == "left" else 1
        incl = lean + P[f"{axle}.camber_gain"] * phi + sign * P[f"{axle}.camber"]
        np.testing.assert_allclose(sol[f"incl{i}"][k], incl, rtol=0, atol=1e-12)
        f = tyre.forces(sol[f"kappa{i}"][k], sol[f"alpha{i}"][k], sol[f"N{i}"][k], incl,
                        pressure=P[f"{axle}.INFLPRES"], side=SIDE[i], speed=_wheel_speed(sol, i, P)[k])  # fmt: skip
        for name, got in (("Fx", "Fx"), ("Fy", "Fy"), ("Mz", "Mz_tyre"), ("Mx", "Mx"), ("My", "My")):
            want = getattr(f, name)
            np.testing.assert_allclose(sol[f"{got}{i}"][k], want, rtol=1e-8, atol=1e-6 * np.abs(want).max(),
                                       err_msg=f"{got}{i}")  # fmt: skip
    assert np.abs(sol["Fy1"]).max() > 500 and np.abs(sol["Mx2"]).max() > 5 and np.all(sol["My3"][10:] < 0)


def test_a_pac2002_file_on_the_rear_axle_gives_pac2002s_forces_through_the_weight_and_a_mirrored_side():
    """The rear axle carries the Chrono PAC2002 file as a right-side tyre (side -1): its
    parameters as the PAC2002 weight needs them (absent terms at their neutral values)."""
    pac = Tyre.sample("chrono_pac2002_185_80R14")
    values = {**pac.coefficients, **mf61.PAC2002_ABSENT, "NOMPRES": 2e5, "INFLPRES": 2e5, "pac2002": 1.0,
              "side": -1.0, **{k: pac.data.values[k] for k in mf61.RELAXATION}}  # fmt: skip
    params = {f"rear.{k}": v for k, v in values.items()}
    sol = ve.simulate("paper", variant="a1-mf61", params=params)
    P = {**DEFAULTS, **params}
    k = slice(20, None, 25)
    for i in (3, 4):
        # the file describes a left tyre; side -1 tells the model it is a right one, so the
        # model's left wheel 3 is the mirror image: ve.Tyre's "right" for it, "left" for wheel 4
        f = pac.forces(sol[f"kappa{i}"][k], sol[f"alpha{i}"][k], sol[f"N{i}"][k], sol[f"incl{i}"][k],
                       side="right" if i == 3 else "left", speed=_wheel_speed(sol, i, P)[k])  # fmt: skip
        for name, got in (("Fx", "Fx"), ("Fy", "Fy"), ("Mz", "Mz_tyre"), ("Mx", "Mx"), ("My", "My")):
            want = getattr(f, name)
            np.testing.assert_allclose(sol[f"{got}{i}"][k], want, rtol=1e-8, atol=1e-6 * np.abs(want).max(),
                                       err_msg=f"{got}{i}")  # fmt: skip


STEER = dict(speed_kmh=60.0, steering_angle_deg=40.0)


@pytest.fixture(scope="module")
def step_runs():
    return {v: handling.step_steer(variant=v, **STEER) for v in ("a1-mf61", "a1-mf61-relax")}


def test_settled_relaxed_forces_equal_the_steady_variants(step_runs):
    steady, relaxed = (step_runs[v].runs["step"] for v in ("a1-mf61", "a1-mf61-relax"))
    for i in (1, 2, 3, 4):
        np.testing.assert_allclose(relaxed[f"Fy{i}"][-1], steady[f"Fy{i}"][-1], rtol=1e-4)
        np.testing.assert_allclose(relaxed.state(f"alpha_r{i}")[-1], relaxed[f"alpha{i}"][-1], rtol=0, atol=1e-6)
        np.testing.assert_allclose(relaxed.state(f"kappa_r{i}")[-1], relaxed[f"kappa{i}"][-1], rtol=0, atol=1e-6)
    assert abs(steady["Fy1"][-1]) > 1000


def _lag(alpha, tau, t):
    """alpha_r of d(alpha_r)/dt = (alpha - alpha_r) / tau from alpha_r(t0) = alpha(t0), exact for
    alpha and tau linear between samples (tau taken at mid-interval)."""
    out = np.empty_like(alpha)
    out[0] = alpha[0]
    for j in range(1, len(t)):
        h, tm = t[j] - t[j - 1], 0.5 * (tau[j] + tau[j - 1])
        e = math.exp(-h / tm)
        slope = (alpha[j] - alpha[j - 1]) / h
        out[j] = alpha[j] + (out[j - 1] - alpha[j - 1]) * e - slope * tm * (1 - e)
    return out


def test_a_step_steer_relaxes_the_slip_angle_with_time_constant_sigma_alpha_over_v(step_runs):
    sol = step_runs["a1-mf61-relax"].runs["step"]
    c = read_tir(SAMPLE).values
    P = DEFAULTS
    k = (sol.t >= 0.9) & (sol.t <= 2.0)
    t = sol.t[k]
    assert np.ptp(sol["alpha1"][k]) > 0.01  # a real step of slip angle
    for i in (1, 2, 3, 4):
        # PAC2002's lateral relaxation length from the file's keys at the run's load and inclination
        Fz0 = c["FNOMIN"] * c["LFZO"]
        Fz, gamma = sol[f"N{i}"][k], sol[f"incl{i}"][k]
        sigma = c["PTY1"] * np.sin(2 * np.arctan(Fz / (c["PTY2"] * Fz0))) * (1 - c["PKY3"] * np.abs(gamma))
        sigma = sigma * c["UNLOADED_RADIUS"] * c["LFZO"] * c["LSGAL"]
        V = np.sqrt(_wheel_speed(sol, i, P)[k] ** 2 + P["v_eps"] ** 2)
        alpha, alpha_r = sol[f"alpha{i}"][k], sol.state(f"alpha_r{i}")[k]
        scales = np.linspace(0.8, 1.2, 401)
        err = [np.sum((_lag(alpha, s * sigma / V, t) - alpha_r) ** 2) for s in scales]
        best = scales[int(np.argmin(err))]
        assert abs(best - 1) < 0.05, (i, best)
        assert 0.01 < float(np.mean(sigma / V)) < 0.1  # a time constant of some 30 ms


SPLITS = ((1e4, 3e4), (3e4, 1e4))  # (k_arb_f, k_arb_r), N*m/rad: the same total roll stiffness


@pytest.fixture(scope="module")
def balance():
    return [handling.steady_state_circular(variant="a1-mf61", params={"k_arb_f": f, "k_arb_r": r}) for f, r in SPLITS]


def _single_track_understeer(res, tyre: Tyre) -> float:
    """K (deg/g) of a linear single-track model whose axle cornering stiffnesses are the sums of
    the tyre's K_yalpha at the run's own wheel loads, with the camber thrust of the wheels'
    inclinations as an axle force at zero slip angle."""
    sol, lin = res.runs["circle"], res.data["linear"]
    P = res.data["car"].values
    L = P["a"] + P["b"]
    ay = res.data["a_y"][lin]
    slip = {}
    for axle, wheels, share in (("front", (1, 2), P["b"] / L), ("rear", (3, 4), P["a"] / L)):
        C = sum(tyre.cornering_stiffness(sol[f"N{i}"][lin]) for i in wheels)
        F0 = sum(tyre.forces(0.0, 0.0, sol[f"N{i}"][lin], sol[f"incl{i}"][lin], side=SIDE[i]).Fy for i in wheels)
        slip[axle] = (P["m"] * share * ay - F0) / C  # ISO slip angle of the axle
    excess = -slip["front"] + slip["rear"]  # delta - L/R of the single-track model, rad
    return float(np.polyfit(ay, excess, 1)[0]) * 180 / math.pi * 9.81


def test_roll_stiffness_to_the_front_raises_the_understeer_gradient_as_the_single_track_model_says(balance):
    K = [r.kpis["understeer_gradient_deg_per_g"] for r in balance]
    assert K[1] > K[0] + 0.05
    tyre = Tyre.sample()
    ref = [_single_track_understeer(r, tyre) for r in balance]
    change, predicted = K[1] - K[0], ref[1] - ref[0]
    assert abs(predicted / change - 1) < 0.15, (change, predicted)


@pytest.mark.slow
def test_the_adjoint_gradient_of_the_understeer_gradient_along_the_split_agrees_with_central_differences(balance):
    res = balance[1]  # 30/10 kN*m/rad
    kf, kr = SPLITS[1]
    g = handling.steady_state_circular_gradient(res, free=["k_arb_f", "k_arb_r"])
    K = g["value"]
    along = g["gradient"]["k_arb_f"] - g["gradient"]["k_arb_r"]  # k_arb_f up, k_arb_r down by the same
    assert kf / K * along > 0.05
    h = 2000.0
    K_plus, K_minus = (
        handling.steady_state_circular(variant="a1-mf61", params={"k_arb_f": kf + s, "k_arb_r": kr - s}).kpis[
            "understeer_gradient_deg_per_g"
        ]
        for s in (h, -h)
    )
    assert along == pytest.approx((K_plus - K_minus) / (2 * h), rel=0.05)
