"""One formatter for KPI values of every type (`record.format_kpi`), used by the console summary
of ``vehicle-eom procedure``, report.md and the result's repr. No procedure runs here but in
the slow test at the end."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from vehicle_eom.runtime.app import cli
from vehicle_eom.runtime.procedures import record as records
from vehicle_eom.runtime.procedures.common import ProcedureResult
from vehicle_eom.runtime.procedures.record import PROCEDURES, format_kpi


@pytest.mark.parametrize(
    ("value", "unit", "shown"),
    [
        (1.23456, "m", "1.235 m"),
        (np.float64(2.5), "s", "2.5 s"),
        (3, "-", "3"),
        (np.int64(7), "rpm", "7 rpm"),
        (True, "yes/no", "yes"),
        (np.bool_(False), "yes/no", "no"),
        (None, "yes/no", "MISSING"),
        (math.nan, "km/h", "MISSING"),
        (math.inf, "m", "inf m"),
        (["fl", "rr"], "-", "FL, RR"),
        ([], "-", "none"),
        ([1.5, 2.25], "s", "1.5, 2.25 s"),
        (np.array([4500.0, 4510.0]), "rpm", "4500, 4510 rpm"),
        ("left first", "", "left first"),
    ],
)
def test_every_type_of_kpi_value_formats(value, unit, shown):
    assert format_kpi(value, unit, "MISSING") == shown


def _odd_values(keys: list[str]) -> dict:
    """A value of each awkward type in turn: a list of wheel names, an empty list, a bool, None,
    NaN, a whole number, a list of floats, a float."""
    cycle = [["fl", "rr"], [], True, None, math.nan, 3, [1.5, 2.0], 0.123456]
    return {k: cycle[i % len(cycle)] for i, k in enumerate(keys)}


@pytest.mark.parametrize("name", list(PROCEDURES))
def test_the_printed_summary_and_report_of_every_procedure_take_any_kpi_type(name, tmp_path, monkeypatch, capsys):
    rec = PROCEDURES[name]
    kpis = _odd_values(list(rec.kpis))
    fake = ProcedureResult(name, rec.standard, {"speed_kmh": 80.0, "amplitudes": ["1.5 A", "2 A"]}, kpis)
    monkeypatch.setitem(PROCEDURES, name, dataclasses.replace(rec, function=lambda **kw: fake))
    assert cli.main(["procedure", name, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    lines = {line.split()[0]: line.split(None, 1)[1] for line in out.splitlines()[1:] if line.startswith("  ")}
    report = (tmp_path / "report.md").read_text()
    rows = {r.split(" | ")[0].strip("| "): r.split(" | ")[1] for r in report.splitlines() if r.startswith("| ")}
    for k, v in kpis.items():
        unit, _, missing = rec.kpi(k)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            assert lines[k] == rows[k] == missing, k
        elif isinstance(v, bool):
            assert lines[k] == rows[k] == "yes", k
        elif v == ["fl", "rr"]:
            assert lines[k] == rows[k] == "FL, RR", k
        elif v == []:
            assert lines[k] == rows[k] == "none", k
        else:
            assert "[" not in lines[k] and "nan" not in lines[k].lower(), (k, lines[k])
    saved = json.loads((tmp_path / "kpis.json").read_text())
    assert all(saved[k] is None for k, v in kpis.items() if isinstance(v, float) and math.isnan(v))
    assert "nan" not in repr(fake).lower() and "[" not in repr(fake)


def test_a_nan_kpi_says_what_it_means():
    fish = PROCEDURES["fishhook"]
    assert fish.format("wheel_lift_speed_kmh_esc", math.nan) == "no lift at any speed"
    assert fish.format("wheel_lift_speed_kmh_esc", 64.0) == "64 km/h"
    assert PROCEDURES["split-mu-braking"].format("stopping_distance_no_abs", math.nan) == "not at rest"
    assert records.Kpi("m", "d").missing  # every KPI has a text for NaN and None


def test_kpis_that_repeat_others_are_left_out_of_summary_and_report(tmp_path, monkeypatch, capsys):
    rec = PROCEDURES["sine-with-dwell"]
    kpis = {k: 0.1 for k in rec.kpis}
    fake = ProcedureResult(rec.name, rec.standard, {}, kpis, unshown={"passed_without_esc": "ESC is off"})
    monkeypatch.setitem(PROCEDURES, rec.name, dataclasses.replace(rec, function=lambda **kw: fake))
    assert cli.main(["procedure", rec.name, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    report = (tmp_path / "report.md").read_text()
    assert "yaw_rate_ratio_1s_without_esc" in out and "passed_without_esc" not in out
    assert "| passed_without_esc |" not in report and "passed_without_esc: in kpis.json, left out" in report
    assert "passed_without_esc" in json.loads((tmp_path / "kpis.json").read_text())


@pytest.mark.slow
def test_braking_with_a_locked_wheel_prints_its_summary(tmp_path, capsys):
    """The README's "braking at mu g, no ABS" row: a wheel locks and the summary names it."""
    assert cli.main(["procedure", "braking", "--deceleration", "9", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.strip().startswith("locked_wheels"))
    assert line.split(None, 1)[1] in ("FL", "FR", "RL", "RR", "RL, RR", "FL, FR, RL, RR", "FL, RL", "FR, RR")
    report = (tmp_path / "report.md").read_text()
    assert "['" not in report and "| locked_wheels | " in report
