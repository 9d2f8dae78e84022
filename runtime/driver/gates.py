"""A path through a lane-change course's gates that uses the lanes' width (the README's
"Driver and test procedures").

`gate_path` computes, with CasADi's Opti and IPOPT, the smoothest lateral path y(x) through
the cone lanes of an ISO 3888-1 or -2 course (`paths.LaneChange`, `paths.ObstacleAvoidance`):
the least integral of the curvature's derivative squared, int (d kappa / dx)^2 dx, with

- the centre of mass inside every lane by ``width / 2 + clearance`` from its cone lines;
- the body's sides, on the path's tangent, clear of each cone pair by ``clearance`` while
  the body (``front`` m ahead of the centre of mass, ``rear`` m behind) spans the cone's x;
- the path straight (no slope, no curvature) at its start and end, y = 0 at its start.

The unknowns are the `paths.Table` path's own samples and the constraints are written on the
table's own spline (`Table.profile`), so the path the driver follows is the one checked. The
path is geometric: the same at every entry speed, so a procedure computes it once per car.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from vehicle_eom.runtime.driver.paths import LaneChange, Table
from vehicle_eom.runtime.errors import ParameterError, SimulationError

#: length (m) over which the path's curvature may change by its peak: the weight of the
#: curvature's rate against its peak in the objective
TRANSITION = 5.0

#: the constraints' tightening (m) that keeps the spline between the points inside too
SLACK = 1e-3

#: spacing (m) of the points at which the constraints and the objective are evaluated
STEP = 0.25


def gate_path(course: LaneChange, width: float, front: float, rear: float, clearance: float = 0.1,
              run_out: float = 10.0, transition: float = TRANSITION) -> Table:  # fmt: skip
    """The smoothest table path through ``course``'s lanes for a body ``width`` m wide.

    Parameters
    ----------
    course : LaneChange
        The cone layout (its `sections` and `cones`), e.g. ``ObstacleAvoidance(width=w)``.
    width : float
        Width of the body outline, m (the procedures' larger track + 0.25 m).
    front, rear : float
        Distance from the centre of mass to the body's front and rear, m.
    clearance : float
        Least distance, m, the path leaves between the body and a cone line (room for the
        driver's tracking error and the body's sideslip).
    run_out : float
        Length, m, of the straight after the last lane over which the path ends.

    Returns
    -------
    Table
        The path from x = 0 (y = 0) to the last lane's end + ``run_out``, as `Table.SAMPLES` samples.
    """
    for name, value, low, high in (("width", width, 0.5, 5.0), ("front", front, 0.0, 10.0),
                                   ("rear", rear, 0.0, 10.0), ("clearance", clearance, 0.0, 1.0),
                                   ("run_out", run_out, 1.0, 100.0)):  # fmt: skip
        if not (isinstance(value, (int, float)) and low <= value <= high):
            raise ParameterError(f"gate_path: {name} must be a number in [{low:g}, {high:g}] m, got {value!r}")
    sections = course.sections
    x1 = max(s[1] for s in sections.values()) + run_out
    n = Table.SAMPLES
    grid = np.linspace(0.0, x1, n)
    room = min(s[3] for s in sections.values()) - width - 2 * clearance
    if room < 0:
        raise ParameterError(f"gate_path: a lane is {-room:.2f} m too narrow for a body of width {width:g} m with "
                             f"clearance {clearance:g} m; give a smaller clearance or width")  # fmt: skip

    opti = ca.Opti()
    Y = opti.variable(n)
    xs = np.arange(0.0, x1 + 1e-9, STEP)
    B0, B1, B2 = _profile(grid, xs)
    y, dy, ddy = ca.mtimes(B0, Y), ca.mtimes(B1, Y), ca.mtimes(B2, Y)
    kappa = ddy / (1 + dy**2) ** 1.5
    peak = opti.variable()  # the largest |kappa|, 1/m
    opti.subject_to(opti.bounded(-peak, kappa, peak))
    opti.minimize(peak**2 + transition**2 / x1 * ca.sumsqr(ca.diff(kappa)) / STEP)
    opti.subject_to([y[0] == 0, dy[0] == 0, ddy[0] == 0, dy[-1] == 0, ddy[-1] == 0])
    half = width / 2 + clearance + SLACK
    for x_a, x_b, yc, w in sections.values():
        k = (xs >= x_a) & (xs <= x_b)
        opti.subject_to(opti.bounded(yc - w / 2 + half, y[np.flatnonzero(k)], yc + w / 2 - half))
    sides = width / 2 * ca.sqrt(1 + dy**2)  # half the body's width measured along y
    for xc, y_left, y_right in course.cones():
        k = np.flatnonzero((xs >= xc - front) & (xs <= xc + rear))
        at_cone = y[k] + (xc - xs[k]) * dy[k]  # the body's axis, on the path's tangent, at the cone's x
        opti.subject_to([at_cone - sides[k] >= y_right + clearance + SLACK,
                         at_cone + sides[k] <= y_left - clearance - SLACK])
    xg, yg = course.centre_line(x1, n=n)
    opti.set_initial(Y, np.interp(grid, xg, yg))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 500, "tol": 1e-8})
    try:
        sol = opti.solve()
    except RuntimeError as err:
        raise SimulationError(f"gate_path: IPOPT found no path through the {course.kind} course for width "
                              f"{width:g} m and clearance {clearance:g} m ({err}); give a smaller clearance") from err
    return Table(tuple(float(v) for v in grid), tuple(float(v) for v in np.asarray(sol.value(Y)).ravel()))


def _profile(grid: np.ndarray, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matrices (m, n) from the ``grid`` table's samples to (y, dy/dx, d2y/dx2) at ``xs``.

    `Table.profile` is the B-spline through the samples over the sample index, linear in the
    samples: column k is that spline through the unit sample k (the same interpolant, with
    the unit sample as its data), its derivatives scaled from index to x.
    """
    n = len(grid)
    scale = (n - 1) / (grid[-1] - grid[0])
    idx = np.clip((np.asarray(xs) - grid[0]) * scale, 0.0, n - 1.0).reshape(1, -1)
    inside = ((xs >= grid[0]) & (xs <= grid[-1])).astype(float)
    s = ca.SX.sym("s")
    cols = []
    for k in range(n):
        f = ca.interpolant("unit", "bspline", [list(map(float, range(n)))], list(np.eye(n)[k]))
        y = f(s)
        d1 = ca.jacobian(y, s)
        g = ca.Function("unit_profile", [s], [y, d1, ca.jacobian(d1, s)]).map(idx.shape[1])
        cols.append([np.asarray(v).ravel() for v in g(idx)])
    B = np.array(cols)  # (sample, quantity, point)
    return B[:, 0].T, (B[:, 1] * scale * inside).T, (B[:, 2] * scale**2 * inside).T
