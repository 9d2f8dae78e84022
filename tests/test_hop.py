"""Unsprung masses (the -hop variants, derive/elements/hop.py): names and refusals, the default
springs in series, the static loads, the ride modes against a linear full-car ride model and the
two-mass quarter car, and the understeer gradient against the 12-DOF variant's."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.derive.errors import DerivationError
from vehicle_eom.derive.variants import VARIANTS, ModelSpec
from vehicle_eom.runtime.choice import ModelChoice
from vehicle_eom.runtime.integrate.plan import default_input
from vehicle_eom.runtime.integrate.trim import trim_state

HOP = "a1-mf-hop"


def test_the_hop_variants_are_named_and_shipped_and_vdof_is_refused():
    assert {"a1-mf-hop", "a2-mf-hop", "a1-mf61-hop"} <= {s.name for s in VARIANTS}
    assert ModelSpec.from_name("a1-mf61-relax-hop") == ModelSpec(tyre="mf61", relaxation=True, hop=True)
    with pytest.raises(DerivationError, match="drop '-vdof' or '-hop'"):
        ModelSpec.from_name("a1-mf-vdof-hop")


def _values(variant, params=None):
    return ModelChoice.of(variant=variant, params=params or {}).resolve()


def test_the_default_springs_in_series_are_the_12_dof_corner_springs():
    P, P12 = _values(HOP).values, _values("a1-mf").values
    for axle in ("f", "r"):
        c_s, c_t = P[f"c_s_{axle}"], P[f"c_t_{axle}"]
        assert c_s * c_t / (c_s + c_t) == pytest.approx(P12[f"c_ok_{axle}"], rel=1e-6)


def _at_rest(variant, params=None):
    r = _values(variant, params)
    m = r.model
    # at rest, clutch open: no drive torque squats the car
    u0 = np.array([0.0 if n == "clutch" else default_input(n) for n in m.input_names])
    x0, z0 = trim_state(m, np.asarray(r.parameters, float), u0, 0.0, 1)
    y = np.asarray(m.outputs(0.0, x0, z0, u0, r.parameters)).ravel()
    return dict(zip(m.output_names, y)), dict(zip(m.state_names, x0)), r.values


@pytest.mark.parametrize("params", [{}, {"m_u_f": 55.0, "m_u_r": 25.0, "c_t_f": 150000.0}], ids=["default", "other"])
def test_the_loads_at_rest_are_the_12_dof_ones(params):
    y, x, P = _at_rest(HOP, params)
    y12, x12, _ = _at_rest("a1-mf")
    for i in (1, 2, 3, 4):
        assert y[f"N{i}"] == pytest.approx(y12[f"N{i}"], rel=1e-6)
        axle = "f" if i < 3 else "r"
        # the suspension carries the corner's load less its unsprung weight
        assert y[f"F_s{i}"] == pytest.approx(y12[f"N{i}"] - P[f"m_u_{axle}"] * P["g"], rel=1e-6)
        assert abs(x[f"z_u{i}"]) < 1e-6  # the lift-off clamp's smoothing: some 1e-8 m
    assert x["z_c"] == pytest.approx(P["h"], abs=1e-6) and abs(x["theta"]) < 1e-6 and abs(x["phi"]) < 1e-6


def _ride_model(P):
    """M, C, K of a linear full-car ride model: sprung heave, pitch, roll at the sprung centre and
    the four wheel hops, vertical springs and dampers only (no anti-roll bar on the default car)."""
    m_u = {"f": P["m_u_f"], "r": P["m_u_r"]}
    m_s = P["m"] - 2 * m_u["f"] - 2 * m_u["r"]
    x_s = 2 * (m_u["r"] * P["b"] - m_u["f"] * P["a"]) / m_s  # the whole car's centre stays at a, b
    corners = [("f", P["a"], P["t_f"] / 2), ("f", P["a"], -P["t_f"] / 2),
               ("r", -P["b"], P["t_r"] / 2), ("r", -P["b"], -P["t_r"] / 2)]  # fmt: skip
    M = np.diag([m_s, P["I_yy"], P["I_xx"]] + [m_u[ax] for ax, _, _ in corners])
    K, C = np.zeros((7, 7)), np.zeros((7, 7))
    for k, (ax, x, y) in enumerate(corners):
        # body point above the corner: z - (x - x_s) theta + y phi; spring to the carrier k
        r = np.zeros(7)
        r[:3] = (1.0, -(x - x_s), y)
        r[3 + k] = -1.0
        K += P[f"c_s_{ax}"] * np.outer(r, r)
        C += P[f"beta_s_{ax}"] * np.outer(r, r)
        K[3 + k, 3 + k] += P[f"c_t_{ax}"]
        C[3 + k, 3 + k] += P[f"beta_t_{ax}"]
    return M, C, K


def _modes(M, C, K):
    """(frequency Hz, damping ratio, mode shape) of each oscillatory pair, lowest first."""
    n = len(M)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    lam, vec = np.linalg.eig(A)
    out = [(abs(v) / (2 * math.pi), -v.real / abs(v), np.abs(vec[:n, k])) for k, v in enumerate(lam) if v.imag > 0]
    return sorted(out, key=lambda row: row[0])


@pytest.fixture(scope="module")
def hop_modes():
    return ve.linearise(speed_kmh=60, variant=HOP).modes(), _values(HOP).values


def test_heave_pitch_and_wheel_hop_are_the_ride_models(hop_modes):
    modes, P = hop_modes
    ref = _modes(*_ride_model(P))
    # the reference's modes by their largest motion: 0 heave, 1 pitch, 2 roll, 3.. wheel hops
    by, hops = {}, []
    for f, zeta, shape in ref:
        energy = (shape * np.sqrt(np.diag(_ride_model(P)[0]))) ** 2  # kinetic energy share by coordinate
        if energy[3:].sum() > energy[:3].sum():
            hops.append((f, zeta))
        else:
            by[int(np.argmax(energy[:3]))] = (f, zeta)
    checks = [("z_c", by[0]), ("theta", by[1])]
    assert len(hops) == 4
    found = sorted(modes.find("z_u1", "z_u2", "z_u3", "z_u4", n=4), key=lambda m: m.frequency)
    for (f_ref, zeta_ref), mode in zip(hops, found):
        assert mode.frequency == pytest.approx(f_ref, rel=0.03)
        assert mode.damping_ratio == pytest.approx(zeta_ref, rel=0.03)
    for name, (f_ref, zeta_ref) in checks:
        mode = modes.find(name)[0]
        assert mode.frequency == pytest.approx(f_ref, rel=0.03), name
        assert mode.damping_ratio == pytest.approx(zeta_ref, rel=0.03), name


def test_the_wheel_hop_and_bounce_are_the_quarter_cars(hop_modes):
    modes, P = hop_modes
    L = P["a"] + P["b"]
    for i, axle, share in ((1, "f", P["b"]), (3, "r", P["a"])):
        m_u = P[f"m_u_{axle}"]
        m_s = P["m"] * share / (2 * L) - m_u  # the sprung share of the corner's static load
        c_s, c_t = P[f"c_s_{axle}"], P[f"c_t_{axle}"]
        M, K = np.diag([m_s, m_u]), np.array([[c_s, -c_s], [-c_s, c_s + c_t]])
        bounce, hop = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real)) / (2 * math.pi)
        assert 10 < hop < 15 and 1.2 < bounce < 1.7  # front 1.37 Hz, rear 1.61 Hz on the default car
        assert modes.find(f"z_u{i}")[0].frequency == pytest.approx(hop, rel=0.05)


@pytest.mark.slow
def test_the_understeer_gradient_is_the_12_dof_ones():
    ssc = ve.procedures.steady_state_circular
    K = ssc(variant=HOP).kpis["understeer_gradient_deg_per_g"]
    K12 = ssc(variant="a1-mf").kpis["understeer_gradient_deg_per_g"]
    assert K == pytest.approx(K12, rel=0.03)
