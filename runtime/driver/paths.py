"""Paths a driver follows, as CasADi expressions of a point (the README's "Driver and test procedures").

Each path gives, at a point (x, y) of the road plane, the signed lateral offset of the
point from the path (positive to the left of the direction of travel) and the path's
curvature there (positive turning left). Both are smooth, so the closed loop stays
differentiable.

A path's geometry is data: `Path.parameters` gives its numbers by name (``path_*``), and
`Path.offset_curvature` takes them as symbols (the closed-loop driver passes its model's
``path_*`` parameters), so the composed DAE holds the path's kind and none of its numbers:
one compiled library serves every circle, every lane change and every table path of a kind.
`Path.key` is what the graph depends on (the kind), for the model caches.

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
    """Base class: ``offset_curvature(x, y, q)`` -> (lateral offset e in m, curvature in 1/m).

    ``q``: the path's parameters by name (numbers or CasADi symbols); None takes the path's
    own numbers (`parameters`).
    """

    kind = "path"

    def parameters(self) -> dict[str, float]:
        """The path's geometry by parameter name (``path_*``), in the composed model's order."""
        return {}

    def parameter_info(self) -> dict[str, tuple[str, str, float, float]]:
        """name -> (unit, description, low, high) of each of `parameters`."""
        return {}

    def key(self) -> tuple:
        """What the path's CasADi graph depends on: its kind (and, for tables, the sample count)."""
        return (self.kind,)

    def _q(self, q):
        return self.parameters() if q is None else q

    def geometry(self, x, y, q):  # pragma: no cover - abstract
        raise NotImplementedError

    def offset_curvature(self, x, y, q=None):
        return self.geometry(x, y, self._q(q))

    def centre_line(self, x_end: float, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) samples of the path for plots, from x = 0 to ``x_end``."""
        xs = np.linspace(0.0, x_end, n)
        return xs, np.zeros_like(xs)


@dataclass(frozen=True)
class Straight(Path):
    y0: float = 0.0
    kind = "straight"

    def parameters(self):
        return {"path_y0": float(self.y0)}

    def parameter_info(self):
        return {"path_y0": ("m", "path: y of the straight line", -1e6, 1e6)}

    def geometry(self, x, y, q):
        return y - q["path_y0"], 0 * x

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

    def parameters(self):
        return {"path_R": float(self.radius)}

    def parameter_info(self):
        return {"path_R": ("m", "path: circle radius (> 0 turns left)", -1e6, 1e6)}

    def geometry(self, x, y, q):
        R = q["path_R"]
        d = ca.sqrt(x**2 + (y - R) ** 2)
        return ca.sign(R) * (ca.fabs(R) - d), (1.0 / R) + 0 * x

    def centre_line(self, x_end: float = 0.0, n: int = 400):
        a = np.linspace(0, 2 * np.pi, n)
        R = self.radius
        return R * np.sin(a), R - R * np.cos(a)


@dataclass(frozen=True)
class Table(Path):
    """y(x) through the points (x strictly increasing), a cubic B-spline; straight beyond them.

    The spline through the points is sampled at `SAMPLES` evenly spaced x from the first
    point to the last, and the path is the cubic B-spline through those samples: the
    samples and the two ends are the path's parameters, so every table path shares one
    graph (the samples follow the spline through the points to well under a millimetre
    for points a few metres apart).
    """

    xs: tuple
    ys: tuple
    kind = "table"
    #: samples of the spline through the points (the composed model's ``path_y*`` parameters)
    SAMPLES = 101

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

    def parameters(self):
        x0, x1 = float(self.xs[0]), float(self.xs[-1])
        ys = np.asarray(self._spline()(np.linspace(x0, x1, self.SAMPLES))).ravel()
        return {"path_x0": x0, "path_x1": x1, **{f"path_y{k}": float(v) for k, v in enumerate(ys)}}

    def parameter_info(self):
        info = {"path_x0": ("m", "path table: x of its first point", -1e6, 1e6),
                "path_x1": ("m", "path table: x of its last point", -1e6, 1e6)}  # fmt: skip
        for k in range(self.SAMPLES):
            info[f"path_y{k}"] = ("m", f"path table: y of sample {k} (evenly spaced from x0 to x1)", -1e6, 1e6)
        return info

    def key(self):
        return (self.kind, self.SAMPLES)

    def profile(self, x, q=None):
        """(y, dy/dx, d2y/dx2) of the path at ``x`` (the spline through the samples; beyond
        the ends, the end's y with no slope), for the parameters ``q`` (numbers or symbols)."""
        q = self._q(q)
        n = self.SAMPLES
        # over the sample index, so the grid is fixed and the samples are the interpolant's data
        spline = ca.interpolant("path", "bspline", [list(map(float, range(n)))], 1)
        coeffs = ca.vertcat(*[q[f"path_y{k}"] for k in range(n)])
        x0, x1 = q["path_x0"], q["path_x1"]
        scale = (n - 1) / (x1 - x0)
        xs, cs = ca.SX.sym("xs"), ca.SX.sym("cs", n)
        yx = spline(xs, cs)
        d1 = ca.jacobian(yx, xs)
        d2 = ca.jacobian(d1, xs)
        g = ca.Function("path_geometry", [xs, cs], [yx, d1, d2])
        inside = ca.logic_and(x >= x0, x <= x1)
        idx = ca.fmin(ca.fmax((x - x0) * scale, 0.0), n - 1.0)
        yp, s, c = g(idx, coeffs)
        return yp, ca.if_else(inside, s * scale, 0.0), ca.if_else(inside, c * scale**2, 0.0)

    def geometry(self, x, y, q):
        yp, s, c = self.profile(x, q)
        nrm = ca.sqrt(1 + s**2)
        return (y - yp) / nrm, c / nrm**3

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

    def parameters(self):
        return {"path_width": float(self.width), "path_lead": float(self.lead)}

    def parameter_info(self):
        return {"path_width": ("m", "lane change: vehicle width the lanes are laid out for", 0.5, 5.0),
                "path_lead": ("m", "lane change: distance from x = 0 to lane 1's start", -1e6, 1e6)}  # fmt: skip

    @property
    def sections(self) -> dict[str, tuple[float, float, float, float]]:
        """name -> (x start, x end, lane centre y, lane width) of the three lanes."""
        return self.sections_of(self.parameters())

    def sections_of(self, q) -> dict:
        """`sections` for the parameters ``q`` (numbers or CasADi symbols)."""
        w, lead = q["path_width"], q["path_lead"]
        w1, w3, w5 = 1.1 * w + 0.25, w + 1.0, ca.fmax(1.3 * w + 0.25, 3.0)
        # lane 1 centred on y = 0; lane 3's right edge 1 m left of lane 1's left edge
        y3 = w1 / 2 + 1.0 + w3 / 2
        lanes = zip(("lane1", "lane3", "lane5"), self.LANES, (0.0, y3, self.exit_centre(w1, w5)), (w1, w3, w5))
        return {name: (lead + a, lead + b, y, width) for name, (a, b), y, width in lanes}

    def _y(self, x, q=None):
        s = self.sections_of(self._q(q))
        a0, a1 = s["lane1"][1], s["lane3"][0]
        b0, b1 = s["lane3"][1], s["lane5"][0]
        y3 = s["lane3"][2]
        return y3 * (_blend(x, a0, a1) - _blend(x, b0, b1))

    def geometry(self, x, y, q):
        xs, w, lead = ca.SX.sym("xs"), ca.SX.sym("w"), ca.SX.sym("lead")
        yx = self._y(xs, {"path_width": w, "path_lead": lead})
        d1 = ca.jacobian(yx, xs)
        d2 = ca.jacobian(d1, xs)
        yp, s, c = ca.Function("lane_change", [xs, w, lead], [yx, d1, d2])(x, q["path_width"], q["path_lead"])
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

    def _y(self, x, q=None):
        s = self.sections_of(self._q(q))
        y3, y5 = s["lane3"][2], s["lane5"][2]
        return y3 * _blend(x, s["lane1"][1], s["lane3"][0]) + (y5 - y3) * _blend(x, s["lane3"][1], s["lane5"][0])


def _blend(x, a: float, b: float):
    """0 before a, 1 after b, a cosine in between (continuous slope; smooth enough for preview)."""
    r = ca.fmin(ca.fmax((x - a) / (b - a), 0.0), 1.0)
    return 0.5 - 0.5 * ca.cos(np.pi * r)


def double_lane_change(width: float = 1.8, lead: float = 20.0) -> LaneChange:
    return LaneChange(width=width, lead=lead)
