"""Bad input and faults: clear errors, nothing on disk lost or half-written (issue classes of the README)."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vehicle_eom.derive.errors import DerivationError
from vehicle_eom.derive.export import check_target
from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.errors import ModelFileError, ParameterError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Ramp, Step
from vehicle_eom.runtime.model import default_model_dir, load_model


@pytest.mark.parametrize("content", ["notes.md", "sub/data.csv"])
def test_derive_refuses_a_folder_that_is_not_a_model_set(tmp_path, content, capsys):
    target = tmp_path / "project"
    (target / content).parent.mkdir(parents=True, exist_ok=True)
    (target / content).write_text("mine")
    assert main(["derive", "--out", str(target), "--variant", "a1-mf", "--no-progress"]) == 2
    assert "not a model set" in capsys.readouterr().err
    assert (target / content).read_text() == "mine"


def test_derive_refuses_a_model_set_holding_other_files(tmp_path):
    target = tmp_path / "set"
    shutil.copytree(default_model_dir(), target, ignore=shutil.ignore_patterns("a2*", "a1l*", "a1-tanh", "a1-mf-*"))
    (target / "notes.md").write_text("mine")
    with pytest.raises(DerivationError, match="notes.md"):
        check_target(target)
    (target / "notes.md").unlink()
    check_target(target)  # a model set alone may be replaced
    file = tmp_path / "file"
    file.write_text("x")
    with pytest.raises(DerivationError, match="is a file"):
        check_target(file)


def test_a_hand_edited_manifest_is_stale(tmp_path):
    target = tmp_path / "set"
    shutil.copytree(default_model_dir(), target)
    manifest = json.loads((target / "manifest.json").read_text())
    manifest["parameters"][3]["default"] *= 1.1  # e.g. a mass edited by hand
    (target / "manifest.json").write_text(json.dumps(manifest, indent=1))
    with pytest.raises(ModelFileError, match="manifest.json was changed"):
        load_model("a1-mf", target)
    assert main(["derive", "--check", "--out", str(target)]) == 1


def test_a_damaged_compiled_library_is_rebuilt(tmp_path, monkeypatch):
    """A truncated library in the cache is never loaded (it would crash the process): it is rebuilt."""
    monkeypatch.setenv("VEHICLE_EOM_CACHE", str(tmp_path))
    code = """
import casadi as ca, sys
from vehicle_eom.runtime.integrate.compiled import compile_function
x = ca.SX.sym("x", 2)
f, msg = compile_function(ca.Function("f", [x], [ca.sin(x) * x[0]]), "hardening_f", derivatives=False)
print(float(f([0.5, 1.0])[1]))
"""
    env = dict(os.environ, VEHICLE_EOM_CACHE=str(tmp_path))
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    (lib,) = tmp_path.glob("hardening_f-*.so")
    data = lib.read_bytes()
    lib.write_bytes(data[: len(data) // 3])  # truncated, as by a full disk or a killed copy
    again = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert "cannot be verified" in again.stderr and again.stdout == first.stdout
    assert lib.stat().st_size == len(data)


@pytest.mark.parametrize(
    "gear, match",
    [(Constant(0.0), "is 0"), (Constant(2.5), "is 2.5"), (Step(1.0, 3.0, 9.0), "from t = 1 s is 9"),
     (Ramp(0.0, 1.0, 1.0, 3.0), "not constant")],
)  # fmt: skip
def test_gears_are_whole_numbers_of_the_gearbox(model, gear, match):
    from vehicle_eom.runtime.integrate.simulator import Simulator

    sim = Simulator(model)
    with pytest.raises(ParameterError, match=match):
        sim.run(inputs={"gear": gear}, parameters=model.pack_parameters({}), duration=2.0, output_step=0.1)


def test_written_files_get_the_usual_mode(tmp_path):
    from vehicle_eom.runtime.files import atomic_write_text

    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o644


def test_output_count_and_pieces_are_bounded(model):
    from vehicle_eom.runtime.inputs.maneuvers import Staircase
    from vehicle_eom.runtime.integrate.simulator import Simulator

    sim = Simulator(model)
    p = model.pack_parameters({})
    with pytest.raises(ParameterError, match="output times"):
        sim.run(inputs={}, parameters=p, duration=10.0, output_step=1e-9)
    with pytest.raises(ParameterError, match="pieces"):
        sim.run(inputs={"phi_p": Staircase(0.0, 5.0, 0.0, 0.1, 10**8)}, parameters=p, duration=1.0, output_step=0.1)


def _ranges(tmp_path, text="alpha = [0.5, 2.0]\nmu = [0.6, 1.0]\n", name="ranges.toml"):
    path = tmp_path / name
    path.write_text("[ranges]\n" + text)
    return path


def _sweep(tmp_path, out, ranges, *extra):
    return main(["sweep", "--design", "lhs", "--n", "4", "--ranges", str(ranges), "--scenario", "paper",
                 "--approach", "2", "--out", str(out), "--workers", "1", "--output-step", "1.0", *extra])  # fmt: skip


def test_a_sweep_folder_is_keyed_by_its_definition(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert _sweep(tmp_path, out, _ranges(tmp_path)) == 0
    before = {p.name: p.read_bytes() for p in (out / "runs").iterdir()}
    other = _ranges(tmp_path, "alpha = [0.5, 3.0]\nmu = [0.6, 1.0]\n", "other.toml")
    capsys.readouterr()
    assert _sweep(tmp_path, out, other) == 2
    assert "differs in bounds" in capsys.readouterr().err
    assert _sweep(tmp_path, out, _ranges(tmp_path), "--seed", "7") == 2
    assert {p.name: p.read_bytes() for p in (out / "runs").iterdir()} == before  # nothing relabelled


def test_a_damaged_batch_is_run_again(tmp_path):
    out = tmp_path / "sweep"
    ranges = _ranges(tmp_path)
    assert _sweep(tmp_path, out, ranges, "--batch-size", "2") == 0
    first = (out / "sweep.nc").read_bytes()
    batch = out / "runs" / "batch_00001.npz"
    batch.write_bytes(batch.read_bytes()[:100])  # truncated
    assert _sweep(tmp_path, out, ranges, "--batch-size", "2") == 0
    import xarray as xr

    with xr.open_dataset(out / "sweep.nc", engine="scipy") as ds:
        assert not bool(ds["failed"].any()) and ds.sizes["sample"] == 4
    assert len(first) == len((out / "sweep.nc").read_bytes())


@pytest.mark.parametrize(
    "extra, message",
    [(["--metric", "v_fianl"], "not a sweep metric"), (["--batch-size", "0"], "--batch-size"),
     (["--workers", "0"], "--workers"), (["--output-step", "0"], "--output-step")],
)  # fmt: skip
def test_sweep_options_are_checked_before_any_run(tmp_path, capsys, extra, message):
    out = tmp_path / "sweep"
    assert _sweep(tmp_path, out, _ranges(tmp_path), *extra) == 2
    assert message in capsys.readouterr().err
    assert not (out / "runs").exists()


def test_sweep_of_no_samples_is_refused(tmp_path, capsys):
    code = main(["sweep", "--design", "random", "--n", "0", "--ranges", str(_ranges(tmp_path)), "--scenario", "paper",
                 "--out", str(tmp_path / "s")])  # fmt: skip
    assert code == 2 and "--n must be" in capsys.readouterr().err


@pytest.mark.parametrize(
    "entry, message",
    [({"kind": "sine", "amplitude": 1.0, "freq": 2.0}, "did you mean 'frequency'"),
     ({"kind": "table", "file": "x.csv"}, "no 'column'"),
     ({"kind": "sine_with_dwell", "amplitude": 1.0, "frequency": 0.0}, "frequency must be > 0"),
     ({"kind": "sine_with_dwell", "amplitude": 1.0, "dwell": -0.5}, "dwell must be >= 0"),
     ({"kind": "step", "t_step": 1.0}, "missing before, after"),
     ({"kind": "table", "times": [0.0, 1.0], "values": [0.0, "a"]}, "list of numbers")],
)  # fmt: skip
def test_maneuver_errors_name_the_field_and_list_the_valid_ones(entry, message):
    from vehicle_eom.runtime.errors import ScenarioError
    from vehicle_eom.runtime.inputs.maneuvers import maneuver_from_dict

    with pytest.raises(ScenarioError, match=message) as info:
        maneuver_from_dict(entry, "inputs.delta_sw")
    assert "inputs.delta_sw" in str(info.value)


def test_readme_lists_every_maneuver_and_its_fields():
    import dataclasses

    from vehicle_eom.runtime.inputs.maneuvers import KINDS

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    lines = [line for line in text.splitlines() if line.startswith("| `")]
    rows = [(line.split("|")[1].strip(" `"), line.split("|")[2]) for line in lines]
    for kind, cls in KINDS.items():  # a road kind may share the name (`step`): one of the rows lists the fields
        cells = [cell for name, cell in rows if name == kind]
        assert cells, kind
        names = [f.name for f in dataclasses.fields(cls)]
        assert any(all(n in cell for n in names) for cell in cells), (kind, names)


def _bad_inputs(tmp_path):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)))
    latin = tmp_path / "latin.csv"
    latin.write_bytes("t,v\n0.5,5.1\n1.0,5.2 \xb5\n".encode("latin-1"))
    folder = tmp_path / "folder"
    folder.mkdir()
    return binary, latin, folder


def test_unreadable_input_files_are_one_line_errors(tmp_path, capsys):
    binary, latin, folder = _bad_inputs(tmp_path)
    out = str(tmp_path / "out")
    cases = [
        (["simulate", "--scenario", "paper", "--params", str(binary), "--out", out], "not UTF-8"),
        (["simulate", "--scenario", "paper", "--params", str(folder), "--out", out], "is a folder"),
        (["simulate", "--scenario", str(binary), "--out", out], "not UTF-8"),
        (["fit", "--data", str(latin), "--scenario", "paper", "--free", "alpha", "--out", out], "not UTF-8"),
        (["fit", "--data", str(folder), "--scenario", "paper", "--free", "alpha", "--out", out], "is a folder"),
    ]
    for argv, message in cases:
        capsys.readouterr()
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err


def test_output_that_cannot_be_written_exits_1_and_keeps_what_is_there(tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("keep")
    assert main(["simulate", "--scenario", "paper", "--out", str(blocker), "--no-plots"]) == 1
    assert main(["simulate", "--scenario", "paper", "--out", str(blocker / "sub"), "--no-plots"]) == 1
    assert "cannot write" in capsys.readouterr().err and blocker.read_text() == "keep"
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", "paper", "--out", str(out), "--no-plots"]) == 0
    before = (out / "timeseries.csv").read_bytes()
    import errno

    def full(*args):
        raise OSError(errno.ENOSPC, "No space left on device", str(args[1]))

    monkeypatch.setattr(os, "replace", full)  # the disk fills up while the new files are written
    assert main(["simulate", "--scenario", "paper", "--approach", "2", "--out", str(out), "--no-plots"]) == 1
    assert "No space left" in capsys.readouterr().err
    assert (out / "timeseries.csv").read_bytes() == before
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left


def test_cli_name_errors_come_before_any_work(tmp_path, capsys):
    out = str(tmp_path / "out")
    cases = [
        (["sensitivity", "--scenario", "paper", "--free", "mu,foo", "--out", out], "'foo' does not exist"),
        (["sensitivity", "--scenario", "paper", "--outputs", "speed", "--out", out], "output 'speed' does not exist"),
        (["fit", "--data", "DATA", "--scenario", "paper", "--free", "alpha", "--approach", "1", "--out", out],
         "not used by the variant a1-mf, so it has no effect on it; variants that use it: a2-mf"),
    ]  # fmt: skip
    data = tmp_path / "d.csv"
    data.write_text("t,v\n0.5,5.1\n1.0,5.3\n")
    for argv, message in cases:
        capsys.readouterr()
        assert main([str(data) if a == "DATA" else a for a in argv]) == 2, argv
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, err
    assert (
        main(["fit", "--data", str(data), "--scenario", "paper", "--free", "alpha", "--sigma", "v=0", "--out", out])
        == 2
    )
    assert "noise level must be a positive number" in capsys.readouterr().err


def test_a_failed_run_names_the_cause_the_fix_and_the_state(tmp_path, capsys):
    assert main(["simulate", "--scenario", "paper", "--out", str(tmp_path), "--max-steps", "3", "--no-plots"]) == 3
    err = capsys.readouterr().err
    assert "--max-steps" in err and "--output-step" not in err and "x_c_dot = 5" in err
    assert err.count("mxstep steps taken") <= 1  # IDAS's own warning once, not again from the retry
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == -1 and "x_c_dot" in summary["failure_state"]


def test_python_api_errors_say_what_to_pass(model):
    import math

    import vehicle_eom as ve

    with pytest.raises(ParameterError, match=r"Simulator\(load_model\('a1-mf'\)\)"):
        ve.Simulator("a1-mf")
    with pytest.raises(ParameterError, match="'mu' must be finite"):
        model.pack_parameters({"mu": math.nan})
    sim = ve.Simulator(model)
    with pytest.raises(ParameterError, match="must be a number or a maneuver"):
        sim.run(inputs={"delta_sw": "0.5"}, parameters=model.pack_parameters({}), duration=1.0)
    numbers = sim.run(inputs={"phi_p": 0.05}, parameters=model.pack_parameters({}), duration=1.0)
    maneuvers = sim.run(inputs={"phi_p": Constant(0.05)}, parameters=model.pack_parameters({}), duration=1.0)
    assert np.array_equal(numbers.x, maneuvers.x)  # a number is a constant input
    with pytest.raises(ParameterError, match=r"gives \[parameters\].*ve.simulate"):  # never dropped silently
        sim.run_scenario("paper")
    assert sim.run_scenario("paper", ve.ModelChoice(variant=model.variant).resolve("paper").parameters).success


def test_every_option_has_help_without_markup(capsys):
    import argparse

    from vehicle_eom.runtime.app.cli import build_parser

    ap = build_parser()
    (sub,) = [a for a in ap._actions if isinstance(a, argparse._SubParsersAction)]
    for name, parser in sub.choices.items():
        for action in parser._actions:
            assert action.help, (name, action.option_strings or action.dest)
        text = parser.format_help()
        assert "``" not in text and ":func:" not in text and ":class:" not in text, name
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.startswith("vehicle-eom ")


def test_physically_questionable_results_are_flagged(tmp_path):
    import vehicle_eom as ve

    scenario = tmp_path / "brake.toml"
    scenario.write_text(
        '[scenario]\nname = "brake"\nduration = 8.0\ninitial_speed = 25.0\n[inputs]\ngear = 4\nphi_p = 0.0\n'
        '[inputs.M_b]\nkind = "step"\nt_step = 0.5\nbefore = 0.0\nafter = 2500.0\n'
    )
    sol = ve.simulate(scenario)
    s = sol.summary()
    kinds = {w["kind"]: w["t"] for w in s["warnings"]}
    # braked to a stop with the clutch closed: the governor cannot keep the engine at idle
    assert {"crank below idle", "sideslip at low speed"} <= set(kinds)
    moving = np.abs(sol["v"]) >= 1.0
    assert s["peak_abs_sideslip"] == pytest.approx(np.max(np.abs(sol["beta"][moving])))  # standstill left out
    # fourth gear, clutch closed, 20 % uphill, pedal released: the car stops and rolls back
    uphill = tmp_path / "uphill.toml"
    uphill.write_text(
        '[scenario]\nname = "uphill"\nduration = 8.0\ninitial_speed = 2.0\n[parameters]\nalpha_x = -0.2\n'
        "[inputs]\ngear = 4\nphi_p = 0.0\n"
    )
    sol = ve.simulate(uphill)
    kinds = {w["kind"]: w["t"] for w in sol.summary()["warnings"]}
    assert {"crank below idle", "crank reversing", "vehicle reversing"} <= set(kinds)
    assert kinds["crank below idle"] < kinds["crank reversing"]
    reversing = np.flatnonzero(sol["n_d"] < 0)[0]
    assert kinds["crank reversing"] == pytest.approx(sol.t[reversing])
    assert ve.simulate("paper").summary()["warnings"] == []


def _bad_cli_calls(tmp_path):
    out = str(tmp_path / "out")
    bad_toml = tmp_path / "bad.toml"
    bad_toml.write_text("[scenario\nduration = ")
    data = tmp_path / "map.csv"
    data.write_text("q,omega_d,M\n1e-5,100,x\n")
    ranges = tmp_path / "ranges.toml"
    ranges.write_text("[ranges]\nmu = [0.9, 0.5]\n")
    return [
        ["derive", "--variant", "a9-mf", "--out", out],
        ["derive", "--variant", "a1-nosuch", "--out", out],
        ["params", "--params", str(bad_toml)],
        ["simulate", "--scenario", "nosuch", "--out", out],
        ["simulate", "--scenario", str(bad_toml), "--out", out],
        ["simulate", "--scenario", "paper", "--approach", "7", "--out", out],
        ["compare", "--scenario", "nosuch", "--out", out],
        ["fit", "--data", str(tmp_path / "missing.csv"), "--scenario", "paper", "--free", "alpha", "--out", out],
        ["fit", "--data", str(data), "--scenario", "paper", "--free", "", "--out", out],
        ["fit-map", "--data", str(data), "--out", out],
        ["sensitivity", "--scenario", "paper", "--dof", "variable", "--out", out],
        ["sweep", "--design", "lhs", "--n", "4", "--ranges", str(ranges), "--scenario", "paper", "--out", out],
        ["sweep", "--design", "sobol", "--n", "3", "--ranges", str(ranges), "--scenario", "paper", "--out", out],
    ]


def test_every_input_error_exits_2_without_a_traceback(tmp_path, capsys):
    for argv in _bad_cli_calls(tmp_path):
        capsys.readouterr()
        code = main(argv)
        err = capsys.readouterr().err
        assert code == 2, (argv, code, err[-500:])
        assert err.startswith("error: ") and "Traceback" not in err, (argv, err[-500:])


@pytest.mark.parametrize("approach", ["1", "2s"])
@pytest.mark.parametrize(("speed", "gear"), [(10.0, 2), (3.0, 1)])
def test_a_trimmed_start_has_no_driveline_jolt(approach, speed, gear):
    """Constant pedal from a trimmed start: the crank turns with the driven wheels (their slip
    included), so the acceleration at 0.05 s is within 1 % of the one at 0 (it was -10 % with
    the crank set from the vehicle speed alone)."""
    import vehicle_eom as ve

    sc = ve.Scenario(
        name="steady",
        duration=0.1,
        output_step=0.05,
        initial_speed=speed,
        approach=approach,
        inputs={"phi_p": 0.6, "gear": gear},
    )
    sol = ve.simulate(sc)
    ax = sol["ax_b"]
    assert abs(ax[0]) > 1.0
    assert abs(ax[1] / ax[0] - 1) < 0.01, (ax[0], ax[1])
    i_ratio = sol.state("phi_d_dot")[0] / (0.5 * (sol.state("gamma3_dot")[0] + sol.state("gamma4_dot")[0]))
    p = ve.Parameters.defaults()
    assert i_ratio == pytest.approx(p[f"i_g{gear}"] * p["i_0"], rel=1e-12)


@pytest.mark.slow
def test_animate_writes_a_gif_of_a_run(tmp_path, capsys):
    """`vehicle-eom animate --run DIR`: one frame per 1/fps s of the run; bad input is one line."""
    from PIL import Image

    sc = tmp_path / "short.toml"
    sc.write_text('[scenario]\nname = "short"\nduration = 1.0\noutput_step = 0.05\ninitial_speed = 8.0\n'
                  '[inputs]\ngear = 2\ndelta_sw = 0.3\nphi_p = 0.05\n')  # fmt: skip
    run = tmp_path / "run"
    assert main(["simulate", "--scenario", str(sc), "--out", str(run), "--no-plots"]) == 0
    assert main(["animate", "--run", str(run)]) == 0
    im = Image.open(run / "animation.gif")
    assert im.n_frames == 13  # 1 s at 12.5 frames per second
    capsys.readouterr()
    assert main(["animate", "--run", str(tmp_path)]) == 2  # no timeseries.csv
    assert main(["animate", "--run", str(run), "--out", str(tmp_path / "a.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("error: ") == 2 and "Traceback" not in err
