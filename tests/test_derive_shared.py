"""What the variants of one derive share: kinematics (a copy each), partial velocities, mechanics."""

from __future__ import annotations

import pytest
import sympy as sp
from sympy.physics.mechanics import Point, ReferenceFrame, RigidBody

from vehicle_eom.derive import elements as el
from vehicle_eom.derive.casadi_export import _mechanics_markdown
from vehicle_eom.derive.errors import DerivationError
from vehicle_eom.derive.kinematics import build_kinematics
from vehicle_eom.derive.lagrange import partial_velocities
from vehicle_eom.derive.model import ModelSpec, build_model, elements, shared_kinematics
from vehicle_eom.derive.symbols import Declared, SymbolTable


def _table(variant: str = "a1-tanh") -> SymbolTable:
    return SymbolTable(el.assemble(elements(variant)))


def _same_vector(sym, a, frame_a, b, frame_b) -> bool:
    """Whether two vectors, each in its own copy of the frames, have the same components."""
    diff = sym.to_plain(a.to_matrix(frame_a)) - sym.to_plain(b.to_matrix(frame_b))
    return all(sp.expand(e) == 0 for e in diff)


def test_partial_velocities_equal_sympys_derivative_in_N():
    sym = _table()
    kin = build_kinematics(sym, "ackermann")
    wheel = kin.wheels[1]
    for where in (wheel.contact_knuckle, wheel.frame, kin.B):
        vel = where.vel(kin.N) if isinstance(where, Point) else where.ang_vel_in(kin.N)
        ours = partial_velocities(kin, where)
        assert len(ours) == len(sym.qd)
        for j, qdj in enumerate(sym.qd_dyn):
            assert _same_vector(sym, ours[j], kin.N, vel.diff(qdj, kin.N), kin.N), (where, sym.qd[j])


def test_partial_velocity_in_a_frame_turned_by_a_speed_is_re_expressed():
    # a frame whose orientation holds a speed: its components alone would miss d(dcm)/dq'
    sym = _table()
    kin = build_kinematics(sym, "parallel")
    u0, u1 = sym.qd_dyn[0], sym.qd_dyn[1]
    A = ReferenceFrame("A")
    A.orient_axis(kin.N, kin.N.z, u1)
    P = Point("P")
    P.set_vel(kin.N, u0 * A.x)
    ours = partial_velocities(kin, P)
    expected = P.vel(kin.N).diff(u1, kin.N)
    assert expected != 0
    assert _same_vector(sym, ours[1], kin.N, expected, kin.N)


def test_shared_kinematics_are_copies_that_change_no_other_variant():
    cache: dict = {}
    sym = _table()
    first = shared_kinematics(sym, "parallel", cache)
    inertia = (first.bodies[0].inertia[0], first.G)
    first.bodies.append(RigidBody("carrier1", first.G, first.B, sp.Symbol("m_u"), inertia))
    first.wheels[1].centre.locatenew("extra", first.B.x)
    second = shared_kinematics(_table("a2-mf"), "parallel", cache)
    assert second.N is not first.N and second.wheels[1].centre is not first.wheels[1].centre
    assert "carrier1" not in [b.name for b in second.bodies]
    assert len(second.bodies) == len(first.bodies) - 1
    fresh = build_kinematics(sym, "parallel")
    for i in (1, 4):
        assert _same_vector(
            sym,
            second.wheels[i].contact_knuckle.vel(second.N),
            second.N,
            fresh.wheels[i].contact_knuckle.vel(fresh.N),
            fresh.N,
        )
    # the copy's symbols are the caller's table
    assert second.sym is not sym


def test_shared_kinematics_still_names_a_parameter_no_element_declares():
    cache: dict = {}
    shared_kinematics(_table(), "parallel", cache)
    lacking = _table()
    lacking.p = Declared("parameter", {k: v for k, v in lacking.p.items() if k != "I_theta"})
    with pytest.raises(DerivationError, match="parameter 'I_theta' is used but declared by no element"):
        shared_kinematics(lacking, "parallel", cache)


def test_variants_alike_in_loads_share_their_mechanics_and_its_text():
    cache: dict = {}
    a1 = build_model(ModelSpec.from_name("a1-tanh"), cache=cache)
    a2 = build_model(ModelSpec.from_name("a2-tanh"), cache=cache)
    assert a1.mechanics is a2.mechanics
    assert a1.kinematics is not a2.kinematics
    lines = a1.mechanics.memo("markdown", lambda: _mechanics_markdown(a1))
    assert a2.mechanics.memo("markdown", lambda: pytest.fail("formed twice")) is lines
    assert lines == _mechanics_markdown(a2)
    assert a1.energy["E_kin"] is a2.energy["E_kin"]


def test_a_variable_dof_variant_shares_the_mechanics_of_its_smooth_twin():
    # derive/export.py's mechanics_group puts them on one process for this
    from vehicle_eom.derive.export import as_model, mechanics_group

    cache: dict = {}
    smooth = build_model(ModelSpec.from_name("a1-mf"), cache=cache)
    vdof = build_model(ModelSpec.from_name("a1-mf-vdof"), cache=cache)
    assert vdof.mechanics is smooth.mechanics
    assert mechanics_group(as_model("a1-mf")) == mechanics_group(as_model("a1-mf-vdof"))
    assert mechanics_group(as_model("a1-mf")) != mechanics_group(as_model("a1-mf-hop"))


def test_the_mf61_variants_share_m_and_c_of_the_same_bodies_but_not_q():
    from vehicle_eom.derive.export import as_model, mechanics_group

    cache: dict = {}
    mf = build_model(ModelSpec.from_name("a1-tanh"), cache=cache)
    mf61 = build_model(ModelSpec.from_name("a1-mf61"), cache=cache)
    assert mf61.mechanics is not mf.mechanics
    assert mf61.mass_matrix is mf.mass_matrix
    assert mf61.mechanics.velocity_terms is mf.mechanics.velocity_terms
    assert mf61.generalized_forces != mf.generalized_forces
    assert mechanics_group(as_model("a1-tanh")) == mechanics_group(as_model("a1-mf61"))


def test_balance_keeps_each_group_whole_and_evens_the_cost():
    from vehicle_eom.derive.export import FIRST_OF_GROUP, balance

    groups = [[f"g{g}v{k}" for k in range(n)] for g, n in enumerate((10, 4, 1, 1))]
    batches = balance(groups, 2)
    assert sorted(v for b in batches for v in b) == sorted(v for g in groups for v in g)
    for g in groups:
        assert sum(set(g) <= set(b) for b in batches) == 1
    cost = [sum(FIRST_OF_GROUP + len(g) for g in groups if set(g) <= set(b)) for b in batches]
    assert max(cost) - min(cost) <= FIRST_OF_GROUP + 1
    assert balance([["only"]], 2) == [["only"]]


class _Ballast(el.Element):
    """A body of the car's mass at the centre of mass, no loads of its own (test only)."""

    name = "ballast"

    def extend_kinematics(self, kin) -> None:
        zero = kin.bodies[0].inertia[0] * 0
        kin.bodies.append(RigidBody("ballast", kin.G, kin.B, kin.sym.p["m"], (zero, kin.G)))


def test_a_variant_with_another_body_but_the_same_loads_gets_its_own_mechanics():
    from vehicle_eom.derive.model import Model

    cache: dict = {}
    plain = build_model(ModelSpec.from_name("a1-tanh"), cache=cache)
    heavy = build_model(Model("a1-tanh-ballast", elements("a1-tanh") + [_Ballast()], "a1-tanh"), cache=cache)
    assert heavy.mechanics is not plain.mechanics
    assert sp.expand(heavy.mass_matrix[0, 0] - 2 * plain.mass_matrix[0, 0]) == 0
