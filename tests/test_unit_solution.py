"""Unit tests of runtime/solution.py: a Solution built by hand, its lookup, conversions, files and summary."""

from __future__ import annotations

import json
import os

import matplotlib
import numpy as np
import pytest

from vehicle_eom.runtime import files
from vehicle_eom.runtime.solution import Solution, plausibility_warnings, summary_columns

matplotlib.use("Agg")


def _solution(n: int = 11, **meta) -> Solution:
    t = np.linspace(0.0, 1.0, n)
    columns = {
        "t": t,
        "v": 5.0 + 2.0 * t,
        "x_c": 5.0 * t + t**2,
        "y_c": 0.5 * t**2,
        "yaw_rate": 0.1 * np.sin(3 * t),
        "beta": -0.02 * t,
    }
    units = {"t": "s", "v": "m/s", "x_c": "m", "y_c": "m", "yaw_rate": "rad/s", "beta": "rad"}
    descriptions = {"v": "speed of the centre of mass", "yaw_rate": "yaw rate"}
    x = np.vstack([columns["x_c"], columns["y_c"]])
    return Solution(t, columns, x, ["x_c", "y_c"], units, meta=dict(meta), descriptions=descriptions)


def test_columns_by_name_and_states_by_name():
    sol = _solution()
    assert sol["t"] is sol.t
    assert np.array_equal(sol["v"], 5.0 + 2.0 * sol.t)
    assert np.array_equal(sol.state("y_c"), 0.5 * sol.t**2)
    assert sol.final()["v"] == pytest.approx(7.0)


def test_an_unknown_column_suggests_the_closest_name():
    with pytest.raises(KeyError, match=r"no column 'yawrate'; did you mean 'yaw_rate'\?"):
        _solution()["yawrate"]
    with pytest.raises(KeyError) as err:
        _solution()["zzzz"]
    assert "did you mean" not in str(err.value) and "columns: t, v" in str(err.value)


def test_repr_is_a_short_summary():
    text = repr(_solution(variant="a1-mf", scenario="paper"))
    lines = text.splitlines()
    assert len(lines) == 4
    assert lines[0] == "Solution of a1-mf, scenario 'paper'"
    assert "t = 0 .. 1 s, 11 times; completed" in lines[1]
    assert lines[3] == "  speed 5 -> 7 m/s"
    failed = _solution()
    failed.status, failed.message = -1, "IDA_CONV_FAIL " + "x" * 500
    assert "failed: IDA_CONV_FAIL" in repr(failed) and len(repr(failed)) < 400
    many = _solution()
    many.columns |= {f"c{k}": many.t for k in range(20)}
    assert f"... ({len(many.columns)} columns)" in repr(many)


def test_to_dataframe_carries_units_and_descriptions():
    df = _solution().to_dataframe()
    assert list(df.columns) == ["t", "v", "x_c", "y_c", "yaw_rate", "beta"]
    assert df.attrs["units"]["v"] == "m/s" and df.attrs["units"]["beta"] == "rad"
    assert df.attrs["descriptions"]["v"] == "speed of the centre of mass"
    assert df.attrs["descriptions"]["x_c"] == "x_c"  # no description: the name
    assert np.array_equal(df["v"].to_numpy(), 5.0 + 2.0 * np.linspace(0, 1, 11))


def test_to_xarray_has_cf_units_over_time():
    sol = _solution(variant="a2-mf")
    ds = sol.to_xarray()
    assert "t" not in ds.data_vars and set(ds.data_vars) == {"v", "x_c", "y_c", "yaw_rate", "beta"}
    assert ds["v"].attrs == {"units": "m/s", "long_name": "speed of the centre of mass"}
    assert ds["time"].attrs["units"] == "s"
    assert np.array_equal(ds["time"].values, sol.t)
    assert ds.attrs["variant"] == "a2-mf" and ds.attrs["status"] == 0


def test_csv_round_trip(tmp_path):
    sol = _solution()
    path = sol.to_csv(tmp_path / "run.csv")
    header = path.read_text().splitlines()[0]
    assert header == "t,v,x_c,y_c,yaw_rate,beta"
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    for k, name in enumerate(header.split(",")):
        assert np.allclose(data[:, k], sol[name], rtol=1e-9, atol=1e-12)


def test_save_writes_atomically_and_leaves_no_temporary_file(tmp_path, monkeypatch):
    sol = _solution(variant="a1-mf")
    written = sol.save(tmp_path / "out", plots=False)
    assert [p.name for p in written] == ["timeseries.csv", "columns.json", "summary.json"]
    info = json.loads((tmp_path / "out" / "columns.json").read_text())
    assert info["v"] == {"unit": "m/s", "description": "speed of the centre of mass"}
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["v_final"] == pytest.approx(7.0) and summary["variant"] == "a1-mf"
    assert sorted(os.listdir(tmp_path / "out")) == ["columns.json", "summary.json", "timeseries.csv"]

    # a write whose rename fails leaves the file that was there whole, and no temporary beside it
    before = (tmp_path / "out" / "summary.json").read_text()
    sol.columns["v"] = sol.columns["v"] + 1.0

    def no_rename(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(files.os, "replace", no_rename)
    with pytest.raises(OSError, match="disk full"):
        sol.write_summary(tmp_path / "out" / "summary.json")
    assert (tmp_path / "out" / "summary.json").read_text() == before
    assert sorted(os.listdir(tmp_path / "out")) == ["columns.json", "summary.json", "timeseries.csv"]


def test_summary_against_the_columns():
    sol = _solution()
    s = sol.summary()
    t = sol.t
    assert s["v_initial"] == 5.0 and s["v_final"] == pytest.approx(7.0)
    assert s["lateral_displacement"] == pytest.approx(0.5)
    assert s["peak_abs_yaw_rate"] == pytest.approx(np.max(np.abs(0.1 * np.sin(3 * t))))
    assert s["peak_abs_sideslip"] == pytest.approx(0.02)
    assert "min_normal_load" not in s  # no N1..N4 columns
    assert summary_columns(["v_final", "peak_abs_sideslip"]) == ["beta", "v"]


def test_plausibility_warnings_start_where_the_condition_starts():
    t = np.linspace(0.0, 2.0, 21)
    c = {
        "n_d": np.where(t < 1.0, 900.0, 300.0),
        "vx_b": np.where(t < 1.5, 3.0, -0.5),  # back by REVERSE_DISTANCE (0.1 m) at 1.8 s
        "kappa1": np.where(t >= 0.5, -0.8, 0.0),
        "N3": np.where(t >= 0.3, 5.0, 3000.0),
        "v": np.where(t < 1.8, 3.0, 0.2),
        "beta": np.zeros_like(t),
    }
    w = plausibility_warnings(t, c)
    starts = {x["kind"]: x["t"] for x in w}
    assert starts == pytest.approx(
        {"crank below idle": 1.0, "vehicle reversing": 1.8, "wheel 1 locked": 0.5, "wheel 3 lifted": 0.3,
         "sideslip at low speed": 1.8}
    )  # fmt: skip
    assert [x["t"] for x in w] == sorted(x["t"] for x in w)
    assert plausibility_warnings(t, {"n_d": np.full_like(t, 2000.0)}) == []


def _stop(t, vx_back, wheel_back_speed):
    """A car braked from 10 m/s to rest at t = 1 s that then moves back at vx_back (body) with its
    wheels turning back at wheel_back_speed (rad/s)."""
    moving = t < 1.0
    return {"vx_b": np.where(moving, 10.0 * (1 - t), vx_back),
            **{f"omega_w{i}": np.where(moving, 33.0 * (1 - t), wheel_back_speed) for i in (1, 2, 3, 4)}}  # fmt: skip


def test_a_body_pitching_back_at_a_stop_is_not_reversing():
    t = np.linspace(0.0, 3.0, 151)
    # the measured pitch-back of a braking stop: the centre of mass at -0.03 m/s, the wheels creeping
    # back 1.6 mm at a 0.3 m tread over 0.3 s
    pitch = _stop(t, np.where(t < 1.3, -0.03, 0.0), np.where(t < 1.3, -0.0016 / 0.3 / 0.3, 0.0))
    assert [w["kind"] for w in plausibility_warnings(t, pitch)] == []
    # a car that rolls back at 0.5 m/s on its wheels (1.67 rad/s at 0.3 m) is flagged once its wheels
    # have turned back by REVERSE_TURN (0.2 rad: 0.12 s)
    back = plausibility_warnings(t, _stop(t, -0.5, -0.5 / 0.3))
    assert [w["kind"] for w in back] == ["vehicle reversing"]
    assert back[0]["t"] == pytest.approx(1.0 + 0.2 / (0.5 / 0.3), abs=0.03)
    # the body sliding back on locked wheels is flagged once it has gone back REVERSE_DISTANCE (0.1 m)
    slide = plausibility_warnings(t, _stop(t, -0.5, 0.0))
    assert [w["kind"] for w in slide] == ["vehicle reversing"] and slide[0]["t"] == pytest.approx(1.2, abs=0.03)
