"""The synthetic measurement shipped for trying `fit` (runtime/inputs/measurements/): it ships
with the package, parses by its name, is what its generator makes, and the README's fit
examples (command and Python) recover its true values within their 95 % intervals."""

from __future__ import annotations

import re
import shlex
import tomllib
from pathlib import Path

import numpy as np
import pytest

from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.inputs.data import MEASUREMENTS_DIR, measurement_names, read_measurement
from vehicle_eom.runtime.studies import synthetic_data

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
NAME = synthetic_data.NAME


def test_the_measurement_ships_labelled_and_parses_by_name():
    assert "synthetic" in NAME and NAME in measurement_names()
    globs = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert {"measurements/*.csv", "measurements/*.md"} <= set(globs["vehicle_eom.runtime.inputs"])
    m = read_measurement(NAME, ["t", "v", "n_d"], duration=10.0)  # by its name, as `--data` and `ve.fit` take it
    assert list(m.signals) == ["v", "n_d"] and len(m.t) == 100 and m.t[0] == pytest.approx(0.1)
    note = (MEASUREMENTS_DIR / "README.md").read_text()
    for fact in (NAME, "synthetic", f"default_rng({synthetic_data.SEED})", "alpha` = 0.8", "q1` = 7.0e-6",
                 "0.05 m/s", "10 rpm", "python -m vehicle_eom.runtime.studies.synthetic_data"):  # fmt: skip
        assert fact in note, fact
    assert synthetic_data.TRUE == {"alpha": 0.8, "q1": 7.0e-6} and synthetic_data.NOISE == {"v": 0.05, "n_d": 10.0}


def test_the_generator_makes_the_shipped_file(tmp_path):
    made = synthetic_data.write(tmp_path / "again.csv")
    shipped = np.loadtxt(MEASUREMENTS_DIR / f"{NAME}.csv", delimiter=",", skiprows=1)
    again = np.loadtxt(made, delimiter=",", skiprows=1)
    assert shipped.shape == again.shape == (100, 3)
    # the same seed and model: the same samples (up to the integrator's last digits across machines)
    assert np.allclose(again, shipped, rtol=1e-7, atol=1e-6)


def _readme_fit_block() -> str:
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    return next(b for b in blocks if NAME in b and "ve.fit(" in b)


def _readme_fit_command() -> list[str]:
    line = next(x for x in README.splitlines() if x.startswith(f"$ vehicle-eom fit --data {NAME}"))
    return shlex.split(line.removeprefix("$ vehicle-eom "))


def test_the_readme_fit_examples_use_the_shipped_data_on_a_variant_that_has_its_parameters():
    argv = _readme_fit_command()
    assert argv[argv.index("--approach") + 1] == "2" and argv[argv.index("--free") + 1] == "alpha,q1"
    assert 'approach="2"' in _readme_fit_block()


@pytest.mark.slow
def test_the_readme_fit_command_recovers_the_true_values(tmp_path, capsys):
    argv = _readme_fit_command()
    argv[argv.index("--out") + 1] = str(tmp_path / "fit")
    assert main(argv) == 0
    out = capsys.readouterr().out
    for name, true in synthetic_data.TRUE.items():
        row = next(x for x in out.splitlines() if x.startswith(f"{name} "))
        low, high = (float(v) for v in re.search(r"\[(\S+), (\S+)\]", row).groups())
        assert low <= true <= high, row
    shown = README.split(f"$ vehicle-eom fit --data {NAME}", 1)[1].split("```", 1)[0]
    for line in shown.splitlines()[2:]:  # the README's rows are the command's
        if line.strip():
            assert line in out.splitlines(), line


@pytest.mark.slow
def test_the_readme_fit_python_block_runs_as_copied(capsys):
    exec(compile(_readme_fit_block(), "README.md", "exec"), {})  # noqa: S102 - the README's own code; it asserts
    assert "alpha: 0.82" in capsys.readouterr().out
