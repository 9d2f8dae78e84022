"""Local sensitivities of chosen outputs to parameters, from IDAS forward sensitivities.

S_ij(t) = (p_j / y_i(t)) * dy_i/dp_j (t), the relative change of output i per relative
change of parameter j. Where an output passes through zero (y_c at the start, yaw rate
before the steering input) the instantaneous normalisation is undefined, so y_i(t) is
replaced by max(|y_i(t)|, 0.01 * max_t |y_i|): the sensitivity is then relative to the
signal's own scale there. A parameter whose nominal value is zero has no relative change;
it is normalised by a reference value instead (`reference_scales`: half its allowed range
where that is finite, e.g. 0.5 rad for a road slope; for an engine-map coefficient the
change that moves the map by its own value; else the natural scale of its effect on the
equations), the result names it, and rankings list it apart (`ranking_at_zero`).
Scores are signed: + means the output rises with the parameter.

The result is a `SensitivityResult`: a short repr, ``plot()`` (the report's heat map and
time histories), ``to_xarray()`` (output x parameter x time), ``ranking()`` and
``ranking_at_zero()``; it also reads as a dict of its fields (``result["S"]["v"]``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from vehicle_eom.runtime.arguments import spelled
from vehicle_eom.runtime.display import SHOWN, html_table, shortened, with_unit
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.integrate.functions import signals_function
from vehicle_eom.runtime.integrate.interrupts import reraise_interrupt
from vehicle_eom.runtime.integrate.plan import output_grid
from vehicle_eom.runtime.integrate.segments import quiet_stderr
from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.model import symbolic_inputs
from vehicle_eom.runtime.studies.gradient import Result, gradients
from vehicle_eom.runtime.studies.reference import SIGNED, ranked_apart, reference_scales

# IDAS steps per output interval on the fast path. Plain runs need < 30 and the full sets of
# both approaches up to about 1 000; a Newton iteration without second-order terms that
# converges badly can make IDAS shrink its steps to tens of thousands per segment instead of
# failing, and the budget turns that into a fallback
FAST_STEP_BUDGET = 2000
CHUNK = 64  # most forward directions per IDAS sensitivity run (all 62 in one run is the fastest)


@dataclass(frozen=True, eq=False, repr=False)
class SensitivityResult(Mapping):
    """Local sensitivities of outputs to parameters over time.

    Reads as a mapping too, with the keys ``t``, ``names``, ``y``, ``dy_dp``, ``S``,
    ``method`` and ``reference`` (``result["S"]["v"]`` is ``result.S["v"]``).

    Attributes
    ----------
    t : ndarray
        Output times (s), shape (n_t,).
    names : list[str]
        The parameters, in the column order of ``dy_dp`` and ``S``.
    y : dict[str, ndarray]
        Each output over time, shape (n_t,), in its unit (``units``).
    dy_dp : dict[str, ndarray]
        dy/dp, shape (n_t, n_p), in the output's unit per the parameter's unit.
    S : dict[str, ndarray]
        The normalised sensitivities (p / y) dy/dp, shape (n_t, n_p), dimensionless.
    method : str
        How they were computed (forward: which DAE; adjoint).
    reference : dict[str, tuple[float, str]]
        Parameters at zero: the value they are normalised by instead of p (in the
        parameter's unit) and how it was chosen (`reference_scales`).
    units : dict[str, str]
        Unit of every output and parameter.
    variant : str
        The model variant.
    """

    t: np.ndarray
    names: list[str]
    y: dict[str, np.ndarray]
    dy_dp: dict[str, np.ndarray]
    S: dict[str, np.ndarray]
    method: str
    reference: dict[str, tuple[float, str]] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    variant: str = ""

    #: The keys of the mapping (the dict `local_sensitivities` returned before this class).
    KEYS = ("t", "names", "y", "dy_dp", "S", "method", "reference")

    @property
    def outputs(self) -> list[str]:
        return list(self.S)

    def __getitem__(self, key: str):
        if key not in self.KEYS:
            raise KeyError(f"no {key!r} in a SensitivityResult (keys: {', '.join(self.KEYS)})")
        return getattr(self, key)

    def __iter__(self):
        return iter(self.KEYS)

    def __len__(self) -> int:
        return len(self.KEYS)

    def ranking(self, output: str, times=None) -> list[tuple[str, float]]:
        """The parameters normalised by their own value, by |S| of ``output``: the largest at
        ``times`` (s), or time-averaged; each with its signed score (`ranking`)."""
        self._check_output(output)
        return ranking(self, output, times)

    def ranking_at_zero(self, output: str, times=None) -> list[tuple[str, float]]:
        """The parameters at zero (``reference``), ranked apart the same way (`ranking_at_zero`)."""
        self._check_output(output)
        return ranking_at_zero(self, output, times)

    def _check_output(self, output: str) -> None:
        if output not in self.S:
            raise KeyError(f"no output {output!r} in this result (outputs: {', '.join(self.S)})")

    def _span(self) -> str:
        t = self.t
        return f"{len(t)} times (t = {t[0]:g} .. {t[-1]:g} s)" if len(t) else "no times"

    def _apart(self, output: str, n: int) -> str:
        shown = ", ".join(f"{k}* {v:.3g}" for k, v in self.ranking_at_zero(output)[:n])
        return f"; at zero: {shown}" if shown else ""

    def __repr__(self) -> str:
        lines = [
            f"SensitivityResult of {self.variant or '?'}: {len(self.S)} outputs x {len(self.names)} parameters x "
            f"{self._span()}; {self.method}",
            f"  time-averaged normalised sensitivity (p/y) dy/dp, {SIGNED}",
        ]
        for o in self.outputs[:SHOWN]:
            top = ", ".join(f"{n} {v:.3g}" for n, v in self.ranking(o)[:3])
            lines.append(f"  {with_unit(o, self.units.get(o, ''))}: {top}{self._apart(o, 2)}")
        if len(self.S) > SHOWN:
            lines.append(f"  ... ({len(self.S)} outputs in all)")
        if self.reference:
            lines.append(f"  * at zero, normalised by a reference value, ranked apart: {shortened(self.reference)}")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        rows = []
        for o in self.outputs:
            top = ", ".join(f"{n} {v:.3g}" for n, v in self.ranking(o)[:5])
            rows.append((o, self.units.get(o, ""), top + self._apart(o, 3)))
        note = (f"* at zero, normalised by a reference value, ranked apart: {', '.join(self.reference)}"
                if self.reference else "")  # fmt: skip
        caption = f"SensitivityResult of {self.variant or '?'}: {len(self.names)} parameters, {self._span()}; "
        head = f"largest time-averaged (p/y) dy/dp, {SIGNED}"
        return html_table(("output", "unit", head), rows, caption + self.method, note)

    def plot(self, output: str | None = None, times=None, top: int = 12):
        """A matplotlib Figure of one output (the first by default): the heat map of S over time
        for its ``top`` parameters (ranked as `ranking` with ``times`` in s) and their time histories."""
        from vehicle_eom.runtime.reports.sensitivity_report import sensitivity_figure

        output = self.outputs[0] if output is None else output
        if output not in self.S:
            raise KeyError(f"no output {output!r} in this result (outputs: {', '.join(self.S)})")
        return sensitivity_figure(self, output, times, top)

    def to_xarray(self):
        """An xarray Dataset over output x parameter x time: ``S`` (units "1"), ``dy_dp`` and ``y``.

        ``y`` is in each output's unit (coordinate ``output_unit``), ``dy_dp`` in the output's
        unit per the parameter's (``parameter_unit``); ``reference_value`` is the value a
        parameter at zero is normalised by (NaN where it is its own value).
        """
        import xarray as xr

        outs, names = self.outputs, list(self.names)
        dims = ("output", "parameter", "time")
        per_output = "in the unit of the coordinate output_unit"
        data = {
            "S": (dims, np.stack([self.S[o].T for o in outs]),
                  {"units": "1", "long_name": "normalised sensitivity (p / y) dy/dp"}),
            "dy_dp": (dims, np.stack([self.dy_dp[o].T for o in outs]),
                      {"long_name": "sensitivity dy/dp", "unit_of_values": f"{per_output} per parameter_unit"}),
            "y": (("output", "time"), np.stack([self.y[o] for o in outs]),
                  {"long_name": "output", "unit_of_values": per_output}),
        }  # fmt: skip
        coords = {
            "output": outs,
            "parameter": names,
            "time": ("time", np.asarray(self.t), {"units": "s", "long_name": "time"}),
            "output_unit": ("output", [self.units.get(o, "") for o in outs], {"long_name": "unit of the output"}),
            "parameter_unit": ("parameter", [self.units.get(n, "") for n in names],
                               {"long_name": "unit of the parameter"}),
            "reference_value": ("parameter", [self.reference[n][0] if n in self.reference else np.nan for n in names],
                                {"long_name": "value a parameter at zero is normalised by (NaN: by its own value)"}),
        }  # fmt: skip
        return xr.Dataset(data, coords=coords, attrs={"method": self.method, "variant": self.variant})


def _typed(out: dict, model) -> SensitivityResult:
    """The SensitivityResult of a dict of `_local_sensitivities` or `_adjoint_sensitivities`, with units."""
    outputs = {o["name"]: o.get("unit", "") for o in model.info.get("outputs", ())}
    params = {e["name"]: e.get("unit", "") for e in model.manifest.get("parameters", ())}
    units = {o: outputs.get(o, "") for o in out["S"]} | {n: params.get(n, "") for n in out["names"]}
    return SensitivityResult(**out, units=units, variant=model.variant)


def local_sensitivities(
    sim: Simulator,
    scenario,
    p: np.ndarray,
    outputs: list[str],
    names: list[str],
    dt: float | None = None,
    compiled: bool = True,
    method: str = "forward",
) -> SensitivityResult:
    """A `SensitivityResult`: t, y[out] (n_t,), dy_dp[out] and S[out] (n_t, n_p), method, reference.

    ``method``: "forward" (below), "adjoint" (IDAS backwards once for every output and time,
    `studies.gradient`; its cost does not grow with the parameters), or "auto": adjoint
    when outputs x times are fewer than the parameters.

    ``compiled`` (default): IDAS forward sensitivities of the compiled DAE, whose Newton
    matrix leaves out the second-order terms (fastest); where IDAS fails that way (tight
    tolerances, or a step budget exhausted), the compiled DAE with the full Newton matrix
    (its library carries the second derivatives), then the interpreted DAE with the full
    matrix, which is also used without a compiler. ``method`` says which ran.
    """
    from vehicle_eom.runtime.integrate.compiled import find_compiler

    sim.model.check_outputs(outputs)
    sim.model.check_free(names, used=False)  # an unused parameter's sensitivity is zero
    if method not in ("forward", "adjoint", "auto"):
        raise ParameterError(f"--method must be forward, adjoint or auto, got {method!r}")
    step = None if dt is not None else spelled("the scenario's [scenario] output_step", "the scenario's output_step")
    dt = scenario.output_step if dt is None else dt
    # state and output sensitivities at every output time, checked before anything is allocated
    output_grid(0.0, scenario.duration, dt, columns=(sim.model.nx + len(outputs)) * max(1, len(names)), name=step)
    n_t = int(np.floor(scenario.duration / dt + 1e-9))
    if method == "adjoint" or (method == "auto" and len(outputs) * n_t < len(names)):
        return _adjoint_sensitivities(sim, scenario, p, outputs, names, dt, compiled)
    if compiled and find_compiler() is not None:
        # a step budget (FAST_STEP_BUDGET) turns a badly converging fast path into a fallback
        fast = sim.twin(compiled=True, max_num_steps=min(sim.options.max_num_steps, FAST_STEP_BUDGET))
        try:
            with quiet_stderr():  # IDAS and CasADi print the failing inputs; the fallback follows
                return _local_sensitivities(fast, scenario, p, outputs, names, dt, allow_compiled=True)
        except RuntimeError as err:
            reraise_interrupt(err)  # e.g. the Newton iteration without second-order terms did not converge
        # the full Newton matrix, compiled (its library carries the second derivatives)
        full = sim.twin(compiled=True, second_order_correction=True)
        full.functions.dae()  # compiled outside the quiet block, so its message is seen
        try:
            with quiet_stderr():
                return _local_sensitivities(full, scenario, p, outputs, names, dt, allow_compiled=True)
        except RuntimeError as err:
            reraise_interrupt(err)
    return _local_sensitivities(sim, scenario, p, outputs, names, dt, allow_compiled=False)


def _local_sensitivities(sim, scenario, p, outputs, names, dt, allow_compiled) -> SensitivityResult:
    model = sim.model
    dt = dt or scenario.output_step
    t = np.arange(1, int(np.floor(scenario.duration / dt + 1e-9)) + 1) * dt
    speed = scenario.initial_speed
    idx = [model.parameter_names.index(n) for n in names]
    theta = p[idx]
    # forward sensitivities of the states in relative directions (seed p_j, not 1): the
    # sensitivity states are then of the order of the states, so IDAS's error test on them
    # (the same atol) does not demand 1e-13 relative accuracy of dx/dq0 (q0 ~ 1e-5 kg).
    # All directions go in one augmented IDAS system where they fit (CHUNK): the error test
    # is an RMS norm over every component, and one chunk is the fastest.
    run = sim if allow_compiled else sim.twin(compiled=False)
    plan = run.plan(scenario.inputs, 0.0, 0.0, times=t)
    scale_p, how = reference_scales(run, plan, speed, p, idx)
    dX = None
    for cols in np.array_split(np.arange(len(names)), -(-len(names) // CHUNK)):
        seeds = np.zeros((len(names), len(cols)))
        seeds[cols, np.arange(len(cols))] = scale_p[cols]
        X, block = run.state_sensitivities(plan, p, speed, names, seeds)
        X, block = X[:, 1:], block[:, :, 1:]  # t0 is not an output here
        if dX is None:
            dX = np.empty((X.shape[0], len(names), X.shape[1]))
        dX[:, cols, :] = block / scale_p[cols][None, :, None]
    # outputs y(t, x, u, p) and their Jacobians at every output time, numerically:
    # dy/dp_j = dy/dx dx/dp_j + dy/dp_j (explicit)
    y, Jx, Jp = _output_jacobians(model, outputs, t, X, plan.inputs_at(t), p)
    dY = np.einsum("ksx,xjk->ksj", Jx, dX) + Jp[:, :, idx]
    method = "interpreted"
    if allow_compiled and sim.options.compiled:
        terms = "second-order terms" if sim.options.second_order_correction else "no second-order terms"
        method = f"compiled, {terms}"
    out = {"t": t, "names": list(names), "y": {}, "dy_dp": {}, "S": {}, "method": method}
    out["reference"] = {n: (float(scale_p[k]), how[k]) for k, n in enumerate(names) if how[k] != "nominal"}
    scale_p = np.where(theta != 0, theta, scale_p)  # signed: S = (p / y) dy/dp
    for k, o in enumerate(outputs):
        yo, Jo = y[:, k], dY[:, k, :]
        ref = np.maximum(np.abs(yo), 0.01 * max(np.abs(yo).max(), 1e-300))
        out["y"][o] = yo
        out["dy_dp"][o] = Jo
        out["S"][o] = Jo * scale_p[None, :] / ref[:, None]
    return _typed(out, model)


def _adjoint_sensitivities(sim, scenario, p, outputs, names, dt, compiled) -> SensitivityResult:
    dt = dt or scenario.output_step
    t = np.arange(1, int(np.floor(scenario.duration / dt + 1e-9)) + 1) * dt
    results = [Result(f"{o}@{tk:.12g}", "at", o, float(tk)) for o in outputs for tk in t]
    g = gradients(sim, scenario, p, results, names, dt=dt, method="adjoint", compiled=compiled)
    out = {"t": t, "names": list(names), "y": {}, "dy_dp": {}, "S": {}, "method": g.method}
    out["reference"] = {n: (v, "reference") for n, v in g.reference.items()}
    idx = [sim.model.parameter_names.index(n) for n in names]
    theta = np.asarray(p, float)[idx]
    scale = np.array([g.reference.get(n, abs(th)) for n, th in zip(names, theta)])
    scale = np.where(theta != 0, theta, scale)
    for o in outputs:
        keys = [f"{o}@{tk:.12g}" for tk in t]
        yo = np.array([g.values[k] for k in keys])
        Jo = np.array([[g.gradients[k][n] for n in names] for k in keys])
        ref = np.maximum(np.abs(yo), 0.01 * max(np.abs(yo).max(), 1e-300))
        out["y"][o] = yo
        out["dy_dp"][o] = Jo
        out["S"][o] = Jo * scale[None, :] / ref[:, None]
    return _typed(out, sim.model)


def _output_jacobians(model, outputs, t, X, U, p):
    """(y (n_t, n_y), dy/dx (n_t, n_y, nx), dy/dp (n_t, n_y, n_par)) at the output times."""
    sel = [model.output_names.index(o) for o in outputs]
    sig = signals_function(model, sel)
    tt, x, u, pp = symbolic_inputs(sig)  # MX: a car on a road
    y = sig(tt, x, u, pp)
    fn = ca.Function("output_jacobians", [tt, x, u, pp], [y, ca.jacobian(y, x), ca.jacobian(y, pp)])
    n_t = len(t)
    Y, Jx, Jp = fn.map(n_t)(t[None, :], X, U, p)
    ny, nx, npar = len(sel), X.shape[0], len(p)
    Y = np.array(Y).T
    # the map puts time point k's (ny x n) block in columns k*n ... (k+1)*n - 1
    Jx = np.array(Jx).reshape(ny, nx, n_t, order="F").transpose(2, 0, 1)
    Jp = np.array(Jp).reshape(ny, npar, n_t, order="F").transpose(2, 0, 1)
    return Y, Jx, Jp


def _scores(result: Mapping, output: str, times=None) -> dict[str, float]:
    """Every parameter's signed score of ``output``: the largest |S| at ``times`` (s) or the
    time-averaged |S|, with the sign of S where |S| is largest (+: the output rises with p)."""
    S = np.asarray(result["S"][output])
    t = result["t"]
    if times:
        S = S[[int(np.argmin(np.abs(t - tt))) for tt in times]]
        size = np.abs(S).max(axis=0)
    else:
        size = np.trapezoid(np.abs(S), t, axis=0) / (t[-1] - t[0] if len(t) > 1 else 1.0)
    sign = np.sign(S[np.argmax(np.abs(S), axis=0), np.arange(S.shape[1])])
    return {n: float(sign[j] * size[j]) for j, n in enumerate(result["names"])}


def ranking(result: Mapping, output: str, times=None) -> list[tuple[str, float]]:
    """The parameters normalised by their own value, by |S| at chosen times (largest over them)
    or by time-averaged |S|, each with its signed score (`_scores`). Parameters at zero are
    listed apart (`ranking_at_zero`): a reference value is a choice of scale."""
    return ranked_apart(_scores(result, output, times), result.get("reference", {}))[0]


def ranking_at_zero(result: Mapping, output: str, times=None) -> list[tuple[str, float]]:
    """The parameters at zero, ranked as `ranking`, their scores per change of their reference value."""
    return ranked_apart(_scores(result, output, times), result.get("reference", {}))[1]
