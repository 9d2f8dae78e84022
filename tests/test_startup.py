"""Start-up of the command and the package: ``--help`` and ``--version`` import none of the
numerics, and a Ctrl-C or SIGTERM at any moment of a command, from the console command's
first module on, exits 130 with one line (before that, the interpreter's own death by it)."""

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


LONG = ('[scenario]\nname = "long"\nduration = 50000.0\noutput_step = 10.0\n[inputs]\nphi_p = 0.05\n'
        '[inputs.delta_sw]\nkind = "sine"\namplitude = 0.3\nfrequency = 1.0\n')  # fmt: skip
LINE = "interrupted; files on disk are unchanged or complete"


def _command() -> list[str]:
    script = Path(sys.executable).with_name("vehicle-eom")
    if script.exists() or shutil.which("vehicle-eom"):
        return [str(script if script.exists() else shutil.which("vehicle-eom"))]
    return [sys.executable, "-c", "from vehicle_eom.runtime.app.console import entry; entry()"]


def _start(tmp_path) -> subprocess.Popen:
    """`vehicle-eom simulate` of a run that outlasts every test here (50000 s of simulated time)."""
    (tmp_path / "long.toml").write_text(LONG)
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.Popen([*_command(), "simulate", "--scenario", str(tmp_path / "long.toml"), "--out",
                             str(tmp_path / "o")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)  # fmt: skip


def _handler_installed(pid: int) -> bool:
    """Whether process ``pid`` has a handler on SIGTERM (Linux: SigCgt of /proc/PID/status), which the
    console command's first module installs: the sign that the process runs vehicle-eom's own code."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    return False


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="waits for the handler through /proc (Linux)")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("after", [0.0, 0.3, 1.0])
def test_an_interrupt_at_start_up_exits_130_with_one_line(sig, after, tmp_path):
    """From the moment the handler is in place (the console command's first module), during the
    command line's imports, the model's loading or the run: 130, one line, never a traceback."""
    proc = _start(tmp_path)
    try:
        deadline = time.monotonic() + 60
        while not _handler_installed(proc.pid):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.002)
        time.sleep(after)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines() == [LINE], err


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("after", [0.0, 0.05, 0.15])
def test_an_interrupt_before_the_handler_ends_the_process_by_the_signal(sig, after, tmp_path):
    """Earlier, while the interpreter itself starts, the signal ends the process as the interpreter
    does (killed by the signal); from the handler on, 130 and the one line. Nothing else, at any speed."""
    proc = _start(tmp_path)
    time.sleep(after)
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    # the interpreter's own start-up fails on a Ctrl-C while it imports `site` (status 1, its own words)
    in_site = sig == signal.SIGINT and proc.returncode == 1 and "init_import_site" in err
    assert proc.returncode in (130, -sig) or in_site, err
    if proc.returncode == 130:
        assert "Traceback" not in err and err.strip().splitlines() == [LINE], err


def test_bench_startup_times_the_three_commands(capsys):
    from vehicle_eom.runtime.app.bench import run_bench

    assert run_bench("startup", repeat=1, as_json=True) == 0
    rows = json.loads(capsys.readouterr().out)["seconds"]
    assert {"vehicle-eom --help, fresh process (wall)", "vehicle-eom --version, fresh process (wall)"} <= set(rows)
