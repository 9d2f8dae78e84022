"""What a dynamic fit returns (studies/fit.py): estimates, their uncertainty, how the fit went.

A short repr (status, cost, each parameter's estimate ± standard error with its unit), a
small HTML table, ``plot()`` (measured against fitted, the report's figure) and
``to_json()`` (report.json).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vehicle_eom.runtime.display import SHOWN, html_table
from vehicle_eom.runtime.errors import FitError


@dataclass(frozen=True, eq=False, repr=False)
class FitResult:
    """Estimates of a dynamic fit, their uncertainty, and how the fit went.

    Attributes
    ----------
    free : list[str]
        The fitted parameters.
    estimate, initial, std_error : dict[str, float]
        Estimate, starting value and standard error of each, in its unit (``units``).
    interval95 : dict[str, tuple[float, float]]
        95 % Student-t interval of each (its unit).
    correlation : ndarray
        Correlation matrix of the estimates, in ``free`` order.
    sigma : dict[str, float]
        Noise level of each fitted signal ("experiment:signal"), in the signal's unit.
    converged : bool
    message : str
    iterations, simulations, sensitivity_runs : int
        Evaluations of the residuals, runs, and runs with IDAS forward sensitivities.
    seconds : float
        Wall time of the fit (s).
    cost : float
        Half the sum of squared weighted residuals at the estimate (dimensionless).
    condition_number : float
        Of the Fisher information matrix.
    warnings : list[str]
        Parameter pairs the data cannot separate, a near-singular information matrix.
    residuals, fitted : dict[(int, str), ndarray]
        Model minus measurement, and the model, per (experiment, signal) at the measurement times.
    units : dict[str, str]
        Unit of each free parameter.
    signal_units : dict[str, str]
        Unit of each fitted signal.
    experiments : list[Experiment]
        The measured runs (for `plot`).
    """

    free: list[str]
    estimate: dict[str, float]
    initial: dict[str, float]
    std_error: dict[str, float]
    interval95: dict[str, tuple[float, float]]
    correlation: np.ndarray
    sigma: dict[str, float]
    converged: bool
    message: str
    iterations: int
    simulations: int
    sensitivity_runs: int
    seconds: float
    cost: float
    condition_number: float
    warnings: list[str] = field(default_factory=list)
    residuals: dict = field(default_factory=dict)
    fitted: dict = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    signal_units: dict[str, str] = field(default_factory=dict)
    experiments: list = field(default_factory=list)

    def _status(self) -> str:
        state = "converged" if self.converged else f"NOT converged ({self.message[:100]})"
        return (
            f"FitResult: {state} after {self.iterations} iterations; cost {self.cost:.6g}, "
            f"{self.simulations} simulations, {self.seconds:.2f} s"
        )

    def _rows(self) -> list[tuple[str, ...]]:
        """(parameter, initial, estimate, std. error, 95 % interval, unit) as text."""
        return [
            (n, f"{self.initial[n]:.6g}", f"{self.estimate[n]:.6g}", f"{self.std_error[n]:.3g}",
             f"[{self.interval95[n][0]:.6g}, {self.interval95[n][1]:.6g}]", self.units.get(n, ""))
            for n in self.free
        ]  # fmt: skip

    def __repr__(self) -> str:
        lines = [self._status()]
        lines += [f"  {n} = {est} ± {se}" + (f" {u}" if u else "") for n, _, est, se, _, u in self._rows()[:SHOWN]]
        if len(self.free) > SHOWN:
            lines.append(f"  ... ({len(self.free)} parameters in all)")
        if self.warnings:
            first = self.warnings[0]
            first = first if len(first) <= 100 else first[:97] + "..."
            lines.append(f"  {len(self.warnings)} warning(s): {first}")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        header = ("parameter", "initial", "estimate", "std. error", "95 % interval", "unit")
        return html_table(header, self._rows(), self._status(), "; ".join(self.warnings))

    def plot(self, experiment: int = 0):
        """A matplotlib Figure of one experiment (by index): each fitted signal, measured and fitted, against time."""
        from vehicle_eom.runtime.reports.fit_report import experiment_figure

        if not 0 <= experiment < len(self.experiments):
            raise FitError(
                f"experiment {experiment}: this fit has {len(self.experiments)} experiment(s) with their measurements"
            )
        return experiment_figure(self, experiment, self.experiments[experiment], self.signal_units)

    def to_json(self) -> dict:
        return {
            "free": self.free,
            "estimate": self.estimate,
            "initial": self.initial,
            "std_error": self.std_error,
            "interval95": {k: list(v) for k, v in self.interval95.items()},
            "correlation": self.correlation.tolist(),
            "sigma": self.sigma,
            "converged": self.converged,
            "message": self.message,
            "iterations": self.iterations,
            "simulations": self.simulations,
            "sensitivity_runs": self.sensitivity_runs,
            "seconds": self.seconds,
            "cost": self.cost,
            "condition_number": self.condition_number,
            "warnings": self.warnings,
            "units": self.units,
        }
