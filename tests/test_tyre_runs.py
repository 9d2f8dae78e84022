"""Runs on tyre files: a --tir run is the default mf61 run exactly where the file's coefficients differ.

The mf61 variants' defaults are the ExternData sample (derive/tyre_parameters.py), so a run on
that file is the default run bit for bit, and a run on the PAC2002 file with every coefficient
where the files differ named back at its default is too; the PAC2002 run itself differs. The
scenario's [tyres] table, ``--tir`` on the command line and ``tir=`` in Python are one
path: the same run. A file's side acts exactly through the tyre's asymmetric terms. Short runs
of the compiled a1-mf61 variant.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.choice import ModelChoice
from vehicle_eom.runtime.inputs.scenario import load_scenario
from vehicle_eom.runtime.inputs.tyre_params import DEFAULT_FILE

TYRES = Path(__file__).resolve().parents[1] / "runtime" / "inputs" / "tyres"
PAC_FILE = TYRES / "chrono_pac2002_185_80R14.tir"
COLUMNS = ("v", "y_c", "yaw_rate", "Fy1", "Fy3", "N1", "kappa3")


@pytest.fixture(scope="module")
def short():
    """The paper scenario's first 1.5 s on the mf61 tyre: the steer ramp and the first pedal steps."""
    return dataclasses.replace(load_scenario("paper"), duration=1.5, tyre="mf61")


def _same(a, b) -> bool:
    return all(np.array_equal(a[c], b[c]) for c in COLUMNS)


def test_a_tir_run_differs_from_the_default_run_exactly_where_the_files_coefficients_do(short):
    default = ModelChoice(tyre="mf61").resolve(short)
    pac = ModelChoice(tir=PAC_FILE).resolve(short)
    names = default.model.parameter_names
    changed = {names[k] for k in np.flatnonzero(default.parameters != pac.parameters)}
    mapped = ve.tyre_parameters(PAC_FILE)
    assert changed == {n for n, v in mapped.items() if default.values[n] != v}
    assert {n.split(".", 1)[1] for n in changed} >= {"PKY1", "FNOMIN", "pac2002", "PPX1"}
    base = ve.simulate(short)
    assert _same(ve.simulate(short, tir=DEFAULT_FILE), base)  # the defaults are this file's
    on_pac = ve.simulate(short, tir=PAC_FILE)
    assert not np.allclose(on_pac["Fy1"], base["Fy1"], rtol=1e-3)
    back = ve.simulate(short, tir=PAC_FILE, params={n: default.values[n] for n in changed})
    assert _same(back, base)  # named values over the file, and nothing else of the file acts


def test_tyres_table_tir_option_and_tir_keyword_are_the_same_run(short, tmp_path, capsys):
    text = (Path(load_scenario("paper").source).read_text().replace("duration = 10.0", "duration = 1.5")
            .replace('tyre = "mf"\n', ""))  # fmt: skip
    (tmp_path / "plain.toml").write_text(text)
    (tmp_path / "tyres.toml").write_text(text + f'\n[tyres]\nfront = "{PAC_FILE}"\n')  # rear defaults to front
    assert main(["simulate", "--scenario", str(tmp_path / "tyres.toml"), "--out", str(tmp_path / "a"),
                 "--no-plots"]) == 0  # fmt: skip
    assert main(["simulate", "--scenario", str(tmp_path / "plain.toml"), "--tir", str(PAC_FILE), "--out",
                 str(tmp_path / "b"), "--no-plots"]) == 0  # fmt: skip
    capsys.readouterr()
    a = np.genfromtxt(tmp_path / "a" / "timeseries.csv", delimiter=",", names=True)
    b = np.genfromtxt(tmp_path / "b" / "timeseries.csv", delimiter=",", names=True)
    ours = ve.simulate(short, tir=PAC_FILE)
    for c in COLUMNS:
        np.testing.assert_array_equal(a[c], b[c])
        np.testing.assert_allclose(a[c], ours[c], rtol=1e-9, atol=1e-9)  # the CSV's digits
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["variant"] == "a1-mf61" and summary["tyres"]["rear"]["file"] == str(PAC_FILE)
    assert summary["tyres"]["front"]["ranges"]["load"] == [190.0, 8550.0]  # FZMIN, FZMAX of the file


#: the terms of MF 6.1 that are not odd in (alpha, gamma) for Fy, Mz, Mx (or even for Fx): conicity and
#: ply-steer shifts, the residual torque's offset, Fx's moment arm at zero Fy, camber-odd trail terms, ...
ODD_BREAKING = ("PHY1", "PHY2", "PVY1", "PVY2", "PEY3", "QHZ1", "QHZ2", "QDZ3", "QBZ4", "QEZ4", "QDZ6", "QDZ7",
                "SSZ1", "RBY3", "RVY1", "RVY2", "RHX1", "QSX1")  # fmt: skip


def test_the_side_a_file_names_matters_exactly_through_the_tyres_asymmetric_terms(short, tmp_path):
    """A right-side file of the same numbers puts every wheel's mirror image on the car. A tyre
    without the terms that break its mirror symmetry is its own mirror image: then the side
    changes no run at all; with any one of them it does (here the conicity shift PHY1)."""
    text = DEFAULT_FILE.read_text(encoding="latin-1")
    right = tmp_path / "right.tir"
    right.write_text(text.replace("TYRESIDE                 = 'Left'", "TYRESIDE = 'Right'"), encoding="latin-1")
    assert ve.tyre_parameters(right)["front.side"] == -1.0
    symmetric = {f"{axle}.{n}": 0.0 for axle in ("front", "rear") for n in ODD_BREAKING}
    a, b = (ve.simulate(short, tir=f, params=symmetric) for f in (DEFAULT_FILE, right))
    assert np.max(np.abs(a["Fy1"])) > 200 and _same(a, b)  # a turning run, the same to the last bit
    conicity = {**symmetric, "front.PHY1": -0.0018, "rear.PHY1": -0.0018}
    a, b = (ve.simulate(short, tir=f, params=conicity) for f in (DEFAULT_FILE, right))
    assert np.max(np.abs(a["Fy3"] - b["Fy3"])) > 0.05 * np.max(np.abs(a["Fy3"]))
