"""Where a variable-DOF run switches a mode (runtime/integrate/events.py, steps 1-3).

- `check_grid`: the output times, segment bounds and check points (at most ``event_step``
  apart) on which the guards are evaluated;
- `first_switch`: the first guard crossing of a batch of check points;
- `EventLocator`: one thread's guard maps (the guards at n points in one buffered call)
  and the locating integrator, and the Illinois method that brackets a crossing to
  ``time_tol``.

A rolling wheel's guard is mu N - |F| (eq 10), a slipping wheel's sigma vs (sigma the sign
of its sliding velocity since the release); a guard at or below zero has crossed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from vehicle_eom.runtime.integrate.buffered import BufferedCall
from vehicle_eom.runtime.integrate.functions import BoundedCache, ModelFunctions
from vehicle_eom.runtime.integrate.idas import idas_integrator, idas_options
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.integrate.plan import Plan, pieces_u
from vehicle_eom.runtime.model import Model


def inputs_at(man, t) -> np.ndarray:
    """The values of the maneuvers ``man`` at time ``t``."""
    return np.array([float(mv.piece_at(t).value(t)) for mv in man])


@dataclass(frozen=True)
class CheckGrid:
    """The points a variable-DOF run checks its guards at (sorted), and what each one is."""

    bounds: list  # segment bounds, then t_end
    t: np.ndarray  # check times
    is_out: list  # check point k is an output time
    is_break: list  # check point k is an input breakpoint
    U: np.ndarray  # the inputs there (mode rows are set per batch)


def check_grid(plan: Plan, event_step: float, max_chunk: float) -> CheckGrid:
    """Every output time exactly, every segment bound, and check points at most ``event_step`` apart."""
    t0, t_end, t_out, breaks = plan.t0, plan.t_end, plan.t_out, plan.breaks.tolist()
    n_chk = max(1, int(math.ceil((t_end - t0) / event_step - 1e-9)))
    bounds = [seg.start for seg in plan.segments(max_chunk)] + [t_end]
    tol = 1e-9 * max(1.0, abs(t_end))

    def apart(a, b):  # points of a farther than tol from every point of b
        if not len(b):
            return a
        b = np.sort(b)
        i = np.clip(np.searchsorted(b, a), 1, len(b) - 1) if len(b) > 1 else np.zeros(len(a), int)
        d = np.minimum(np.abs(a - b[i]), np.abs(a - b[np.maximum(i - 1, 0)]))
        return a[d > tol]

    bnd = np.array(bounds)
    extra = np.concatenate([apart(np.linspace(t0, t_end, n_chk + 1), bnd), bnd])
    extra = apart(extra, t_out)
    t_chk = np.concatenate([t_out, extra])
    order = np.argsort(t_chk, kind="stable")
    t_chk = t_chk[order]
    is_out = (order < len(t_out)).tolist()
    is_break = np.isin(np.round(t_chk, 9), np.round(np.array(breaks), 9)).tolist()
    U_chk = np.vstack([mv(t_chk) for mv in plan.maneuvers])
    return CheckGrid(bounds, t_chk, is_out, is_break, U_chk)


def first_switch(VS, MARG, modes, sigma):
    """(grid index, wheels) of the first guard crossing in a batch, or None.

    ``sigma`` of a slipping wheel whose sign is not known yet is set in place from the
    first point where its sliding velocity is not zero.
    """
    n = VS.shape[1]
    best = None
    for k in range(4):
        if modes[k] == 1:
            idx = np.flatnonzero(MARG[k] < 0)
        else:
            s = sigma[k]
            if s == 0:
                nz = np.flatnonzero(np.abs(VS[k]) > 1e-9)
                if not len(nz):
                    continue
                s = math.copysign(1.0, VS[k, nz[0]])
                idx = nz[0] + np.flatnonzero(s * VS[k, nz[0] :] <= 0)
                sigma[k] = s
            else:
                idx = np.flatnonzero(s * VS[k] <= 0)
        if len(idx):
            if best is None or idx[0] < best[0]:
                best = (int(idx[0]), [k])
            elif idx[0] == best[0]:
                best[1].append(k)
    return best if best is not None and best[0] < n else None


class EventLocator:
    """One thread's guard evaluation and event location of a variable-DOF model.

    Parameters
    ----------
    model : Model
    functions : ModelFunctions
        This thread's Functions of the model (the DAE and the guards).
    options : SolverOptions
        The run's solver options (tolerances of the locating integrator; cache size).
    time_tol : float
        Width of the final bracket of a located switching time (s).
    """

    def __init__(self, model: Model, functions: ModelFunctions, options: SolverOptions, time_tol: float):
        self.model = model
        self.functions = functions
        self.options = options
        self.time_tol = time_tol
        self._maps = BoundedCache(options.cache_size)
        self._locator: ca.Function | None = None

    def guards(self, t, x, z, u, p):
        """(vs, margin) per wheel at one point: sliding velocity, mu N - |F|."""
        vs, margin = self.functions.guards()(t, x, z, u, p)
        return np.array(vs).ravel(), np.array(margin).ravel()

    def contact_map(self, n: int):
        """The guards at n time points in one buffered call: (t, X, Z, U, p) -> [VS, MARGIN]."""

        def build():
            fmap = self.functions.guards().map("guard_map", "serial", n, [4], [])
            names = [fmap.name_in(i) for i in range(5)]
            outs = [fmap.name_out(0), fmap.name_out(1)]
            call = BufferedCall(fmap, names, outs)
            return lambda *a: [call(**dict(zip(names, a)))[o] for o in outs]

        return self._maps.get(n, build)

    def locator(self) -> ca.Function:
        """IDAS over a variable length H: the run DAE in tau = (t - t_a) / H, tau in [0, 1], u = [u; H]."""
        if self._locator is None:
            dae = self.functions.dae()
            nu = dae.size1_in(4)
            tau, x, z = ca.MX.sym("t"), ca.MX.sym("x", self.model.nx), ca.MX.sym("z", self.model.nz)
            p, uh = ca.MX.sym("p", dae.size1_in(3)), ca.MX.sym("u", nu + 1)
            H = uh[nu]
            out = dae(H * tau, x, z, p, uh[:nu])
            fn = ca.Function(
                "scaled_dae", [tau, x, z, p, uh], [H * out[0], out[1], ca.MX(0, 1), ca.MX(0, 1)],
                ["t", "x", "z", "p", "u"], ["ode", "alg", "quad", "zero"],
            )  # fmt: skip
            opts = idas_options(self.model, self.options, calc_ic=False, step0=1e-5)
            self._locator = idas_integrator("idas_locate", fn, (0.0, 1.0), opts)
        return self._locator

    def guard_at(self, ta, H, xa, za, p, man, modes, sigma, k):
        """Integrate from ta over H with the modes held; return (x, guard of wheel k)."""
        res = self.locator()(x0=xa, z0=za, p=p, u=np.append(pieces_u(man, ta, ta), H))
        x, z = np.array(res["xf"]).ravel(), np.array(res["zf"]).ravel()
        vs, margin = self.guards(ta + H, x, z, inputs_at(man, ta + H), p)
        g = margin[k] if modes[k] == 1 else sigma[k] * vs[k]
        return x, float(g)

    def locate(self, ta, tb, xa, za, p, man, modes, sigma, k, gb):
        """Illinois (modified regula falsi) on the guard of wheel k in (ta, tb]: (t, x, guard, bracket width)."""
        tol = self.time_tol
        u_a = inputs_at(man, ta)
        vs, margin = self.guards(ta, xa, za, u_a, p)
        ga = float(margin[k] if modes[k] == 1 else sigma[k] * vs[k])
        lo, hi, g_lo, g_hi = 0.0, tb - ta, ga, float(gb)
        x_hi = None
        side = 0
        if not g_lo > 0:  # the guard was zero at the bracket's start (just switched): bisect
            g_lo = abs(g_hi) + 1e-30
        for _ in range(200):
            if hi - lo <= tol:
                break
            c = (lo * g_hi - hi * g_lo) / (g_hi - g_lo) if g_hi != g_lo else 0.5 * (lo + hi)
            c = min(max(c, lo + 0.1 * tol), hi - 0.1 * tol)
            x_c, g_c = self.guard_at(ta, c, xa, za, p, man, modes, sigma, k)
            if g_c > 0:
                lo, g_lo = c, g_c
                if side == -1:
                    g_hi *= 0.5
                side = -1
            else:
                hi, g_hi, x_hi = c, g_c, x_c
                if side == 1:
                    g_lo *= 0.5
                side = 1
        if x_hi is None:
            x_hi, g_hi = self.guard_at(ta, hi, xa, za, p, man, modes, sigma, k)
        return ta + hi, x_hi, float(g_hi), hi - lo
