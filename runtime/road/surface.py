"""A road as data: height and friction on an evenly spaced grid of the road plane, and their CasADi functions.

Every road kind (runtime/road/kinds.py) reduces to a `Surface`: heights z (m) and friction
coefficients mu on a grid of ``nx`` x ``ny`` points, x from ``x0`` in steps ``dx``, y from
``y0`` in steps ``dy`` (y to the left). At any point (x, y):

- the height is a uniform cubic B-spline along x through the grid heights (natural ends,
  twice continuously differentiable), linear across y, so the slopes dz/dx and dz/dy
  are its derivatives and smooth along x;
- the friction coefficient is the linear interpolation of the grid's;
- beyond the grid the nearest edge's values hold (flat beyond its ends).

The CasADi side is built over the grid's index, so the graph depends only on the grid's
size class (`Surface.key`: the number of points along x rounded up to a power of two, at
least `LEAST_CLASS`, and the number across): the grid's origin, steps, length, heights'
B-spline coefficients and frictions are one data vector (`Surface.data`, padded to the
class), an argument of `surface_function`, never constants in the graph. A new road of the
same kind and size class (a 600 m and a 1 km ISO 8608 road at 0.05 m: 32768 points)
compiles nothing.

The data are read, not differentiated: the look-ups of the coefficients and frictions
declare their data argument non-differentiable (CasADi's ``is_diff_in``), so the
Jacobians with respect to the data are structural zeros, whatever the grid's size. The
road stays differentiable in the point (x, y): the slopes come from the spline's weights,
the friction's from the interpolation between the grid's points.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from vehicle_eom.runtime.errors import ParameterError

#: the least size class along x (grid points): the obstacles' 241 points, a flat road's 4, share it
LEAST_CLASS = 256
#: the data vector's head: x0, dx, y0, dy, the number of grid points along x and the friction mu0
HEAD = 6
#: size classes per doubling of the grid: ``nx`` is padded by less than 1 / CLASSES_PER_OCTAVE
CLASSES_PER_OCTAVE = 4


def size_class(nx: int) -> int:
    """The grid points along x a graph is built for: ``nx`` rounded up to the next of
    m 2^e (m = 4 .. 7, `CLASSES_PER_OCTAVE`), at least `LEAST_CLASS`: 20001 points -> 20480."""
    nx = max(int(nx), LEAST_CLASS)
    e = max(nx.bit_length() - 3, 0)  # nx < 8 * 2^e
    return -(-nx // (1 << e)) * (1 << e)


@dataclass(frozen=True, eq=False)
class Surface:
    """Heights ``z`` and friction ``mu`` (arrays of shape (nx, ny)) on an even grid; ``relief``: the
    height is more than the plane of the road's slopes (obstacles, random profiles, height maps)."""

    x0: float
    dx: float
    y0: float
    dy: float
    z: np.ndarray
    mu: np.ndarray
    relief: bool
    friction: bool  # False: the road leaves the tyre's own friction (mu is the nominal everywhere)

    def __post_init__(self):
        z, mu = np.asarray(self.z, float), np.asarray(self.mu, float)
        if z.ndim != 2 or z.shape != mu.shape or z.shape[0] < 4 or z.shape[1] < 2:
            raise ParameterError(f"road grid: heights and frictions must be (nx >= 4, ny >= 2) arrays of one "
                                 f"shape, got {z.shape} and {mu.shape}")  # fmt: skip
        if not (self.dx > 0 and self.dy > 0):
            raise ParameterError(f"road grid: steps must be positive, got dx={self.dx}, dy={self.dy}")
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(mu))):
            raise ParameterError("road grid: heights and frictions must be finite numbers")
        if np.any(mu < 0):
            raise ParameterError(f"road friction must be >= 0, got {mu.min()}")
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "mu", mu)

    @property
    def shape(self) -> tuple[int, int]:
        return self.z.shape

    def key(self) -> tuple:
        """What the graph depends on: the grid's size class (`size_class` along x), the points
        across and whether the road sets the friction."""
        return size_class(self.shape[0]), self.shape[1], self.friction

    @property
    def xs(self) -> np.ndarray:
        return self.x0 + self.dx * np.arange(self.shape[0])

    @property
    def ys(self) -> np.ndarray:
        return self.y0 + self.dy * np.arange(self.shape[1])

    def data(self) -> np.ndarray:
        """The data vector of `surface_function` (`key`): (x0, dx, y0, dy, nx, mu0), the height
        coefficients and, for a road that sets the friction, the frictions, the coefficients and
        frictions padded with zeros to the size class. mu0 is the friction of a road that leaves
        it alone (the nominal 1)."""
        nx, ny = self.shape
        nc = self.key()[0]
        coeffs = np.zeros((nc + 2, ny))
        coeffs[: nx + 2] = _spline_coefficients(self.z)
        parts = [[self.x0, self.dx, self.y0, self.dy, nx, float(self.mu.flat[0])], coeffs.ravel(order="F")]
        if self.friction:
            mu = np.zeros((nc, ny))
            mu[:nx] = self.mu
            parts.append(mu.ravel(order="F"))
        return np.concatenate(parts)

    def at(self, x, y) -> dict[str, np.ndarray]:
        """Height (m), slopes dz/dx and dz/dy (-) and friction (-) at the points (x, y) (m, arrays).

        Evaluated in numpy by the formulas of `surface_function` (the same spline and
        interpolation; `casadi_at` evaluates the CasADi function itself).
        """
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        nx, ny = self.shape
        ix = np.clip((x - self.x0) / self.dx, 0.0, nx - 1.0)
        iy = np.clip((y - self.y0) / self.dy, 0.0, ny - 1.0)
        i = np.minimum(np.floor(ix), nx - 2).astype(int)
        j = np.minimum(np.floor(iy), ny - 2).astype(int)
        t, s = ix - i, iy - j
        c = _spline_coefficients(self.z)
        w, dw = _basis(t), _basis_slope(t)
        cols = [(sum(wk * c[i + k, jj] for k, wk in enumerate(w)), sum(wk * c[i + k, jj] for k, wk in enumerate(dw)))
                for jj in (j, j + 1)]  # fmt: skip
        inside_x = (x >= self.x0) & (x <= self.x0 + (nx - 1) * self.dx)
        inside_y = (y >= self.y0) & (y <= self.y0 + (ny - 1) * self.dy)
        m = self.mu
        mu = (1 - t) * ((1 - s) * m[i, j] + s * m[i, j + 1]) + t * ((1 - s) * m[i + 1, j] + s * m[i + 1, j + 1])
        return {"z": (1 - s) * cols[0][0] + s * cols[1][0],
                "dz_dx": np.where(inside_x, ((1 - s) * cols[0][1] + s * cols[1][1]) / self.dx, 0.0),
                "dz_dy": np.where(inside_y, (cols[1][0] - cols[0][0]) / self.dy, 0.0), "mu": mu}  # fmt: skip

    def casadi_at(self, x: float, y: float) -> dict[str, float]:
        """`at` of one point through the CasADi function the composed models use."""
        out = surface_function(*self.key())([x, y], self.data())
        return {k: float(v) for k, v in zip(("z", "dz_dx", "dz_dy", "mu"), out)}


def _spline_coefficients(z: np.ndarray) -> np.ndarray:
    """Coefficients (nx + 2, ny) of the uniform cubic B-spline along x through ``z`` at the index grid.

    S(i) = (c[i-1] + 4 c[i] + c[i+1]) / 6 = z[i] with natural ends (S'' = 0), a banded
    system; a linear profile (a constant grade) is reproduced exactly.
    """
    from scipy.linalg import solve_banded

    nx, ny = z.shape
    c = np.zeros((nx + 2, ny))
    # natural ends with the end rows give c[1] = z[0] and c[nx] = z[-1]; the rows between are
    # c[i] + 4 c[i+1] + c[i+2] = 6 z[i], i = 1 .. nx-2, tridiagonal in c[2] .. c[nx-1]
    c[1], c[nx] = z[0], z[-1]
    m = nx - 2
    rhs = 6 * z[1:-1].copy()
    rhs[0] -= c[1]
    rhs[-1] -= c[nx]
    ab = np.zeros((3, m))
    ab[0, 1:], ab[1], ab[2, :-1] = 1.0, 4.0, 1.0
    c[2:nx] = solve_banded((1, 1), ab, rhs)
    c[0] = 2 * c[1] - c[2]
    c[nx + 1] = 2 * c[nx] - c[nx - 1]
    return c


def _basis(t):
    """The uniform cubic B-spline's four weights at t in [0, 1]."""
    return ((1 - t) ** 3 / 6, (3 * t**3 - 6 * t**2 + 4) / 6, (-3 * t**3 + 3 * t**2 + 3 * t + 1) / 6, t**3 / 6)


def _basis_slope(t):
    """d/dt of `_basis`."""
    return (-((1 - t) ** 2) / 2, (9 * t**2 - 12 * t) / 6, (-9 * t**2 + 6 * t + 3) / 6, t**2 / 2)


@lru_cache(maxsize=32)
def surface_function(nc: int, ny: int, friction: bool = True, offset: int = 0, size: int | None = None) -> ca.Function:
    """MX Function (xy[2], data) -> (z, dz_dx, dz_dy, mu) at one point, of a grid of size class
    nc x ny (`Surface.key`; the data's own nx <= nc points along x are used).

    ``data`` is a vector of ``size`` values (default: the data alone) holding `Surface.data`
    from index ``offset`` on: a composed model passes its whole parameter vector, the data
    after the car's parameters. Each coefficient and friction is read at an index computed
    from the point (CasADi's parametric indexing ``data[k]``), so the generated code reads
    the caller's vector in place: no copy of the data, whatever their size. The data input
    is not differentiated (``is_diff_in``; module docstring).
    """
    ncoef = (nc + 2) * ny
    need = offset + HEAD + ncoef + (nc * ny if friction else 0)
    size = need if size is None else int(size)
    if size < need:
        raise ParameterError(f"road grid: a data vector of {size} values cannot hold {need - offset} from {offset} on")
    q, data = ca.MX.sym("q", 2), ca.MX.sym("data", size)
    x0, dx, y0, dy, n, mu0 = (data[offset + k] for k in range(HEAD))
    ix = ca.fmin(ca.fmax((q[0] - x0) / dx, 0.0), n - 1.0)
    iy = ca.fmin(ca.fmax((q[1] - y0) / dy, 0.0), ny - 1.0)
    i = ca.fmin(ca.floor(ix), n - 2.0)
    j = ca.fmin(ca.floor(iy), ny - 2.0)
    t, s = ix - i, iy - j
    w, dw = _basis(t), _basis_slope(t)
    cols = []
    for jj in (j, j + 1):
        base = offset + HEAD + i + (nc + 2) * jj
        c = [data[base + k] for k in range(4)]
        cols.append((sum(wk * ck for wk, ck in zip(w, c)), sum(wk * ck for wk, ck in zip(dw, c))))
    z = (1 - s) * cols[0][0] + s * cols[1][0]
    dz_di = (1 - s) * cols[0][1] + s * cols[1][1]
    dz_dj = cols[1][0] - cols[0][0]
    inside_x = ca.logic_and(q[0] >= x0, q[0] <= x0 + (n - 1) * dx)
    inside_y = ca.logic_and(q[1] >= y0, q[1] <= y0 + (ny - 1) * dy)
    if friction:
        m0 = offset + HEAD + ncoef + i + nc * j
        m = [[data[m0 + a + nc * b] for b in (0, 1)] for a in (0, 1)]
        mu = (1 - t) * ((1 - s) * m[0][0] + s * m[0][1]) + t * ((1 - s) * m[1][0] + s * m[1][1])
    else:
        mu = mu0
    return ca.Function("road_point", [q, data], [z, ca.if_else(inside_x, dz_di / dx, 0.0),
                                                 ca.if_else(inside_y, dz_dj / dy, 0.0), mu],
                       ["xy", "data"], ["z", "dz_dx", "dz_dy", "mu"], {"is_diff_in": [True, False]})  # fmt: skip


def even_grid(start: float, end: float, step: float, what: str) -> np.ndarray:
    """Points from ``start`` to ``end`` (m) at most ``step`` apart, at least 4."""
    if not (np.isfinite(start) and np.isfinite(end) and end > start):
        raise ParameterError(f"{what}: the road's end must lie after its start, got {start} .. {end} m")
    if not (np.isfinite(step) and step > 0):
        raise ParameterError(f"{what}: the grid step must be a positive number of metres, got {step!r}")
    n = max(int(np.ceil((end - start) / step - 1e-9)) + 1, 4)
    if n > 2_000_001:
        raise ParameterError(f"{what}: {n} grid points along the road; give a larger step or a shorter road")
    return np.linspace(start, end, n)
