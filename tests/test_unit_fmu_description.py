"""Unit tests of runtime/fmu/description.py: SI base units and the modelDescription.xml document."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from vehicle_eom.runtime.fmu.description import Variable, base_units, derivative_unit, model_description


@pytest.mark.parametrize(
    "unit, exps, factor",
    [
        ("N*m", {"kg": 1, "m": 2, "s": -2}, 1.0),
        ("N*m*s/rad", {"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0),
        ("kg*m^2", {"kg": 1, "m": 2}, 1.0),
        ("m/s^2", {"m": 1, "s": -2}, 1.0),
        ("N/(m*s)", {"kg": 1, "s": -3}, 1.0),
        ("rpm", {"rad": 1, "s": -1}, 2 * math.pi / 60),
        ("1/min", {"s": -1}, 1 / 60),
        ("W", {"kg": 1, "m": 2, "s": -3}, 1.0),
        ("rad/rad", {}, 1.0),
    ],
)
def test_base_units_by_dimensional_analysis(unit, exps, factor):
    got, f = base_units(unit)
    assert got == exps
    assert f == pytest.approx(factor)


def test_an_unknown_unit_symbol_is_named():
    with pytest.raises(ValueError, match=r"unknown symbol 'furlong'"):
        base_units("furlong/s")


@pytest.mark.parametrize(
    "unit, want", [("m", "m/s"), ("m/s", "m/s^2"), ("rad/s", "rad/s^2"), (None, "1/s"), ("N*m", "N*m/s")]
)
def test_derivative_unit_is_the_unit_per_second(unit, want):
    assert derivative_unit(unit) == want
    # and it has one more s^-1 than the unit itself
    assert base_units(want)[0].get("s", 0) == (base_units(unit)[0].get("s", 0) if unit else 0) - 1


def _document():
    V = [
        Variable("x", 0, "Real", "local", "continuous", "approx", 1.5, "m", "position"),
        Variable(
            "der(x)", 1, "Real", "local", "continuous", None, None, "m/s", "speed", derivative=1, dependencies=[1, 3]
        ),  # fmt: skip
        Variable("F", 2, "Real", "input", "continuous", None, 0.0, "N", "force"),
        Variable("n", 3, "Real", "output", "continuous", None, None, "rpm", "engine speed", dependencies=[1]),
        Variable(
            "k", 4, "Real", "parameter", "tunable", "exact", 2000.0, "N/m", "stiffness", minimum=0.0, maximum=math.inf
        ),  # fmt: skip
        Variable("gear", 5, "Integer", "input", "discrete", None, 2, None, "gear", minimum=1, maximum=5),
        Variable("trim", 6, "Boolean", "parameter", "fixed", "exact", True, None, "trimmed start"),
    ]
    xml = model_description(model_name="toy", identifier="toy_id", guid="{abc}", description="a toy", tool="t",
                            variables=V, outputs=[4], derivatives=[2], initial_unknowns=[2, 4], sources=["a.c"],
                            stop_time=3.0, tolerance=1e-6)  # fmt: skip
    return V, xml


def test_model_description_is_valid_xml_with_every_variable():
    V, xml = _document()
    assert xml.startswith(b'<?xml version="1.0" encoding="UTF-8"?>')
    root = ET.fromstring(xml)
    assert root.tag == "fmiModelDescription" and root.get("fmiVersion") == "2.0" and root.get("guid") == "{abc}"
    assert root.find("ModelExchange").get("modelIdentifier") == "toy_id"
    assert [f.get("name") for f in root.iter("File")] == ["a.c"]
    assert root.find("DefaultExperiment").get("stopTime") == "3.0"
    svs = root.find("ModelVariables").findall("ScalarVariable")
    assert [s.get("name") for s in svs] == [v.name for v in V]
    assert [int(s.get("valueReference")) for s in svs] == [v.vr for v in V]
    by = {s.get("name"): s for s in svs}
    assert by["x"].find("Real").get("unit") == "m" and float(by["x"].find("Real").get("start")) == 1.5
    assert by["der(x)"].find("Real").get("derivative") == "1"
    k = by["k"].find("Real")
    assert k.get("min") == "0.0" and k.get("max") is None  # an infinite bound is left out
    assert by["gear"].find("Integer").attrib == {"min": "1", "max": "5", "start": "2"}
    assert by["trim"].find("Boolean").get("start") == "true"


def test_every_unit_used_is_defined_with_its_base_units():
    V, xml = _document()
    root = ET.fromstring(xml)
    defined = {u.get("name"): u.find("BaseUnit").attrib for u in root.find("UnitDefinitions")}
    used = {el.get("unit") for el in root.iter() if el.get("unit")}
    assert used == {"m", "m/s", "N", "rpm", "N/m"} == set(defined)
    assert defined["N/m"] == {"kg": "1", "s": "-2"}
    assert float(defined["rpm"]["factor"]) == pytest.approx(2 * math.pi / 60)
    assert "factor" not in defined["N"]


def test_model_structure_lists_1_based_indices_and_dependencies():
    _, xml = _document()
    ms = ET.fromstring(xml).find("ModelStructure")
    outs = ms.find("Outputs").findall("Unknown")
    assert [(u.get("index"), u.get("dependencies")) for u in outs] == [("4", "1")]
    ders = ms.find("Derivatives").findall("Unknown")
    assert [(u.get("index"), u.get("dependencies")) for u in ders] == [("2", "1 3")]
    init = ms.find("InitialUnknowns").findall("Unknown")
    assert [u.get("index") for u in init] == ["2", "4"] and all(u.get("dependencies") is None for u in init)


def test_the_generation_time_is_iso_8601_utc_or_left_out():
    V, plain = _document()
    assert ET.fromstring(plain).get("generationDateAndTime") is None  # not given: left out, not "None"
    args = dict(model_name="toy", identifier="toy_id", guid="{abc}", description="a toy", tool="t", variables=V,
                outputs=[4], derivatives=[2], initial_unknowns=[2, 4], sources=["a.c"], stop_time=3.0,
                tolerance=1e-6)  # fmt: skip
    root = ET.fromstring(model_description(**args, generated="2026-12-25T10:00:00Z"))
    assert root.get("generationDateAndTime") == "2026-12-25T10:00:00Z"
    with pytest.raises(ValueError, match="ISO 8601 UTC"):
        model_description(**args, generated="25.12.2026")


def test_the_description_lists_only_the_parameters_the_variant_uses(tmp_path, monkeypatch):
    """An mf variant's FMU has no Magic Formula 6.1 coefficient: the variables come from `_variables`."""
    from vehicle_eom.runtime.fmu import export
    from vehicle_eom.runtime.model import load_model

    model = load_model("a2-mf")
    unused = set(model.info["unused_parameters"])
    assert any(n.startswith("front.P") for n in unused)
    lay = export._Layout.of(model, [], model.input_names.index("gear"), 5)
    x0 = np.zeros(model.nx)
    u0 = np.zeros(len(model.input_names))
    u0[model.input_names.index("gear")] = 2
    V = export._variables(model, lay, [], x0, u0, model.pack_parameters({}), 5.0)
    params = [v.name for v in V if v.causality == "parameter"]
    assert params == [n for n in model.parameter_names if n not in unused] + ["initial_speed", "trim"]
    assert all(v.vr == lay.vr_p + model.parameter_names.index(v.name) for v in V if v.name in model.parameter_names)
