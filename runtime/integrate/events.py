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
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from vehicle_eom.derive.corners import WHEELS
from vehicle_eom.runtime.arguments import annotated_kinds, check_fields
from vehicle_eom.runtime.errors import ModelFileError, ParameterError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Maneuver, Piece
from vehicle_eom.runtime.integrate.event_location import CheckGrid, EventLocator, check_grid, first_switch, inputs_at
from vehicle_eom.runtime.integrate.interrupts import reraise_interrupt
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.integrate.plan import pieces_u
from vehicle_eom.runtime.integrate.segments import tiled
from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.model import Model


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
        check_fields(self, annotated_kinds(EventOptions))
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


@dataclass
class _ModeRun:
    """A variable-DOF run in progress: where it is, its modes, and what it has recorded."""

    t: float
    x: np.ndarray
    modes: np.ndarray
    #: sign of vs of a slipping wheel since its release (0: not yet known)
    sigma: np.ndarray = field(default_factory=lambda: np.zeros(4))
    ts: list = field(default_factory=list)
    xs: list = field(default_factory=list)
    zs: list = field(default_factory=list)
    history: list = field(default_factory=list)
    events: list = field(default_factory=list)
    failure: object = None

    @classmethod
    def start(cls, t0: float, x0: np.ndarray, modes0, nz: int) -> _ModeRun:
        modes = np.array(modes0, dtype=int)
        run = cls(t0, x0.copy(), modes, ts=[t0], xs=[x0.copy()], zs=[np.full(nz, np.nan)])
        run.history = [[(t0, int(modes[k]))] for k in range(4)]
        return run

    def release(self, k: int, t: float, guard: float, width: float) -> None:
        self.modes[k], self.sigma[k] = 0, 0.0
        self.events.append(Event(t, k + 1, "release", guard, width))
        self.history[k].append((t, 0))

    def record(self, batch: SimpleNamespace, keep: int, chk: CheckGrid, nz: int) -> None:
        """Keep the first ``keep`` points of a batch that are output times."""
        for j in range(keep):
            if chk.is_out[batch.idx[j]]:
                self.ts.append(batch.grid[j])
                self.xs.append(batch.X[:, j])
                self.zs.append(np.full(nz, np.nan) if chk.is_break[batch.idx[j]] else batch.Z[:, j])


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

    def new_thread_state(self) -> SimpleNamespace:
        """A thread's caches, with its `EventLocator` (guard maps, the locating integrator)."""
        st = super().new_thread_state()
        st.events = EventLocator(self.model, st.functions, self.options, self.events.time_tol)
        return st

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

    def guards(self, t, x, z, u, p):
        """(vs, margin) per wheel at one point: sliding velocity, mu N - |F|."""
        return self.thread_state.events.guards(t, x, z, u, p)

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
        return inputs_at(self._with_modes(list(plan.maneuvers), self.events.modes0), plan.t0)

    def integrate_run(self, plan, p, x0, outputs=None, progress=None):
        """Integrate with mode switching: hold the modes, check the guards, locate, switch, restart."""
        ev = self.events
        chk = check_grid(plan, ev.event_step, self.options.max_chunk)
        base = list(plan.maneuvers)
        run = _ModeRun.start(plan.t0, x0, ev.modes0, self.model.nz)
        while run.t < plan.t_end - 1e-12:
            man = self._with_modes(base, run.modes)
            z_cur = self._restart(run, man, p)
            if z_cur is None:
                continue
            batch = self._hold_modes(run, chk, man, z_cur, p)
            hit = batch.hit
            run.record(batch, batch.n if hit is None else hit[0], chk, self.model.nz)
            if hit is None:
                if run.failure is not None:
                    break
                run.t, run.x = float(batch.grid[batch.n - 1]), batch.X[:, batch.n - 1]
                if progress is not None:
                    progress(run.t)
                continue
            self._switch(run, batch, z_cur, man, base, p)
            if len(run.events) > ev.max_events:
                run.failure = (run.t, RuntimeError(f"more than {ev.max_events} mode switches (chattering?)"))
                break
            if progress is not None:
                progress(run.t)
        return (
            self._mode_solution(run, plan, base, p, outputs),
            run.failure,
            {
                "what": f"the variable-DOF run (modes {run.modes.tolist()}) failed",
                "hint": "Try tighter tolerances, a larger engage_margin, or check the inputs and parameters",
            },
        )

    def _restart(self, run: _ModeRun, man, p):
        """Consistent z at a (re)start, or None when a guard is violated there already (then
        the wheel is released at once, e.g. a start on ice); sets the sign of a slipping
        wheel's sliding velocity when it becomes known."""
        u_cur = inputs_at(man, run.t)
        z_cur = self.consistent_z(run.t, run.x, u_cur, p)
        vs, margin = self.guards(run.t, run.x, z_cur, u_cur, p)
        now = [k for k in range(4) if run.modes[k] == 1 and margin[k] < 0]
        if now:
            run.release(now[0], run.t, float(margin[now[0]]), 0.0)
            return None
        for k in range(4):
            if run.modes[k] == 0 and run.sigma[k] == 0 and abs(vs[k]) > 1e-9:
                run.sigma[k] = math.copysign(1.0, vs[k])
        return z_cur

    def _hold_modes(self, run: _ModeRun, chk: CheckGrid, man, z_cur, p) -> SimpleNamespace:
        """Integrate with the modes held to the next segment bound (or, after a switch, to the
        next check point) and find the first guard crossing there (``hit``, or None)."""
        eps = 1e-12
        t_cur, t_chk = run.t, chk.t
        b = next(bb for bb in chk.bounds if bb > t_cur + 1e-12)
        k0 = int(np.searchsorted(t_chk, t_cur + eps, side="right"))  # first check point after t_cur
        k1 = int(np.searchsorted(t_chk, b - eps, side="left"))  # first at or after b (b itself)
        on_grid = k0 > 0 and abs(t_chk[k0 - 1] - t_cur) < eps
        if not on_grid:  # after a switch: one step to the next check point, so that the
            k1 = k0  # cached integrators keep serving the regular grid
        grid = t_chk[k0 : k1 + 1].tolist()
        rel = (t_chk[k0 : k1 + 1] - t_cur).round(12).tolist()
        u = pieces_u(man, t_cur, t_cur)
        try:
            if on_grid:
                X, Z = self.integrate((0.0, *rel), run.x, z_cur, p, tiled(u, len(rel)))
            else:
                res = self.thread_state.events.locator()(x0=run.x, z0=z_cur, p=p, u=np.append(u, rel[0]))
                X, Z = np.array(res["xf"]), np.array(res["zf"])
        except RuntimeError as err:
            reraise_interrupt(err)
            X, Z, run.failure = self._stepwise(run.x, z_cur, p, man, rel, t_cur, err)
        batch = SimpleNamespace(X=X, Z=Z, n=X.shape[1], grid=grid, idx=list(range(k0, k1 + 1)), hit=None)
        if batch.n:
            tg = np.array(grid[: batch.n])
            if on_grid:  # the driver's inputs at the check points, evaluated once per run
                U = chk.U[:, k0 : k0 + batch.n].copy()
                U[self._mode_index] = run.modes[:, None]
            else:
                U = np.vstack([mv(tg) for mv in man])
            contact_map = self.thread_state.events.contact_map(batch.n)
            batch.VS, batch.MARG = (np.array(v) for v in contact_map(tg[None, :], X, Z, U, p))
            batch.hit = first_switch(batch.VS, batch.MARG, run.modes, run.sigma)
        return batch

    def _switch(self, run: _ModeRun, batch: SimpleNamespace, z_cur, man, base, p) -> None:
        """Locate every wheel whose guard crossed in the batch's interval and switch the earliest."""
        j, wheels = batch.hit
        modes, sigma, grid = run.modes, run.sigma, batch.grid
        ta = run.t if j == 0 else grid[j - 1]
        xa = run.x if j == 0 else batch.X[:, j - 1]
        za = z_cur if j == 0 else batch.Z[:, j - 1]
        located = []
        for k in wheels:
            g_b = batch.MARG[k, j] if modes[k] == 1 else sigma[k] * batch.VS[k, j]
            located.append((*self.thread_state.events.locate(ta, grid[j], xa, za, p, man, modes, sigma, k, g_b), k))
        t_star, x_star, g_star, width, k = min(located, key=lambda r: r[0])
        run.failure = None  # whatever failed lies after the switch, which is integrated again
        run.t, run.x = t_star, x_star
        if modes[k] == 1:
            run.release(k, t_star, g_star, width)
            return
        trial = modes.copy()
        trial[k] = 1
        u_t = inputs_at(self._with_modes(base, trial), t_star)
        x_t = self.project(t_star, x_star, u_t, p, trial)
        z_t = self.consistent_z(t_star, x_t, u_t, p)
        _, F, Fm, _ = self.functions.contact()(t_star, x_t, z_t, u_t, p)
        if float(F[k]) <= (1 - self.events.engage_margin) * float(Fm[k]):
            run.modes, run.x = trial, x_t
            run.events.append(Event(t_star, k + 1, "engage", g_star, width))
            run.history[k].append((t_star, 1))
        else:
            sigma[k] = -sigma[k]
            run.events.append(Event(t_star, k + 1, "engage refused", g_star, width))

    def _mode_solution(self, run: _ModeRun, plan, base, p, outputs):
        """The run's Solution, with each wheel's mode history as its mode input and the switches in its meta."""
        final = list(base)
        for k, idx in enumerate(self._mode_index):
            final[idx] = ModeHistory(tuple(run.history[k]))
        sol = self.solution(np.array(run.ts), np.column_stack(run.xs), final, p, np.column_stack(run.zs), names=outputs)
        sol.meta["breakpoints"] = plan.breaks.tolist()
        sol.meta["events"] = [e.as_dict() for e in run.events]
        return sol
