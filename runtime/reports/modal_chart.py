"""The chart of a modal analysis (runtime/studies/modes_result.py): the modes in the complex
plane, and their damping ratios over their undamped frequencies."""

from __future__ import annotations

import math

import numpy as np

from vehicle_eom.runtime.reports.plots import subplots

#: damping ratios drawn as rays in the complex plane
ZETA_LINES = (0.1, 0.2, 0.4, 0.7)


def modes_figure(modes):
    """Two panels: the eigenvalues (upper half plane, both on symmetric log scales: Re in
    1/s, Im as the damped frequency in Hz) with lines of constant damping ratio, and damping ratio over
    undamped frequency (log), each mode numbered as in the legend below."""
    fig, ax = subplots(1, 2, figsize=(13, 5.8))
    colours = [f"C{k % 10}" for k in range(len(modes))]
    re = np.array([m.eigenvalue.real for m in modes])
    im = np.array([abs(m.eigenvalue.imag) / (2 * math.pi) for m in modes])
    span = max(1.0, float(np.max(np.abs(re)))) if len(modes) else 1.0
    top = 2.0 * max(1.0, float(np.max(im)) if len(modes) else 1.0)
    for zeta in ZETA_LINES:  # sigma = -zeta / sqrt(1 - zeta^2) * omega_d
        sigma = -np.geomspace(1e-3, span, 300)
        f = -sigma * math.sqrt(1 - zeta**2) / zeta / (2 * math.pi)
        ax[0].plot(sigma, f, color="0.75", lw=0.8, ls="--")
        k = int(np.argmin(np.abs(f - 0.7 * top)))
        ax[0].annotate(f"ζ = {zeta}", (sigma[k], f[k]), fontsize=7, color="0.45", ha="right")
    for k, (m, c) in enumerate(zip(modes, colours), start=1):
        label = f"{k}: {m.name} ({m.frequency:.3g} Hz, ζ = {m.damping_ratio:.2f})"
        ax[0].plot(re[k - 1], im[k - 1], "o" if m.oscillatory else "s", color=c, label=label)
        ax[0].annotate(str(k), (re[k - 1], im[k - 1]), textcoords="offset points", xytext=(4, 4), fontsize=8)
        ax[1].plot(m.frequency, m.damping_ratio, "o" if m.oscillatory else "s", color=c)
        ax[1].annotate(str(k), (m.frequency, m.damping_ratio), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax[0].set_xscale("symlog", linthresh=1.0)
    ax[0].set_yscale("symlog", linthresh=1.0)
    ax[0].set_ylim(-0.1, top)
    ax[0].set(xlabel="Re λ [1/s]", ylabel="Im λ / 2π, damped frequency [Hz]",
              title="eigenvalues (upper half plane; ■ real)")  # fmt: skip
    ax[0].axvline(0, color="k", lw=0.6)
    ax[1].set_xscale("log")
    ax[1].set(xlabel="undamped natural frequency [Hz]", ylabel="damping ratio ζ [-]",
              title="damping ratio over frequency")  # fmt: skip
    for a in ax:
        a.grid(alpha=0.3)
    p = modes.point
    fig.suptitle(f"Modes of {p.variant} at {p.describe()}, gear {p.gear} "
                 f"({len(modes.rigid)} rigid-body modes not shown)", fontsize=11)  # fmt: skip
    handles, labels = ax[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7.5, frameon=False)
    rows = math.ceil(len(labels) / 3)
    fig.tight_layout(rect=(0, 0.04 * rows + 0.02, 1, 0.96))
    return fig
