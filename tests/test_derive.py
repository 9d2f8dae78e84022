"""The derivation stage: Lagrange against Kane, structure of M, ZYX kinematics, validation."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from conftest import with_wheels
from sympy.physics.mechanics import ReferenceFrame, dynamicsymbols

from vehicle_eom.derive.errors import DerivationError
from vehicle_eom.derive.kane import kane_equations
from vehicle_eom.derive.model import ModelSpec, build_model, validate
from vehicle_eom.derive.symbols import Quantity


@pytest.fixture(scope="module", params=["parallel", "ackermann"])
def sym_model(request):
    return build_model(ModelSpec(approach="2s", tyre="mf", steering=request.param))


def _random_values(symbols, rng):
    vals = {}
    for s in symbols:
        v = rng.uniform(-1.0, 1.0)
        if s.name in (
            "m",
            "a",
            "b",
            "h",
            "r_w",
            "t_f",
            "t_r",
            "I_xx",
            "I_yy",
            "I_zz",
            "I_w",
            "I_d",
            "I_theta",
            "i_0",
            "i_g1",
            "i_g2",
            "i_g3",
            "i_g4",
            "i_g5",
        ):
            v = rng.uniform(0.5, 2.0)
        vals[s] = v
    return vals


@pytest.mark.slow
def test_lagrange_agrees_with_kane_at_random_states(sym_model):
    M_k, f_k = kane_equations(sym_model.kinematics, sym_model.loads)
    M_l, f_l = sym_model.mass_matrix, sym_model.forcing
    syms = sorted(M_l.free_symbols | f_l.free_symbols | M_k.free_symbols | f_k.free_symbols, key=lambda s: s.name)
    fn = sp.lambdify(syms, [M_l, f_l, M_k, f_k], "numpy", cse=True)
    rng = np.random.default_rng(20261214)
    for _ in range(20):
        vals = _random_values(syms, rng)
        A, a, B, b = (np.asarray(v, dtype=float) for v in fn(*[vals[s] for s in syms]))
        scale = max(1.0, np.abs(A).max())
        assert np.abs(A - B).max() <= 1e-12 * scale
        assert np.abs(a - b).max() <= 1e-11 * max(1.0, np.abs(a).max())


def test_mass_matrix_symmetric_positive_definite(model):
    rng = np.random.default_rng(1)
    p = model.pack_parameters({})
    for _ in range(20):
        x = rng.uniform(-1, 1, model.nx)
        x[model.state_names.index("theta")] = rng.uniform(-1.2, 1.2)
        M, _ = model.mass_forcing(0.0, x, with_wheels([0.0, 0.1, 0.0, 2.0, 1.0]), p)
        assert np.allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0


def _euler_rate_matrix(order):
    psi, theta, phi = dynamicsymbols("psi theta phi")
    N, B = ReferenceFrame("N"), ReferenceFrame("B")
    if order == "zyx":
        B.orient_body_fixed(N, (psi, theta, phi), "zyx")
    else:
        B.orient_body_fixed(N, (psi, theta, phi), "zxz")
    t = dynamicsymbols._t
    rates = [q.diff(t) for q in (psi, theta, phi)]
    w = B.ang_vel_in(N).to_matrix(B)
    return w.jacobian(rates), (psi, theta, phi)


def test_zyx_kinematics_well_conditioned_at_level_attitude():
    A, (psi, theta, phi) = _euler_rate_matrix("zyx")
    assert sp.simplify(A.det() - (-sp.cos(theta))) == 0 or sp.simplify(A.det() + (-sp.cos(theta))) == 0
    level = np.array(A.subs({psi: 0.3, theta: 0, phi: 0}), dtype=float)
    assert np.linalg.cond(level) < 1.0 + 1e-12
    # the paper's ZXZ angles (eq 4) are singular exactly there
    A_zxz, (psi2, theta2, phi2) = _euler_rate_matrix("zxz")
    level_zxz = np.array(A_zxz.subs({psi2: 0.3, theta2: 0, phi2: 0}), dtype=float)
    assert abs(np.linalg.det(level_zxz)) < 1e-14


@pytest.mark.slow
def test_validation_names_undeclared_symbol():
    model = build_model(ModelSpec())
    rogue = sp.Symbol("k_rogue", real=True)
    model.quantities.append(Quantity(sp.Symbol("oops", real=True), rogue * 2, "-", "test"))
    with pytest.raises(DerivationError, match="k_rogue"):
        validate(model)


def test_every_parameter_used_by_some_variant(model):
    unused = [set(v["unused_parameters"]) for v in model.manifest["variants"].values()]
    assert set.intersection(*unused) == set()
    # and each variant says which ones it does not use, e.g. Approach 1 ignores eq 18
    assert {"q0", "q1"} <= set(model.manifest["variants"]["a1-mf"]["unused_parameters"])
    assert "K_s" in model.manifest["variants"]["a1-mf"]["unused_parameters"]


def test_quantity_may_not_shadow_a_parameter():
    from vehicle_eom.derive import elements as el
    from vehicle_eom.derive.kinematics import build_kinematics
    from vehicle_eom.derive.model import elements
    from vehicle_eom.derive.symbols import SymbolTable

    ctx = el.ModelContext(build_kinematics(SymbolTable(el.assemble(elements("a1-mf")))))
    with pytest.raises(ValueError, match="shadow"):
        ctx.define("h", sp.Integer(1), "m", "clashes with the centre-of-mass height")


def test_bad_spec_is_an_error():
    with pytest.raises(DerivationError, match="tyre"):
        ModelSpec(tyre="pacejka96")
    with pytest.raises(DerivationError, match="approach"):
        ModelSpec(approach="3")
