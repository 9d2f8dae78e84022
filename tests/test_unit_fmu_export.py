"""Unit tests of runtime/fmu/export.py without a C compiler run: the binary's build is replaced by a stub.

What the FMU carries (every state, input, output and parameter, with units, in valid XML by
FMPy's schema check), its determinism, and the errors raised before anything is built.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

import vehicle_eom.runtime.fmu.export as export
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.model import load_model


def _stub_binary(sources, binary, cc=None):
    binary.write_bytes(b"not built in unit tests")


@pytest.fixture(scope="module")
def exported(tmp_path_factory, model):
    mp = pytest.MonkeyPatch()
    mp.setattr(export, "build_binary", _stub_binary)
    mp.setattr(export, "find_compiler", lambda: "cc")
    try:
        out = tmp_path_factory.mktemp("fmu") / "a1.fmu"
        p = model.pack_parameters({"m": 1400.0})
        info = export.export_fmu(model, out, parameters=p, inputs0={"gear": 2.0, "clutch": 1.0}, initial_speed=7.0)
    finally:
        mp.undo()
    with zipfile.ZipFile(out) as zf:
        xml = zf.read("modelDescription.xml")
        names = zf.namelist()
        data_h = zf.read("sources/model_data.h").decode()
    return info, ET.fromstring(xml), names, data_h, out


def test_the_fmu_holds_sources_binary_and_description(exported):
    info, root, names, data_h, _ = exported
    assert sorted(names) == sorted(
        ["modelDescription.xml", "sources/fmi2_model.c", "sources/functions.c", "sources/functions.h",
         "sources/model_data.h", f"binaries/{export.platform_folder()}/{info.identifier}.so"]
    )  # fmt: skip
    assert info.identifier == "vehicle_a1_mf" == root.find("ModelExchange").get("modelIdentifier")
    assert root.get("guid") == info.guid and info.guid in data_h


def test_every_state_input_output_and_parameter_is_a_variable_with_its_unit(exported, model):
    info, root, _, _, _ = exported
    svs = {s.get("name"): s for s in root.iter("ScalarVariable")}
    unit = {s.get("name"): next(iter(s)).get("unit") for s in root.iter("ScalarVariable")}
    pinfo = {p["name"]: p for p in model.manifest["parameters"]}
    unused = set(model.info["unused_parameters"])
    assert unused and not unused & set(svs)  # only the parameters the variant uses: no MF 6.1 coefficient
    for n in model.parameter_names:
        if n in unused:
            continue
        assert svs[n].get("causality") == "parameter"
        want = pinfo[n]["unit"]
        assert unit[n] == (None if want in ("", "-") else want), n
    assert float(next(iter(svs["m"])).get("start")) == 1400.0  # the given parameters are the start values
    for s in model.info["states"]:
        assert s["name"] in svs and f"der({s['name']})" in svs
    for n in model.input_names:
        assert svs[n].get("causality") == "input"
    oinfo = {o["name"]: o for o in model.info["outputs"]}
    for n in model.output_names:
        if n in ("t", *model.input_names):
            continue
        name = export.OUTPUT_NAMES.get(n, n)
        assert name in svs, n
        want = oinfo[n]["unit"]
        assert unit[name] == (None if want in ("", "-") else want), n
    used = len(model.parameter_names) - len(unused)
    assert sum(s.get("causality") == "parameter" for s in svs.values()) == used + 2
    assert info.n_parameters == used and info.n_states == model.nx
    assert float(next(iter(svs["initial_speed"])).get("start")) == 7.0


def test_the_description_passes_the_fmi_schema(exported):
    fmpy = pytest.importorskip("fmpy")
    md = fmpy.read_model_description(str(exported[4]), validate=True)
    assert md.fmiVersion == "2.0" and len(md.modelVariables) == len(list(exported[1].iter("ScalarVariable")))


def test_value_references_are_unique_and_in_the_wrapper_order(exported, model):
    _, root, _, data_h, _ = exported
    named = {s.get("name"): int(s.get("valueReference")) for s in root.iter("ScalarVariable")}
    vrs = list(named.values())
    defines = dict(line.split()[1:3] for line in data_h.splitlines() if line.startswith("#define ") and
                   len(line.split()) == 3)  # fmt: skip
    # the wrapper's order; an unused parameter's reference VR_P + j is left out, the others keep theirs
    assert vrs == sorted(set(vrs)) and vrs[-1] == int(defines["VR_TRIM"])
    vr_p = int(defines["VR_P"])
    assert vrs[:vr_p] == list(range(vr_p))
    for j, n in enumerate(model.parameter_names):
        assert named.get(n, vr_p + j) == vr_p + j
    assert int(defines["NX"]) == model.nx and int(defines["VR_DX"]) == model.nx
    assert int(defines["VR_GEAR"]) == int(defines["VR_P"]) + len(model.parameter_names) + 1
    assert int(defines["VR_TRIM"]) == int(defines["VR_GEAR"]) + 1


def test_the_description_carries_its_generation_time(exported, monkeypatch):
    root = exported[1]
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", root.get("generationDateAndTime"))
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1798156800")
    assert export.generation_time() == "2026-12-25T00:00:00Z"  # reproducible builds: the date they give
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "soon")
    with pytest.raises(export.FMUError, match="SOURCE_DATE_EPOCH='soon'.*unset it"):
        export.generation_time()


def test_the_zip_is_deterministic(tmp_path):
    src = tmp_path / "src"
    (src / "sub").mkdir(parents=True)
    (src / "b.txt").write_text("b")
    (src / "sub" / "a.txt").write_text("a")
    export._zip(src, tmp_path / "one.zip")
    (src / "b.txt").touch()  # a newer mtime changes nothing
    export._zip(src, tmp_path / "two.zip")
    assert (tmp_path / "one.zip").read_bytes() == (tmp_path / "two.zip").read_bytes()
    with zipfile.ZipFile(tmp_path / "one.zip") as zf:
        assert zf.namelist() == ["b.txt", "sub/a.txt"]


def test_c_arrays_and_identifiers():
    assert (
        export._c_array("double", "P", [1.5, np.inf, -np.inf])
        == "static const double P[3] = {1.5, HUGE_VAL, -HUGE_VAL};\n"
    )
    assert export._c_array("int", "E", []) == "static const int E[1] = {0};\n"
    assert export._c_array("const char *", "S", ['a"b']) == 'static const const char * S[1] = {"a\\"b"};\n'
    assert export.identifier_of("a1-mf+driver(speed)") == "vehicle_a1_mf_driver_speed_"


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fmi": "3"}, "FMI 2.0 Model Exchange"),
        ({"out": "model.zip"}, r"ends in \.fmu"),
        ({"inputs0": {"gear": 2.5}}, "gear at t = 0 is 2.5"),
        ({"inputs0": {"gear": 2.0, "throttle": 1.0}}, r"initial inputs \['throttle'\]"),
    ],
)
def test_export_refuses_bad_arguments_before_building(model, tmp_path, monkeypatch, kwargs, match):
    monkeypatch.setattr(export, "build_binary", lambda *a, **k: pytest.fail("must not build"))
    monkeypatch.setattr(export, "find_compiler", lambda: "cc")
    args = {"parameters": model.pack_parameters({}), "inputs0": {"gear": 2.0}, "initial_speed": 5.0}
    args |= kwargs
    out = tmp_path / args.pop("out", "a.fmu")
    with pytest.raises(ParameterError, match=match):
        export.export_fmu(model, out, **args)
    assert not out.exists()


def test_export_refuses_a_variable_dof_variant(tmp_path):
    m = load_model("a1-mf-vdof")
    with pytest.raises(ParameterError, match="export its smooth counterpart a1-mf"):
        export.export_fmu(m, tmp_path / "v.fmu", parameters=m.pack_parameters({}), inputs0={}, initial_speed=5.0)


def test_no_compiler_is_an_fmu_error(model, tmp_path, monkeypatch):
    monkeypatch.setattr(export, "find_compiler", lambda: None)
    with pytest.raises(export.FMUError, match="no C compiler"):
        export.export_fmu(model, tmp_path / "a.fmu", parameters=model.pack_parameters({}), inputs0={"gear": 2.0},
                          initial_speed=5.0)  # fmt: skip


def test_large_generated_sources_are_built_without_optimisation(tmp_path):
    from vehicle_eom.runtime.fmu.export import LARGE_SOURCE_BYTES, SOURCES, optimisation_flag

    for name in SOURCES:
        (tmp_path / name).write_text("x" * 1000)
    assert optimisation_flag(tmp_path) == "-O2"
    (tmp_path / SOURCES[-1]).write_text("x" * LARGE_SOURCE_BYTES)
    assert optimisation_flag(tmp_path) == "-O0"
