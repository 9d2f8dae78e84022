"""Unit tests of runtime/driver/paths.py: offsets and curvatures of the driver's paths against geometry."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from vehicle_eom.runtime.driver.paths import Circle, LaneChange, Straight, Table, double_lane_change
from vehicle_eom.runtime.errors import ParameterError


def _fn(path):
    """The path's (offset, curvature) as a numeric CasADi Function of (x, y)."""
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    e, k = path.offset_curvature(x, y)
    return ca.Function("oc", [x, y], [e, k])


def _eval(path, x, y):
    e, k = _fn(path)(x, y)
    return float(e), float(k)


@pytest.mark.parametrize("y0", [0.0, -1.5, 3.0])
def test_straight_offset_is_the_distance_from_the_line_left_positive(y0):
    for x, y in [(0.0, 0.0), (10.0, 2.0), (-3.0, -4.0)]:
        e, k = _eval(Straight(y0), x, y)
        assert e == pytest.approx(y - y0)
        assert k == 0.0
    xs, ys = Straight(y0).centre_line(50.0, n=11)
    assert xs[-1] == 50.0 and np.all(ys == y0)


@pytest.mark.parametrize("radius", [50.0, -80.0])
def test_circle_offset_and_curvature_against_geometry(radius):
    c = Circle(radius)
    # a point at distance d from the centre (0, R): offset |R| - d to the inside (left for R > 0)
    for ang, d in [(0.3, abs(radius) - 2.0), (2.0, abs(radius) + 1.0), (-1.0, abs(radius))]:
        x, y = d * math.sin(ang), radius - math.copysign(d, radius) * math.cos(ang)
        e, k = _eval(c, x, y)
        assert e == pytest.approx(math.copysign(1.0, radius) * (abs(radius) - d), abs=1e-9)
        assert k == pytest.approx(1.0 / radius)
    xs, ys = c.centre_line(n=50)
    assert np.allclose(np.hypot(xs, ys - radius), abs(radius))
    assert xs[0] == pytest.approx(0.0) and ys[0] == pytest.approx(0.0)


@pytest.mark.parametrize("radius", [4.0, float("inf"), float("nan")])
def test_circle_refuses_a_tiny_or_infinite_radius(radius):
    with pytest.raises(ParameterError, match="circle radius"):
        Circle(radius)


def test_table_of_a_straight_line_has_its_normal_offset_and_no_curvature():
    # y = 0.1 x: the normal distance of (x, y) from the line is (y - 0.1 x) / sqrt(1.01)
    xs = tuple(float(v) for v in range(0, 60, 10))
    t = Table(xs, tuple(0.1 * v for v in xs))
    e, k = _eval(t, 25.0, 4.0)
    assert e == pytest.approx((4.0 - 2.5) / math.sqrt(1.01), rel=1e-6)
    assert k == pytest.approx(0.0, abs=1e-9)
    # beyond the table the path continues straight: slope and curvature are zero
    e, k = _eval(t, 80.0, 6.0)
    assert k == 0.0 and e == pytest.approx(6.0 - 5.0, rel=1e-6)


def test_table_of_a_parabola_has_its_curvature():
    xs = tuple(np.linspace(0.0, 40.0, 41))
    a = 0.002
    t = Table(xs, tuple(a * x**2 for x in xs))
    x = 20.0
    _, k = _eval(t, x, a * x**2)
    assert k == pytest.approx(2 * a / (1 + (2 * a * x) ** 2) ** 1.5, rel=1e-3)


def test_table_names_the_point_where_x_does_not_increase():
    with pytest.raises(ParameterError, match=r"point 3: 1.0 after 2.0"):
        Table((0.0, 2.0, 1.0, 3.0), (0, 0, 0, 0))
    with pytest.raises(ParameterError, match="at least 4 points"):
        Table((0.0, 1.0, 2.0), (0, 0, 0))


def test_lane_change_cones_are_the_iso_3888_1_lanes():
    w = 1.8
    dlc = double_lane_change(width=w, lead=20.0)
    assert isinstance(dlc, LaneChange)
    cones = dlc.cones()
    assert [c[0] for c in cones] == [20.0, 35.0, 65.0, 90.0, 115.0, 130.0]
    widths = [left - right for _, left, right in cones]
    assert widths[0] == widths[1] == pytest.approx(1.1 * w + 0.25)
    assert widths[2] == widths[3] == pytest.approx(w + 1.0)
    assert widths[4] == widths[5] == pytest.approx(max(1.3 * w + 0.25, 3.0))
    # lanes 1 and 5 centred on y = 0; lane 3's right cone line 1 m left of lane 1's left one
    assert cones[0][1] == pytest.approx(-cones[0][2])
    assert cones[4][1] == pytest.approx(-cones[4][2])
    assert cones[2][2] == pytest.approx(cones[0][1] + 1.0)


def test_lane_change_centre_line_holds_the_lane_centres_and_is_smooth():
    dlc = LaneChange(width=2.0, lead=10.0)
    s = dlc.sections
    y3 = s["lane3"][2]
    for x, y in [(5.0, 0.0), (17.0, 0.0), (s["lane3"][0] + 5, y3), (s["lane5"][0] + 5, 0.0)]:
        e, k = _eval(dlc, x, y)
        assert e == pytest.approx(0.0, abs=1e-12) and k == pytest.approx(0.0, abs=1e-12)
    # halfway through the first transition the cosine blend is at y3 / 2 with the slope pi y3 / (2 * 30)
    xm = (s["lane1"][1] + s["lane3"][0]) / 2
    e, _ = _eval(dlc, xm, y3 / 2)
    assert e == pytest.approx(0.0, abs=1e-12)
    e, _ = _eval(dlc, xm, y3 / 2 + 1.0)
    slope = math.pi * y3 / (2 * 30.0)
    assert e == pytest.approx(1.0 / math.sqrt(1 + slope**2), rel=1e-9)
    xs, ys = dlc.centre_line(150.0, n=301)
    assert ys.max() == pytest.approx(y3) and ys[0] == 0.0 and ys[-1] == pytest.approx(0.0, abs=1e-12)
    # continuous: no step between samples 0.5 m apart beyond the steepest blend's, pi y3 / (2 * 25 m) (section 4)
    assert np.max(np.abs(np.diff(ys))) <= 0.5 * math.pi * y3 / 50.0 * (1 + 1e-9)


def test_a_table_path_builds_into_the_closed_loop_driver(model):
    """The driver's DAE is SX: a spline path must evaluate with SX arguments (it did not, before)."""
    from vehicle_eom.runtime.driver import ClosedLoop, closed_loop_model

    xs = (0.0, 10.0, 20.0, 30.0, 40.0)
    cm = closed_loop_model(model, ClosedLoop(path=Table(xs, (0.0, 0.0, 1.0, 2.0, 2.0)), speed_control=False))
    assert "e_path" in cm.output_names and "drv_delta_sw" in cm.state_names
