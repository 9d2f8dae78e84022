"""Start-up of the command and the package: ``--help`` and ``--version`` import none of the
numerics, and a Ctrl-C or SIGTERM at any moment of a command exits 130 with one line."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

HEAVY = ("casadi", "numpy", "matplotlib", "sympy", "scipy")


def _imported_after(code: str) -> list[str]:
    probe = f"import sys\n{code}\nprint(__import__('json').dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("argv", [["--help"], ["--version"], ["procedure", "--help"], ["simulate", "--help"],
                                  ["bench", "--help"], ["optimise", "--help"]])  # fmt: skip
def test_help_and_version_import_no_numerics(argv):
    code = (f"from vehicle_eom.runtime.app.cli import main\ntry:\n    main({argv!r})\nexcept SystemExit:\n"
            "    pass")  # fmt: skip
    assert _imported_after(code) == []


def test_import_vehicle_eom_is_lazy_and_its_dir_is_the_api():
    assert _imported_after("import vehicle_eom as ve; ve.procedures.PROCEDURES; ve.ParameterError") == []
    import vehicle_eom as ve

    names = dir(ve)
    assert names == sorted(ve.__all__)
    assert "PackageNotFoundError" not in names and "runtime" not in names and "version" not in names
    assert ve.simulate.__module__ == "vehicle_eom.runtime.public" and ve.__version__
    assert callable(ve.procedures.step_steer) and "step_steer" in dir(ve.procedures)
    with pytest.raises(AttributeError):
        ve.no_such_thing  # noqa: B018


def _command() -> list[str]:
    script = Path(sys.executable).with_name("vehicle-eom")
    if script.exists() or shutil.which("vehicle-eom"):
        return [str(script if script.exists() else shutil.which("vehicle-eom"))]
    return [sys.executable, "-m", "vehicle_eom.runtime.app.cli"]


@pytest.mark.parametrize("sig, after", [(signal.SIGINT, 0.3), (signal.SIGINT, 1.0), (signal.SIGTERM, 0.6)])
def test_an_interrupt_at_start_up_exits_130_with_one_line(sig, after, tmp_path):
    """During the imports, the model's loading or the run: never a traceback."""
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    proc = subprocess.Popen([*_command(), "simulate", "--scenario", "paper", "--out", str(tmp_path / "o")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)  # fmt: skip
    time.sleep(after)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    if proc.returncode == 0:  # the run finished before the signal came: nothing to check
        pytest.skip("the run ended before the signal")
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines() == [
        "interrupted; files on disk are unchanged or complete"
    ], err


def test_bench_startup_times_the_three_commands(capsys):
    from vehicle_eom.runtime.app.bench import run_bench

    assert run_bench("startup", repeat=1, as_json=True) == 0
    rows = json.loads(capsys.readouterr().out)["seconds"]
    assert {"vehicle-eom --help, fresh process (wall)", "vehicle-eom --version, fresh process (wall)"} <= set(rows)
