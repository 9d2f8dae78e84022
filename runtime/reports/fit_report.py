"""Files a fit writes: fitted.toml, report.md, report.json and plots."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib
import numpy as np

from vehicle_eom.runtime.display import with_unit
from vehicle_eom.runtime.files import atomic_write_text
from vehicle_eom.runtime.inputs.params import format_toml
from vehicle_eom.runtime.reports.plots import save_figure, subplots


def _table_md(names, est, se, ci, initial=None):
    head = "| parameter | " + ("initial | " if initial else "") + "estimate | std. error | 95 % interval |"
    lines = [head, "|---" * (5 if initial else 4) + "|"]
    for n in names:
        init = f"{initial[n]:.6g} | " if initial else ""
        lines.append(f"| {n} | {init}{est[n]:.6g} | {se[n]:.3g} | [{ci[n][0]:.6g}, {ci[n][1]:.6g}] |")
    return lines


def output_units(manifest: dict, names) -> list[str]:
    """The unit of each output column (the output vocabulary of any of the set's variants)."""
    units = {o["name"]: o.get("unit", "") for v in manifest.get("variants", {}).values() for o in v.get("outputs", ())}
    return [units.get(n, "") for n in names]


def experiment_figure(result, k: int, exp, units: dict | None = None):
    """A Figure of experiment ``k`` of a fit: each fitted signal, measured and fitted, against time.

    ``units``: unit of each signal, for the axis labels.
    """
    units = units or {}
    sigs = list(exp.measurement.signals)
    fig, ax = subplots(len(sigs), 1, figsize=(8, 2.8 * len(sigs)), squeeze=False)
    for a, n in zip(ax[:, 0], sigs):
        a.plot(exp.measurement.t, exp.measurement.signals[n], ".", ms=3, label="measured")
        a.plot(exp.measurement.t, result.fitted[(k, n)], "-", label="fitted")
        a.set(xlabel="t [s]", ylabel=with_unit(n, units.get(n, "")))
        a.grid(alpha=0.3)
        a.legend()
    fig.suptitle(f"experiment {k}: {exp.name}")
    fig.tight_layout()
    return fig


def write_dynamic_report(out: Path, result, experiments, base_values: dict, manifest: dict, model_outputs) -> None:
    """fitted.toml, report.json, report.md and a figure per experiment of a dynamic fit, in ``out``.

    fitted.toml holds the estimates alone (never a parameter the variant does not use, never the
    values the run took from elsewhere), so it layers on top of any scenario.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # only the estimates: the scenario's, the tyre files' and the default values the fit ran
    # with stay where they come from, so this file on top of another scenario keeps that one's
    header = (
        "parameters fitted by `vehicle-eom fit`"
        + ("" if result.converged else " (NOT CONVERGED: last iterate)")
        + f"\nfree: {', '.join(result.free)}; every other parameter as in the fit's run (not repeated here)"
    )
    atomic_write_text(out / "fitted.toml", format_toml(dict(result.estimate), manifest, header))
    atomic_write_text(out / "report.json", json.dumps(result.to_json(), indent=2) + "\n")
    lines = [
        "# Parameter fit",
        "",
        f"- status: {'converged' if result.converged else 'NOT converged'} ({result.message})",
        f"- {result.iterations} iterations, {result.simulations} simulations, {result.sensitivity_runs} "
        "of them with IDAS forward sensitivities, "
        f"{result.seconds:.2f} s",
        f"- final cost {result.cost:.6g}, information condition number {result.condition_number:.3g}",
        "",
    ]
    lines += _table_md(result.free, result.estimate, result.std_error, result.interval95, result.initial)
    lines += ["", "## Correlation", "", "| | " + " | ".join(result.free) + " |", "|---" * (len(result.free) + 1) + "|"]
    for i, n in enumerate(result.free):
        lines.append(
            f"| {n} | " + " | ".join(f"{result.correlation[i, j]:+.3f}" for j in range(len(result.free))) + " |"
        )
    if result.warnings:
        lines += ["", "## Warnings", ""] + [f"- {w}" for w in result.warnings]
    lines += ["", "## Residuals", "", "| experiment | signal | sigma | RMS residual |", "|---|---|---|---|"]
    for (k, n), r in result.residuals.items():
        lines.append(f"| {k} | {n} | {result.sigma[f'{k}:{n}']:.4g} | {np.sqrt(np.mean(r**2)):.4g} |")
    for k, exp in enumerate(experiments):
        save_figure(experiment_figure(result, k, exp, dict(zip(model_outputs, output_units(manifest, model_outputs)))),
                    out / f"fit_experiment{k}.png")  # fmt: skip
        lines += ["", f"![experiment {k}](fit_experiment{k}.png)"]
    atomic_write_text(out / "report.md", "\n".join(lines) + "\n")


def write_map_report(out: Path, fits: list, manifest: dict, base_values: dict, data: dict) -> None:
    """fitted.toml, report.md/json and the family plot (paper Fig. 2 style)."""

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    est = {}
    for f in fits:
        est |= f.estimate
    atomic_write_text(
        out / "fitted.toml",
        format_toml(est, manifest, "engine maps fitted by `vehicle-eom fit-map` (only the maps' coefficients)"),
    )
    atomic_write_text(out / "report.json", json.dumps([f.to_json() for f in fits], indent=2) + "\n")
    lines = ["# Engine map fit", ""]
    for f in fits:
        lines += [f"## {f.map}: n = {f.n}, R² = {f.r2:.6f}, residual sigma = {f.sigma:.4g}", ""]
        lines += _table_md(list(f.estimate), f.estimate, f.std_error, f.interval95)
        lines.append("")
    P = dict(base_values) | est
    fig, ax = subplots(figsize=(9, 4.8))
    n = np.linspace(800, 4500, 200)
    w = n * np.pi / 30
    M_fl = P["a_fl1"] + P["a_fl2"] * n + P["a_fl3"] * n**2
    levels = np.linspace(0.1, 1.0, 6) * 0.012  # rack positions h (m)
    cmap = matplotlib.colormaps["viridis"]
    for k, h in enumerate(levels):
        wp = P["i_p"] * w
        q = P["b1"] + P["b2"] * wp + P["b3"] * h + P["b4"] * wp**2 + P["b5"] * h**2 + P["b6"] * wp * h
        M = P["a1"] + P["a2"] * q + P["a3"] * w + P["a4"] * q**2 + P["a5"] * w**2 + P["a6"] * q * w
        ax.plot(n, np.minimum(M, M_fl), color=cmap(k / (len(levels) - 1)), lw=1.2, label=f"h = {h * 1e3:.1f} mm")
    ax.plot(n, M_fl, color="k", lw=2, label="full load (eq 14)")
    measured = []
    for name, cols in data.items():
        if "omega_d" in cols and "M" in cols:
            ax.plot(cols["omega_d"] * 30 / np.pi, cols["M"], ".", ms=3, color="C1", label=f"data ({Path(name).name})")
            measured.append(cols["M"])
        elif "n_d" in cols and "M" in cols:
            ax.plot(cols["n_d"], cols["M"], "x", ms=4, color="C3", label=f"data ({Path(name).name})")
            measured.append(cols["M"])
    # the torque range of the engine, not of a characteristic extrapolated far below zero
    top = 1.1 * max(float(np.max(M_fl)), *(float(np.max(m)) for m in measured))
    bottom = min(-0.1 * top, *(float(np.min(m)) for m in measured)) if measured else -0.1 * top
    ax.set_ylim(bottom, top)
    ax.set(xlabel="n_d [rpm]", ylabel="M_e [N·m]", title="fitted partial characteristics (eq 15-16) and full load")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    fig.tight_layout()
    save_figure(fig, out / "map_family.png")
    lines.append("![partial characteristics](map_family.png)")
    atomic_write_text(out / "report.md", "\n".join(lines) + "\n")
