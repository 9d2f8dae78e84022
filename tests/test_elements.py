"""The element base: declarations assembled per variant, their checks, and the corners in one place."""

from __future__ import annotations

import pytest
import sympy as sp

from vehicle_eom.derive import elements as el
from vehicle_eom.derive.corners import CORNERS, FRONT, REAR, WHEEL_SUFFIX, WHEELS
from vehicle_eom.derive.errors import DerivationError
from vehicle_eom.derive.model import VARIANTS, Model, build_model, elements
from vehicle_eom.derive.vocabulary import INPUTS


def test_the_scenario_vocabulary_is_what_the_packages_elements_declare():
    declared = {}
    for spec in VARIANTS:
        for i in el.assemble(elements(spec)).inputs:
            if i.scenario:
                declared[i.name] = (i.unit, i.description)
    assert declared == {n: (u, d) for n, u, d in INPUTS}


def test_each_variant_assembles_its_own_table():
    a1 = {p.name for p in el.assemble(elements("a1-mf")).parameters}
    a1l = {p.name for p in el.assemble(elements("a1l-tanh")).parameters}
    mf61 = {p.name for p in el.assemble(elements("a2-mf61")).parameters}
    vdof = {p.name for p in el.assemble(elements("a1-mf-vdof")).parameters}
    assert {"B_mf", "a1", "b1"} <= a1 and not {"K_s", "q0", "tau_c", "k"} & a1
    assert {"K_s", "k", "a_i"} <= a1l and not {"B_mf", "a1"} & a1l
    assert {"front.PCY1", "rear.PCY1", "q0", "alpha"} <= mf61 and not {"mu", "B_mf", "f_r"} & mf61
    assert "tau_c" in vdof
    coords = el.assemble(elements("a1-mf")).coordinate_names
    assert coords == ("x_c", "y_c", "z_c", "psi", "theta", "phi", "gamma1", "gamma2", "gamma3", "gamma4", "delta",
                      "phi_d")  # fmt: skip


def test_no_global_table_remains():
    import vehicle_eom.derive.parameters as parameters
    import vehicle_eom.derive.symbols as symbols

    assert not hasattr(parameters, "PARAMETERS")
    assert not hasattr(symbols, "COORDINATES")


def test_corners_come_from_one_table():
    assert WHEELS == (1, 2, 3, 4) and FRONT == (1, 2) and REAR == (3, 4)
    assert [c.suffix for c in CORNERS] == ["fl", "fr", "rl", "rr"] == list(WHEEL_SUFFIX.values())
    assert [c.y_sign for c in CORNERS] == [1, -1, 1, -1]


class _Twice(el.Element):
    name = "twice"
    coordinates = (el.Coordinate("delta", "rad", "a second steer angle"),)
    parameters = (el.param("m", "kg", "another mass", 1.0, "test"),)


def test_clashing_declarations_are_one_error_naming_both_elements():
    with pytest.raises(DerivationError) as err:
        el.assemble([*elements("a1-mf"), _Twice()])
    text = str(err.value)
    assert "coordinate 'delta' is declared by both 'steering' and 'twice'" in text
    assert "parameter 'm' is declared by both 'body' and 'twice' with different values" in text


class _Undeclared(el.Element):
    name = "undeclared"

    def to_loads(self, ctx):
        return [sp.physics.mechanics.Force(ctx.kin.G, ctx.p["C_L_x"] * ctx.kin.N.z)]


def test_a_parameter_no_element_declares_is_an_error_naming_it():
    with pytest.raises(DerivationError, match="parameter 'C_L_x' is used but declared by no element"):
        build_model(Model("a1-mf-bad", [*elements("a1-mf"), _Undeclared()]))


def test_a_model_name_must_be_a_folder_name():
    with pytest.raises(DerivationError, match="not a variant name"):
        Model("../up", elements("a1-mf"))
