"""A variable number of degrees of freedom: rolling constraints that engage and release.

A variable-DOF variant (``a1-mf-vdof``, ``a2-mf-vdof``; `derive.casadi_export`) has,
per wheel, a mode input: rolling (1), where the constraint vs_i = 0 holds (vs_i is the
sliding velocity of the contact point along the wheel's heading, r_w dgamma_i/dt minus
the contact point's forward velocity) and the longitudinal tyre force is the
constraint's multiplier lambda_i; or slipping (0), where the wheel spins freely and the
slip law gives the force. The number of DOF is 12 minus the number of rolling wheels.

`VariableDofSimulator` switches the modes itself; CasADi's IDAS interface in 3.8 does not
report events, so they are found here:

1. integrate with the modes held, on the output times plus a check grid of at most
   ``event_step`` (default 10 ms, finer than the internal steps of IDAS here, about 30 ms);
2. evaluate the guards at every point: a rolling wheel releases when the force it needs,
   with its lateral force, leaves the friction circle of eq 10,
   g_i = mu N_i - sqrt(lambda_i^2 + Fy_i^2) < 0; a slipping wheel engages when its sliding
   velocity crosses zero, g_i = sigma_i vs_i <= 0 with sigma_i the sign of vs_i since the
   release;
3. locate the first crossing by the Illinois method on re-integrations from the last
   check point before it, to ``time_tol`` (default 1e-6 s);
4. switch the mode and restart IDAS there. Positions and free velocities are continuous:
   a release needs no change; at an engagement vs_i is zero to the located tolerance,
   and the velocities are projected onto the constraint with the plastic (mass-weighted)
   impulse dq' = -M^-1 J^T (J M^-1 J^T)^-1 J q', which never adds kinetic energy.

No chattering (hysteresis): a wheel engages only if the force it would need right after
engaging is inside the friction circle with a margin, sqrt(lambda^2 + Fy^2) <=
(1 - engage_margin) mu N (default margin 5 %); otherwise it stays slipping and its
sliding velocity changes sign. A rolling wheel releases only at the circle itself, so
after an engagement its force has to grow by the margin before it can release again.
``max_events`` bounds the number of switches of one run.

The run's switches are in ``Solution.meta["events"]`` (time, wheel, kind, guard value)
and the outputs mode1..mode4 and n_dof hold the modes over time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from vehicle_eom.runtime.errors import ModelFileError, ParameterError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Maneuver, Piece
from vehicle_eom.runtime.integrate.buffered import BufferedCall
from vehicle_eom.runtime.integrate.functions import BoundedCache
from vehicle_eom.runtime.integrate.idas import idas_integrator, idas_options
from vehicle_eom.runtime.integrate.interrupts import reraise_interrupt
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.integrate.plan import pieces_u
from vehicle_eom.runtime.integrate.segments import tiled
from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.model import Model

WHEELS = (1, 2, 3, 4)


@dataclass(frozen=True, kw_only=True)
class EventOptions:
    """Event detection and switching settings of a variable-DOF run.

    Parameters
    ----------
    event_step : float
        Longest interval between two guard checks (s); the output times are checked too.
    time_tol : float
        Width of the final bracket of a located switching time (s).
    engage_margin : float
        Hysteresis: a slipping wheel engages only if the force it would need is at most
        (1 - engage_margin) mu N.
    max_events : int
        Most switches in one run; more is reported as an error (chattering).
    modes0 : tuple of int
        Each wheel's mode at the start (1 rolling, 0 slipping); the trimmed start puts
        rolling wheels on their constraint.
    """

    event_step: float = 0.01
    time_tol: float = 1e-6
    engage_margin: float = 0.05
    max_events: int = 500
    modes0: tuple = (1, 1, 1, 1)

    def __post_init__(self):
        for name in ("event_step", "time_tol"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"event option {name} must be a positive number, got {v!r}")
        if not 0 <= self.engage_margin < 1:
            raise ParameterError(f"event option engage_margin must be in [0, 1), got {self.engage_margin!r}")
        if self.max_events < 1:
            raise ParameterError("event option max_events must be >= 1")
        modes = tuple(self.modes0)
        if len(modes) != 4 or any(m not in (0, 1) for m in modes):
            raise ParameterError(f"event option modes0 must be four values 0 or 1, got {self.modes0!r}")


@dataclass(frozen=True)
class ModeHistory(Maneuver):
    """Piecewise-constant mode of one wheel: ``changes`` is ((t, mode), ...), first at t0."""

    changes: tuple
    kind = "modes"

    def _pieces(self):
        return [Piece(t, float(m)) for t, m in self.changes]


@dataclass
class Event:
    t: float
    wheel: int
    kind: str  # "release", "engage" or "engage refused"
    guard: float  # the guard's value at the located time
    bracket: float  # width of the final bracket (s)

    def as_dict(self) -> dict:
        return {"t": self.t, "wheel": self.wheel, "kind": self.kind, "guard": self.guard, "bracket": self.bracket}


class VariableDofSimulator(Simulator):
    """Run a variable-DOF variant, switching each wheel between rolling and slipping.

    Parameters
    ----------
    model : Model
        A ``-vdof`` variant.
    options : SolverOptions, optional
    events : EventOptions, optional
    """

    #: every (re)start is given consistent z (solved here), so IDAS's own initial-condition
    #: search, which can fail its line search on an already consistent start, is skipped
    calc_ic = False

    def __init__(self, model: Model, options: SolverOptions | None = None, events: EventOptions | None = None):
        if not model.variable_dof:
            raise ModelFileError(
                f"variant {model.variant} has a fixed number of DOF; use its '-vdof' variant "
                f"(e.g. a1-mf-vdof) for --dof variable"
            )
        super().__init__(model, options)
        self.events = events or EventOptions()
        ui = {n: k for k, n in enumerate(model.input_names)}
        self._mode_index = [ui[f"mode{i}"] for i in WHEELS]

    # ------------------------------------------------------------------ building (per thread)
    def _event_cache(self):
        st = self.thread_state
        if not hasattr(st, "guard_maps"):
            st.guard_maps = BoundedCache(self.options.cache_size)
            st.locator = None
        return st

    def _contact_map(self, n: int):
        """The guards at n time points in one buffered call: (t, X, Z, U, p) -> [VS, MARGIN]."""

        def build():
            fmap = self.functions.guards().map("guard_map", "serial", n, [4], [])
            names = [fmap.name_in(i) for i in range(5)]
            outs = [fmap.name_out(0), fmap.name_out(1)]
            call = BufferedCall(fmap, names, outs)
            return lambda *a: [call(**dict(zip(names, a)))[o] for o in outs]

        return self._event_cache().guard_maps.get(n, build)

    def _locator(self) -> ca.Function:
        """IDAS over a variable length H: the run DAE in tau = (t - t_a) / H, tau in [0, 1], u = [u; H]."""
        st = self._event_cache()
        if st.locator is None:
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
            st.locator = idas_integrator("idas_locate", fn, (0.0, 1.0), opts)
        return st.locator

    def _stepwise(self, x, z, p, man, rel, t_a, err):
        """Integrate from t_a one relative grid interval at a time, up to the first failure."""
        cols_x, cols_z = [], []
        prev = 0.0
        for g in rel:
            u = pieces_u(man, t_a, t_a + prev)
            try:
                X, Z = self.integrate((0.0, g - prev), x, z, p, u[:, None])
            except RuntimeError as err2:
                reraise_interrupt(err2)
                X = np.column_stack(cols_x) if cols_x else np.zeros((len(x), 0))
                Z = np.column_stack(cols_z) if cols_z else np.zeros((len(z), 0))
                return X, Z, (t_a + prev, err2)
            x, z = X[:, -1], Z[:, -1]
            cols_x.append(x)
            cols_z.append(z)
            prev = g
        return np.column_stack(cols_x), np.column_stack(cols_z), None

    # ------------------------------------------------------------------ helpers
    def _with_modes(self, man: list[Maneuver], modes) -> list[Maneuver]:
        out = list(man)
        for k, idx in enumerate(self._mode_index):
            out[idx] = Constant(float(modes[k]))
        return out

    def _u(self, man, t):
        return np.array([float(mv.piece_at(t).value(t)) for mv in man])

    def guards(self, t, x, z, u, p):
        """(vs, margin) per wheel at one point: sliding velocity, mu N - |F|."""
        vs, margin = self.functions.guards()(t, x, z, u, p)
        return np.array(vs).ravel(), np.array(margin).ravel()

    def project(self, t, x, u, p, modes) -> np.ndarray:
        """Velocities projected onto the rolling constraints of ``modes`` (plastic impulse)."""
        rolling = [k for k in range(4) if modes[k] == 1]
        if not rolling:
            return x
        nq = len(self.model.coordinates)
        z0 = np.zeros(self.model.nz)
        vs, _, _, J = self.functions.contact()(t, x, z0, u, p)
        J = np.array(J)[rolling]
        vs = np.array(vs).ravel()[rolling]
        M = self.model.mass_forcing(t, x, u, p)[0][:nq, :nq]
        MiJt = np.linalg.solve(M, J.T)
        nu = np.linalg.solve(J @ MiJt, -vs)
        x = x.copy()
        x[nq : 2 * nq] += MiJt @ nu
        return x

    # ------------------------------------------------------------------ running
    def check_plan(self, plan, inputs: dict) -> None:
        super().check_plan(plan, inputs)
        given = sorted(set(inputs) & {f"mode{i}" for i in WHEELS})
        if given:
            raise ParameterError(
                f"input(s) {given} are switched by the event handling of a variable-DOF run; "
                f"give only {', '.join(self.model.driver_inputs)}, or use Simulator for prescribed modes"
            )

    def start_inputs(self, plan) -> np.ndarray:
        """The inputs at t0 with each wheel in its starting mode (`EventOptions.modes0`)."""
        return self._u(self._with_modes(list(plan.maneuvers), self.events.modes0), plan.t0)

    def _check_grid(self, plan):
        """(segment bounds, check times, which are output times, which are breakpoints, driver inputs there)."""
        ev = self.events
        t0, t_end, t_out, breaks = plan.t0, plan.t_end, plan.t_out, plan.breaks.tolist()
        n_chk = max(1, int(math.ceil((t_end - t0) / ev.event_step - 1e-9)))
        bounds = [seg.start for seg in plan.segments(self.options.max_chunk)] + [t_end]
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
        # every output time exactly, every segment bound, and check points in between
        t_chk = np.concatenate([t_out, extra])
        order = np.argsort(t_chk, kind="stable")
        t_chk = t_chk[order]
        is_out = (order < len(t_out)).tolist()  # check point k is an output time
        is_break = np.isin(np.round(t_chk, 9), np.round(np.array(breaks), 9)).tolist()
        U_chk = np.vstack([mv(t_chk) for mv in plan.maneuvers])  # mode rows are set per batch
        return bounds, t_chk, is_out, is_break, U_chk

    def integrate_run(self, plan, p, x0, outputs=None, progress=None):
        """Integrate with mode switching: hold the modes, check the guards, locate, switch, restart."""
        m, ev = self.model, self.events
        t0, t_end = plan.t0, plan.t_end
        bounds, t_chk, is_out, is_break, U_chk = self._check_grid(plan)
        base = list(plan.maneuvers)
        modes = np.array(ev.modes0, dtype=int)
        x_cur = x0.copy()
        eps = 1e-12

        ts, xs, zs = [t0], [x_cur.copy()], [np.full(m.nz, np.nan)]
        history = [[(t0, int(modes[k]))] for k in range(4)]
        events: list[Event] = []
        sigma = np.zeros(4)  # sign of vs of a slipping wheel since its release (0: not yet known)
        t_cur = t0
        failure = None
        while t_cur < t_end - 1e-12:
            man = self._with_modes(base, modes)
            u_cur = self._u(man, t_cur)
            # a guard already violated at a (re)start switches at once (e.g. a start on ice)
            z_cur = self.consistent_z(t_cur, x_cur, u_cur, p)
            vs, margin = self.guards(t_cur, x_cur, z_cur, u_cur, p)
            now = [k for k in range(4) if modes[k] == 1 and margin[k] < 0]
            if now:
                k = now[0]
                modes[k], sigma[k] = 0, 0.0
                events.append(Event(t_cur, k + 1, "release", float(margin[k]), 0.0))
                history[k].append((t_cur, 0))
                continue
            for k in range(4):
                if modes[k] == 0 and sigma[k] == 0 and abs(vs[k]) > 1e-9:
                    sigma[k] = math.copysign(1.0, vs[k])
            b = next(bb for bb in bounds if bb > t_cur + 1e-12)
            k0 = int(np.searchsorted(t_chk, t_cur + eps, side="right"))  # first check point after t_cur
            k1 = int(np.searchsorted(t_chk, b - eps, side="left"))  # first at or after b (b itself)
            on_grid = k0 > 0 and abs(t_chk[k0 - 1] - t_cur) < eps
            if not on_grid:  # after a switch: one step to the next check point, so that the
                k1 = k0  # cached integrators keep serving the regular grid
            idx = list(range(k0, k1 + 1))
            grid = t_chk[k0 : k1 + 1].tolist()
            rel = (t_chk[k0 : k1 + 1] - t_cur).round(12).tolist()
            u = pieces_u(man, t_cur, t_cur)
            try:
                if on_grid:
                    X, Z = self.integrate((0.0, *rel), x_cur, z_cur, p, tiled(u, len(rel)))
                else:
                    res = self._locator()(x0=x_cur, z0=z_cur, p=p, u=np.append(u, rel[0]))
                    X, Z = np.array(res["xf"]), np.array(res["zf"])
            except RuntimeError as err:
                reraise_interrupt(err)
                X, Z, failure = self._stepwise(x_cur, z_cur, p, man, rel, t_cur, err)
            n = X.shape[1]
            hit = None
            if n:
                tg = np.array(grid[:n])
                if on_grid:  # the driver's inputs at the check points, evaluated once per run
                    U = U_chk[:, k0 : k0 + n].copy()
                    U[self._mode_index] = modes[:, None]
                else:
                    U = np.vstack([mv(tg) for mv in man])
                VS, MARG = (np.array(v) for v in self._contact_map(n)(tg[None, :], X, Z, U, p))
                hit = self._first_switch(VS, MARG, modes, sigma)
            keep = n if hit is None else hit[0]
            for j in range(keep):
                if is_out[idx[j]]:
                    ts.append(grid[j])
                    xs.append(X[:, j])
                    zs.append(np.full(m.nz, np.nan) if is_break[idx[j]] else Z[:, j])
            if hit is None:
                if failure is not None:
                    break
                t_cur, x_cur = float(grid[n - 1]), X[:, n - 1]
                if progress is not None:
                    progress(t_cur)
                continue
            j, wheels = hit
            ta = t_cur if j == 0 else grid[j - 1]
            xa = x_cur if j == 0 else X[:, j - 1]
            za = z_cur if j == 0 else Z[:, j - 1]
            # every wheel whose guard crossed in this interval is located; the earliest switches
            located = []
            for k in wheels:
                g_b = MARG[k, j] if modes[k] == 1 else sigma[k] * VS[k, j]
                located.append((*self._locate(ta, grid[j], xa, za, p, man, modes, sigma, k, g_b), k))
            t_star, x_star, g_star, width, k = min(located, key=lambda r: r[0])
            failure = None  # whatever failed lies after the switch, which is integrated again
            t_cur, x_cur = t_star, x_star
            if modes[k] == 1:
                modes[k], sigma[k] = 0, 0.0
                events.append(Event(t_star, k + 1, "release", g_star, width))
                history[k].append((t_star, 0))
            else:
                trial = modes.copy()
                trial[k] = 1
                man_t = self._with_modes(base, trial)
                u_t = self._u(man_t, t_star)
                x_t = self.project(t_star, x_star, u_t, p, trial)
                z_t = self.consistent_z(t_star, x_t, u_t, p)
                _, F, Fm, _ = self.functions.contact()(t_star, x_t, z_t, u_t, p)
                if float(F[k]) <= (1 - ev.engage_margin) * float(Fm[k]):
                    modes, x_cur = trial, x_t
                    events.append(Event(t_star, k + 1, "engage", g_star, width))
                    history[k].append((t_star, 1))
                else:
                    sigma[k] = -sigma[k]
                    events.append(Event(t_star, k + 1, "engage refused", g_star, width))
            if len(events) > ev.max_events:
                failure = (t_cur, RuntimeError(f"more than {ev.max_events} mode switches (chattering?)"))
                break
            if progress is not None:
                progress(t_cur)

        mode_man = [ModeHistory(tuple(history[k])) for k in range(4)]
        final = list(base)
        for k, idx in enumerate(self._mode_index):
            final[idx] = mode_man[k]
        sol = self.solution(np.array(ts), np.column_stack(xs), final, p, np.column_stack(zs), names=outputs)
        sol.meta["breakpoints"] = plan.breaks.tolist()
        sol.meta["events"] = [e.as_dict() for e in events]
        notes = {
            "what": f"the variable-DOF run (modes {modes.tolist()}) failed",
            "hint": "Try tighter tolerances, a larger engage_margin, or check the inputs and parameters",
        }
        return sol, failure, notes

    def _first_switch(self, VS, MARG, modes, sigma):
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

    def _guard_at(self, ta, H, xa, za, p, man, modes, sigma, k):
        """Integrate from ta over H with the modes held; return (x, guard of wheel k)."""
        res = self._locator()(x0=xa, z0=za, p=p, u=np.append(pieces_u(man, ta, ta), H))
        x, z = np.array(res["xf"]).ravel(), np.array(res["zf"]).ravel()
        vs, margin = self.guards(ta + H, x, z, self._u(man, ta + H), p)
        g = margin[k] if modes[k] == 1 else sigma[k] * vs[k]
        return x, float(g)

    def _locate(self, ta, tb, xa, za, p, man, modes, sigma, k, gb):
        """Illinois (modified regula falsi) on the guard of wheel k in (ta, tb]."""
        tol = self.events.time_tol
        u_a = self._u(man, ta)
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
            x_c, g_c = self._guard_at(ta, c, xa, za, p, man, modes, sigma, k)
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
            x_hi, g_hi = self._guard_at(ta, hi, xa, za, p, man, modes, sigma, k)
        return ta + hi, x_hi, float(g_hi), hi - lo
