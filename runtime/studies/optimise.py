"""Move chosen parameters so that a test procedure's KPIs meet targets (the README's
"Gradients by adjoints", optimisation).

Bounded least squares (scipy's trust-region reflective `least_squares`) on the relative
misses (KPI - target) / target, with the Jacobian from the KPI gradients (IDAS adjoints,
the procedure's record in `procedures.PROCEDURES`). Each iterate runs the procedure once and its gradient once; the
parameters are the car's (its defaults with ``params`` on top), the allowed ranges of the
manifest intersected with ``bounds``.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.errors import ParameterError, SimulationError
from vehicle_eom.runtime.files import atomic_write_text


@dataclass
class OptimiseResult:
    procedure: str
    targets: dict[str, float]
    free: list[str]
    start: dict[str, float]
    optimum: dict[str, float]
    kpis: dict[str, float]
    success: bool
    message: str
    history: list[dict] = field(default_factory=list)
    seconds: float = 0.0

    def __repr__(self) -> str:
        got = ", ".join(f"{k} {self.kpis[k]:.5g} (target {v:.5g})" for k, v in self.targets.items())
        moved = ", ".join(f"{n} {self.start[n]:.5g} -> {self.optimum[n]:.5g}" for n in self.free)
        return f"OptimiseResult({self.procedure}: {got}; {moved}; {self.message})"

    def save(self, folder: Path, manifest: dict) -> list[Path]:
        """optimised.toml (a parameter file every command accepts), optimise.json, optimise.png."""
        from vehicle_eom.runtime.files import output_path
        from vehicle_eom.runtime.inputs.params import format_toml
        from vehicle_eom.runtime.reports.plots import save_figure, subplots

        folder = output_path(folder, "folder")
        folder.mkdir(parents=True, exist_ok=True)
        toml = folder / "optimised.toml"
        header = (f"vehicle-eom optimise: {self.procedure}, targets "
                  + ", ".join(f"{k}={v:g}" for k, v in self.targets.items()))  # fmt: skip
        atomic_write_text(toml, format_toml(self.optimum, manifest, header))
        doc = folder / "optimise.json"
        atomic_write_text(doc, json.dumps({k: v for k, v in vars(self).items()}, indent=2, default=float) + "\n")
        fig, axes = subplots(1, 2, figsize=(10, 3.8))
        from matplotlib.ticker import MaxNLocator

        it = np.arange(1, len(self.history) + 1)  # numbered as the progress lines number them
        for k, target in self.targets.items():
            axes[0].plot(it, [h["kpis"][k] for h in self.history], "o-", label=k)
            axes[0].axhline(target, ls="--", color="0.4", lw=1)
        axes[0].set(xlabel="evaluation", ylabel="KPI (dashed: target)")
        for n in self.free:
            axes[1].plot(it, [h["x"][n] / self.start[n] if self.start[n] else h["x"][n] for h in self.history],
                         "o-", label=n)  # fmt: skip
        axes[1].set(xlabel="evaluation", ylabel="parameter / start value [-]")
        for ax in axes:
            ax.grid(alpha=0.3)
            ax.legend(loc="best", fontsize=8)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        fig.suptitle(f"optimise {self.procedure}: {self.message}")
        fig.tight_layout()
        return [toml, doc, save_figure(fig, folder / "optimise.png")]


def parse_targets(text) -> dict[str, float]:
    """``yaw_rate_gain=0.36`` (comma-separated) -> {key: value}."""
    from vehicle_eom.runtime.inputs.params import parse_assignments

    if isinstance(text, dict):
        return {str(k): float(v) for k, v in text.items()}
    out = parse_assignments(text, "target", "yaw_rate_gain=0.36")
    if not out:
        raise ParameterError("--target: give at least one KEY=VALUE")
    return out


@checked(targets=("name", "mapping"), progress=("callable", None))
def optimise(procedure: str, targets, free: list[str], bounds: dict | None = None, *, max_evaluations: int = 20,
             tolerance: float = 1e-4, progress=print, settings: dict | None = None,
             **model) -> OptimiseResult:  # fmt: skip
    """Meet ``targets`` of ``procedure`` (see the module docstring); returns an `OptimiseResult`.

    ``model``: the car, the model choice of the procedures (`procedures.vehicle`), its chassis
    controllers included (``abs=True``: their parameters, e.g. ``abs_slip``, may be free);
    ``settings``: the procedure's own keywords (e.g. ``{"deceleration": 8.8}`` for braking).
    """
    from scipy.optimize import least_squares

    from vehicle_eom.runtime.inputs.params import bound_value, parameter_table
    from vehicle_eom.runtime.procedures import PROCEDURES, vehicle

    record = PROCEDURES.get(procedure)
    if record is None:
        raise ParameterError(f"--procedure {procedure!r}: one of {', '.join(sorted(PROCEDURES))}")
    if not record.differentiated:
        have = ", ".join(p.name for p in PROCEDURES.values() if p.differentiated)
        raise ParameterError(f"--procedure {procedure}: its KPIs have no gradient ({record.why_not_differentiated()}); "
                             f"have: {have}")  # fmt: skip
    targets = parse_targets(targets)
    car = vehicle(**model)
    probe = record.differentiated
    for k, v in targets.items():
        if k not in probe:
            why = f" ({record.not_differentiable[k]})" if k in record.not_differentiable else ""
            raise ParameterError(f"--target {k}{why}: {procedure} differentiates {', '.join(probe)}; use one of those")
        if not (math.isfinite(v) and v != 0):
            raise ParameterError(f"--target {k}={v}: a finite, non-zero value")
    from vehicle_eom.runtime.driver.closed_loop import closed_loop_manifest
    from vehicle_eom.runtime.model import Model

    controlled = car.model
    if car.choice is not None and any(car.choice.controllers.values()):
        # the parameter table of the car with its chassis controllers, whose parameters may be free too; nothing
        # is composed here (the procedure composes them with its driver): check_free reads the table alone
        variant, manifest = closed_loop_manifest(car.model, car.choice.loop())
        controlled = Model(variant, car.model.model_dir, manifest, None, None, None)
    free = controlled.check_free(list(free), "--free")
    if not free:
        raise ParameterError("--free: name the parameters to move, e.g. --free i_s,k_s")
    table = parameter_table(controlled.manifest)
    lo = np.array([bound_value(table[n]["low"]) for n in free])
    hi = np.array([bound_value(table[n]["high"]) for n in free])
    for k, (a, b) in (bounds or {}).items():
        j = free.index(k)
        lo[j], hi[j] = max(lo[j], a), min(hi[j], b)
    x0 = np.array([car.values[n] for n in free])
    if np.any(x0 < lo) or np.any(x0 > hi):
        raise ParameterError("--bounds: the start values must lie inside the bounds")
    scale = np.where(x0 != 0, np.abs(x0), 1.0)
    history: list[dict] = []
    cache: dict = {}
    keys = list(targets)
    t_start = time.perf_counter()

    def evaluate(y):
        x = y * scale
        key = tuple(np.round(x, 14))
        if key not in cache:
            values = dict(car.values, **dict(zip(free, x)))
            try:
                res = record(choice=car.choice, params=values, **(settings or {}))
                grad = record.gradients(res, free=free, kpis=keys)
            except SimulationError as err:
                # a car the procedure cannot run (e.g. no trimmed start): a large miss, so the
                # trust region shrinks back towards the last good point
                if progress:
                    progress("  evaluation at " + ", ".join(f"{n}={v:.5g}" for n, v in zip(free, x))
                             + f" failed ({str(err)[:80]}); stepping back")  # fmt: skip
                last = next(reversed(cache.values()), (None, np.zeros((len(keys), len(free)))))[1]
                cache[key] = (np.full(len(keys), 1e3), last)
                return cache[key]
            r = np.array([(res.kpis[k] - targets[k]) / targets[k] for k in keys])
            J = np.array([[grad[k]["gradient"][n] * scale[j] / targets[k] for j, n in enumerate(free)] for k in keys])
            cache[key] = (r, J)
            history.append({"x": dict(zip(free, map(float, x))), "kpis": {k: float(res.kpis[k]) for k in keys}})
            if progress:
                progress(f"  evaluation {len(history)}: " + ", ".join(f"{n}={v:.5g}" for n, v in zip(free, x))
                         + "; " + ", ".join(f"{k}={res.kpis[k]:.5g}" for k in keys))  # fmt: skip
        return cache[key]

    sol = least_squares(lambda y: evaluate(y)[0], x0 / scale, jac=lambda y: evaluate(y)[1],
                        bounds=(lo / scale, hi / scale), xtol=tolerance, ftol=tolerance * 1e-2,
                        max_nfev=max_evaluations, method="trf")  # fmt: skip
    best = min(history, key=lambda h: sum(((h["kpis"][k] - targets[k]) / targets[k]) ** 2 for k in keys))
    met = all(abs(best["kpis"][k] / targets[k] - 1) < 1e-3 for k in keys)
    return OptimiseResult(
        procedure, targets, free, dict(zip(free, map(float, x0))), dict(best["x"]), dict(best["kpis"]),
        bool(met), "targets met within 0.1 %" if met else f"not met: {sol.message}", history,
        time.perf_counter() - t_start,
    )  # fmt: skip
