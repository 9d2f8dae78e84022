"""Modal analysis (runtime/studies/modes.py) of the straight run: the linearisation against finite
differences, the yaw/sideslip mode against the linear single-track model, the result's table, chart
and files. The steady turn: tests/test_modes_turn.py."""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.choice import ModelChoice
from vehicle_eom.runtime.driver.chassis import probe_stiffness
from vehicle_eom.runtime.procedures.common import SingleTrack

#: what a single-track model leaves out, switched off: the aligning moments' steering compliance
#: (pneumatic and caster trail), the roll that a high centre of mass and I_xz couple to the yaw
SINGLE_TRACK_CAR = {"t_p": 0.0, "t_c": 0.0, "h": 0.05, "I_xz": 0.0}
#: the same without the trails switched off: the single-track model then carries the compliance
COMPLIANT_CAR = {"h": 0.05, "I_xz": 0.0}


@pytest.fixture(scope="module")
def lin100():
    return ve.linearise(speed_kmh=100)


def _pair(eigenvalues) -> tuple[float, float]:
    """(undamped frequency in Hz, damping ratio) of a second-order pair, complex or two real roots."""
    l1, l2 = eigenvalues
    wn = math.sqrt((l1 * l2).real)
    return wn / (2 * math.pi), -(l1 + l2).real / (2 * wn)


def _yaw_pair(modes):
    """The yaw/sideslip pair: the mode the yaw and lateral coordinates move most in and its
    conjugate, or, if that mode is real, the two real modes they move most in."""
    top = modes.find("psi", "y_c", n=2)
    if top[0].oscillatory:
        return top[0].eigenvalue, top[0].eigenvalue.conjugate()
    assert not top[1].oscillatory
    return top[0].eigenvalue, top[1].eigenvalue


def single_track_eigenvalues(P: dict, C_f: float, C_r: float, speed: float, trails: bool = False):
    """The yaw/sideslip eigenvalues of the linear single-track model at ``speed`` (m/s).

    ``trails``: what the single-track model can carry of the front wheels' trails. The
    aligning moment C_f (t_p + t_c) per rad twists the steering system k_s, so the front
    stiffness is C_f / (1 + C_f (t_p + t_c) / k_s); the force acts at the contact point,
    t_c behind the axle, where the slip angle is taken, and the aligning moment t_p F_yf
    reaches the body through the steering, so the front force's yaw arm is a - t_c - t_p.
    Without: `SingleTrack` of runtime/procedures/common.py (arm and slip point a).
    """
    if not trails:
        st = SingleTrack(m=P["m"], I_z=P["I_zz"], a=P["a"], b=P["b"], C_f=C_f, C_r=C_r, i_s=P["i_s"])
        return np.linalg.eigvals(st.matrices(speed)[0])
    m, Iz, b, v = P["m"], P["I_zz"], P["b"], speed
    C_f = C_f / (1 + C_f * (P["t_p"] + P["t_c"]) / P["k_s"])
    slip, arm = P["a"] - P["t_c"], P["a"] - P["t_c"] - P["t_p"]
    A = np.array([[-(C_f + C_r) / (m * v), -v - (slip * C_f - b * C_r) / (m * v)],
                  [-(arm * C_f - b * C_r) / (Iz * v), -(arm * slip * C_f + b * b * C_r) / (Iz * v)]])  # fmt: skip
    return np.linalg.eigvals(A)


def roll_track_yaw_pair(P: dict, C_f: float, C_r: float, speed: float):
    """The yaw/sideslip pair of the single-track model with the body's roll (states v, r, phi, p).

    The lateral and yaw equations of `single_track_eigenvalues` (trails included) about the
    centre of mass, and the roll about it, for the car of the model (no suspension
    kinematics: the body rolls on the corner springs, which act at the road):

        m (v' + V r) = F_f + F_r
        I_z r' - I_xz p' = (a - t_c - t_p) F_f - b F_r - H p
        I_x p' - I_xz r' = h (F_f + F_r) - (K_phi - m g h) phi - D_phi p + H r

    with F_f = -C_f' ((v + (a - t_c) r + d p) / V + G p), F_r = -C_r (v - b r + d p) / V:
    d = h - r_w, the slip angles being those of the wheel centres; K_phi, D_phi =
    sum c t^2 / 2 (+ anti-roll bars), beta t^2 / 2 of the corner springs and dampers;
    I_x, I_z with the wheels' transverse inertia 4 I_wt; H = 4 I_w V / r_w the wheels'
    spin momentum (gyroscopic moments); G = 2 I_w V / (r_w k_s) the front wheels' gyroscopic
    steer per roll rate through the steering compliance. Quasi-static: steering, wheel spin.
    The pair is the two eigenvalues in which v and r take the larger share.
    """
    m, a, b, h, V = P["m"], P["a"], P["b"], P["h"], speed
    C_f = C_f / (1 + C_f * (P["t_p"] + P["t_c"]) / P["k_s"])
    slip, arm, d = a - P["t_c"], a - P["t_c"] - P["t_p"], h - P["r_w"]
    Ix, Iz, Ixz = P["I_xx"] + 4 * P["I_wt"], P["I_zz"] + 4 * P["I_wt"], P["I_xz"]
    K = P["c_ok_f"] * P["t_f"] ** 2 / 2 + P["c_ok_r"] * P["t_r"] ** 2 / 2 + P["k_arb_f"] + P["k_arb_r"]
    D = P["beta_ok_f"] * P["t_f"] ** 2 / 2 + P["beta_ok_r"] * P["t_r"] ** 2 / 2
    H = 4 * P["I_w"] * V / P["r_w"]
    G = 2 * P["I_w"] * V / P["r_w"] / P["k_s"]
    Ff = -C_f * np.array([1 / V, slip / V, 0.0, d / V + G])  # per (v, r, phi, p)
    Fr = -C_r / V * np.array([1.0, -b, 0.0, d])
    E = np.array([[m, 0, 0, 0], [0, Iz, 0, -Ixz], [0, 0, 1, 0], [0, -Ixz, 0, Ix]])
    A = np.vstack([Ff + Fr - [0, m * V, 0, 0], arm * Ff - b * Fr - [0, 0, 0, H], [0, 0, 0, 1],
                   h * (Ff + Fr) + [0, H, -(K - m * P["g"] * h), -D]])  # fmt: skip
    lam, vec = np.linalg.eig(np.linalg.solve(E, A))
    left = np.linalg.inv(vec)
    share = [np.sum(np.abs(vec[:2, k] * left[k, :2])) for k in range(4)]
    return lam[np.argsort(share)[2:]]


def operating_stiffness(lin, params):
    """(C_f, C_r) N/rad at the operating point: each wheel's dFy/dalpha at its trimmed load, slip ratio
    and slip angle (central differences of the model's outputs in the lateral velocity), summed by axle."""
    r = ModelChoice.of(params=params).resolve()
    m, pt = r.model, lin.point
    x = m.pack_state(pt.state)
    u = np.array([pt.inputs[n] for n in m.input_names])
    iy, on = m.state_names.index("y_c_dot"), m.output_names

    def out(dv):
        xx = x.copy()
        xx[iy] += dv
        y = np.array(m.outputs(0, xx, np.zeros(m.nz), u, r.parameters)).ravel()
        return {n: y[on.index(n)] for n in on}

    hi, lo = out(1e-4), out(-1e-4)
    C = {i: -(hi[f"Fy{i}"] - lo[f"Fy{i}"]) / (hi[f"alpha{i}"] - lo[f"alpha{i}"]) for i in (1, 2, 3, 4)}
    return C[1] + C[2], C[3] + C[4], r.values


def _single_track(params, speed_kmh, compliance=False):
    r = ModelChoice.of(params=params).resolve()
    C_f, C_r = (float(c) for c in probe_stiffness(r.model, ca.DM(r.parameters)))
    return single_track_eigenvalues(r.values, C_f, C_r, speed_kmh / 3.6, trails=compliance)


@pytest.mark.parametrize("speed_kmh", [60, 80, 120])
@pytest.mark.parametrize("params, compliance", [(SINGLE_TRACK_CAR, False), (COMPLIANT_CAR, True)],
                         ids=["single-track car", "trails"])  # fmt: skip
def test_yaw_mode_is_the_single_track_models(speed_kmh, params, compliance):
    modes = ve.linearise(speed_kmh=speed_kmh, params=params).modes()
    f_model, zeta_model = _pair(_yaw_pair(modes))
    f_ref, zeta_ref = _pair(_single_track(params, speed_kmh, compliance))
    assert f_model == pytest.approx(f_ref, rel=0.05)
    assert zeta_model == pytest.approx(zeta_ref, rel=0.05)


@pytest.mark.parametrize("speed_kmh", [60, 80, 100, 120])
def test_the_default_cars_yaw_mode_is_the_single_track_model_with_roll(speed_kmh):
    """The default car (h 0.55 m, I_xz 60 kg m^2, trails): its roll mode (1.4 Hz) lies in the yaw
    band, and the single-track model misses the pair by 17-24 %; with the roll it holds to 5 %."""
    lin = ve.linearise(speed_kmh=speed_kmh)
    C_f, C_r, P = operating_stiffness(lin, {})
    f_model, zeta_model = _pair(_yaw_pair(lin.modes()))
    f_ref, zeta_ref = _pair(roll_track_yaw_pair(P, C_f, C_r, speed_kmh / 3.6))
    assert f_model == pytest.approx(f_ref, rel=0.05)
    assert zeta_model == pytest.approx(zeta_ref, rel=0.05)
    f_plain, _ = _pair(single_track_eigenvalues(P, C_f, C_r, speed_kmh / 3.6, trails=True))
    assert f_model / f_plain - 1 > 0.1


def test_the_default_cars_yaw_mode_couples_with_roll(lin100):
    modes = lin100.modes()
    yaw = modes.find("psi", "y_c")[0]
    assert yaw.share("phi") > 0.2 and yaw.share("psi", "y_c") > 0.3
    assert "roll" in yaw.name


def _xdot(model, p, xi, u):
    """The state derivative in the heading frame: (x_c', y_c') of ``xi`` turned by psi into the
    inertial frame, the model's derivative, and its (x_c'', y_c'') turned back, plus psi' (v, -u)."""
    names = model.state_names
    ix, iy, ipsi, ir = (names.index(n) for n in ("x_c_dot", "y_c_dot", "psi", "psi_dot"))
    c, s = math.cos(xi[ipsi]), math.sin(xi[ipsi])
    x = xi.copy()
    x[ix], x[iy] = c * xi[ix] - s * xi[iy], s * xi[ix] + c * xi[iy]
    M, f = model.mass_forcing(0.0, x, u, p)
    z = np.linalg.solve(M, f)
    d = np.array(model.dae(0.0, x, z, u, p)[0]).ravel()
    d[ix], d[iy] = c * d[ix] + s * d[iy] + xi[ir] * xi[iy], -s * d[ix] + c * d[iy] - xi[ir] * xi[ix]
    return d


def test_a_and_b_are_the_central_difference_jacobians(lin100):
    r = ModelChoice.of().resolve()
    m, p = r.model, r.parameters
    pt = lin100.point
    x0 = m.pack_state(pt.state)
    u0 = np.array([pt.inputs[n] for n in m.input_names])
    for M, names, which in ((lin100.A, lin100.states, "x"), (lin100.B, lin100.inputs, "u")):
        for k, name in enumerate(names):
            base = x0 if which == "x" else u0
            j = (m.state_names if which == "x" else m.input_names).index(name)
            h = 1e-6 * max(1.0, abs(base[j]))
            plus, minus = base.copy(), base.copy()
            plus[j] += h
            minus[j] -= h
            args = ((plus, u0), (minus, u0)) if which == "x" else ((x0, plus), (x0, minus))
            column = (_xdot(m, p, *args[0]) - _xdot(m, p, *args[1])) / (2 * h)
            scale = max(1.0, np.max(np.abs(M[:, k])))
            assert np.max(np.abs(column - M[:, k])) <= 1e-4 * scale, f"d x'/d {name}"


def test_the_operating_point_is_steady(lin100):
    pt = lin100.point
    assert abs(pt.acceleration) < 1e-6
    assert pt.inputs["phi_p"] > 0 and pt.inputs["delta_sw"] == 0
    assert pt.state["x_c_dot"] == pytest.approx(100 / 3.6)


def test_rigid_body_modes_are_kept_apart(lin100):
    modes = lin100.modes()
    rigid = {m.dominant(1)[0] for m in modes.rigid}
    assert {"x_c", "y_c", "gamma1", "gamma2", "gamma3", "gamma4", "phi_d"} <= rigid
    assert all(m.rigid and m.eigenvalue == 0 for m in modes.rigid)
    assert all(abs(m.eigenvalue) > 0 and not m.rigid for m in modes)
    freqs = [m.frequency for m in modes]
    assert freqs == sorted(freqs)
    assert all(abs(sum(m.participation.values()) - 1) < 1e-9 for m in modes)


def test_repr_html_chart_and_files(lin100, tmp_path):
    modes = lin100.modes()
    text = repr(modes)
    assert text.splitlines()[0].startswith("Modes of a1-mf at 100 km/h")
    assert len(text.splitlines()) == len(modes) + 2
    assert "<table>" in modes._repr_html_() and "steering" in modes._repr_html_()
    assert "Linearisation of a1-mf" in repr(lin100)
    fig = modes.plot()
    assert fig.axes[0].get_xlabel() == "Re λ [1/s]" and "[Hz]" in fig.axes[1].get_xlabel()
    written = modes.save(tmp_path)
    data = json.loads((tmp_path / "modes.json").read_text())
    assert len(data["modes"]) == len(modes) and len(data["rigid_body_modes"]) == len(modes.rigid)
    assert data["units"]["frequency_hz"] == "Hz"
    assert (tmp_path / "modes.png").stat().st_size > 10_000 and len(written) == 2
    assert lin100.matrix("A", ["psi_dot"], ["y_c_dot"]).shape == (1, 1)


def test_refusals():
    with pytest.raises(ve.ParameterError, match="two of speed_kmh, radius and lateral_acceleration"):
        ve.linearise(speed_kmh=80, radius=100, lateral_acceleration=4)
    with pytest.raises(ve.ParameterError, match="speed_kmh"):
        ve.linearise(radius=100)
    with pytest.raises(ve.ParameterError, match="--radius"):
        ve.linearise(speed_kmh=80, radius=-100)
    with pytest.raises(ve.ParameterError, match="lateral_acceleration"):
        ve.linearise(speed_kmh=80, lateral_acceleration="4")
    with pytest.raises(ve.ParameterError, match="speed_kmh"):
        ve.linearise(speed_kmh=-5)
    with pytest.raises(ve.ParameterError, match="smooth variant"):
        ve.linearise(speed_kmh=80, dof="variable")
    with pytest.raises(ve.ParameterError, match="gear"):
        ve.linearise(speed_kmh=80, gear=9)
    with pytest.raises(ve.ParameterError, match="abs"):
        ve.linearise(speed_kmh=80, abs=True)


def test_the_command_writes_and_prints(tmp_path, capsys):
    assert main(["modes", "--speed", "90", "--out", str(tmp_path), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "Modes of a1-mf at 90 km/h" in out and "steering" in out
    assert json.loads((tmp_path / "modes.json").read_text())["operating_point"]["speed_kmh"] == pytest.approx(90)
    assert main(["modes", "--speed", "0", "--out", str(tmp_path)]) == 2
