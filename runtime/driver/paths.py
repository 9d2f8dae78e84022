"""Paths a driver follows, as CasADi expressions of a point (the README's "Driver and test procedures").

Each path gives, at a point (x, y) of the road plane, the signed lateral offset of the
point from the path (positive to the left of the direction of travel) and the path's
curvature there (positive turning left). Both are smooth, so the closed loop stays
differentiable.

- `Straight`: the line y = y0 along +x;
- `Circle`: a circle of radius R entered at the origin heading +x (left turn for R > 0);
- `Table`: y(x) through (x, y) points, a cubic B-spline (x strictly increasing);
- `double_lane_change`: ISO 3888-1, the lane centres joined by smooth transitions.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from vehicle_eom.runtime.errors import ParameterError


class Path:
    """Base class: ``offset_curvature(x, y)`` -> (lateral offset e in m, curvature in 1/m)."""

    kind = "path"

    def offset_curvature(self, x, y):  # pragma: no cover - abstract
        raise NotImplementedError

    def centre_line(self, x_end: float, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) samples of the path for plots, from x = 0 to ``x_end``."""
        xs = np.linspace(0.0, x_end, n)
        return xs, np.zeros_like(xs)


@dataclass(frozen=True)
class Straight(Path):
    y0: float = 0.0
    kind = "straight"

    def offset_curvature(self, x, y):
        return y - self.y0, 0 * x

    def centre_line(self, x_end: float, n: int = 400):
        xs = np.linspace(0.0, x_end, n)
        return xs, np.full_like(xs, self.y0)


@dataclass(frozen=True)
class Circle(Path):
    """A circle of radius |R| through the origin, tangent to +x there; R > 0 turns left."""

    radius: float
    kind = "circle"

    def __post_init__(self):
        if not (np.isfinite(self.radius) and abs(self.radius) >= 5.0):
            raise ParameterError(f"circle radius must be at least 5 m in size, got {self.radius!r}")

    def offset_curvature(self, x, y):
        R = float(self.radius)
        d = ca.sqrt(x**2 + (y - R) ** 2)
        side = 1.0 if R > 0 else -1.0
        return side * (abs(R) - d), (1.0 / R) + 0 * x

    def centre_line(self, x_end: float = 0.0, n: int = 400):
        a = np.linspace(0, 2 * np.pi, n)
        R = self.radius
        return R * np.sin(a), R - R * np.cos(a)


@dataclass(frozen=True)
class Table(Path):
    """y(x) through the points (x strictly increasing), a cubic B-spline; straight beyond them."""

    xs: tuple
    ys: tuple
    kind = "table"

    def __post_init__(self):
        x = np.asarray(self.xs, dtype=float)
        if len(x) < 4 or len(x) != len(self.ys):
            raise ParameterError("path table: give at least 4 points, as many x as y")
        if np.any(np.diff(x) <= 0):
            k = int(np.argmax(np.diff(x) <= 0)) + 1
            raise ParameterError(
                f"path table: x must increase strictly (point {k + 1}: {x[k]} after {x[k - 1]}); "
                "a path that turns back is not a function y(x)"
            )

    def _spline(self):
        return ca.interpolant("path", "bspline", [list(map(float, self.xs))], list(map(float, self.ys)))

    def offset_curvature(self, x, y):
        f = self._spline()
        # an SX function around the spline's call: the closed-loop driver builds its DAE in SX, and an
        # MX function of a B-spline cannot be evaluated with SX arguments (no eval_sx for BSpline)
        xs = ca.SX.sym("xs")
        yx = f(xs)
        d1 = ca.jacobian(yx, xs)
        d2 = ca.jacobian(d1, xs)
        g = ca.Function("path_geometry", [xs], [yx, d1, d2])
        x_in = ca.fmin(ca.fmax(x, float(self.xs[0])), float(self.xs[-1]))
        yp, s, c = g(x_in)
        inside = ca.logic_and(x >= float(self.xs[0]), x <= float(self.xs[-1]))
        s = ca.if_else(inside, s, 0.0)
        c = ca.if_else(inside, c, 0.0)
        n = ca.sqrt(1 + s**2)
        return (y - yp) / n, c / n**3

    def centre_line(self, x_end: float, n: int = 400):
        xs = np.linspace(0.0, x_end, n)
        f = self._spline()
        return xs, np.array([float(f(min(max(x, self.xs[0]), self.xs[-1]))) for x in xs])


@dataclass(frozen=True)
class LaneChange(Path):
    """ISO 3888-1 double lane change for a vehicle of width ``width`` (m).

    Lanes (length, width): 1 entry, 15 m, 1.1 w + 0.25; 2, 30 m, the offset; 3 side lane,
    25 m, w + 1; 4, 25 m, back; 5 exit, 15 m, 1.3 w + 0.25 (at least 3 m). Lane 3's right
    cone line is 1 m to the left of lane 1's left cone line; lanes 1 and 5 are centred on
    y = 0. The path joins the lane centres with cosine transitions over sections 2 and 4;
    lane 1 starts ``lead`` m after x = 0.
    """

    width: float = 1.8
    lead: float = 20.0
    kind = "double_lane_change"
    #: (start, end) of lanes 1, 3 and 5 in m from lane 1's start
    LANES = ((0.0, 15.0), (45.0, 70.0), (95.0, 110.0))

    def exit_centre(self, w1: float, w5: float) -> float:
        """y of lane 5's centre: on lane 1's (y = 0)."""
        return 0.0

    @property
    def sections(self) -> dict[str, tuple[float, float, float, float]]:
        """name -> (x start, x end, lane centre y, lane width) of the three lanes."""
        w = self.width
        w1, w3, w5 = 1.1 * w + 0.25, w + 1.0, max(1.3 * w + 0.25, 3.0)
        # lane 1 centred on y = 0; lane 3's right edge 1 m left of lane 1's left edge
        y3 = w1 / 2 + 1.0 + w3 / 2
        lanes = zip(("lane1", "lane3", "lane5"), self.LANES, (0.0, y3, self.exit_centre(w1, w5)), (w1, w3, w5))
        return {name: (self.lead + a, self.lead + b, y, width) for name, (a, b), y, width in lanes}

    def _y(self, x):
        s = self.sections
        a0, a1 = s["lane1"][1], s["lane3"][0]
        b0, b1 = s["lane3"][1], s["lane5"][0]
        y3 = s["lane3"][2]
        return y3 * (_blend(x, a0, a1) - _blend(x, b0, b1))

    def offset_curvature(self, x, y):
        xs = ca.SX.sym("xs")
        yx = self._y(xs)
        d1 = ca.jacobian(yx, xs)
        d2 = ca.jacobian(d1, xs)
        yp, s, c = ca.Function("lane_change", [xs], [yx, d1, d2])(x)
        n = ca.sqrt(1 + s**2)
        return (y - yp) / n, c / n**3

    def centre_line(self, x_end: float, n: int = 600):
        xs = np.linspace(0.0, x_end, n)
        f = ca.Function("y", [(q := ca.SX.sym("q"))], [self._y(q)])
        return xs, np.array([float(f(x)) for x in xs])

    def cones(self) -> list[tuple[float, float, float]]:
        """(x, y_left, y_right) of each cone pair: both ends of each lane."""
        out = []
        for x0, x1, yc, w in self.sections.values():
            for x in (x0, x1):
                out.append((x, yc + w / 2, yc - w / 2))
        return out


@dataclass(frozen=True)
class ObstacleAvoidance(LaneChange):
    """ISO 3888-2 obstacle avoidance (the "moose test") for a vehicle of width ``width`` (m).

    Sections (length, width): 1 entry, 12 m, 1.1 w + 0.25; 2, 13.5 m, the offset; 3 side lane,
    11 m, w + 1; 4, 12.5 m, back; 5 exit, 12 m, 1.3 w + 0.25 (at least 3 m). Lane 3's right
    cone line is 1 m to the left of lane 1's left cone line; lane 5's right cone line is in
    line with lane 1's. Cosine transitions join the lane centres over sections 2 and 4.
    """

    kind = "obstacle_avoidance"
    LANES = ((0.0, 12.0), (25.5, 36.5), (49.0, 61.0))

    def exit_centre(self, w1: float, w5: float) -> float:
        """y of lane 5's centre: its right cone line in line with lane 1's."""
        return -w1 / 2 + w5 / 2

    def _y(self, x):
        s = self.sections
        y3, y5 = s["lane3"][2], s["lane5"][2]
        return y3 * _blend(x, s["lane1"][1], s["lane3"][0]) + (y5 - y3) * _blend(x, s["lane3"][1], s["lane5"][0])


def _blend(x, a: float, b: float):
    """0 before a, 1 after b, a cosine in between (continuous slope; smooth enough for preview)."""
    r = ca.fmin(ca.fmax((x - a) / (b - a), 0.0), 1.0)
    return 0.5 - 0.5 * ca.cos(np.pi * r)


def double_lane_change(width: float = 1.8, lead: float = 20.0) -> LaneChange:
    return LaneChange(width=width, lead=lead)
