"""Dynamic parameter identification from measured time series, with exact gradients.

The simulation of each experiment is written as one CasADi MX graph of the free
parameters: the trim (Newton rootfinder, differentiated by the implicit function
theorem), the chain of IDAS segment integrations, and the outputs at the measurement
times. Its Jacobian comes from IDAS forward sensitivities (no finite differences). The
weighted residuals r = (y_model - y_measured) / sigma are minimised by
scipy.optimize.least_squares (trust-region reflective, a Levenberg-Marquardt-type
method that honours bounds) in scaled parameters p / |p_nominal|.

Uncertainty: the covariance is (J^T J)^-1 at the optimum (the inverse Fisher
information), with sigma per signal either given or estimated from the residuals (then
the fit is repeated once with those weights). Standard errors, 95 % intervals, the
correlation matrix, and a warning naming parameter pairs with |correlation| > 0.95 or
a near-singular information matrix.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from vehicle_eom.runtime.errors import FitError, ParameterError
from vehicle_eom.runtime.inputs.data import Measurement
from vehicle_eom.runtime.inputs.params import bound_value
from vehicle_eom.runtime.integrate.functions import signals_function
from vehicle_eom.runtime.integrate.interrupts import reraise_interrupt
from vehicle_eom.runtime.integrate.plan import Plan
from vehicle_eom.runtime.integrate.segments import state_graph
from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.studies.fit_result import FitResult

CORRELATION_LIMIT = 0.95


@dataclass
class Experiment:
    """One measured run and the scenario that reproduces its inputs."""

    measurement: Measurement
    inputs: dict
    initial_speed: float
    name: str = ""


def _differentiable(sim: Simulator) -> Simulator:
    """The twin whose IDAS sensitivities use the full Newton matrix: compiled with second
    derivatives where a C compiler is found (3-4 times faster), else interpreted.

    With unit seeds and tight tolerances the Newton matrix without the second-order terms
    does not converge, so fits always use the full one.
    """
    from vehicle_eom.runtime.integrate.compiled import find_compiler

    if find_compiler() is not None:
        return sim.twin(compiled=True, second_order_correction=True)
    return sim.twin(compiled=False)


def trajectory_function(
    sim: Simulator, exp: Experiment, p_nominal: np.ndarray, free: list[str], allow_compiled: bool = False,
    states: tuple[str, ...] = (),
) -> ca.Function:
    """Function(p_free) -> model signals at the measurement times, stacked by signal, then the
    ``states`` named (e.g. ``z_c_dot``, which no output holds) at the same times.

    The simulator is replaced by its full-Newton-matrix twin (`_differentiable`) unless
    ``allow_compiled`` (its sensitivities then run as configured, see `local_sensitivities`).
    """
    pf, p, X, U = _state_graph(sim, exp, p_nominal, free, allow_compiled)
    m = sim.model
    t_meas = exp.measurement.t
    # outputs at the measurement times, with z = M^-1 f and the right-continuous inputs, as
    # one mapped call (one node in the graph, so its derivatives are built once)
    sel = [m.output_names.index(n) for n in exp.measurement.signals]
    Y = signals_function(m, sel).map("signals_map", "serial", len(t_meas), [3], [])(t_meas[None, :], X, U, p)
    if states:
        unknown = [n for n in states if n not in m.state_names]
        if unknown:
            raise ParameterError(f"states {unknown} are not states of {m.variant}; name some of {m.state_names}")
        Y = ca.vertcat(Y, X[[m.state_names.index(n) for n in states], :])
    return ca.Function("trajectory", [pf], [ca.vec(Y.T)], ["p_free"], ["y"])


def experiment_plan(sim: Simulator, exp: Experiment) -> Plan:
    """The plan of an experiment: its inputs, outputs at t = 0 and at the measurement times."""
    return sim.plan(exp.inputs, 0.0, 0.0, times=exp.measurement.t)


def _free_parameters(m, p_nominal: np.ndarray, free: list[str]):
    """(p_free symbol, the full parameter vector with the free entries replaced by it)."""
    pf = ca.MX.sym("p_free", len(free))
    p = ca.MX(ca.DM(p_nominal))
    for k, n in enumerate(free):
        p[m.parameter_names.index(n)] = pf[k]
    return pf, p


def _measured_columns(t_out: np.ndarray, t_meas: np.ndarray):
    """Columns of t_out at the measurement times: a slice where they are contiguous."""
    cols = np.searchsorted(t_out, t_meas)
    if len(cols) and np.array_equal(cols, np.arange(cols[0], cols[0] + len(cols))):
        return slice(int(cols[0]), int(cols[0]) + len(cols))
    return [int(c) for c in cols]


def _state_graph(sim, exp, p_nominal, free, allow_compiled):
    """(p_free symbol, full parameter vector, states at the measurement times, inputs there)."""
    sim = sim if allow_compiled else _differentiable(sim)
    pf, p = _free_parameters(sim.model, p_nominal, free)
    plan = experiment_plan(sim, exp)
    gear0, args0, _ = sim.initial_state_inputs(plan, p_nominal, exp.initial_speed)
    x0 = sim.initial_state_function(gear0)(p, args0["w0"], args0["u0"], args0["speed"])
    X = state_graph(sim, plan, p, x0)[:, _measured_columns(plan.t_out, exp.measurement.t)]
    return pf, p, X, plan.inputs_at(exp.measurement.t)


def state_sensitivities(
    sim: Simulator, exp: Experiment, p: np.ndarray, free: list[str], seeds: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States at the measurement times and their directional derivatives.

    Returns (X (nx, n_t), dX (nx, n_dir, n_t), inputs U (nu, n_t)) with
    dX[:, d] = sum_j dX/dp_j seeds[j, d] over the ``free`` parameters: the trim's
    derivatives from its implicit-function Jacobian, then IDAS forward sensitivities
    (`Simulator.state_sensitivities`).
    """
    plan = experiment_plan(sim, exp)
    X, dX = sim.state_sensitivities(plan, p, exp.initial_speed, free, seeds)
    cols = _measured_columns(plan.t_out, exp.measurement.t)
    return X[:, cols], dX[:, :, cols], plan.inputs_at(exp.measurement.t)


def check_max_iterations(max_iterations) -> int:
    """``max_iterations`` if it is a whole number >= 1, else a ParameterError naming the option."""
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)) or max_iterations < 1:
        raise ParameterError(
            f"--max-iterations (max_iterations) must be a whole number >= 1, got {max_iterations!r}; the default is 50"
        )
    return int(max_iterations)


def parse_bounds(text: str | None, free: list[str]) -> dict[str, tuple[float, float]]:
    """``alpha=0.1:10,q1=0:1e-4`` -> {name: (low, high)}."""
    out = {}
    if not text:
        return out
    for item in text.split(","):
        try:
            name, rng = item.split("=")
            lo, hi = (float(v) if v.strip() else math.inf * (1 if k else -1) for k, v in enumerate(rng.split(":")))
        except ValueError:
            raise ParameterError(f"--bounds: cannot read {item!r}; write name=low:high, e.g. alpha=0.1:10") from None
        if name.strip() not in free:
            raise ParameterError(f"--bounds: {name.strip()!r} is not a free parameter ({', '.join(free)})")
        if not lo < hi:
            raise ParameterError(f"--bounds: {name.strip()}: low {lo} must be below high {hi}")
        out[name.strip()] = (lo, hi)
    return out


class _Residuals:
    """The weighted residuals of all experiments and their Jacobian, one simulation per new point.

    ``theta`` is the scaled free parameters (p = theta * scale). Residuals alone are cheap;
    the Jacobian (IDAS forward sensitivities) is computed only when asked.
    """

    def __init__(self, sims, experiments, p0, free, scale, progress):
        self.free, self.scale, self.progress = free, scale, progress
        trajs = [trajectory_function(s, e, p0, free) for s, e in zip(sims, experiments)]
        thetas = ca.MX.sym("theta", len(free))
        Yall = ca.vertcat(*[tr(thetas * ca.DM(scale)) for tr in trajs])
        self.F_y = ca.Function("y", [thetas], [Yall])
        self.F_j = ca.Function("j", [thetas], [ca.jacobian(Yall, thetas)])
        self.meas = np.concatenate(
            [np.concatenate([e.measurement.signals[n] for n in e.measurement.signals]) for e in experiments]
        )
        labels = [
            (k, n)
            for k, e in enumerate(experiments)
            for n in e.measurement.signals
            for _ in range(len(e.measurement.t))
        ]
        self.label_idx = {
            key: np.array([i for i, lab in enumerate(labels) if lab == key]) for key in sorted(set(labels))
        }
        self.given = {(k, n): e.measurement.sigma[n] for k, e in enumerate(experiments) for n in e.measurement.signals}
        self.sigma = {
            key: (self.given[key] if math.isfinite(self.given[key]) else max(1e-12, 0.01 * np.abs(self.meas[ix]).max()))
            for key, ix in self.label_idx.items()
        }
        self.counter = {"sim": 0, "sens": 0, "it": 0}
        self.cache: dict = {}
        self.W = self.weights()

    def _call(self, fn, theta, what):
        try:
            return np.array(fn(theta))
        except RuntimeError as err:
            reraise_interrupt(err)
            raise FitError(
                f"a simulation failed during the fit ({what}) at {dict(zip(self.free, theta * self.scale))}: "
                f"{str(err).strip().splitlines()[-1]}"
            ) from err

    def evaluate(self, theta, jacobian=False):
        """(outputs at the measured times, their Jacobian in theta or None)."""
        key = theta.tobytes()
        if self.cache.get("key") != key:
            self.cache = {"key": key}
        if "y" not in self.cache:
            self.counter["sim"] += 1
            self.cache["y"] = self._call(self.F_y, theta, "simulation").ravel()
        if jacobian and "J" not in self.cache:
            self.counter["sens"] += 1
            self.cache["J"] = self._call(self.F_j, theta, "sensitivities")
        return self.cache["y"], self.cache.get("J")

    def weights(self) -> np.ndarray:
        w = np.empty(len(self.meas))
        for key, ix in self.label_idx.items():
            w[ix] = 1.0 / self.sigma[key]
        return w

    def fun(self, theta):
        y, _ = self.evaluate(theta)
        r = (y - self.meas) * self.W
        self.counter["it"] += 1
        self.progress(
            f"  evaluation {self.counter['it']:3d}: cost {0.5 * r @ r:.6g}  "
            + ", ".join(f"{n}={v:.6g}" for n, v in zip(self.free, theta * self.scale))
        )
        return r

    def jac(self, theta):
        _, J = self.evaluate(theta, jacobian=True)
        return J * self.W[:, None]

    @property
    def estimates_sigma(self) -> bool:
        return any(not math.isfinite(v) for v in self.given.values())

    def estimate_sigma(self, theta) -> None:
        """Noise levels not given: the RMS residual of each signal at ``theta``."""
        y, _ = self.evaluate(theta)
        meas = self.meas
        dof = max(1, len(meas) - len(self.free))
        for key, ix in self.label_idx.items():
            if not math.isfinite(self.given[key]):
                rms = math.sqrt(np.sum((y[ix] - meas[ix]) ** 2) / max(1.0, len(ix) * dof / len(meas)))
                self.sigma[key] = max(rms, 1e-12)


def _scaled_box(model, free, p0, bounds):
    """(indices, scale, lower, upper, start) of the scaled free parameters within their bounds."""
    names = model.parameter_names
    idx = [names.index(n) for n in free]
    scale = np.array([abs(p0[j]) if p0[j] != 0 else 1.0 for j in idx])
    table = {e["name"]: e for e in model.manifest["parameters"]}
    box = [bounds.get(n, (bound_value(table[n]["low"]), bound_value(table[n]["high"]))) for n in free]
    lb = np.array([b[0] for b in box]) / scale
    ub = np.array([b[1] for b in box]) / scale
    strict = np.array([table[n].get("strict_low", False) for n in free])
    shift = strict & np.isfinite(lb)
    lb[shift] += 1e-9 * (np.abs(lb[shift]) + 1)  # strictly positive parameters stay off zero
    return idx, scale, lb, ub, np.clip(p0[idx] / scale, lb, ub)


def _minimise(problem: _Residuals, theta, lb, ub, max_iterations):
    """scipy's trust-region least squares within the bounds; twice when noise levels are estimated."""
    from scipy.optimize import least_squares

    sol = None
    for _ in range(2 if problem.estimates_sigma else 1):
        problem.W = problem.weights()
        sol = least_squares(
            problem.fun, theta, jac=problem.jac, bounds=(lb, ub), method="trf", x_scale=1.0,
            max_nfev=max_iterations, xtol=1e-10, ftol=1e-12, gtol=1e-10,
        )  # fmt: skip
        theta = sol.x
        if problem.estimates_sigma:
            problem.estimate_sigma(theta)
    problem.W = problem.weights()
    return sol


def _uncertainty(Jw, scale, est, free, n_meas):
    """Standard errors, correlation, 95 % intervals and warnings from the Fisher information J^T J."""
    from scipy.stats import t as student

    info = Jw.T @ Jw
    cond = float(np.linalg.cond(info)) if info.size else float("nan")
    cov = np.linalg.pinv(info, rcond=1e-14) * np.outer(scale, scale)
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    q = float(student.ppf(0.975, max(1, n_meas - len(free))))
    warnings = [
        f"{free[i]} and {free[j]} are not separately identifiable from these data (correlation {corr[i, j]:+.4f})"
        for i in range(len(free))
        for j in range(i + 1, len(free))
        if abs(corr[i, j]) > CORRELATION_LIMIT
    ]
    if cond > 1e12:
        warnings.append(
            f"the information matrix is near-singular (condition number {cond:.3g}); "
            "some combination of the free parameters is not determined by the data"
        )
    interval = {n: (float(v - q * s), float(v + q * s)) for n, v, s in zip(free, est, se)}
    return se, corr, cond, interval, warnings


def fit(
    sims: list[Simulator],
    experiments: list[Experiment],
    p_nominal: np.ndarray,
    free: list[str],
    bounds: dict | None = None,
    max_iterations: int = 50,
    progress=print,
) -> FitResult:
    """Fit ``free`` parameters (by name) to all experiments at once."""
    check_max_iterations(max_iterations)
    model = sims[0].model
    model.check_free(free)
    if not free:
        raise FitError("no free parameters: name them with --free, e.g. --free alpha,q1")
    p0 = np.asarray(p_nominal, dtype=float)
    idx, scale, lb, ub, theta0 = _scaled_box(model, free, p0, bounds or {})
    t0 = time.perf_counter()
    progress(f"building the sensitivity graph for {len(experiments)} experiment(s), free: {', '.join(free)}")
    problem = _Residuals(sims, experiments, p0, free, scale, progress)
    sol = _minimise(problem, theta0, lb, ub, max_iterations)
    theta = sol.x
    y, J = problem.evaluate(theta, jacobian=True)
    est = theta * scale
    se, corr, cond, interval, warnings = _uncertainty(J * problem.W[:, None], scale, est, free, len(problem.meas))
    converged = bool(sol.success) and sol.status > 0
    message = sol.message if converged else f"did not converge: {sol.message}; the last iterate is reported"
    fitted, res, offset = {}, {}, 0
    for k, e in enumerate(experiments):
        for n in e.measurement.signals:
            ln = len(e.measurement.t)
            fitted[(k, n)] = y[offset : offset + ln]
            res[(k, n)] = y[offset : offset + ln] - problem.meas[offset : offset + ln]
            offset += ln
    table = {e["name"]: e for e in model.manifest["parameters"]}
    return FitResult(
        free=list(free),
        estimate=dict(zip(free, map(float, est))),
        initial=dict(zip(free, map(float, p0[idx]))),
        std_error=dict(zip(free, map(float, se))),
        interval95=interval,
        correlation=corr,
        sigma={f"{k}:{n}": float(v) for (k, n), v in problem.sigma.items()},
        converged=converged,
        message=message,
        iterations=int(sol.nfev),
        simulations=problem.counter["sim"],
        sensitivity_runs=problem.counter["sens"],
        seconds=time.perf_counter() - t0,
        cost=float(sol.cost),
        condition_number=cond,
        warnings=warnings,
        residuals=res,
        fitted=fitted,
        units={n: table[n].get("unit", "") for n in free},
        signal_units={
            o["name"]: o.get("unit", "")
            for o in model.info["outputs"]
            if any(o["name"] in e.measurement.signals for e in experiments)
        },
        experiments=list(experiments),
    )


def finite_difference_check(
    traj: ca.Function, theta: np.ndarray, step: float = 1e-6, reference: ca.Function | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(IDAS sensitivities, central finite differences) of a trajectory Function.

    ``reference``: the same trajectory integrated at tighter tolerances, whose differences
    are taken instead of ``traj``'s (a difference quotient amplifies the integration error
    by 1/step, so its runs need a tolerance well below the one the sensitivities are checked at).
    """
    J = np.array(ca.Function("j", [traj.mx_in(0)], [ca.jacobian(traj(traj.mx_in(0)), traj.mx_in(0))])(theta))
    fd = np.empty_like(J)
    traj = reference if reference is not None else traj
    for k in range(len(theta)):
        h = step * (abs(theta[k]) if theta[k] != 0 else 1.0)
        e = np.zeros(len(theta))
        e[k] = h
        fd[:, k] = (np.array(traj(theta + e)).ravel() - np.array(traj(theta - e)).ravel()) / (2 * h)
    return J, fd


def synthetic_experiment(
    sim: Simulator,
    inputs: dict,
    p: np.ndarray,
    duration: float,
    dt: float,
    signals: dict[str, float],
    rng: np.random.Generator,
    initial_speed: float = 5.0,
    name: str = "synthetic",
) -> Experiment:
    """A measurement made by the simulator itself, with seeded Gaussian noise (sigma per signal)."""
    sol = sim.run(inputs=inputs, parameters=p, duration=duration, output_step=dt, initial_speed=initial_speed)
    t = sol.t[1:]
    data = {n: sol[n][1:] + rng.normal(0.0, s, len(t)) for n, s in signals.items()}
    return Experiment(Measurement(None, t, data, dict(signals)), inputs, initial_speed, name)


def write_measurement_csv(path, exp: Experiment) -> None:
    """Write an experiment's measurement as a CSV file `fit --data` reads."""
    from vehicle_eom.runtime.files import atomic_write_text

    names = list(exp.measurement.signals)
    rows = [",".join(["t", *names])]
    for k, t in enumerate(exp.measurement.t):
        rows.append(",".join(f"{v:.12g}" for v in [t, *(exp.measurement.signals[n][k] for n in names)]))
    atomic_write_text(path, "\n".join(rows) + "\n")
