"""Bad input gets one clear line (exit status 2), never a traceback (issue 23: "No tracebacks, ever",
"Bad input accepted"): one test per class of failure, parametrized over its examples."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.errors import ParameterError, ScenarioError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Ramp, Sine, Step
from vehicle_eom.runtime.integrate.plan import check_input_ranges, make_plan

SHORT = '[scenario]\nname = "short"\nduration = 1.0\noutput_step = 0.1\n[inputs]\nphi_p = 0.1\n'


def one_line_error(capsys, argv, status=2) -> str:
    """Run the command in-process; check its status and a single error line without a traceback."""
    assert main([str(a) for a in argv]) == status
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, err
    return lines[0]


@pytest.fixture
def files(tmp_path):
    """A short scenario, a ranges file and a measured data file in ``tmp_path``."""
    (tmp_path / "short.toml").write_text(SHORT)
    (tmp_path / "ranges.toml").write_text("[ranges]\nmu = [0.6, 1.0]\n")
    t = np.arange(1, 11) * 0.1
    (tmp_path / "data.csv").write_text("t,v\n" + "".join(f"{a:g},{5.0 + 0.01 * a:g}\n" for a in t))
    return tmp_path


# ----------------------------------------------------------------- input files: regular files only
@pytest.mark.parametrize("kind", ["fifo", "device", "folder"])
@pytest.mark.parametrize("option", ["--params", "--scenario", "--data", "--ranges"])
def test_every_input_file_must_be_a_regular_file(files, capsys, kind, option):
    """A FIFO (which would block the read), a device (/dev/zero: a read without end) or a folder."""
    if kind == "fifo":
        bad = files / "pipe"
        os.mkfifo(bad)
    else:
        bad = Path("/dev/zero") if kind == "device" else files
    short, out = files / "short.toml", files / "out"
    argv = {
        "--params": ["simulate", "--scenario", short, "--params", bad, "--out", out],
        "--scenario": ["simulate", "--scenario", bad, "--out", out],
        "--data": ["fit", "--data", bad, "--scenario", short, "--free", "alpha", "--out", out],
        "--ranges": ["sweep", "--design", "lhs", "--n", 4, "--ranges", bad, "--scenario", short, "--out", out],
    }[option]
    line = one_line_error(capsys, argv)
    assert str(bad) in line and ("not a regular file" in line or "is a folder" in line)


def test_an_oversized_input_file_is_refused_before_it_is_read(tmp_path, monkeypatch):
    from vehicle_eom.runtime import files

    monkeypatch.setattr(files, "MAX_TEXT_BYTES", 10)
    path = tmp_path / "p.toml"
    path.write_text("m = 1500.0  # kg\n")
    with pytest.raises(ParameterError, match="at most"):
        files.read_text(path, "parameter file", ParameterError)


# ----------------------------------------------------------------- a corrupted sweep record
@pytest.mark.parametrize("record", ["[]", "null", "{", '"sweep"', "3"])
def test_a_malformed_sweep_record_is_one_line(files, capsys, record):
    out = files / "sweep"
    out.mkdir()
    (out / "sweep.json").write_text(record)
    argv = ["sweep", "--design", "lhs", "--n", 4, "--ranges", files / "ranges.toml", "--scenario",
            files / "short.toml", "--out", out, "--workers", 1]  # fmt: skip
    line = one_line_error(capsys, argv)
    assert "sweep.json" in line and f"remove {out}" in line and "another --out" in line
    assert (out / "sweep.json").read_text() == record  # left as it was


# ----------------------------------------------------------------- option values checked before use
@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["fit", "--data", "{d}/data.csv", "--scenario", "{d}/short.toml", "--free", "alpha", "--max-iterations", 0,
          "--out", "{d}/o"], "--max-iterations"),
        (["fit", "--data", "{d}/data.csv", "--scenario", "{d}/short.toml", "--free", "alpha", "--sigma", "speed=1",
          "--out", "{d}/o"], "--sigma speed"),
        (["sensitivity", "--scenario", "{d}/short.toml", "--free", "m", "--times", "a,b", "--out", "{d}/o"],
         "--times"),
        (["gradient", "--scenario", "{d}/short.toml", "--of", "mean(v)", "--free", "m", "--output-step", 1e-9,
          "--out", "{d}/o"], "--output-step"),
        (["gradient", "--scenario", "{d}/short.toml", "--of", "v@1", "--free", "m", "--output-step", 0,
          "--out", "{d}/o"], "--output-step"),
        (["sensitivity", "--scenario", "{d}/short.toml", "--free", "m", "--output-step", 1e-9, "--out", "{d}/o"],
         "--output-step"),
        (["sweep", "--design", "lhs", "--n", 1_000_000_000, "--ranges", "{d}/ranges.toml", "--scenario",
          "{d}/short.toml", "--out", "{d}/o", "--workers", 1], "--n 1000000000"),
        (["sweep", "--design", "lhs", "--n", 4, "--ranges", "{d}/ranges.toml", "--scenario", "{d}/short.toml",
          "--output-step", 1e-12, "--out", "{d}/o", "--workers", 1], "--output-step"),
        (["bench", "simulate", "--repeat", 0], "--repeat"),
    ],
)  # fmt: skip
def test_option_values_are_checked_before_they_reach_a_library(files, capsys, argv, expected):
    line = one_line_error(capsys, [str(a).replace("{d}", str(files)) for a in argv])
    assert expected in line
    assert not (files / "o").exists() or not any((files / "o").rglob("*.npz"))


def test_a_noise_level_names_the_fitted_columns(files):
    with pytest.raises(ve.DataError, match=r"fitted: v\)"):
        ve.fit(files / "data.csv", files / "short.toml", ["alpha"], sigma={"speed": 1.0})


# ----------------------------------------------------------------- input ranges over the run
@pytest.mark.parametrize(
    ("inputs", "expected"),
    [
        ({"clutch": -0.5}, "input clutch is -0.5 at t = 0 s"),
        ({"clutch": 1.5}, "input clutch is 1.5 at t = 0 s"),
        ({"clutch": Ramp(0.2, 0.8, 1.0, 2.0)}, "input clutch is 2 at t = 0.8 s"),
        ({"clutch": Sine(0.6, 1.0, offset=0.5)}, "input clutch is 1.1 at t = 0.25 s"),
        ({"phi_p": Step(0.5, 0.1, -0.2)}, "input phi_p is -0.2 at t = 0.5 s"),
        ({"M_b": Sine(100.0, 2.0)}, "input M_b is -100 at t = 0.375 s"),
    ],
)
def test_every_input_is_checked_over_the_run(model, inputs, expected):
    plan = make_plan(model.input_names, inputs, 0.0, 1.0, 0.1)
    with pytest.raises(ParameterError, match=expected):
        check_input_ranges(plan)


def test_inputs_at_their_limits_and_beyond_the_run_are_accepted(model):
    inside = {"clutch": Sine(0.5, 1.0, offset=0.5), "phi_p": Ramp(0.0, 1.0, 0.0, 0.3), "M_b": Constant(0.0),
              "delta_sw": Sine(-2.0, 0.5)}  # fmt: skip
    check_input_ranges(make_plan(model.input_names, inside, 0.0, 1.0, 0.1))
    later = {"clutch": Step(2.0, 1.0, 5.0)}  # out of range only after the run's end
    check_input_ranges(make_plan(model.input_names, later, 0.0, 1.0, 0.1))


def test_an_input_out_of_range_is_one_line_on_the_command_line(files, capsys):
    (files / "clutch.toml").write_text(
        SHORT + 'clutch = {kind = "ramp", t_start = 0.2, t_end = 0.8, start_value = 1.0, end_value = 2.0}\n'
    )
    line = one_line_error(capsys, ["simulate", "--scenario", files / "clutch.toml", "--out", files / "o"])
    assert "clutch is 2 at t = 0.8 s" in line and "[0, 1]" in line


# ----------------------------------------------------------------- sweep ranges checked by name
@pytest.mark.parametrize(
    ("ranges", "error", "expected"),
    [
        ({"mu": (1.0, 0.6)}, ScenarioError, "mu must be"),
        ({"mu": (0.6, float("inf"))}, ScenarioError, "mu must be"),
        ({"mu": (0.6,)}, ScenarioError, "mu must be"),
        ({"mu": (-1.0, 1.0)}, ParameterError, "'mu'.*allowed range"),
        ({"mass": (1200.0, 1600.0)}, ParameterError, "did you mean 'm'"),
        ({}, ScenarioError, "dict of parameter name"),
    ],
)
def test_sweep_ranges_are_checked_by_name(files, ranges, error, expected):
    with pytest.raises(error, match=expected):
        ve.sweep(files / "short.toml", ranges, design="lhs", n=4, out=files / "o", workers=1, progress=False)
    assert not (files / "o").exists()


# ----------------------------------------------------------------- suggestions
@pytest.fixture(scope="module")
def short_solution(tmp_path_factory):
    path = tmp_path_factory.mktemp("sol") / "short.toml"
    path.write_text(SHORT)
    return ve.simulate(path)


@pytest.mark.parametrize(
    ("lookup", "error", "expected"),
    [
        (lambda sol: ve.Parameters.defaults().updated({"mass": 1500.0}), ParameterError, "did you mean 'm'"),
        (lambda sol: ve.Parameters.defaults()["Mu"], KeyError, "did you mean 'mu'"),
        (lambda sol: ve.Parameters.defaults().info("road friction"), KeyError, "did you mean 'mu'"),
        (lambda sol: sol["V"], KeyError, "did you mean 'v'"),
        (lambda sol: sol["crank speed in rpm"], KeyError, "did you mean 'n_d'"),
        (lambda sol: sol[0], TypeError, "indexed by column name.*'v'"),
    ],
)
def test_a_name_not_found_suggests_the_closest(short_solution, lookup, error, expected):
    with pytest.raises(error, match=expected):
        lookup(short_solution)


def test_a_misspelt_option_name_suggests_by_description(files, capsys):
    line = one_line_error(capsys, ["simulate", "--scenario", files / "short.toml", "--out", files / "o", "--params",
                                   _toml(files, "mass = 1500.0")])  # fmt: skip
    assert "did you mean 'm' (total vehicle mass" in line


def _toml(folder: Path, text: str) -> Path:
    (folder / "p.toml").write_text(text + "\n")
    return folder / "p.toml"


# ----------------------------------------------------------------- the scheduler
def test_an_unreachable_scheduler_is_named(files, capsys):
    import dask
    import distributed  # noqa: F401 - its configuration is loaded before a value of it is changed

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        line = one_line_error(capsys, ["sweep", "--design", "lhs", "--n", 4, "--ranges", files / "ranges.toml",
                                       "--scenario", files / "short.toml", "--out", files / "o",
                                       "--scheduler", "tcp://127.0.0.1:1"])  # fmt: skip
    assert "--scheduler tcp://127.0.0.1:1" in line and "cannot be reached" in line and "disk" not in line


# ----------------------------------------------------------------- a batch on another time axis
def test_a_batch_on_another_time_axis_is_run_again(files):
    kw = dict(design="lhs", n=4, out=files / "o", workers=1, batch_size=2, progress=False)
    first = ve.sweep(files / "short.toml", files / "ranges.toml", **kw)
    batch = files / "o" / "runs" / "batch_00001.npz"
    with np.load(batch) as f:
        saved = {k: f[k] for k in f.files}
    saved["t"], saved["signals"] = saved["t"][:5], saved["signals"][:, :, :5]  # e.g. copied from a shorter run
    with open(batch, "wb") as fh:
        np.savez(fh, **saved)
    again = ve.sweep(files / "short.toml", files / "ranges.toml", **kw)
    np.testing.assert_allclose(again.dataset["v"].values, first.dataset["v"].values)


# ----------------------------------------------------------------- Ctrl-C of a pool sweep
@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_of_a_pool_sweep_is_quiet(tmp_path, signum):
    """Ctrl-C reaches every process of the group: the workers ignore it, the parent ends them, exit 130."""
    (tmp_path / "long.toml").write_text(SHORT.replace("duration = 1.0", "duration = 10.0"))
    (tmp_path / "ranges.toml").write_text("[ranges]\nmu = [0.6, 1.0]\n")
    argv = [sys.executable, "-m", "vehicle_eom.runtime.app.cli", "sweep", "--design", "lhs", "--n", "64",
            "--ranges", str(tmp_path / "ranges.toml"), "--scenario", str(tmp_path / "long.toml"),
            "--out", str(tmp_path / "o"), "--workers", "2", "--batch-size", "1"]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list((tmp_path / "o" / "runs").glob("batch_*.npz"))) < 2:
        time.sleep(0.1)  # the pool's workers are running samples
    assert proc.poll() is None
    target = os.getpgid(proc.pid) if signum == signal.SIGINT else proc.pid  # Ctrl-C: the group; kill: the parent
    (os.killpg if signum == signal.SIGINT else os.kill)(target, signum)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err.decode()
    assert b"Traceback" not in err and b"KeyboardInterrupt" not in err, err.decode()
