"""The gates path (runtime/driver/gates.py) against the ISO 3888 cone layouts written out here,
and the ISO 3888-2 procedure that drives it."""

from __future__ import annotations

import numpy as np
import pytest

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


def test_the_gates_path_is_smoother_than_the_lane_centres():
    """Its largest curvature is below the lane centres' (cosine transitions between the centres)."""
    w = 1.75
    c = ObstacleAvoidance(width=w)
    path = gate_path(c, w, front=2.0, rear=2.4)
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
def test_the_default_car_passes_iso_3888_2_at_40_kmh_and_fails_faster():
    """On the gates path the default car passes at 40 km/h (the lane centres do not) and its
    largest passing speed lies inside the search, so a faster entry fails."""
    res = ve.procedures.obstacle_avoidance(speed_kmh=40.0, bisection=(40.0, 100.0), tolerance_kmh=2.0)
    k = res.kpis
    assert k["passed_no_esc"] and k["passed_esc"], k
    for key in ("no_esc", "esc"):
        assert 50.0 <= k[f"max_passed_speed_kmh_{key}"] < 98.0, k
    centre = ve.procedures.obstacle_avoidance(speed_kmh=40.0, bisection=(40.0, 41.0), path="centre").kpis
    assert not centre["passed_no_esc"], centre
