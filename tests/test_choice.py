"""The model choice (runtime/choice.py): validated, resolved once, its simulators kept per thread and bounded."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest

import vehicle_eom as ve
import vehicle_eom.runtime.choice as choice_module
from vehicle_eom.runtime.app.cli import _model, build_parser
from vehicle_eom.runtime.choice import ModelCache, ModelChoice
from vehicle_eom.runtime.driver import ClosedLoop
from vehicle_eom.runtime.errors import ModelFileError, ParameterError
from vehicle_eom.runtime.inputs.scenario import load_scenario
from vehicle_eom.runtime.integrate import SolverOptions
from vehicle_eom.runtime.public import resolve


@pytest.fixture(scope="module")
def short():
    """The paper scenario's first half second (its inputs, a short run)."""
    return dataclasses.replace(load_scenario("paper"), duration=0.5)


@pytest.fixture
def cache(monkeypatch):
    """A fresh cache of the public functions (the module's `MODELS`), for this test only."""
    fresh = ModelCache(4)
    monkeypatch.setattr(choice_module, "MODELS", fresh)
    return fresh


def test_a_bad_choice_is_named_with_the_choices():
    with pytest.raises(ParameterError, match=r"approach '7' is not in the model set; choose one of 1, 1l, 2, 2s"):
        ModelChoice(approach="7")
    with pytest.raises(ParameterError, match=r"tyre 'nosuch' .* choose one of mf, mf61, tanh"):
        ModelChoice(tyre="nosuch")
    with pytest.raises(ParameterError, match=r"dof 'rigid' is not a choice; choose one of smooth, variable"):
        ModelChoice(dof="rigid")
    with pytest.raises(ModelFileError, match=r"variant 'a9-mf' is not in .* it has a1-mf"):
        ModelChoice(variant="a9-mf")
    with pytest.raises(ParameterError, match="compiled must be True or False"):
        ModelChoice(compiled="yes")
    with pytest.raises(ParameterError, match="params must be a dict"):
        ModelChoice(params=3.0)
    with pytest.raises(TypeError, match="unknown model choice tyres; the choices are approach, tyre"):
        ModelChoice.of(tyres="mf")
    with pytest.raises(TypeError):
        ModelChoice("2")  # keyword-only


def test_a_choice_is_an_immutable_value():
    a = ModelChoice(approach=2, params={"mu": 0.8})
    assert a.approach == "2" and a.params == ((("mu", 0.8),),) and a.compiled
    assert a == ModelChoice(approach="2", params={"mu": 0.8}) and hash(a) == hash(
        ModelChoice(approach="2", params={"mu": 0.8})
    )
    assert a != ModelChoice(approach="2", params={"mu": 0.7})
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.approach = "1"
    b = ModelChoice.of(a, tyre="tanh", approach=None)  # None leaves the choice's value
    assert (b.approach, b.tyre, b.overrides) == ("2", "tanh", {"mu": 0.8})
    assert ModelChoice.of(a) is a


def test_resolves_to_variant_model_and_parameters(short, cache, monkeypatch):
    loads = []
    real = choice_module.load_model
    monkeypatch.setattr(choice_module, "load_model", lambda *a: loads.append(a) or real(*a))
    sc = dataclasses.replace(short, parameters={"mu": 0.9, "m": 1300.0})
    r = ModelChoice(approach="2", params={"mu": 0.7}).resolve(sc)
    assert r.variant == r.model.variant == "a2-mf"
    assert r.values["mu"] == 0.7 and r.values["m"] == 1300.0  # defaults, the scenario's, then params
    assert np.array_equal(r.parameters, r.model.pack_parameters(r.values))
    assert ModelChoice(approach="2").resolve(sc).model is r.model  # loaded once
    assert len(loads) == 1
    assert ModelChoice().resolve().variant == "a1-mf"  # no scenario: the procedures' defaults
    assert resolve(sc, approach="2")[1] is r.model  # the public function returns the same tuple as before


def test_a_second_call_reuses_the_simulator(short, cache, monkeypatch):
    import vehicle_eom.runtime.integrate as integrate

    made = []
    real = integrate.make_simulator
    monkeypatch.setattr(integrate, "make_simulator", lambda *a: made.append(a) or real(*a))
    first = ve.simulate(short, approach="2")
    second = ve.simulate(short, approach="2")
    assert len(made) == 1 and np.array_equal(first["v"], second["v"])
    r = ModelChoice(approach="2").resolve(short)
    assert r.simulator() is r.simulator(SolverOptions())
    ve.simulate(short, approach="2", options=SolverOptions(rtol=1e-8))  # other options: another simulator
    assert len(made) == 2


def test_other_parameters_reuse_the_simulator_not_the_results(short, cache):
    base = ve.simulate(short)
    wet = ve.simulate(short, params={"mu": 0.3, "m": 1500.0})
    assert abs(wet["v"][-1] - base["v"][-1]) > 1e-4
    r = ModelChoice(params={"mu": 0.3, "m": 1500.0}).resolve(short, cache=ModelCache(1))  # a fresh simulator
    fresh = r.simulator().run_scenario(short, r.parameters)
    assert np.array_equal(fresh["v"], wet["v"])
    assert np.array_equal(ve.simulate(short)["v"], base["v"])


def test_the_cache_is_bounded(short):
    cache = ModelCache(1)
    for a in ("1", "2", "1"):
        ModelChoice(approach=a).resolve(short, cache=cache).simulator()
    st = cache.entries
    assert len(st.models) == 1 and len(st.simulators) == 1 and len(st.manifests) == 1
    with pytest.raises(ParameterError, match="size must be a whole number >= 1"):
        ModelCache(0)


def test_compiled_is_the_default_and_compiled_false_interprets(short, cache):
    assert ModelChoice().compiled
    assert ve.simulate(short).meta["compiled"]
    assert not ve.simulate(short, compiled=False, options=SolverOptions(rtol=1e-6)).meta["compiled"]
    assert not ve.simulate(short, options=SolverOptions(compiled=False)).meta["compiled"]  # the options' mode
    with pytest.raises(ParameterError, match=r"SolverOptions\(compiled=True\) and the model choice's compiled=False"):
        ve.simulate(short, compiled=False, options=SolverOptions(compiled=True))  # two modes: refused
    r = ModelChoice(compiled=False).resolve(short)
    assert not r.simulator().options.compiled and r.options(SolverOptions(rtol=1e-8)).rtol == 1e-8
    parser = build_parser()
    args = ["simulate", "--scenario", "paper", "--out", "o"]
    assert _model(parser.parse_args(args))["compiled"]
    assert _model(parser.parse_args([*args, "--compiled"]))["compiled"]  # the former switch, accepted
    assert not _model(parser.parse_args([*args, "--interpreted"]))["compiled"]
    assert "--compiled" not in parser._subparsers._group_actions[0].choices["simulate"].format_help()
    for command in (["sweep", "--design", "lhs", "--n", "2", "--ranges", "r", "--scenario", "paper", "--out", "o"],
                    ["compare"], ["gradient", "--scenario", "paper", "--of", "v@1", "--out", "o"]):  # fmt: skip
        assert parser.parse_args([*command, "--interpreted"]).interpreted


def test_each_thread_has_its_own_simulator(short):
    cache = ModelCache(2)
    r = ModelChoice().resolve(short, cache=cache)
    here = r.simulator()
    there = []
    t = threading.Thread(target=lambda: there.extend([r.simulator(), r.simulator()]))
    t.start()
    t.join()
    assert there[0] is there[1] and there[0] is not here and r.simulator() is here


def test_procedures_resolve_through_the_choice(cache):
    from vehicle_eom.runtime.procedures import vehicle

    loop = ClosedLoop(path=None, speed_control=True)
    car = vehicle(approach="1", params={"m": 1555.0})
    sim, p = car.simulator(loop)
    assert car.compiled and sim.options.compiled and car.values["m"] == 1555.0
    again, p2 = vehicle().simulator(loop)
    assert again is sim and not np.array_equal(p, p2)  # one simulator, the parameters of each car
    interpreted, _ = vehicle(compiled=False).simulator(loop)
    assert not interpreted.options.compiled
    with pytest.raises(ParameterError, match="the test procedures run the smooth model"):
        vehicle(dof="variable")


def test_a_second_gradient_reuses_its_built_functions(short, cache, monkeypatch):
    import vehicle_eom.runtime.studies.gradient as gradient

    built = []
    real = gradient.result_function
    monkeypatch.setattr(gradient, "result_function", lambda *a, **k: built.append(a) or real(*a, **k))
    first = ve.gradient(short, "v@0.5", free=["m", "mu"])
    again = ve.gradient(short, "v@0.5", free=["m", "mu"])
    assert len(built) == 1 and again.gradients == first.gradients
    heavy = ve.gradient(short, "v@0.5", free=["m", "mu"], params={"m": 1800.0})  # other values: built anew
    assert len(built) == 2 and heavy.gradients["v@0.5"]["m"] != first.gradients["v@0.5"]["m"]
