"""generated/: staleness check, determinism across processes, atomic regeneration."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from vehicle_eom.derive.check import check_model_set
from vehicle_eom.derive.errors import DerivationError
from vehicle_eom.derive.export import write_model_set
from vehicle_eom.derive.model import ModelSpec
from vehicle_eom.runtime.errors import ModelFileError
from vehicle_eom.runtime.model import default_model_dir, load_model

ONE = [ModelSpec(approach="1", tyre="tanh")]


def test_shipped_set_is_current():
    assert check_model_set(default_model_dir()) == []


@pytest.fixture(scope="module")
def small_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("sets") / "one"
    write_model_set(out, ONE, show_progress=False)
    return out


def _derive(out, seed):
    env = dict(os.environ, PYTHONHASHSEED=str(seed))
    cmd = [
        sys.executable,
        "-m",
        "vehicle_eom.runtime.app.cli",
        "derive",
        "--out",
        str(out),
        "--variant",
        "a1-tanh",
        "--no-progress",
    ]
    subprocess.run(cmd, check=True, env=env, capture_output=True)


@pytest.mark.slow
def test_deriving_is_deterministic_across_hash_seeds(tmp_path):
    _derive(tmp_path / "a", 1)
    _derive(tmp_path / "b", 4242)
    files_a = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*") if p.is_file())
    assert files_a == files_b and len(files_a) > 5
    for rel in files_a:
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes(), rel


@pytest.mark.slow
@pytest.mark.xdist_group("small_set")  # one worker derives the module's model set
def test_failed_derive_leaves_previous_set_intact(small_set):
    before = {p.name: p.read_bytes() for p in small_set.rglob("*") if p.is_file()}
    with pytest.raises(DerivationError, match="forced failure"):
        write_model_set(small_set, [*ONE, ModelSpec()], show_progress=False, _fail_after=1)
    after = {p.name: p.read_bytes() for p in small_set.rglob("*") if p.is_file()}
    assert after == before
    leftovers = [p.name for p in small_set.parent.iterdir() if p.name.startswith(".")]
    assert leftovers == []


@pytest.mark.xdist_group("small_set")  # one worker derives the module's model set
def test_check_names_hand_edited_file(small_set, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(small_set, copy)
    (copy / "a1-tanh" / "equations.md").write_text("edited by hand\n")
    problems = check_model_set(copy, ONE)
    assert any("equations.md was changed" in p for p in problems)
    with pytest.raises(ModelFileError, match="vehicle-eom derive"):
        load_model("a1-tanh", copy)


@pytest.mark.xdist_group("small_set")  # one worker derives the module's model set
def test_check_names_stale_sources_and_missing_variant(small_set, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(small_set, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["source_hash"] = "0" * 64
    (copy / "manifest.json").write_text(json.dumps(manifest))
    problems = check_model_set(copy, ONE + [ModelSpec(approach="2")])
    assert any("source hash" in p for p in problems)
    assert any("a2-mf" in p for p in problems)
    with pytest.raises(ModelFileError, match="derive/ changed"):
        load_model("a1-tanh", copy)


@pytest.mark.slow
@pytest.mark.xdist_group("small_set")  # one worker derives the module's model set
def test_cli_check_exit_codes(small_set, tmp_path):
    from vehicle_eom.runtime.app.cli import main

    assert main(["derive", "--check", "--out", str(small_set), "--variant", "a1-tanh"]) == 0
    assert main(["derive", "--check", "--out", str(tmp_path / "nothing")]) == 1


@pytest.mark.xdist_group("small_set")  # one worker derives the module's model set
def test_missing_set_and_variant_errors(tmp_path, small_set):
    with pytest.raises(ModelFileError, match="manifest.json is missing"):
        load_model("a1-mf", tmp_path)
    with pytest.raises(ModelFileError, match="not in"):
        load_model("a2-mf", small_set)


@pytest.mark.xdist_group("small_set")  # one worker derives the module's model set
def test_commands_run_a_variant_from_another_model_set(small_set, tmp_path):
    from vehicle_eom.runtime.app.cli import main

    out = tmp_path / "run"
    args = ["simulate", "--scenario", "paper", "--generated", str(small_set), "--out", str(out), "--no-plots",
            "--interpreted"]  # fmt: skip
    assert main([*args, "--variant", "a1-tanh"]) == 0
    assert (out / "timeseries.csv").exists()
    assert main(args) == 2  # the scenario's own variant (a1-mf) is not in that set: a clear error
