"""Exact gradients of scalar results of a run with respect to parameters, by IDAS adjoints
(the README's "Gradients by adjoints").

The run is one CasADi graph of the parameters: the trim (Newton, differentiated by the
implicit-function theorem), one IDAS call per segment between breakpoints (each a fresh
start), and the outputs at the times the results need. Its reverse-mode derivative runs
IDAS backwards through every segment (CasADi's adjoint sensitivities with checkpoints),
once for all results together: its cost does not grow with the number of parameters.

Results (`parse_results`):

- ``NAME@T``: output NAME at time T (s); ``final(NAME)``: at the end of the run;
- ``mean(NAME)``, ``rms(NAME)``, ``integral(NAME)``: over the run, by the trapezoidal rule
  on the output grid (the gradient is exact for that sum);
- ``max(NAME)``, ``min(NAME)``: the largest / smallest grid value (its derivative is the
  derivative at that time: exact unless two samples tie);
- ``peak(NAME)``: a smooth maximum of |NAME| over the N grid values,
  s (1 + log(sum exp(k (|y| / s - 1))) / k) with s = max |y| and k = 500: between max |y|
  and max |y| (1 + ln N / k), and its gradient blends the samples near the maximum.
"""

from __future__ import annotations

import json
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from vehicle_eom.runtime.arguments import spelled
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.files import atomic_write_text
from vehicle_eom.runtime.inputs.data import Measurement
from vehicle_eom.runtime.integrate.interrupts import interruptible, reraise_interrupt
from vehicle_eom.runtime.integrate.plan import output_grid
from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.studies.reference import draw_bars, ranked_apart, reference_scales

FUNCTIONALS = ("final", "mean", "rms", "integral", "max", "min", "peak")
PEAK_SHARPNESS = 500.0
CHUNK_CAP = 0.25  # s: IDAS calls of a gradient run where the longest ones' backward problem failed
#: Most output times of a gradient's functionals (each is an IDAS call, forwards and backwards).
MAX_GRADIENT_TIMES = 20_000
_AT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*@\s*([-+0-9.eE]+)\s*$")
_FN = re.compile(r"^\s*([a-z]+)\s*\(\s*([A-Za-z_][A-Za-z0-9_]*)\s*\)\s*$")


@dataclass(frozen=True)
class Result:
    """One scalar result: ``kind`` is "at" (with ``time``) or one of FUNCTIONALS."""

    text: str
    kind: str
    output: str
    time: float = math.nan


def parse_results(text, outputs: list[str], duration: float) -> list[Result]:
    """Results from ``v@10,y_c@10,mean(ay_b)`` (or a list of such strings), checked."""
    items = [s for s in (text.split(",") if isinstance(text, str) else list(text)) if str(s).strip()]
    if not items:
        raise ParameterError("--of: give at least one result, e.g. v@10 or mean(ay_b)")
    out = []
    for s in items:
        s = str(s).strip()
        m = _AT.match(s)
        if m:
            name, t = m.group(1), float(m.group(2))
            if not (0 < t <= duration + 1e-9):
                raise ParameterError(f"--of {s}: the time must lie in (0, {duration:g}] s, the scenario's duration")
            kind = "at"
        else:
            m = _FN.match(s)
            if not m:
                raise ParameterError(
                    f"--of {s!r}: write NAME@T (an output at T s) or F(NAME) with F one of {', '.join(FUNCTIONALS)}"
                )
            kind, name, t = m.group(1), m.group(2), math.nan
            if kind not in FUNCTIONALS:
                raise ParameterError(f"--of {s}: unknown functional {kind!r}; use one of {', '.join(FUNCTIONALS)}")
        if name not in outputs:
            from vehicle_eom.runtime.suggest import did_you_mean

            hint = did_you_mean(name, outputs, listing="the README's output vocabulary")
            raise ParameterError(f"--of {s}: {name!r} is not an output{hint}")
        out.append(Result(s, kind, name, t))
    return out


@dataclass
class GradientResult:
    """Values and gradients of the results; ``gradients[result][parameter]`` in SI units."""

    results: list[str]
    free: list[str]
    values: dict[str, float]
    gradients: dict[str, dict[str, float]]
    normalised: dict[str, dict[str, float]]
    method: str
    seconds: float
    units: dict[str, str] = field(default_factory=dict)
    reference: dict[str, float] = field(default_factory=dict)  # parameters at 0: the value they are normalised by

    def ranking(self, result: str) -> list[tuple[str, float]]:
        """The parameters normalised by their own value, by |normalised gradient| of ``result``,
        signed (+: the result rises with p); those at zero are in `ranking_at_zero`."""
        return ranked_apart(self._normalised_of(result), self.reference)[0]

    def ranking_at_zero(self, result: str) -> list[tuple[str, float]]:
        """The parameters at zero (``reference``), ranked apart: their gradients per reference value."""
        return ranked_apart(self._normalised_of(result), self.reference)[1]

    def _normalised_of(self, result: str) -> dict[str, float]:
        if result not in self.normalised:
            raise KeyError(f"no result {result!r} in this gradient (results: {', '.join(self.results)})")
        return self.normalised[result]

    def __repr__(self) -> str:
        def largest(r):
            top = self.ranking(r) or self.ranking_at_zero(r)
            return f"{top[0][0]} {top[0][1]:+.3g}" if top else "none"

        shown = ", ".join(f"{r}={self.values[r]:.4g} (largest (p/y) dy/dp: {largest(r)})" for r in self.results)
        return f"GradientResult({len(self.free)} parameters, {self.method}: {shown})"

    def save(self, folder: Path) -> list[Path]:
        """gradients.json and gradients.png (the ranked normalised gradients) in ``folder``."""
        from vehicle_eom.runtime.files import output_path

        folder = output_path(folder, "folder")
        folder.mkdir(parents=True, exist_ok=True)
        doc = {
            "method": self.method,
            "seconds": self.seconds,
            "results": {
                r: {"value": self.values[r], "gradient": self.gradients[r], "normalised": self.normalised[r]}
                for r in self.results
            },
            "units": self.units,
            "reference_values": self.reference,
            "normalised": "(p / y) dy/dp, with p the parameter's value (or its reference value where it is 0)",
        }
        written = [folder / "gradients.json"]
        atomic_write_text(written[0], json.dumps(doc, indent=2) + "\n")
        from vehicle_eom.runtime.reports.plots import save_figure

        written.append(save_figure(self.figure(), folder / "gradients.png"))
        return written

    def figure(self, top: int = 15):
        from vehicle_eom.runtime.reports.plots import subplots

        n = len(self.results)
        fig, axes = subplots(1, n, figsize=(4.6 * n, 0.32 * top + 1.6), squeeze=False)
        for ax, r in zip(axes[0], self.results):
            draw_bars(ax, self.normalised[r], self.reference, top)
            ax.set_title(f"{r} = {self.values[r]:.4g}", fontsize=10)
            ax.set_xlabel("normalised gradient (p/y) dy/dp [-], + : y rises with p")
            ax.grid(axis="x", alpha=0.3)
        fig.suptitle(f"largest normalised gradients ({self.method})")
        if self.reference:
            fig.text(0.5, 0.01, "* hatched, below the line: parameters at 0, normalised by a reference value "
                     "(half its range, its map's scale or its natural scale) and ranked apart",
                     ha="center", fontsize=8)  # fmt: skip
        fig.tight_layout(rect=(0, 0.04, 1, 1))
        return fig


def _functional(kind: str, t: np.ndarray, y):
    """The MX expression of a functional of the samples ``y`` (row) at times ``t``."""
    T = float(t[-1] - t[0])
    w = np.zeros(len(t))
    dt = np.diff(t)
    w[:-1] += dt / 2
    w[1:] += dt / 2
    W = ca.DM(w).T
    if kind == "final":
        return y[-1]
    if kind == "integral":
        return ca.mtimes(W, y.T)
    if kind == "mean":
        return ca.mtimes(W, y.T) / T
    if kind == "rms":
        return ca.sqrt(ca.mtimes(W, (y**2).T) / T)
    if kind in ("max", "min"):
        return y  # picked numerically (`_pick`)
    if kind == "peak":
        a = ca.fabs(y)
        s = ca.mmax(a) + 1e-300
        k = PEAK_SHARPNESS
        return s * ca.log(ca.sum2(ca.exp(k * (a / s - 1)))) / k + s
    raise ParameterError(f"unknown functional {kind!r}")


def functional_grid(scenario, results: list[Result], dt: float) -> np.ndarray:
    """The output grid of the functionals (0, dt, ..., duration), empty without functionals.

    Each of its times is an IDAS call in the gradient's graph: at most `MAX_GRADIENT_TIMES`.
    """
    if all(r.kind == "at" for r in results):
        return np.zeros(0)
    outputs = len({r.output for r in results})
    return output_grid(0.0, scenario.duration, dt, columns=outputs, max_rows=MAX_GRADIENT_TIMES)


def result_times(scenario, results: list[Result], dt: float) -> np.ndarray:
    """Every output time the results need, with t = 0."""
    at = [r.time for r in results if r.kind == "at"]
    return np.unique(np.round(np.concatenate([[0.0], functional_grid(scenario, results, dt), at]), 12))


def result_function(sim: Simulator, scenario, p: np.ndarray, results: list[Result], free: list[str], dt: float,
                    allow_compiled: bool = True):  # fmt: skip
    """Function p_free -> the results' values (max and min: their sample vectors, see `_pick`)."""
    from vehicle_eom.runtime.studies.fit import Experiment, trajectory_function

    grid = functional_grid(scenario, results, dt)
    times = result_times(scenario, results, dt)
    outs = sorted({r.output for r in results})
    meas = Measurement(None, times, {o: 0 * times for o in outs}, {o: 1.0 for o in outs})
    exp = Experiment(meas, scenario.inputs, scenario.initial_speed)
    traj = trajectory_function(sim, exp, p, free, allow_compiled=allow_compiled)
    pf = traj.mx_in(0)
    Y = ca.reshape(traj(pf), len(times), len(outs)).T  # (outputs, times), t = 0 (the trimmed start) first
    on_grid = np.flatnonzero(np.isin(times, np.round(grid, 12))).tolist()
    exprs = []
    for r in results:
        row = Y[outs.index(r.output), :]
        if r.kind == "at":
            exprs.append(row[int(np.argmin(np.abs(times - r.time)))])
        else:
            exprs.append(_functional(r.kind, times[on_grid], row[:, on_grid]))
    return ca.Function("results", [pf], [ca.vertcat(*[e if e.numel() == 1 else ca.vec(e) for e in exprs])])


def gradients(sim: Simulator, scenario, p: np.ndarray, results: list[Result], free: list[str],
              dt: float | None = None, method: str = "adjoint", compiled: bool = True) -> GradientResult:  # fmt: skip
    """Values and gradients of ``results`` with respect to ``free`` (see the module docstring).

    ``method``: "adjoint" (reverse mode: IDAS backwards, all results at once) or "forward"
    (IDAS forward sensitivities, one direction per parameter). ``compiled``: the compiled
    DAE where a C compiler is found, else (or where it fails) the interpreted one.
    """
    dt = _checked(sim, scenario, dt, method)
    free = sim.model.check_free(free, used=False)
    theta = np.asarray(p, float)[[sim.model.parameter_names.index(n) for n in free]]

    def build(run, allow):
        F = result_function(run, scenario, p, results, free, dt, allow_compiled=allow)
        # max and min are sample vectors in the graph: the extreme sample is picked at theta
        return _pick(F, results, np.array(F(theta)).ravel(), theta)[0]

    key = ("gradient", tuple(results))
    times = result_times(scenario, results, dt)
    return _differentiate(sim, scenario, p, free, dt, method, compiled, times, build, key, [r.text for r in results])


@dataclass(frozen=True)
class SeriesResults:
    """Scalar results written as CasADi expressions of whole series of a run on the output grid
    (0, dt, ..., duration), e.g. a filter, an r.m.s. or a least value over the run.

    ``outputs`` and ``states`` name the series they read; ``expressions(t, series, parameter)``
    gives one MX scalar per name of ``names``, with ``series[name]`` a (1, len(t)) MX row and
    ``parameter(name)`` the MX of a model parameter (its free symbol, else its value).
    ``key``: what else identifies the expressions (the built functions are kept by it).
    """

    names: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    expressions: object
    key: tuple = ()


def series_function(sim: Simulator, scenario, p: np.ndarray, series: SeriesResults, free: list[str], dt: float,
                    allow_compiled: bool = True) -> ca.Function:  # fmt: skip
    """Function p_free -> the values of ``series`` (`SeriesResults`), one IDAS call per output time."""
    from vehicle_eom.runtime.studies.fit import Experiment, trajectory_function

    times = output_grid(0.0, scenario.duration, dt, max_rows=MAX_GRADIENT_TIMES)
    outs = list(series.outputs)
    meas = Measurement(None, times, {o: 0 * times for o in outs}, {o: 1.0 for o in outs})
    exp = Experiment(meas, scenario.inputs, scenario.initial_speed)
    traj = trajectory_function(sim, exp, p, free, allow_compiled=allow_compiled, states=tuple(series.states))
    pf = traj.mx_in(0)
    names = outs + list(series.states)
    Y = ca.reshape(traj(pf), len(times), len(names)).T  # (series, times), t = 0 (the trimmed start) first
    rows = {n: Y[k, :] for k, n in enumerate(names)}
    model = sim.model

    def parameter(name):
        if name in free:
            return pf[free.index(name)]
        return ca.MX(float(p[model.parameter_names.index(name)]))

    exprs = list(series.expressions(times, rows, parameter))
    if len(exprs) != len(series.names):
        raise ParameterError(f"the series results give {len(exprs)} expressions for {len(series.names)} names")
    return ca.Function("results", [pf], [ca.vertcat(*exprs)])


def series_gradients(sim: Simulator, scenario, p: np.ndarray, series: SeriesResults, free: list[str],
                     dt: float | None = None, method: str = "adjoint",
                     compiled: bool = True) -> GradientResult:  # fmt: skip
    """Values and gradients of the results of ``series`` (`SeriesResults`) with respect to ``free``:
    one reverse sweep through the run for all of them (``method``, ``compiled``: as `gradients`)."""
    dt = _checked(sim, scenario, dt, method)
    free = sim.model.check_free(free, used=False)
    times = output_grid(0.0, scenario.duration, dt, max_rows=MAX_GRADIENT_TIMES)

    def build(run, allow):
        return series_function(run, scenario, p, series, free, dt, allow_compiled=allow)

    key = ("series", series.names, series.outputs, series.states, series.key)
    return _differentiate(sim, scenario, p, free, dt, method, compiled, times, build, key, list(series.names))


def _checked(sim, scenario, dt, method) -> float:
    """The functionals' step, checked with ``method`` before anything is built (a step of 0 s, or of 1e-9 s)."""
    if method not in ("adjoint", "forward"):
        raise ParameterError(f"method must be 'adjoint' or 'forward', got {method!r}")
    step = None if dt is not None else spelled("the scenario's [scenario] output_step", "the scenario's output_step")
    dt = scenario.output_step if dt is None else dt
    output_grid(0.0, scenario.duration, dt, max_rows=MAX_GRADIENT_TIMES, name=step)
    return dt


def _differentiate(sim, scenario, p, free, dt, method, compiled, times, build, key, names) -> GradientResult:
    """Values and the Jacobian of ``build(run, allow_compiled)`` (a Function p_free -> values) at p,
    on the compiled DAE where it works, else shorter IDAS calls, else the interpreted one."""
    model = sim.model
    idx = [model.parameter_names.index(n) for n in free]
    theta = np.asarray(p, float)[idx]
    t0 = time.perf_counter()
    attempts = [True, False] if compiled else [False]
    last = None
    # one output time per IDAS call: CasADi's IDAS adjoint re-initialises the backward problem
    # only at the end of a call (seeds at intermediate output times make IDASolveB fail,
    # casadi issue 3104). Long backward calls of this DAE can fail too: then shorter calls
    # (CHUNK_CAP, then a fifth of it), then the interpreted DAE
    chunk = float(np.min(np.diff(times))) if len(times) > 1 else scenario.duration
    caps = sorted({chunk, min(chunk, CHUNK_CAP), min(chunk, CHUNK_CAP / 5)}, reverse=True)
    tries = [(allow, c) for allow in attempts for c in (caps if allow else caps[-1:])]
    from contextlib import nullcontext

    from vehicle_eom.runtime.integrate.compiled import compile_reason
    from vehicle_eom.runtime.integrate.segments import quiet_stderr

    for k, (allow, c) in enumerate(tries):
        run = sim.twin(compiled=allow, max_chunk=c)
        # the run itself was interpreted: say why the gradient compiles
        why = nullcontext()
        if allow and not sim.options.compiled:
            why = compile_reason(f"the {method} gradient runs on the compiled DAE, also when the run is interpreted")
        try:
            # IDAS prints a failed backward problem's inputs; the next try follows
            with interruptible(), why, quiet_stderr() if k + 1 < len(tries) else nullcontext():
                F, D = _functions(run, scenario, p, free, dt, allow, method, key, build)
                values = np.array(F(theta)).ravel()
                if method == "adjoint":
                    J = np.array(D(theta, values, np.eye(len(values)))).reshape(len(free), len(values)).T
                else:
                    J = np.array(D(theta, values, np.eye(len(free))))
            break
        except RuntimeError as err:
            reraise_interrupt(err)
            last = err
    else:
        raise ParameterError(f"the gradient could not be computed: {last}") from last
    seconds = time.perf_counter() - t0
    plan = sim.plan(scenario.inputs, scenario.duration, dt)
    scale, _ = reference_scales(sim, plan, scenario.initial_speed, np.asarray(p, float), idx)
    scale = np.where(theta != 0, theta, scale)
    grads = {n: {f: float(J[i, j]) for j, f in enumerate(free)} for i, n in enumerate(names)}
    normalised = {
        n: {f: float(J[i, j] * scale[j] / (values[i] if values[i] != 0 else 1.0)) for j, f in enumerate(free)}
        for i, n in enumerate(names)
    }
    units = {p_["name"]: p_["unit"] for p_ in model.manifest["parameters"] if p_["name"] in free}
    reference = {f: float(scale[j]) for j, f in enumerate(free) if theta[j] == 0}
    return GradientResult(names, list(free), {n: float(values[i]) for i, n in enumerate(names)}, grads, normalised,
                          f"{method}, {'compiled' if allow else 'interpreted'}",
                          seconds, units, reference)  # fmt: skip


def _functions(run, scenario, p, free, dt, allow, method, key, build):
    """The results Function (``build(run, allow)``) and its reverse (adjoint) or forward derivative, built
    once per simulator (kept by it, `Simulator.kept`), inputs, results (``key``), parameter
    values and method (CasADi builds its adjoint integrators when the derivative is made: most
    of a first call)."""
    key = (key, tuple(sorted(scenario.inputs.items())), scenario.duration, scenario.initial_speed,
           tuple(free), dt, allow, method, np.asarray(p, float).tobytes())  # fmt: skip

    def made():
        F = build(run, allow)
        D = F.reverse(F.size1_out(0)) if method == "adjoint" else F.forward(len(free))
        return F, D

    return run.kept(key, made)


def _pick(F: ca.Function, results: list[Result], values: np.ndarray, theta):
    """Replace each max/min sample vector of F by its extreme sample (chosen at ``theta``)."""
    if not any(r.kind in ("max", "min") for r in results):
        return F, values
    pf = F.mx_in(0)
    flat = F(pf)
    picks, k = [], 0
    n_grid = (len(values) - sum(1 for r in results if r.kind not in ("max", "min"))) // max(
        1, sum(1 for r in results if r.kind in ("max", "min"))
    )
    for r in results:
        if r.kind in ("max", "min"):
            block = values[k : k + n_grid]
            j = int(np.argmax(block) if r.kind == "max" else np.argmin(block))
            picks.append(flat[k + j])
            k += n_grid
        else:
            picks.append(flat[k])
            k += 1
    G = ca.Function("results", [pf], [ca.vertcat(*picks)])
    return G, np.array(G(theta)).ravel()
