"""Messages name the setting as the user gave it, settings are honoured or refused, nothing is
written before the settings are checked, and a start that cannot be trimmed says why."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.arguments import on_command_line, option, spelled
from vehicle_eom.runtime.inputs.maneuvers import Constant
from vehicle_eom.runtime.integrate.plan import output_grid
from vehicle_eom.runtime.integrate.trim import engine_speed_note, full_load_range

ROOT = Path(__file__).resolve().parent.parent
SAMPLE_TIR = ROOT / "runtime" / "inputs" / "tyres" / "externdata_sample_225_50R17.tir"


def _cli(*args):
    """The command ``vehicle-eom ARGS`` as the console script runs it (its exit status and output)."""
    code = "from vehicle_eom.runtime.app.cli import entry; entry()"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300)


def test_a_setting_is_named_as_the_user_gave_it():
    assert option("output_step") == "output_step" and spelled("--backend idas", "backend='idas'") == "backend='idas'"
    with on_command_line():
        assert option("output_step") == "--output-step"
        assert option("speed_kmh", "speed") == "--speed"
    assert option("output_step") == "output_step"


def test_an_output_step_too_small_names_output_step():
    with pytest.raises(ve.ParameterError, match=r"^output_step 1e-12 s .* give output_step of at least"):
        output_grid(0.0, 10.0, 1e-12)
    with on_command_line(), pytest.raises(ve.ParameterError, match=r"^--output-step 1e-12 s .* give --output-step"):
        output_grid(0.0, 10.0, 1e-12)
    with pytest.raises(ve.ParameterError, match=r"output_step 1e-12 s"):
        ve.gradient("paper", "v@1", output_step=1e-12)
    sc = ve.Scenario(name="fine", duration=10.0, output_step=1e-12)
    with pytest.raises(ve.ParameterError, match=r"^output_step 1e-12 s"):
        ve.simulate(sc)


def test_cvodes_on_a_variable_dof_variant_advises_the_callers_form():
    from vehicle_eom.runtime.integrate.cvodes import CvodesBackend

    model = ve.load_model("a1-mf-vdof")
    with pytest.raises(ve.ParameterError, match=r"use SolverOptions\(backend='idas'\)$"):
        CvodesBackend().check(model)
    with on_command_line(), pytest.raises(ve.ParameterError, match=r"use --backend idas$"):
        CvodesBackend().check(model)


def test_derive_names_a_bad_variant_and_the_standard_ones(tmp_path):
    for name, close in (("a9-zz", None), ("a1-mff", "'a1-mf'")):
        r = _cli("derive", "--variant", name, "--out", str(tmp_path / "set"))
        assert r.returncode == 2, r.stderr
        line = r.stderr.strip()
        assert line.count("\n") == 0 and f"--variant {name}: not a variant name" in line
        assert "a1-mf, a1-tanh" in line and "a2-mf61-relax" in line
        if close:
            assert f"did you mean {close}" in line
        assert not (tmp_path / "set").exists()


def test_split_mu_friction_is_checked_against_the_tyres_and_named():
    # mu 0.1 on the road: mu_left 1.5 would be 15 times the tyres' friction
    with pytest.raises(ve.ParameterError, match=r"^mu_left 1.5 is 15 times .* give mu_left between 0.001 and 1$"):
        ve.procedures.split_mu_braking(mu_left=1.5, params={"mu": 0.1})
    with on_command_line(), pytest.raises(ve.ParameterError, match=r"^--mu-right 1.2 is 12 times .* give --mu-right"):
        ve.procedures.split_mu_braking(mu_right=1.2, params={"mu": 0.1})
    with pytest.raises(ve.ParameterError, match=r"^speed_kmh must be between 20.0 and 200.0 km/h"):
        ve.procedures.braking(speed_kmh=500.0)
    with on_command_line(), pytest.raises(ve.ParameterError, match=r"^--speed must be between"):
        ve.procedures.braking(speed_kmh=500.0)


def test_a_compile_for_an_interpreted_gradient_says_why(capfd):
    from vehicle_eom.runtime.integrate.compiled import compile_reason, notice
    from vehicle_eom.runtime.integrate.segments import quiet_stderr

    with compile_reason("the adjoint gradient runs on the compiled DAE"), quiet_stderr():
        print("an IDAS message", file=sys.stderr)  # silenced
        notice("compiling x (the function) with cc (once; cached in C) ...", end="")
        notice(" done in 0.1 s")
    err = capfd.readouterr().err
    assert "an IDAS message" not in err
    assert "compiling x (the function) with cc (once; cached in C) ... done in 0.1 s" in err


def test_the_gradient_names_its_reason_when_the_run_is_interpreted(monkeypatch, tmp_path):
    """`gradients` on an interpreted simulator compiles (into an empty cache) under a reason naming it."""
    from vehicle_eom.runtime.integrate import compiled
    from vehicle_eom.runtime.studies import gradient

    monkeypatch.setenv("VEHICLE_EOM_CACHE", str(tmp_path / "cache"))
    reasons = []
    # no build: the reason is recorded and the build "fails", so the gradient runs interpreted
    monkeypatch.setattr(compiled, "_build", lambda *a, **k: reasons.append(compiled._REASON.get()) or "not built")
    model = ve.load_model("a1-mf")
    sim = ve.Simulator(model, ve.SolverOptions(compiled=False))
    sc = ve.Scenario(name="short", duration=0.2, initial_speed=5.0, inputs={"gear": Constant(2)})
    results = gradient.parse_results("v@0.2", model.output_names, sc.duration)
    p = model.pack_parameters({})
    gradient.gradients(sim, sc, p, results, ["m"], compiled=True)
    assert reasons and all("gradient runs on the compiled DAE, also when the run is interpreted" in r for r in reasons)
    reasons.clear()
    gradient.gradients(ve.Simulator(model, ve.SolverOptions(compiled=True)), sc, p, results, ["m"], compiled=True)
    assert reasons and not any(reasons)  # a compiled run compiles for itself: no reason to give


def test_solver_options_mode_is_honoured_or_refused():
    sol = ve.simulate("paper", options=ve.SolverOptions(compiled=False))
    assert sol.meta["compiled"] is False
    assert ve.ModelChoice.with_options(ve.SolverOptions(rtol=1e-7)).compiled is True  # mode not given: the choice's
    with pytest.raises(ve.ParameterError, match=r"\(compiled=False\) and the model choice's compiled=True"):
        ve.simulate("paper", options=ve.SolverOptions(compiled=False), compiled=True)
    with pytest.raises(ve.ParameterError, match=r"\(compiled=True\) and the model choice's compiled=False"):
        ve.simulate("paper", options=ve.SolverOptions(compiled=True), choice=ve.ModelChoice(compiled=False))
    assert ve.Simulator(ve.load_model("a1-mf")).options.compiled is False  # a Simulator alone interprets


def test_a_parameter_files_tyres_table_chooses_the_mf61_tyre(tmp_path):
    f = tmp_path / "car.toml"
    f.write_text(f'[tyres]\nfront = "{SAMPLE_TIR.as_posix()}"\n')
    choice = ve.ModelChoice(params=f)
    assert choice.tyre == "mf61" and choice.variant_for(ve.load_scenario("paper")) == "a1-mf61"
    with pytest.raises(ve.ParameterError, match=r"parameter file .*car.toml \[tyres\] gives Magic Formula 6.1 tyres"):
        ve.ModelChoice(params=f, tyre="mf")
    with pytest.raises(ve.ParameterError, match=r"leave the \[tyres\] table out or choose a mf61 variant"):
        ve.ModelChoice(params=f, variant="a1-mf")


def test_an_unreachable_scheduler_is_refused_before_anything_is_written(tmp_path):
    import dask

    out = tmp_path / "sweep"
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        with pytest.raises(ve.ParameterError, match=r"--scheduler tcp://127.0.0.1:9: the Dask scheduler cannot be"):
            ve.sweep("paper", {"m": (1300.0, 1500.0)}, n=4, out=out, scheduler="tcp://127.0.0.1:9", progress=False)
    assert not out.exists() or not any(out.iterdir())
    with pytest.raises(ve.ArgumentTypeError, match=r"scheduler must be an address"):
        ve.sweep("paper", {"m": (1300.0, 1500.0)}, n=4, out=out, scheduler=8786, progress=False)
    assert not out.exists() or not any(out.iterdir())


def _start(speed, gear, brake=0.0):
    return ve.Scenario(name="start", duration=0.2, initial_speed=speed,
                       inputs={"gear": Constant(gear), "M_b": Constant(brake)})  # fmt: skip


def test_the_engine_speed_of_a_start_is_named_against_the_full_load_curve():
    P = ve.Parameters.defaults()
    low, high = full_load_range(P)
    a1, a2, a3 = P["a_fl1"], P["a_fl2"], P["a_fl3"]
    assert low == 0 and abs(a1 + a2 * high + a3 * high**2) < 1e-9 * a1  # the curve's zero
    ratio = P["i_g2"] * P["i_0"]
    v_top = high * 3.14159265 / 30 * P["r_w"] / ratio
    assert engine_speed_note(P, 0.99 * v_top, ratio, 0.0) == ""
    note = engine_speed_note(P, 1.2 * v_top, ratio, 0.0)
    assert f"{1.2 * high:.0f} rpm" in note and f"falls to zero at {high:.0f} rpm" in note
    assert engine_speed_note(P, 1.2 * v_top, ratio, 1.0) == ""  # clutch open: the engine idles


@pytest.mark.parametrize(("speed_kmh", "gear"), [(80.0, 2), (150.0, 1)])
def test_a_start_beyond_the_engines_range_is_refused_with_the_engine_speed(speed_kmh, gear):
    P = ve.Parameters.defaults()
    rpm = speed_kmh / 3.6 / P["r_w"] * P[f"i_g{gear}"] * P["i_0"] * 30 / 3.14159265
    with pytest.raises(ve.ParameterError, match=rf"the engine would turn at {rpm:.0f} rpm .* falls to zero at 5536"):
        ve.simulate(_start(speed_kmh / 3.6, gear))


def test_a_failed_trim_leaves_its_guess_and_residual_by_equation(tmp_path, monkeypatch, capsys):
    from vehicle_eom.runtime.app.cli import main
    from vehicle_eom.runtime.integrate import trim

    monkeypatch.setattr(trim, "_newton", lambda call, w, prm: None)  # Newton does not converge
    code = main(["simulate", "--scenario", "paper", "--interpreted", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 3 and err.count("\n") == 0, err
    assert "the largest residual is" in err and "wrote" in err and "trim_failure.json" in err
    record = json.loads((tmp_path / "out" / "trim_failure.json").read_text())
    assert record["gear"] == 2 and record["initial_speed"] == 5.0
    assert record["initial_guess"]["z_c"] == pytest.approx(ve.Parameters.defaults()["h"])
    assert {"z_c_ddot = 0", "r_w gamma1_ddot = x_c_ddot", "M z - f, row x_c_ddot"} <= set(record["residual"])
    assert not (tmp_path / "out" / "timeseries.csv").exists()


def test_a_brake_torque_beyond_the_tyres_is_refused_with_the_limit():
    P = ve.Parameters.defaults()
    m, g, r, a, b, h, s, mu = (P[k] for k in ("m", "g", "r_w", "a", "b", "h", "brake_front", "mu"))
    L = a + b
    # the rear axle's limit with the load transfer of the braking: (1 - s) M = mu r m (g a - M h / (m r)) / L
    limit = mu * r * m * g * a / ((1 - s) * L + mu * h)
    ve.simulate(_start(20.0, 3, 0.97 * limit))  # below: it trims and runs
    with pytest.raises(ve.ParameterError, match=r"brake torque on the rear axle .* mu N r_w = 0.9 \* "):
        ve.simulate(_start(20.0, 3, 1.03 * limit))
    with pytest.raises(ve.ParameterError, match=r"brake torque on the front axle at the start, 6.5e\+0?5 N\*m"):
        ve.simulate(_start(20.0, 3, 1e6))
    ve.simulate(_start(0.0, 1, 1e6))  # at rest the brakes hold the car without any tyre force
