"""The workflows on the Magic Formula 6.1 variants: gradients, sensitivities, a fit and the FMU,
each against an independent answer (central differences, a known parameter, IDAS)."""

from __future__ import annotations

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.integrate.simulator import SolverOptions

TIGHT = SolverOptions(rtol=1e-9, atol=1e-9)


def _final(params: dict, variant: str, name: str) -> float:
    return float(ve.simulate("paper", variant=variant, params=params, options=TIGHT)[name][-1])


def test_adjoint_gradients_of_tyre_coefficients_equal_central_differences():
    free = {"front.LKY": 1.0, "rear.PKX1": ve.Parameters.defaults()["rear.PKX1"]}
    g = ve.gradient("paper", "y_c@10", free=list(free), variant="a1-mf61", rtol=1e-9, atol=1e-9)
    for name, value in free.items():
        h = 1e-3 * abs(value)
        cd = (_final({name: value + h}, "a1-mf61", "y_c") - _final({name: value - h}, "a1-mf61", "y_c")) / (2 * h)
        assert g.gradients["y_c@10"][name] == pytest.approx(cd, rel=2e-3), name
    assert abs(g.gradients["y_c@10"]["front.LKY"]) > 1.0  # the front cornering stiffness moves the path


def test_forward_sensitivity_of_a_tyre_coefficient_equals_central_differences():
    r = ve.sensitivity("paper", free=["rear.LKY"], outputs=("yaw_rate",), variant="a2-mf61", method="forward",
                       rtol=1e-9, atol=1e-9)  # fmt: skip
    h = 1e-3
    cd = _final({"rear.LKY": 1 + h}, "a2-mf61", "yaw_rate") - _final({"rear.LKY": 1 - h}, "a2-mf61", "yaw_rate")
    assert r["dy_dp"]["yaw_rate"][-1, 0] == pytest.approx(cd / (2 * h), rel=2e-3)


@pytest.mark.slow
def test_a_fit_recovers_a_rear_tyre_scaling_from_a_run_with_it():
    truth = ve.simulate("paper", variant="a1-mf61", params={"rear.LKY": 1.15})
    k = slice(None, None, 20)
    data = {"t": truth.t[k], "yaw_rate": truth["yaw_rate"][k], "v": truth["v"][k]}
    r = ve.fit(data, "paper", ["rear.LKY"], sigma={"yaw_rate": 1e-3, "v": 1e-2}, variant="a1-mf61",
               progress=lambda s: None)  # fmt: skip
    assert r.converged and r.estimate["rear.LKY"] == pytest.approx(1.15, rel=1e-3)


@pytest.mark.slow
def test_the_fmu_of_the_relaxed_variant_validates_and_runs_as_idas_does(tmp_path):
    from fmpy.validation import validate_fmu

    from vehicle_eom.runtime.fmu.simulate import held_inputs, simulate_fmu
    from vehicle_eom.runtime.integrate.simulator import Simulator
    from vehicle_eom.runtime.public import resolve

    info = ve.export_fmu(tmp_path / "a1-mf61-relax.fmu", scenario="paper", variant="a1-mf61-relax")
    assert validate_fmu(str(info.path)) == []
    sc, model, p, _ = resolve("paper", variant="a1-mf61-relax")
    duration, interval = 4.0, 0.02
    res = simulate_fmu(info.path, sc.inputs, duration, interval=interval, rtol=1e-8, outputs=["v", "yaw_rate"])
    res = res[np.r_[np.diff(res["time"]) > 0, True]]
    sol = Simulator(model, SolverOptions(rtol=1e-8, atol=1e-8)).run(
        inputs=held_inputs(sc.inputs, duration, interval), parameters=p, duration=duration, output_step=interval,
        initial_speed=sc.initial_speed,
    )  # fmt: skip
    for name in ("v", "yaw_rate"):
        assert np.abs(res[name] - sol[name]).max() < 1e-4 * np.abs(sol[name]).max(), name


@pytest.mark.slow
def test_the_relaxed_variant_brakes_to_rest_and_launches_from_rest_as_the_steady_one():
    from vehicle_eom.runtime.procedures import longitudinal

    steady, relaxed = (longitudinal.braking(variant=v) for v in ("a1-mf61", "a1-mf61-relax"))
    assert relaxed.kpis["stopped"] and relaxed.kpis["movement_last_second"] < 1e-3
    for key in ("stopping_distance", "mean_fully_developed_deceleration"):
        assert relaxed.kpis[key] == pytest.approx(steady.kpis[key], rel=0.01), key
    steady, relaxed = (longitudinal.acceleration(variant=v) for v in ("a1-mf61", "a1-mf61-relax"))
    assert relaxed.kpis["time_0_100_s"] == pytest.approx(steady.kpis["time_0_100_s"], rel=0.03)
