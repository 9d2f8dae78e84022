"""Files on disk: nothing of the user's lost, and a compile cache that is private and verified.

One test per class of failure (issue 23, "Data loss" and "The compile cache"). Compile tests
use a cache in a tmp folder (``VEHICLE_EOM_CACHE``) and tiny CasADi functions.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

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
