"""A model of one's own from a file outside the package: loading it, deriving it, per-source staleness."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from vehicle_eom.derive.errors import DerivationError
from vehicle_eom.derive.user import load_model_file, model_file_problems, model_sources

ROOT = Path(__file__).resolve().parent.parent
AERO = ROOT / "notebooks" / "aero_lift.py"


def test_the_example_defines_one_model_on_the_package_elements():
    (model,) = load_model_file(AERO)
    assert model.name == "a1-mf-lift" and model.spec.name == "a1-mf"
    assert [e.name for e in model.elements][-1] == "aero_lift"


@pytest.mark.parametrize(
    "text, pattern",
    [
        ("x = 1\n", "defines no model; end it with MODEL = Model"),
        ("MODELS = [1]\n", "MODELS must be a non-empty list"),
        ("import sympy\n\n\nraise ValueError('bad lift')\n", r"model\.py:4: ValueError: bad lift"),
        ("from vehicle_eom.derive.model import Model\nMODEL = Model('a b', [])\n", "not a variant name"),
    ],
)
def test_a_bad_model_file_is_a_one_line_error_naming_it(tmp_path, text, pattern):
    path = tmp_path / "model.py"
    path.write_text(text)
    with pytest.raises(DerivationError, match=pattern) as err:
        load_model_file(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_missing_or_non_python_file_is_named(tmp_path):
    with pytest.raises(DerivationError, match="no such file"):
        load_model_file(tmp_path / "nope.py")
    (tmp_path / "m.txt").write_text("")
    with pytest.raises(DerivationError, match=r"Python file \(\.py\)"):
        load_model_file(tmp_path / "m.txt")


def test_a_set_from_a_file_is_stale_only_when_the_file_changes(tmp_path):
    path = tmp_path / "mine.py"
    shutil.copy(AERO, path)
    manifest = {"model_file": model_sources(path)}
    assert model_file_problems(manifest) == []
    path.write_text(path.read_text() + "\n# a change\n")
    assert model_file_problems(manifest) == [f"its model file {path.resolve()} changed since it was written"]
    path.unlink()
    assert "is missing" in model_file_problems(manifest)[0]
    assert model_file_problems({}) == []  # the package's set: derive/ alone


def test_derive_model_needs_out_and_no_variant(capsys):
    from vehicle_eom.runtime.app.cli import main

    assert main(["derive", "--model", str(AERO)]) == 2
    assert "--model FILE needs --out DIR" in capsys.readouterr().err


def test_a_procedure_names_the_input_its_model_lacks():
    from vehicle_eom.runtime.errors import ParameterError
    from vehicle_eom.runtime.model import load_model
    from vehicle_eom.runtime.procedures.common import require

    model = load_model("a1-mf")
    require(model)
    with pytest.raises(ParameterError, match="need the output 'L_r', which the variant a1-mf"):
        require(model, outputs=("v", "L_r"), what="the lift study")


@pytest.fixture(scope="module")
def lift_set(tmp_path_factory):
    """The example derived from a copy of it in a temporary folder, through the command line."""
    folder = tmp_path_factory.mktemp("mine")
    src = folder / "aero_lift.py"
    shutil.copy(AERO, src)
    out = folder / "lift"
    cmd = [sys.executable, "-m", "vehicle_eom.runtime.app.cli", "derive", "--model", str(src), "--out", str(out),
           "--no-progress"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
    return src, out


@pytest.mark.slow
def test_the_users_set_runs_and_is_checked_against_its_own_sources(lift_set, tmp_path, capsys):
    import vehicle_eom as ve
    from vehicle_eom.runtime.app.cli import main
    from vehicle_eom.runtime.errors import ModelFileError
    from vehicle_eom.runtime.model import load_model

    src, out = lift_set
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["model_file"]["path"] == str(src.resolve())
    assert list(manifest["variants"]) == ["a1-mf-lift"]
    names = {p["name"] for p in manifest["parameters"]}
    assert {"C_L_f", "C_L_r", "m", "q0"} <= names  # the package's table and the element's own
    assert main(["derive", "--model", str(src), "--out", str(out), "--check"]) == 0
    assert main(["derive", "--out", str(out), "--check"]) == 0  # the set knows its model file
    sol = ve.simulate("paper", generated=out, variant="a1-mf-lift", compiled=False)
    base = ve.simulate("paper", compiled=False)
    assert sol["L_r"][-1] > 0 and "L_r" not in base.columns
    # lift unloads the wheels: less normal load at the end of the run, at 13 m/s
    assert sum(sol[f"N{i}"][-1] for i in (1, 2, 3, 4)) < sum(base[f"N{i}"][-1] for i in (1, 2, 3, 4))
    # an edit of the user's file makes the user's set stale, and the package's set stays current
    text = src.read_text()
    src.write_text(text.replace("0.10, SOURCE", "0.20, SOURCE"))
    try:
        with pytest.raises(ModelFileError, match=f"its model file {src.resolve()} changed.*--model {src.resolve()}"):
            load_model("a1-mf-lift", out)
        assert main(["derive", "--model", str(src), "--out", str(out), "--check"]) == 1
        capsys.readouterr()
        assert main(["derive", "--out", str(out), "--check"]) == 1
        assert f"run `vehicle-eom derive --model {src.resolve()} --out {out}`" in capsys.readouterr().err
        load_model("a1-mf")  # generated/ is checked against derive/ alone
    finally:
        src.write_text(text)
    load_model("a1-mf-lift", out)  # the same file again: current


#: ISO 4138 on a 600 m circle: its linear range, a_y 0.5..2 m/s^2, is driven at 63..125 km/h
RADIUS = 600.0


@pytest.mark.slow
def test_the_understeer_gradient_moves_with_the_lift_and_its_adjoint_gradient_equals_central_differences(lift_set):
    import vehicle_eom as ve
    from vehicle_eom.runtime.procedures import steady_state_circular_gradient

    _, out = lift_set
    ssc = ve.procedures.steady_state_circular
    mine = dict(generated=out, variant="a1-mf-lift")
    res = ssc(radius=RADIUS, **mine)
    K = res.kpis["understeer_gradient_deg_per_g"]
    K_none = ssc(radius=RADIUS, params={"C_L_f": 0.0, "C_L_r": 0.0}, **mine).kpis["understeer_gradient_deg_per_g"]
    K_base = ssc(radius=RADIUS).kpis["understeer_gradient_deg_per_g"]
    assert K_none == pytest.approx(K_base, rel=1e-6)  # no lift: the package's car
    assert K < K_base - 0.02  # rear lift unloads the rear tyres: less understeer
    g = steady_state_circular_gradient(res, free=["C_L_r"])
    assert g["value"] == pytest.approx(K, rel=2e-3)
    C, h = res.data["car"].values["C_L_r"], 0.01
    k = [ssc(radius=RADIUS, params={"C_L_r": C + s * h}, **mine).kpis["understeer_gradient_deg_per_g"] for s in (1, -1)]
    assert g["gradient"]["C_L_r"] < 0
    assert g["gradient"]["C_L_r"] == pytest.approx((k[0] - k[1]) / (2 * h), rel=2e-2)


@pytest.mark.slow
def test_the_example_derives_from_a_temporary_folder_with_the_package_installed_non_editable(tmp_path):
    """pip install (no dependencies) of a copy of the tree into a folder of its own, a regular install,
    then ``derive --model`` and a run from another folder with that copy first on the path."""
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, check=True, capture_output=True, text=True).stdout.split()
    tree = tmp_path / "tree"
    for name in files:
        if (ROOT / name).is_file():
            (tree / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, tree / name)
    site = tmp_path / "site"
    pip = [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(tree)]
    subprocess.run(pip, check=True, capture_output=True, text=True, timeout=600)
    work = tmp_path / "work"
    work.mkdir()
    shutil.copy(AERO, work / "aero_lift.py")
    env = {**__import__("os").environ, "PYTHONPATH": str(site)}
    where = subprocess.run([sys.executable, "-c", "import vehicle_eom.derive as d; print(d.__file__)"], cwd=work,
                           env=env, check=True, capture_output=True, text=True).stdout  # fmt: skip
    assert where.startswith(str(site)), where
    cli = [sys.executable, "-m", "vehicle_eom.runtime.app.cli"]
    run = subprocess.run([*cli, "derive", "--model", "aero_lift.py", "--out", "lift", "--no-progress"], cwd=work,
                         env=env, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert run.returncode == 0, run.stderr
    run = subprocess.run([*cli, "simulate", "--scenario", "paper", "--generated", "lift", "--variant", "a1-mf-lift",
                          "--out", "run", "--no-plots", "--interpreted"], cwd=work, env=env, capture_output=True,
                         text=True, timeout=600)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "L_r" in (work / "run" / "timeseries.csv").read_text().splitlines()[0].split(",")
