"""What `vehicle_eom.sweep` returns: the design and the Dataset of a sweep (studies/sweep.py).

A short repr (design, ranges with units, the metrics' medians), a small HTML table,
``indices()`` (Sobol or Morris, by SALib), ``plot()`` (the report's figures) and
``to_xarray()``; it unpacks as the pair ``design, ds``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.display import html_table, parameter_units, shortened, with_unit
from vehicle_eom.runtime.errors import ParameterError, ScenarioError
from vehicle_eom.runtime.studies.sweep import METRICS, SIGNALS, Design, analyze


@dataclass(frozen=True, eq=False, repr=False)
class SweepResult:
    """A global sweep: its design and its results.

    Unpacks as a pair: ``design, ds = ve.sweep(...)``.

    Attributes
    ----------
    design : Design
        The samples (n, k) of the parameters ``design.names`` within ``design.bounds``.
    dataset : xarray.Dataset or None
        Signals over sample x time, metrics per sample, the sampled parameters, failed and
        error, with ``units`` on every physical variable (``parameter_unit`` for the
        parameters); None when the sweep stopped before every batch was done.
    out : Path or None
        The folder with sweep.nc, sweep.json and the batches.
    """

    design: Design
    dataset: object = None
    out: Path | None = None

    def __iter__(self):
        return iter((self.design, self.dataset))

    @property
    def complete(self) -> bool:
        return self.dataset is not None

    def to_xarray(self):
        """The Dataset (as in sweep.nc), with units."""
        if self.dataset is None:
            where = f" in {self.out}" if self.out else ""
            raise ScenarioError(f"the sweep stopped before every batch was done; run it again to finish it{where}")
        return self.dataset

    def indices(self, metric: str = "v_final") -> dict:
        """Sobol S1/ST or Morris mu*/sigma of a metric (`analyze`), with confidence intervals."""
        return analyze(self.design, self._metric(metric).values, self.design.seed)

    def _metric(self, metric: str):
        if metric not in METRICS:
            raise ParameterError(f"{metric!r} is not a sweep metric; choose one of {', '.join(METRICS)}")
        return self.to_xarray()[metric]

    def plot(self, metric: str = "v_final", kind: str = "scatter"):
        """A matplotlib Figure: ``metric`` against each parameter (``kind="scatter"``), or the
        Sobol or Morris indices of ``metric`` (``kind="indices"``, for those designs)."""
        from vehicle_eom.runtime.reports.sweep_report import indices_figure, scatter_figure

        self._metric(metric)
        if kind == "scatter":
            return scatter_figure(self.design, self.dataset, metric)
        if kind == "indices":
            return indices_figure(self.design, metric, self.indices(metric), self.dataset)
        raise ParameterError(f"kind must be 'scatter' or 'indices', got {kind!r}")

    def _ranges(self) -> list[str]:
        units = parameter_units(self.dataset)
        return [
            with_unit(f"{n} {lo:.4g} .. {hi:.4g}", units.get(n, ""))
            for n, (lo, hi) in zip(self.design.names, self.design.bounds)
        ]

    def _headline(self) -> str:
        n = len(self.design.samples)
        if self.dataset is None:
            return f"SweepResult: {self.design.kind} design of {n} samples, stopped before every batch was done"
        failed = int(self.dataset["failed"].sum())
        return f"SweepResult: {self.design.kind} design of {n} samples, {failed} failed"

    def _medians(self) -> list[tuple[str, str, float, float, float]]:
        """(metric, unit, min, median, max) over the samples that did not fail."""
        ok = ~self.dataset["failed"].values
        out = []
        for m in METRICS:
            v = self.dataset[m].values[ok]
            if v.size:
                out.append((m, self.dataset[m].attrs.get("units", ""), v.min(), np.median(v), v.max()))
        return out

    def __repr__(self) -> str:
        lines = [self._headline(), f"  over {shortened(self._ranges(), 4)}"]
        if self.dataset is not None:
            shown = ", ".join(f"{m} {med:.4g}" + (f" {u}" if u else "") for m, u, _, med, _ in self._medians())
            lines.append(f"  median: {shown}")
            t = self.dataset["time"].values
            span = f"t = {t[0]:g} .. {t[-1]:g} s" if len(t) else "no times"
            lines.append(f"  signals {', '.join(SIGNALS)} over {len(t)} times ({span})")
        if self.out is not None:
            lines.append(f"  in {self.out}")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        rows = [] if self.dataset is None else [(m, u, f"{lo:.4g}", f"{med:.4g}", f"{hi:.4g}")
                                                for m, u, lo, med, hi in self._medians()]  # fmt: skip
        return html_table(("metric", "unit", "min", "median", "max"), rows, self._headline(),
                          "over " + "; ".join(self._ranges()))  # fmt: skip
