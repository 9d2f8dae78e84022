"""The gates path (runtime/driver/gates.py) against the ISO 3888 cone layouts written out here,
and the ISO 3888-2 procedure that drives it."""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import linprog

import vehicle_eom as ve
from vehicle_eom.runtime.driver.gates import gate_path
from vehicle_eom.runtime.driver.paths import LaneChange, ObstacleAvoidance
from vehicle_eom.runtime.errors import ParameterError


def _lanes_3888_2(w: float, lead: float) -> list[tuple[float, float, float, float]]:
    """(x start, x end, right cone line, left cone line) of ISO 3888-2's lanes 1, 3 and 5, from
    the standard: widths 1.1 w + 0.25, w + 1, 1.3 w + 0.25 (at least 3 m); lane 3's right line
    1 m left of lane 1's left line; lane 5's right line in line with lane 1's."""
    w1, w3, w5 = 1.1 * w + 0.25, w + 1.0, max(1.3 * w + 0.25, 3.0)
    return [(lead, lead + 12.0, -w1 / 2, w1 / 2),
            (lead + 25.5, lead + 36.5, w1 / 2 + 1.0, w1 / 2 + 1.0 + w3),
            (lead + 49.0, lead + 61.0, -w1 / 2, -w1 / 2 + w5)]  # fmt: skip


def _lanes_3888_1(w: float, lead: float) -> list[tuple[float, float, float, float]]:
    """The same for ISO 3888-1: 1.1 w + 0.25, w + 1, 1.3 w + 0.25 (at least 3 m); lanes 1 and 5 on y = 0."""
    w1, w3, w5 = 1.1 * w + 0.25, w + 1.0, max(1.3 * w + 0.25, 3.0)
    return [(lead, lead + 15.0, -w1 / 2, w1 / 2),
            (lead + 45.0, lead + 70.0, w1 / 2 + 1.0, w1 / 2 + 1.0 + w3),
            (lead + 95.0, lead + 110.0, -w5 / 2, w5 / 2)]  # fmt: skip


def _least_curvature(w: float, lead: float, step: float = 0.25) -> float:
    """The least peak |y''| (1/m) of any centre-of-mass path y(x) through ISO 3888-2's cones for a
    body of width ``w``, by a linear programme on a grid (independent of gates.py and of IPOPT).

    Necessary for a body that touches no cone: where the centre of mass passes a cone pair's x,
    the body's section there (at least ``w`` wide, centred on the centre of mass) lies between
    the cones. The car starts at x = 0, y = 0, heading +x. On the grid, |y''| <= k gives
    |y[i-1] - 2 y[i] + y[i+1]| <= k h^2 and |y[1] - y[0]| <= k h^2 / 2, so the programme's k is
    a lower bound of the continuous path's peak curvature (to the slope's factor (1 + y'^2)^1.5).
    """
    lanes = _lanes_3888_2(w, lead)
    n = int(round(lanes[-1][1] / step)) + 1
    rows = []
    for i in range(1, n - 1):
        row = np.zeros(n + 1)
        row[i - 1 : i + 2], row[-1] = (1.0, -2.0, 1.0), -step**2
        rows += [row, np.r_[-row[:-1], row[-1]]]
    for sign in (1.0, -1.0):
        row = np.zeros(n + 1)
        row[1], row[-1] = sign, -(step**2) / 2
        rows.append(row)
    bounds = [(None, None)] * n + [(0.0, None)]
    bounds[0] = (0.0, 0.0)
    for x0, x1, right, left in lanes:
        for x in (x0, x1):
            bounds[int(round(x / step))] = (right + w / 2, left - w / 2)
    res = linprog(np.r_[np.zeros(n), 1.0], A_ub=np.array(rows), b_ub=np.zeros(len(rows)), bounds=bounds,
                  method="highs")  # fmt: skip
    assert res.status == 0, res.message
    return float(res.x[-1])


def _peak_curvature(course, path) -> float:
    """The largest |curvature| (1/m) of ``path`` from x = 0 to the end of ``course``'s last lane, on 1200 points."""
    x = ca.SX.sym("x")
    curvature = ca.Function("kappa", [x], [path.offset_curvature(x, 0.0)[1]]).map(1200)
    return float(np.max(np.abs(curvature(np.linspace(0.0, course.sections["lane5"][1], 1200)).full())))


def test_no_path_through_the_iso_3888_2_cones_is_less_curved_than_the_programme_allows(path_1_75):
    """The gates path is one path through the cones: its peak curvature is at least the least one
    (`_least_curvature`), and within 1.5 times it (the lanes' clearance and the body's length cost)."""
    c, path = path_1_75
    w = c.width
    kappa = _peak_curvature(c, path)
    least = _least_curvature(w, c.lead)
    # a circle's worth of check: an S of two arcs over section 2 alone (straight at lane 1's end
    # and lane 3's start, offset 1 m + w) needs 4 (1 + w) / 13.5^2, far more: the path turns inside the lanes
    assert least < kappa < 1.5 * least, (least, kappa)
    assert least < 0.5 * 4 * (1 + w) / 13.5**2


@pytest.mark.parametrize(("course", "lanes", "width"), [
    (ObstacleAvoidance, _lanes_3888_2, 1.75),
    pytest.param(ObstacleAvoidance, _lanes_3888_2, 2.2, marks=pytest.mark.slow),
    pytest.param(LaneChange, _lanes_3888_1, 1.6, marks=pytest.mark.slow),
    pytest.param(LaneChange, _lanes_3888_1, 2.0, marks=pytest.mark.slow),
])  # fmt: skip
def test_the_gates_path_keeps_half_the_width_and_the_clearance_from_every_cone_line(course, lanes, width):
    clearance = 0.1
    c = course(width=width)
    path = gate_path(c, width, front=2.0, rear=2.4, clearance=clearance)
    x_end = c.sections["lane5"][1] + 10.0
    xs, ys = path.centre_line(x_end, n=4001)  # the spline through the table's points, sampled every 3 cm
    assert ys[0] == pytest.approx(0.0, abs=1e-9)
    used = []
    for x0, x1, right, left in lanes(width, c.lead):
        k = (xs >= x0) & (xs <= x1)
        assert np.all(ys[k] >= right + width / 2 + clearance), (x0, ys[k].min(), right)
        assert np.all(ys[k] <= left - width / 2 - clearance), (x0, ys[k].max(), left)
        room = left - right - width - 2 * clearance
        used.append((ys[k].max() - ys[k].min()) / room)
    # it uses the lanes' width (the lane-centre path uses none of it)
    assert max(used) > 0.5, used


@pytest.fixture(scope="module")
def path_1_75():
    """(course, gates path) of ISO 3888-2 for a body 1.75 m wide, 2.0 m ahead of and 2.4 m behind its centre of mass."""
    c = ObstacleAvoidance(width=1.75)
    return c, gate_path(c, 1.75, front=2.0, rear=2.4)


def test_the_gates_path_is_smoother_than_the_lane_centres(path_1_75):
    """Its largest curvature is below the lane centres' (cosine transitions between the centres)."""
    c, path = path_1_75
    xs = np.linspace(0.0, c.sections["lane5"][1], 600)
    k_gates = max(abs(float(path.profile(x)[2])) for x in xs)
    xc, yc = c.centre_line(c.sections["lane5"][1], n=6001)
    k_centre = np.max(np.abs(np.gradient(np.gradient(yc, xc), xc)))
    assert k_gates < 0.7 * k_centre, (k_gates, k_centre)


def test_a_clearance_the_lanes_have_no_room_for_is_refused_by_name():
    with pytest.raises(ParameterError, match="too narrow.*clearance 0.3"):
        gate_path(ObstacleAvoidance(width=1.8), 1.8, front=2.0, rear=2.4, clearance=0.3)
    with pytest.raises(ParameterError, match="clearance must be a number"):
        gate_path(ObstacleAvoidance(width=1.8), 1.8, front=2.0, rear=2.4, clearance=-0.1)


def test_an_unknown_driver_path_is_refused_with_the_choices():
    with pytest.raises(ParameterError, match="path must be one of 'centre', 'gates', got 'cones'"):
        ve.procedures.obstacle_avoidance(path="cones")
    with pytest.raises(ParameterError, match="path must be one of"):
        ve.procedures.double_lane_change(path="middle")


@pytest.mark.slow
def test_the_default_car_passes_iso_3888_2_from_40_to_above_60_kmh_within_its_tyres():
    """On the gates path the default car passes at 40 km/h (the lane centres do not) and up to
    above 60 km/h, and fails faster. Its largest passing run is within what the tyres give: the
    least curvature of any path through the cones (`_least_curvature`) at the run's lowest speed
    in the course needs no more than mu g."""
    res = ve.procedures.obstacle_avoidance(speed_kmh=40.0, bisection=(40.0, 100.0), tolerance_kmh=2.0)
    k = res.kpis
    assert k["passed_no_esc"] and k["passed_esc"], k
    for key in ("no_esc", "esc"):
        assert 60.0 <= k[f"max_passed_speed_kmh_{key}"] < 98.0, k
    best = k["max_passed_speed_kmh_no_esc"]
    fastest = ve.procedures.obstacle_avoidance(speed_kmh=best, bisection=(40.0, 41.0))
    assert fastest.kpis["passed_no_esc"], fastest.kpis
    sol, course = fastest.runs["without ESC"], fastest.data["path"]
    x = sol.state("x_c")
    inside = (x >= course.sections["lane1"][0]) & (x <= course.sections["lane5"][1])
    v_low = float(np.min(sol["v"][inside]))
    slope = float(np.max(np.abs(np.tan(sol.state("psi")[inside] + sol["beta"][inside]))))
    P = ve.ModelChoice().resolve().values
    least = _least_curvature(course.width, course.lead) / (1 + slope**2) ** 1.5
    assert v_low**2 * least <= P["mu"] * P["g"], (v_low, least)
    centre = ve.procedures.obstacle_avoidance(speed_kmh=40.0, bisection=(40.0, 41.0), path="centre").kpis
    assert not centre["passed_no_esc"], centre


def _readme_gates_table() -> dict[str, list[str]]:
    """The README's table of largest passing ISO 3888-2 entry speeds on the gates path: name -> its cells
    (width, mu, without ESC, with ESC, kappa_g, speed, kappa_min, speed)."""
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    lines = [line.strip() for line in text.splitlines()]
    start = next(i for i, line in enumerate(lines) if line.startswith("| vehicle |") and "gates path" in line)
    rows = {}
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0].strip("`")] = cells[1:]
    return rows


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ve.vehicles()))
def test_each_car_passes_iso_3888_2_at_40_kmh_and_fails_where_its_gates_path_needs_more_than_mu_g(name):
    """Two runs of the procedure's own (`obstacle_avoidance`'s car, course, gates path and
    `lane_change_run`) per car, with bounds independent of each other: it passes at 40 km/h, the
    standard's lowest speeds, without ESC; and it fails, with ESC and without, 2 km/h above the speed
    at which its gates path's peak curvature kappa_g asks mu g at constant speed, sqrt(mu g / kappa_g).
    The README's table of largest passing speeds (a bisection) has each car's row, with its width,
    mu, kappa_g, kappa_min (`_least_curvature`) and speeds as computed here, its passing speeds between the two."""
    from vehicle_eom.runtime.driver import gear_for_speed
    from vehicle_eom.runtime.procedures.avoidance import (
        OVERHANG_FRONT,
        OVERHANG_REAR,
        driver_path,
        lane_change_run,
        path_driver,
    )
    from vehicle_eom.runtime.procedures.common import vehicle

    no_esc = path_driver(vehicle(vehicle=name).without("esc"), "gates")
    esc = path_driver(vehicle(vehicle=name, esc=True), "gates")
    P = no_esc.values
    width = max(P["t_f"], P["t_r"]) + 0.25
    front, rear = P["a"] + OVERHANG_FRONT, P["b"] + OVERHANG_REAR
    course = ObstacleAvoidance(width=width)
    path = driver_path(course, "gates", width, front, rear)
    kappa = _peak_curvature(course, path)
    v_mu = math.sqrt(P["mu"] * P["g"] / kappa)  # m/s
    v_fail = v_mu + 2.0 / 3.6

    def clearance(car, v):
        return lane_change_run(car, v, gear_for_speed(P, v), course, front, rear, width, path=path)[1]

    assert clearance(no_esc, 40.0 / 3.6) >= 0.0, name
    for car in (no_esc, esc):
        assert clearance(car, v_fail) < 0.0, (name, car.choice.esc, v_fail * 3.6)

    row = _readme_gates_table()[name]
    least = _least_curvature(width, course.lead)
    assert float(row[0]) == pytest.approx(width, abs=0.006), row
    assert float(row[1]) == pytest.approx(P["mu"], abs=6e-4), row
    assert float(row[4]) == pytest.approx(kappa, abs=6e-5), (row, kappa)
    assert float(row[5]) == pytest.approx(v_mu * 3.6, abs=0.06), (row, v_mu * 3.6)
    assert float(row[6]) == pytest.approx(least, abs=6e-5), (row, least)
    assert float(row[7]) == pytest.approx(math.sqrt(P["mu"] * P["g"] / least) * 3.6, abs=0.06), row
    for cell in row[2:4]:
        assert cell != "-", f"the README's gates table has no passing speeds of {name}: run obstacle_avoidance on it"
        assert 40.0 <= float(cell) < v_fail * 3.6, (row, v_fail * 3.6)
