"""`Parameters` carries only what was set on it: the defaults behind it are for reading and never
undo a scenario's own [parameters] or the tyre files' values (defaults < tyre files < scenario <
the user's explicit values). No run here: the layering is read from the resolved choice."""

from __future__ import annotations

import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.inputs.params import read_parameter_file
from vehicle_eom.runtime.inputs.scenario import load_scenario
from vehicle_eom.runtime.public import resolve

SCENARIO = load_scenario("paper")
CALIBRATED = dict(SCENARIO.parameters)  # q0, q1, alpha of the paper scenario


def _values(params) -> dict:
    return resolve(SCENARIO, approach="2", params=params)[3]


def test_the_defaults_never_undo_a_scenarios_parameters():
    defaults = ve.Parameters.defaults()
    assert set(CALIBRATED) and all(defaults[n] != v for n, v in CALIBRATED.items())  # they differ: a real test
    for params in (defaults, defaults.updated({"m": 1700.0}), [defaults, {"m": 1700.0}], [{"m": 1700.0}, defaults]):
        got = _values(params)
        assert {n: got[n] for n in CALIBRATED} == CALIBRATED, params
    assert _values(defaults.updated({"m": 1700.0}))["m"] == 1700.0
    assert _values(defaults.updated({"m": 1700.0})) == _values({"m": 1700.0})


def test_what_is_set_explicitly_wins_even_a_default_value():
    q0 = ve.Parameters.defaults()["q0"]
    params = ve.Parameters.defaults().updated({"q0": q0})  # set on purpose: the user's value wins
    assert dict(params.overrides) == {"q0": q0} and _values(params)["q0"] == q0


def test_reading_sees_every_parameter_and_the_overrides_on_top():
    p = ve.Parameters.defaults().updated({"m": 1700.0}).updated({"k_s": 2.0e4})
    assert dict(p.overrides) == {"m": 1700.0, "k_s": 2.0e4}
    assert p["m"] == 1700.0 and p["q0"] == ve.Parameters.defaults()["q0"] and len(p) == len(ve.Parameters.defaults())
    assert "2 set: m=1700, k_s=2e+04;" in repr(p)
    with pytest.raises(ParameterError, match="'mass'"):
        p.updated({"mass": 1.0})


def test_a_parameter_file_round_trip_keeps_only_what_was_set(tmp_path):
    p = ve.Parameters.defaults().updated({"m": 1650.0})
    path = p.to_toml(tmp_path / "p.toml")
    assert read_parameter_file(path, p.manifest) == {"m": 1650.0}
    back = ve.Parameters.from_toml(path)
    assert dict(back.overrides) == {"m": 1650.0}
    got = _values(back)
    assert got["m"] == 1650.0 and {n: got[n] for n in CALIBRATED} == CALIBRATED
