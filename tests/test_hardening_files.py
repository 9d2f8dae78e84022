"""Files on disk: nothing of the user's lost, and a compile cache that is private and verified.

One test per class of failure (issue 23, "Data loss" and "The compile cache"). Compile tests
use a cache in a tmp folder (``VEHICLE_EOM_CACHE``) and tiny CasADi functions.
"""

from __future__ import annotations

import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import pytest

from vehicle_eom.derive.errors import DerivationError
from vehicle_eom.derive.export import check_target
from vehicle_eom.runtime.app.cli import build_parser, main
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.model import default_model_dir


# --------------------------------------------------------------------------- derive --out
def _small_set(target: Path) -> Path:
    shutil.copytree(default_model_dir(), target, ignore=shutil.ignore_patterns("a2*", "a1l*", "a1-tanh", "a1-mf-*"))
    return target


@pytest.mark.parametrize("manifest", ["[]", "not json {", "null", '{"variants": []}', '{"variants": {"../x": 1}}'])
def test_derive_never_guesses_the_variants_of_an_unreadable_manifest(tmp_path, capsys, manifest):
    """A manifest that names no variants for sure is an error naming it; the user's folders stay."""
    target = _small_set(tmp_path / "set")
    (target / "manifest.json").write_text(manifest)
    for mine in ("photos", "scans"):
        (target / mine).mkdir()
        (target / mine / "a.jpg").write_text("mine")
    assert main(["derive", "--out", str(target), "--variant", "a1-mf", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "manifest" in err and str(target / "manifest.json") in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert (target / "photos" / "a.jpg").read_text() == "mine" and (target / "scans" / "a.jpg").exists()


def test_derive_keeps_user_files_inside_a_variant_folder(tmp_path):
    """Only model files may be in a folder the manifest names; anything else there is refused, by name."""
    target = _small_set(tmp_path / "set")
    (target / "a1-mf" / "notes.md").write_text("mine")
    with pytest.raises(DerivationError, match="a1-mf/notes.md"):
        check_target(target)
    (target / "a1-mf" / "notes.md").unlink()
    check_target(target)


def test_derive_temporary_folders_never_replace_existing_ones(tmp_path, monkeypatch):
    """The set is written into a fresh folder of a random name; one of the user's with the old
    predictable name (.NAME.tmp-PID) is not removed, and a failed derive leaves nothing behind."""
    from vehicle_eom.derive import export

    out = tmp_path / "set"
    mine = tmp_path / f".set.tmp-{os.getpid()}"
    mine.mkdir()
    (mine / "keep.txt").write_text("mine")
    with pytest.raises(DerivationError, match="forced failure"):
        export.write_model_set(out, variants=export.VARIANTS[:1], show_progress=False, _fail_after=0)
    assert (mine / "keep.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == [mine.name]


# --------------------------------------------------------------------------- empty --out
def _out_options():
    """(subcommand, its --out action) for every subcommand that has --out."""
    parser = build_parser()
    sub = parser._subparsers._group_actions[0]
    for name, p in sub.choices.items():
        for action in p._actions:
            if "--out" in action.option_strings:
                yield name, action


def test_every_out_option_refuses_an_empty_name(capsys):
    """An empty --out (the working folder) is an input error of every command, before any work."""
    commands = [name for name, _ in _out_options()]
    assert {"simulate", "derive", "sweep", "fit", "procedure", "export-fmu", "animate"} <= set(commands)
    for name, action in _out_options():
        for empty in ("", "  "):
            with pytest.raises(Exception) as info:  # argparse's ArgumentTypeError
                action.type(empty)
            assert "empty" in str(info.value) and "--out" in str(info.value).replace("e.g. --out", "--out"), name
        assert action.type("out/x") == Path("out/x")
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--scenario", "paper", "--out", ""])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "argument --out: is empty" in err and "Traceback" not in err


def test_python_functions_refuse_an_empty_out(tmp_path, monkeypatch):
    """The public functions that write take no empty ``out`` either (checked before any run)."""
    import vehicle_eom as ve
    from vehicle_eom.derive.export import write_model_set
    from vehicle_eom.runtime.solution import Solution
    from vehicle_eom.runtime.studies.experiment import run_comparison

    monkeypatch.chdir(tmp_path)
    calls = [
        lambda: ve.sweep("paper", {"mu": (0.6, 1.0)}, out=""),
        lambda: ve.export_fmu(""),
        lambda: ve.fit("data.csv", "paper", ["mu"], out=""),
        lambda: run_comparison(""),
        lambda: Solution.save(None, ""),
    ]
    for call in calls:
        with pytest.raises(ParameterError, match="empty"):
            call()
    with pytest.raises(DerivationError, match="empty"):
        write_model_set("", show_progress=False)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- sweep resume key
def _table_scenario(folder: Path, values=(0.0, 0.02)) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "steer.csv").write_text(f"t,delta_sw\n0,{values[0]}\n1,{values[1]}\n")
    (folder / "scenario.toml").write_text(
        '[scenario]\nduration = 1.0\ninitial_speed = 10.0\napproach = "2"\n'
        '[inputs.delta_sw]\nkind = "table"\nfile = "steer.csv"\ncolumn = "delta_sw"\n'
    )
    return folder / "scenario.toml"


def test_a_sweep_key_covers_every_file_its_inputs_refer_to(tmp_path):
    """An edited CSV of a table input (or any file a scenario or parameter file names) is another
    sweep: resuming would label the old batches with the new inputs."""
    from vehicle_eom.runtime.errors import ScenarioError
    from vehicle_eom.runtime.studies.sweep import Task, claim_folder, definition, make_design

    scenario = _table_scenario(tmp_path / "in")
    (tmp_path / "in" / "tyre.tir").write_text("FNOMIN = 4000\n")
    params = tmp_path / "in" / "car.toml"
    params.write_text('[parameters]\nmu = 0.9\n[meta]\ntyre_file = "tyre.tir"\n')  # a file a later field names
    design = make_design("lhs", {"mu": (0.6, 1.0)}, 4, 0)
    task = Task(str(scenario), "2", None, (str(params),), None, ("mu",), False, 0.5)
    first = definition(design, task, 2)
    assert set(first["files"]) == {"scenario.toml: steer.csv", "car.toml: tyre.tir"}
    out = tmp_path / "sweep"
    out.mkdir()
    claim_folder(out, first)
    claim_folder(out, definition(design, task, 2))  # the same files: resumed
    for edited, text in (("steer.csv", "t,delta_sw\n0,0\n1,0.05\n"), ("tyre.tir", "FNOMIN = 4500\n")):
        original = (tmp_path / "in" / edited).read_text()
        (tmp_path / "in" / edited).write_text(text)
        with pytest.raises(ScenarioError, match="differs in files"):
            claim_folder(out, definition(design, task, 2))
        (tmp_path / "in" / edited).write_text(original)
    # a built-in scenario is keyed by its file's content too, not by its name
    builtin = definition(design, Task("paper", "2", None, (), None, ("mu",), False, 0.5), 2)
    assert len(builtin["scenario"]) == 64 and builtin["scenario"] != "paper"


# --------------------------------------------------------------------------- the compile cache
def _square():
    x = ca.SX.sym("x")
    return ca.Function("f", [x], [x**2])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("VEHICLE_EOM_CACHE", str(folder))
    return folder


def _compile(name="hard_sq"):
    from vehicle_eom.runtime.integrate.compiled import compile_function

    fn, message = compile_function(_square(), name, derivatives=False)
    assert message.startswith("compiled model"), message
    assert float(fn(3.0)) == 9.0
    return fn, message


def test_the_cache_location_follows_xdg(tmp_path, monkeypatch):
    from vehicle_eom.runtime.integrate.compiled import cache_dir

    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("VEHICLE_EOM_CACHE", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert cache_dir() == tmp_path / "home" / ".cache" / "vehicle-eom"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/cache")  # ignored, as the XDG specification says
    assert cache_dir() == tmp_path / "home" / ".cache" / "vehicle-eom"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "vehicle-eom"
    monkeypatch.setenv("VEHICLE_EOM_CACHE", str(tmp_path / "mine"))
    assert cache_dir() == tmp_path / "mine"


def test_the_cache_is_private_whatever_the_umask(cache):
    old = os.umask(0o002)  # a group-writable umask, as on shared workstations
    try:
        _compile()
    finally:
        os.umask(old)
    modes = {p.suffix: stat.S_IMODE(p.stat().st_mode) for p in cache.iterdir()}
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    assert modes == {".so": 0o700, ".c": 0o600, ".sha256": 0o600}  # the library, its parts' sources, its record


def test_a_cache_others_could_change_is_refused(cache):
    """A folder or file writable by group or others, or not the user's, is never loaded from."""
    from vehicle_eom.runtime.errors import CompileCacheError

    _compile()
    os.chmod(cache, 0o770)
    with pytest.raises(CompileCacheError, match=rf"compile cache folder {cache} is writable .* chmod 700 {cache}"):
        _compile()
    os.chmod(cache, 0o700)
    (lib,) = cache.glob("*.so")
    os.chmod(lib, 0o777)
    with pytest.raises(CompileCacheError, match=rf"library {lib} is writable by group or others .*VEHICLE_EOM_CACHE"):
        _compile()
    os.chmod(lib, 0o700)
    _compile()
    if os.geteuid() != 0:
        pytest.skip("a file of another user needs root to make (os.chown); the mode checks above ran")
    os.chown(lib, 12345, -1)
    with pytest.raises(CompileCacheError, match=rf"library {lib} is owned by uid 12345, not by you"):
        _compile()
    os.chown(lib, 0, -1)
    os.chown(cache, 12345, -1)
    with pytest.raises(CompileCacheError, match=r"folder .* is owned by uid 12345"):
        _compile()


def test_cache_temporary_files_never_follow_a_planted_link(tmp_path, cache, monkeypatch):
    """A link at any name a build could use (the former .NAME.c.<pid>.tmp) does not get written through."""
    _compile()
    (lib,) = cache.glob("*.so")
    shutil.rmtree(cache)
    cache.mkdir(mode=0o700)
    victim = tmp_path / "victim.txt"
    victim.write_text("mine")
    for name in (f".{lib.stem}.c.{os.getpid()}.tmp", f".{lib.name}.{os.getpid()}.tmp",
                 f".{lib.name}.sha256.{os.getpid()}.tmp"):  # fmt: skip
        (cache / name).symlink_to(victim)
    _compile()
    assert victim.read_text() == "mine"
    assert sorted(p.name for p in cache.iterdir() if not p.is_symlink()) == sorted(
        [lib.name, lib.stem + ".fn.c", lib.name + ".sha256"]  # the source of its one part (no derivatives)
    )


@pytest.mark.parametrize("step", ["source", "compiler", "record"])
def test_a_failed_build_leaves_nothing_behind(cache, monkeypatch, step):
    """A full disk (or Ctrl-C) at any step: no temporary file left, no library, the error names the cache."""
    import errno

    from vehicle_eom.runtime.errors import CompileCacheError
    from vehicle_eom.runtime.integrate import compiled

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(cache / "x.tmp"))

    if step == "compiler":
        monkeypatch.setattr(compiled, "run_compilers", lambda commands: (_ for _ in ()).throw(KeyboardInterrupt()))
        expected = KeyboardInterrupt
    else:
        monkeypatch.setattr(compiled, "_write_new" if step == "source" else "_write_record", full)
        expected = CompileCacheError
    with pytest.raises(expected) as info:
        _compile()
    if expected is CompileCacheError:
        assert f"the compile cache {cache}" in str(info.value) and "No space left" in str(info.value)
    assert [p.name for p in cache.iterdir() if p.suffix != ".c"] == []


def test_cache_errors_name_the_cache(cache, monkeypatch):
    """A library replaced by a folder (or a record by a folder) is the cache's error, with the fix."""
    from vehicle_eom.runtime.errors import CompileCacheError, VehicleEOMError

    _compile()
    (lib,) = cache.glob("*.so")
    for path in (lib, Path(str(lib) + ".sha256")):
        saved = path.read_bytes()
        path.unlink()
        path.mkdir()
        with pytest.raises(CompileCacheError, match=rf"compile cache {cache}: the .* is a folder, not a file; remove"):
            _compile()
        path.rmdir()
        path.write_bytes(saved)
    assert issubclass(CompileCacheError, VehicleEOMError)  # the CLI prints it as one line, exit 2
    monkeypatch.setenv("VEHICLE_EOM_CACHE", str(lib))  # a file where the folder should be
    with pytest.raises(CompileCacheError, match="is not a folder"):
        _compile()


_BUILD_AND_WAIT = """
import signal, sys
import casadi as ca
from vehicle_eom.runtime.integrate import compiled

lines = ["#include <math.h>", "double big(double x) {", "  double a = x, b = 1.0, c = 2.0;"]
lines += [f"  a = a * {1 + i * 1e-7!r} + sin(b) * {i % 7 + 1}.0; b = b + cos(a) * c; c = c * 0.5 + a;"
          for i in range(1500)]  # about 15 s of gcc -O2: it would outlive the checks below
compiled._sources = lambda *args, **kwargs: [("fn", "\\n".join(lines) + "\\n  return a + b + c;\\n}\\n")]
if sys.argv[1] == "cli":
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # as the command line's main does
x = ca.SX.sym("x")
try:
    compiled.compile_function(ca.Function("f", [x], [x**2]), "sigterm_f", derivatives=False)
except KeyboardInterrupt:
    sys.exit(130)
"""


def _processes_naming(text: str) -> list[str]:
    found = []
    for entry in Path("/proc").iterdir():
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if entry.name.isdigit() and text in cmdline and "python" not in cmdline:
            found.append(cmdline)
    return found


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="lists processes through /proc (Linux)")
@pytest.mark.parametrize("handler", ["cli", "default"])
def test_sigterm_during_a_build_ends_the_compiler(cache, handler):
    """SIGTERM while gcc builds: the compiler's whole group (cc1 too) ends with vehicle-eom, and the
    build's temporary folder is removed; with SIGTERM's default action the process still dies of it."""
    env = dict(os.environ, VEHICLE_EOM_CACHE=str(cache))
    child = subprocess.Popen([sys.executable, "-c", _BUILD_AND_WAIT, handler], env=env, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 30
        while not any("cc1" in c for c in _processes_naming(str(cache))):
            assert child.poll() is None and time.monotonic() < deadline, "the compiler never started"
            time.sleep(0.02)
        child.send_signal(signal.SIGTERM)
        code = child.wait(20)
    finally:
        if child.poll() is None:
            child.kill()
    assert code == (130 if handler == "cli" else -signal.SIGTERM), child.stderr.read().decode()
    deadline = time.monotonic() + 1  # killed at once, so gone at once; a compiler left running is not
    while _processes_naming(str(cache)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _processes_naming(str(cache)) == []
    assert [p.name for p in cache.iterdir() if p.suffix != ".c"] == []


@pytest.mark.parametrize("text", ["[]", "null", '"x"', '{"variants": []}'])
def test_derive_check_names_a_manifest_that_is_not_a_model_sets(tmp_path, text, capsys):
    from vehicle_eom.runtime.app.cli import main

    (tmp_path / "manifest.json").write_text(text)
    assert main(["derive", "--check", "--out", str(tmp_path)]) == 1
    out = capsys.readouterr()
    assert "is not a model set's manifest" in out.out + out.err and "Traceback" not in out.err
