"""Figures: replicas of the paper's Fig. 3 and Fig. 4, and an overview of any run.

A line of more than `MAX_POINTS` points is drawn decimated (`decimated`: the extremes of
each bucket of consecutive points, so peaks and the envelope look the same), which keeps
a figure cheaper than the run it shows however fine its output step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from vehicle_eom.derive.corners import WHEELS
from vehicle_eom.runtime.files import atomic_path


def subplots(*shape, figsize, **kw):
    """A figure outside pyplot: no GUI backend needed, and a notebook's backend is left alone."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*shape, **kw)


#: Most points drawn per line (a 15-inch figure at 120 dpi is 1800 pixels wide).
MAX_POINTS = 4000


def decimated(x, y, max_points: int = MAX_POINTS):
    """``(x, y)`` with at most about ``max_points`` points: per bucket of consecutive points, the
    first and last and those where x and y are smallest and largest, in their order (NaN kept as a gap)."""
    x, y = np.asarray(x), np.asarray(y)
    n = len(y)
    if n <= max_points or x.shape != y.shape or x.ndim != 1:
        return x, y
    per = int(np.ceil(n / max(1, max_points // 6)))  # six points kept per bucket at most
    rows = -(-n // per)
    pad = rows * per - n
    keep = [np.arange(rows) * per, np.minimum(np.arange(rows) * per + per - 1, n - 1)]
    for v in (x, y):
        v = np.asarray(v, float)
        nan = np.isnan(v)
        for fill, pick in ((np.inf, np.argmin), (-np.inf, np.argmax)):
            a = np.concatenate([np.where(nan, fill, v), np.full(pad, fill)]).reshape(rows, per)
            keep.append(np.minimum(np.arange(rows) * per + pick(a, axis=1), n - 1))
        keep.append(np.flatnonzero(nan))  # gaps stay gaps
    idx = np.unique(np.concatenate(keep))
    return x[idx], y[idx]


def _plot(ax, x, y, *args, **kwargs):
    """``ax.plot`` of a decimated line (`decimated`)."""
    return ax.plot(*decimated(x, y), *args, **kwargs)


def save_figure(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fmt = Path(path).suffix.lstrip(".") or "png"
        # zlib level 1: a third of the time of the default level 6 for a file a fifth larger
        fig.savefig(tmp, dpi=120, format=fmt, **({"pil_kwargs": {"compress_level": 1}} if fmt == "png" else {}))
    return Path(path)


def figure3(sol, path: Path) -> Path:
    """Paper Fig. 3: effective torque (a) and cyclic fuel delivery (b) against time, Approach 2."""
    fig, ax = subplots(1, 2, figsize=(10, 3.8))
    _plot(ax[0], sol.t, sol["M_e"], color="C1")
    ax[0].set(xlabel="t [s]", ylabel="M_e [N·m]", title="(a) effective engine torque")
    _plot(ax[1], sol.t, sol["q_c"] * 1e6, color="C1")
    ax[1].set(xlabel="t [s]", ylabel="q_c [mg per stroke]", title="(b) cyclic fuel delivery (eq 18)")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle("Transient engine response, Approach 2")
    fig.tight_layout()
    return save_figure(fig, path)


def figure4(sols: dict, path: Path) -> Path:
    """Paper Fig. 4: trajectory (a) and speed (b) of both approaches."""
    fig, ax = subplots(1, 2, figsize=(10, 4))
    for label, sol in sols.items():
        _plot(ax[0], sol["x_c"], sol["y_c"], label=label)
        _plot(ax[1], sol.t, sol["v"], label=label)
    ax[0].set(xlabel="x_c [m]", ylabel="y_c [m]", title="(a) trajectory of the centre of mass")
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[1].set(xlabel="t [s]", ylabel="v [m/s]", title="(b) speed")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend()
    fig.tight_layout()
    return save_figure(fig, path)


def overview(sol, path: Path, title: str = "") -> Path:
    """Write `overview_figure` of a run to ``path``."""
    return save_figure(overview_figure(sol, title), path)


def columns_figure(sol, names: list[str], title: str = "") -> Figure:
    """One panel per named column of a run against time, with its unit and description."""
    n = len(names)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig, ax = subplots(rows, cols, figsize=(4.6 * cols, 3.3 * rows), squeeze=False)
    for a, name in zip(ax.ravel(), names):
        _plot(a, sol.t, sol[name])
        a.set(xlabel="t [s]", ylabel=f"{name} [{sol.units.get(name, '')}]", title=sol.descriptions.get(name, name))
        a.grid(alpha=0.3)
    for a in ax.ravel()[n:]:
        a.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


#: One colour and label per wheel in every figure.
WHEEL_COLOURS = {1: "C0", 2: "C1", 3: "C2", 4: "C3"}
WHEEL_LABELS = {1: "FL", 2: "FR", 3: "RL", 4: "RR"}


def _legend_below(ax, ncol: int = 4, handles=None) -> None:
    """A legend under the axes, off the data."""
    kw = {"handles": handles} if handles is not None else {}
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=ncol, fontsize=8, frameon=False, **kw)


def _wheels(ax, sol, name: str, style: str = "-", label_suffix: str = "") -> None:
    for i in WHEELS:
        _plot(ax, sol.t, sol[f"{name}{i}"], style, color=WHEEL_COLOURS[i], label=f"{WHEEL_LABELS[i]}{label_suffix}")


def overview_figure(sol, title: str = "") -> Figure:
    """Nine panels: speed, path, lateral response, normal loads, tyre forces, slips, engine, driver inputs.

    Wheels have the same colours in every panel (`WHEEL_COLOURS`); legends sit under the axes.
    """
    fig, ax = subplots(3, 3, figsize=(15, 11.5))
    t = sol.t
    _plot(ax[0, 0], t, sol["v"], color="C0")
    ax[0, 0].set(xlabel="t [s]", ylabel="v [m/s]", title="speed of the centre of mass")
    _plot(ax[0, 1], sol["x_c"], sol["y_c"], color="C0")
    ax[0, 1].set(xlabel="x_c [m]", ylabel="y_c [m]", title="path of the centre of mass")
    ax[0, 1].set_aspect("equal", adjustable="datalim")
    a = ax[0, 2]
    _plot(a, t, sol["yaw_rate"], color="C4", label="yaw rate [rad/s]")
    _plot(a, t, sol["beta"], color="C5", label="sideslip β [rad]")
    _plot(a, t, sol["delta"], color="C6", label="front steer δ [rad]")
    a.set(xlabel="t [s]", ylabel="angle [rad], yaw rate [rad/s]", title="lateral response")
    _legend_below(a, 3)
    _wheels(ax[1, 0], sol, "N")
    ax[1, 0].set(xlabel="t [s]", ylabel="N [N]", title="normal loads")
    _legend_below(ax[1, 0])
    _wheels(ax[1, 1], sol, "Fx")
    ax[1, 1].set(xlabel="t [s]", ylabel="Fx [N]", title="longitudinal tyre forces (wheel heading)")
    _legend_below(ax[1, 1])
    _wheels(ax[1, 2], sol, "Fy")
    ax[1, 2].set(xlabel="t [s]", ylabel="Fy [N]", title="lateral tyre forces (wheel heading)")
    _legend_below(ax[1, 2])
    a = ax[2, 0]
    _wheels(a, sol, "kappa", "-", " κ")
    _wheels(a, sol, "alpha", "--", " α [rad]")
    a.set(xlabel="t [s]", ylabel="slip ratio κ [-], slip angle α [rad]", title="tyre slips")
    _legend_below(a, 4)
    a = ax[2, 1]
    lines = _plot(a, t, sol["M_e"], color="C0", label="M_e [N·m]")
    lines += _plot(a, t, sol["M_c"], color="C1", label="M_c [N·m]")
    a.set(xlabel="t [s]", ylabel="torque [N·m]", title="engine")
    a2 = a.twinx()
    lines += _plot(a2, t, sol["n_d"], color="C2", label="n_d [rpm] (right)")
    a2.set_ylabel("n_d [rpm]")
    _legend_below(a, 3, handles=lines)
    a = ax[2, 2]
    lines = _plot(a, t, sol["delta_sw"], color="C4", label="steering wheel δ_sw [rad]")
    lines += _plot(a, t, sol["phi_p"], color="C5", label="pedal φ_p [rad]")
    a.set(xlabel="t [s]", ylabel="angle [rad]", title="driver inputs")
    a2 = a.twinx()
    lines += a2.step(*decimated(t, sol["gear"]), where="post", color="C3", label="gear [-] (right)")
    a2.set_ylabel("gear [-]")
    top = int(max(float(max(sol["gear"])), 1.0))
    a2.set_ylim(0.5, top + 0.5)
    a2.set_yticks(range(1, top + 1))
    _legend_below(a, 2, handles=lines)
    for a in ax.ravel():
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    # the spacing tight_layout finds for these panels, set at once: a layout pass costs as much as the drawing
    fig.subplots_adjust(left=0.065, right=0.962, bottom=0.097, top=0.91, wspace=0.37, hspace=0.6)
    return fig


def modes(sols: dict, path: Path) -> Path:
    """Variable-DOF runs: number of DOF, each wheel's mode and sliding velocity over time.

    Wheels have their colours of every figure (`WHEEL_COLOURS`); runs differ by line style.
    """
    fig, ax = subplots(1, 3, figsize=(15, 4.6))
    styles = ["-", "--", ":", "-."]
    for c, (label, sol) in enumerate(sols.items()):
        ls = styles[c % len(styles)]
        ax[0].step(*decimated(sol.t, sol["n_dof"]), where="post", color="k", ls=ls, label=label)
        for i in WHEELS:
            # wheel i's mode drawn in its own band: i - 1 (slipping) .. i - 0.2 (rolling)
            ax[1].step(*decimated(sol.t, (i - 1) + 0.8 * sol[f"mode{i}"]), where="post", color=WHEEL_COLOURS[i], ls=ls)
            name = WHEEL_LABELS[i] + (f", {label}" if len(sols) > 1 else "")
            _plot(ax[2], sol.t, sol[f"vs{i}"], color=WHEEL_COLOURS[i], ls=ls, label=name)
        for e in sol.meta.get("events", []):
            if e["kind"] != "engage refused":
                ax[0].axvline(e["t"], color="0.5", lw=0.6, ls=":")
    ax[0].set(xlabel="t [s]", ylabel="DOF [-]", title="number of degrees of freedom")
    ax[0].yaxis.set_major_locator(MaxNLocator(integer=True))
    _legend_below(ax[0], 2)
    ax[1].set(xlabel="t [s]", ylabel="wheel", title="wheel modes (upper level rolling, lower slipping)")
    ax[1].set_yticks([i - 0.6 for i in WHEELS], [WHEEL_LABELS[i] for i in WHEELS])
    ax[1].set_ylim(-0.2, 4.0)
    ax[2].set(xlabel="t [s]", ylabel="vs [m/s]", title="sliding velocity of the contact points")
    _legend_below(ax[2], 4)
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)
