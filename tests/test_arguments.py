"""Every public function checks its arguments' types and names the argument (runtime/arguments.py)."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vehicle_eom as ve
from vehicle_eom.runtime.arguments import annotated_kinds, check

A_TIR = "runtime/inputs/tyres/externdata_sample_225_50R17.tir"


def _model():
    return ve.load_model("a1-mf")


def _solution():
    import numpy as np

    t = np.linspace(0.0, 1.0, 11)
    return ve.Solution(t, {}, np.zeros((0, 11)), [])


def _result():
    return ve.procedures.ProcedureResult(name="braking", standard="", settings={}, kpis={})


#: (public name, call with one wrong-typed argument, the argument the message must name)
CASES = [
    ("simulate", lambda: ve.simulate("paper", options="fast"), "options"),
    ("simulate", lambda: ve.simulate(42), "scenario"),
    ("simulate", lambda: ve.simulate("paper", throw="no"), "throw"),
    ("simulate", lambda: ve.simulate("paper", compiled="no"), "compiled"),
    ("simulate", lambda: ve.simulate("paper", params=3.0), "params"),
    ("simulate", lambda: ve.simulate("paper", tir=3), "tir"),
    ("simulate", lambda: ve.simulate("paper", choice="a1-mf"), "choice"),
    ("gradient", lambda: ve.gradient("paper", of=42), "of"),
    ("gradient", lambda: ve.gradient("paper", of="v@1", free="m"), "free"),
    ("gradient", lambda: ve.gradient("paper", of="v@1", rtol="tight"), "rtol"),
    ("sensitivity", lambda: ve.sensitivity("paper", outputs=7), "outputs"),
    ("sensitivity", lambda: ve.sensitivity("paper", output_step="0.1"), "output_step"),
    ("sensitivity", lambda: ve.sensitivity("paper", settings=1), "settings"),
    ("fit", lambda: ve.fit("x.csv", "paper", free=["m"], max_iterations=2.5), "max_iterations"),
    ("fit", lambda: ve.fit("x.csv", "paper", free=["m"], bounds=[1, 2]), "bounds"),
    ("fit", lambda: ve.fit("x.csv", "paper", free=["m"], progress="yes"), "progress"),
    ("sweep", lambda: ve.sweep("paper", 5, out="o"), "ranges"),
    ("sweep", lambda: ve.sweep("paper", {"m": (1, 2)}, out="o", n="8"), "n"),
    ("sweep", lambda: ve.sweep(ve.load_scenario("paper"), {"m": (1, 2)}, out="o"), "scenario"),
    ("export_fmu", lambda: ve.export_fmu(3), "out"),
    ("export_fmu", lambda: ve.export_fmu("o.fmu", initial_speed="fast"), "initial_speed"),
    ("optimise", lambda: ve.optimise("braking", 5, ["m"]), "targets"),
    ("optimise", lambda: ve.optimise("braking", {"mfdd": 8.0}, ["m"], max_evaluations="9"), "max_evaluations"),
    ("Scenario", lambda: ve.Scenario(name="x", duration=1.0, initial_speed="fast"), "initial_speed"),
    ("Scenario", lambda: ve.Scenario(name="x", duration="10"), "duration"),
    ("Scenario", lambda: ve.Scenario(name="x", duration=1.0, inputs=["gear"]), "inputs"),
    ("load_scenario", lambda: ve.load_scenario(3), "name_or_path"),
    ("SolverOptions", lambda: ve.SolverOptions(rtol="1e-6"), "rtol"),
    ("SolverOptions", lambda: ve.SolverOptions(compiled="yes"), "compiled"),
    ("SolverOptions", lambda: ve.SolverOptions(max_num_steps=2.5), "max_num_steps"),
    ("EventOptions", lambda: ve.EventOptions(max_events="many"), "max_events"),
    ("ModelChoice", lambda: ve.ModelChoice(dof=3), "dof"),
    ("ModelChoice", lambda: ve.ModelChoice(generated=3), "generated"),
    ("ModelChoice", lambda: ve.ModelChoice.of(tyres="mf"), "tyres"),
    ("Parameters", lambda: ve.Parameters.defaults().updated(["m", 1700.0]), "changes"),
    ("Parameters", lambda: ve.Parameters.from_toml(17), "path"),
    ("Parameters", lambda: ve.Parameters.defaults().to_toml(None), "path"),
    ("load_model", lambda: ve.load_model(12), "variant"),
    ("load_model", lambda: ve.load_model("a1-mf", check="yes"), "check"),
    ("Simulator", lambda: ve.Simulator("a1-mf"), "model"),
    ("Simulator", lambda: ve.Simulator(_model(), options="fast"), "options"),
    ("Simulator", lambda: ve.Simulator(_model()).run(inputs={}, parameters=[], duration="1"), "duration"),
    ("make_simulator", lambda: ve.make_simulator(_model(), options={"rtol": 1e-8}), "options"),
    ("Tyre", lambda: ve.Tyre.from_tir(3), "path"),
    ("Tyre", lambda: ve.Tyre.sample(3), "name"),
    ("Tyre", lambda: ve.Tyre(A_TIR), "data"),
    ("tyre_parameters", lambda: ve.tyre_parameters(3), "front"),
    ("simulate_fmu", lambda: ve.simulate_fmu(3, {}, 1.0), "fmu"),
    ("simulate_fmu", lambda: ve.simulate_fmu("m.fmu", {}, "1"), "duration"),
    ("procedures.braking", lambda: ve.procedures.braking(speed_kmh="100"), "speed_kmh"),
    ("procedures.braking", lambda: ve.procedures.braking(out=5), "out"),
    ("procedures.braking_gradient", lambda: ve.procedures.braking_gradient("res"), "res"),
    ("procedures.step_steer_gradient", lambda: ve.procedures.step_steer_gradient(_result(), free="m"), "free"),
    ("procedures.fishhook", lambda: ve.procedures.fishhook(speeds_kmh=60.0), "speeds_kmh"),
    ("procedures.steady_state_circular", lambda: ve.procedures.steady_state_circular(gear="2"), "gear"),
    ("procedures.double_lane_change", lambda: ve.procedures.double_lane_change(bisection=40.0), "bisection"),
    ("procedures.frequency_response", lambda: ve.procedures.frequency_response(steering_angle_deg="2"),
     "steering_angle_deg"),
    ("procedures.step_steer", lambda: ve.procedures.step_steer(lateral_acceleration=[4.0]), "lateral_acceleration"),
    ("procedures.acceleration", lambda: ve.procedures.acceleration(shift_rpm="4500"), "shift_rpm"),
    ("procedures.split_mu_braking", lambda: ve.procedures.split_mu_braking(mu_left="0.8"), "mu_left"),
    ("procedures.ride", lambda: ve.procedures.ride(speed_kmh="72"), "speed_kmh"),
    ("procedures.bump", lambda: ve.procedures.bump(height="0.05"), "height"),
    ("procedures.ride_gradient", lambda: ve.procedures.ride_gradient("res"), "res"),
    ("procedures.ride_gradient", lambda: ve.procedures.ride_gradient(_result(), kpis="aw_z"), "kpis"),
    ("procedures.obstacle_avoidance", lambda: ve.procedures.obstacle_avoidance(tolerance_kmh=None), "tolerance_kmh"),
    ("procedures.sine_with_dwell", lambda: ve.procedures.sine_with_dwell(compare="no"), "compare"),
    ("linearise", lambda: ve.linearise(speed_kmh="100"), "speed_kmh"),
    ("Road", lambda: ve.Road.of(kind=3), "kind"),
    ("Road", lambda: ve.Road.of(kind="bump", height="0.05"), "height"),
    ("read_road", lambda: ve.read_road(3), "path"),
    ("ride_kpis", lambda: ve.ride_kpis(3), "solution"),
    ("ride_kpis", lambda: ve.ride_kpis(_solution(), x_s="1"), "x_s"),
    ("road_model", lambda: ve.road_model("a1-mf", ve.Road.of(kind="split_mu")), "model"),
    ("road_model", lambda: ve.road_model(_model(), {"kind": "bump"}), "road"),
    ("linearise", lambda: ve.linearise(speed_kmh=100.0, gear="5"), "gear"),
    ("linearise", lambda: ve.linearise(speed_kmh=100.0, radius="100"), "radius"),
    ("linearise", lambda: ve.linearise(radius=100.0, lateral_acceleration=[4]), "lateral_acceleration"),
    ("check_vehicles", lambda: ve.check_vehicles(full="yes"), "full"),
    ("vehicles", lambda: ve.vehicles(generated=3), "generated"),
    ("check_vehicles", lambda: ve.check_vehicles(names="paper"), "names"),
    ("check_vehicles", lambda: ve.check_vehicles(out=3), "out"),
]


@pytest.mark.parametrize(("where", "call", "argument"), CASES, ids=[f"{w}-{a}" for w, _, a in CASES])
def test_a_wrong_type_is_a_type_error_naming_the_argument(where, call, argument):
    with pytest.raises(TypeError) as info:
        call()
    err = info.value
    assert isinstance(err, ve.VehicleEOMError), f"{where}: a bare {type(err).__name__}: {err}"
    assert isinstance(err, ve.ArgumentTypeError)
    message = str(err)
    assert argument in message and "\n" not in message, message


#: what is exported but is not a function a user calls with arguments of their own
NOT_CALLED = {"Model", "Solution", "Procedure", "PROCEDURES", "ProcedureResult", "SingleTrack", "single_track",
              "vehicle", "published_vehicle", "save_kpi_gradient", "sine_with_dwell_gradient",
              "steady_state_circular_gradient", "step_steer_time_gradients", "step_steer_gradients",
              "frequency_response_gradients", "Linearisation", "Mode", "Modes", "OperatingPoint",
              "VehicleTable"}  # fmt: skip


def _exported():
    names = [n for n in ve.__all__ if not n.endswith("Error") and n not in ("__version__", "procedures")]
    names += [f"procedures.{n}" for n in ve.procedures.__all__]
    return [n for n in names if n.split(".")[-1] not in NOT_CALLED]


def test_every_public_function_has_a_case():
    covered = {where for where, _, _ in CASES}
    missing = [n for n in _exported() if n not in covered]
    assert not missing, f"public functions without a wrong-type case: {missing}"


def _procedures():
    for name in ve.procedures.__all__:
        func = getattr(ve.procedures, name)
        if inspect.isfunction(func) and name not in NOT_CALLED:
            yield name, func


@pytest.mark.parametrize("name", [n for n, _ in _procedures()])
def test_every_number_of_a_procedure_is_checked_before_it_runs(name):
    func = getattr(ve.procedures, name)
    numbers = [n for n, kinds in annotated_kinds(inspect.unwrap(func)).items() if "number" in kinds]
    for argument in numbers:
        with pytest.raises(ve.ArgumentTypeError, match=f"{name.split('.')[-1]}: {argument} must be a number"):
            func(**{argument: "80"})


@settings(max_examples=60, deadline=None)
@given(st.one_of(st.floats(), st.integers(), st.text(), st.lists(st.integers()), st.none(), st.booleans(),
                 st.dictionaries(st.text(), st.text()), st.floats().map(np.float64), st.integers(-9, 9).map(np.int32)))
def test_check_takes_numbers_and_names_the_argument_otherwise(value):
    expected_ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    try:
        check("f", "x", value, "number")
    except ve.ArgumentTypeError as err:
        assert not expected_ok and "f: x must be a number" in str(err)
    else:
        assert expected_ok
