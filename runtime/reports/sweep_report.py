"""Files a sweep writes besides sweep.nc: report.md, indices.json and plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.display import parameter_units, with_unit
from vehicle_eom.runtime.files import atomic_write_text
from vehicle_eom.runtime.reports.plots import save_figure, subplots


def metrics(ds) -> list[str]:
    """The per-sample metrics of a sweep Dataset (its floating-point variables over sample alone)."""
    return [n for n, v in ds.data_vars.items() if v.dims == ("sample",) and v.dtype.kind == "f"]


def scatter_figure(design, ds, metric: str):
    """A Figure of ``metric`` against each sampled parameter (failed samples left out)."""
    failed = ds["failed"].values
    units = parameter_units(ds)
    fig, ax = subplots(1, len(design.names), figsize=(4 * len(design.names), 3.5), squeeze=False)
    for a, (j, name) in zip(ax[0], enumerate(design.names)):
        a.plot(design.samples[~failed, j], ds[metric].values[~failed], ".", ms=3)
        a.set(xlabel=with_unit(name, units.get(name, "")), ylabel=with_unit(metric, ds[metric].attrs.get("units", "")))
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def indices_figure(design, metric: str, indices: dict, ds=None):
    """A bar chart of the Sobol (S1, ST) or Morris (mu*, sigma) indices of ``metric``, with confidence intervals.

    ``ds``: the sweep's Dataset, for the units of the metric (Morris) and of the parameters (tick labels).
    """
    units = parameter_units(ds)
    unit = ds[metric].attrs.get("units", "") if ds is not None and metric in ds else ""
    fig, ax = subplots(figsize=(max(5, 1.2 * len(design.names)), 3.8))
    x = np.arange(len(design.names))
    if "S1" in indices:
        ax.bar(x - 0.2, indices["S1"], 0.4, yerr=indices["S1_conf"], label="first order S1", capsize=3)
        ax.bar(x + 0.2, indices["ST"], 0.4, yerr=indices["ST_conf"], label="total ST", capsize=3)
        ax.set_ylabel("Sobol index [-]")
    else:
        ax.bar(x - 0.2, indices["mu_star"], 0.4, yerr=indices["mu_star_conf"], label="mu*", capsize=3)
        ax.bar(x + 0.2, indices["sigma"], 0.4, label="sigma")
        # SALib's elementary effects are per step of the normalised range: in the metric's unit
        ax.set_ylabel(with_unit(f"elementary effect on {metric}", unit))
    ax.set_xticks(x, [with_unit(n, units.get(n, "")) for n in design.names])
    ax.set(xlabel="parameter [unit]", title=f"{design.kind} indices of {metric}")
    ax.grid(alpha=0.3, axis="y")
    ax.legend()
    fig.tight_layout()
    return fig


def write_sweep_report(out: Path, design, ds, metric: str, indices: dict | None) -> None:

    out = Path(out)
    failed = ds["failed"].values
    lines = [
        f"# Sweep: {design.kind} design, {len(design.samples)} runs, {int(failed.sum())} failed",
        "",
        "| metric | min | median | max |",
        "|---|---|---|---|",
    ]
    for m in metrics(ds):
        v = ds[m].values[~failed]
        if v.size:
            lines.append(f"| {m} | {v.min():.4g} | {np.median(v):.4g} | {v.max():.4g} |")
    if failed.any():
        lines += ["", "## Failed runs", ""]
        lines += [f"- sample {int(k)}: {ds['error'].values[k]}" for k in np.flatnonzero(failed)[:20]]
    save_figure(scatter_figure(design, ds, metric), out / "scatter.png")
    lines += ["", "![scatter](scatter.png)"]
    if indices is not None:
        data = {k: np.asarray(v).tolist() for k, v in indices.items()}
        atomic_write_text(
            out / "indices.json", json.dumps({"metric": metric, "names": list(design.names)} | data, indent=1) + "\n"
        )
        if "S1" in indices:
            lines += ["", f"## Sobol indices of {metric}", "", "| parameter | S1 | ST |", "|---|---|---|"]
            lines += [
                f"| {n} | {indices['S1'][k]:.3f} ± {indices['S1_conf'][k]:.3f} | "
                f"{indices['ST'][k]:.3f} ± {indices['ST_conf'][k]:.3f} |"
                for k, n in enumerate(design.names)
            ]
        else:
            lines += ["", f"## Morris screening of {metric}", "", "| parameter | mu* | sigma |", "|---|---|---|"]
            lines += [
                f"| {n} | {indices['mu_star'][k]:.4g} ± {indices['mu_star_conf'][k]:.3g} | {indices['sigma'][k]:.4g} |"
                for k, n in enumerate(design.names)
            ]
        save_figure(indices_figure(design, metric, indices, ds), out / "indices.png")
        lines += ["", "![indices](indices.png)"]
    atomic_write_text(out / "report.md", "\n".join(lines) + "\n")
