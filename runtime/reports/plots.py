"""Figures: replicas of the paper's Fig. 3 and Fig. 4, and an overview of any run."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from vehicle_eom.runtime.files import atomic_path


def subplots(*shape, figsize, **kw):
    """A figure outside pyplot: no GUI backend needed, and a notebook's backend is left alone."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*shape, **kw)


def save_figure(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format=Path(path).suffix.lstrip(".") or "png")
    return Path(path)


def figure3(sol, path: Path) -> Path:
    """Paper Fig. 3: effective torque (a) and cyclic fuel delivery (b) against time, Approach 2."""
    fig, ax = subplots(1, 2, figsize=(10, 3.8))
    ax[0].plot(sol.t, sol["M_e"], color="C1")
    ax[0].set(xlabel="t [s]", ylabel="M_e [N·m]", title="(a) effective engine torque")
    ax[1].plot(sol.t, sol["q_c"] * 1e6, color="C1")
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
        ax[0].plot(sol["x_c"], sol["y_c"], label=label)
        ax[1].plot(sol.t, sol["v"], label=label)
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
        a.plot(sol.t, sol[name])
        a.set(xlabel="t [s]", ylabel=f"{name} [{sol.units.get(name, '')}]", title=sol.descriptions.get(name, name))
        a.grid(alpha=0.3)
    for a in ax.ravel()[n:]:
        a.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def overview_figure(sol, title: str = "") -> Figure:
    """Six panels: speed, trajectory, yaw rate and sideslip, normal loads, tyre forces, engine."""
    fig, ax = subplots(2, 3, figsize=(14, 7))
    t = sol.t
    ax[0, 0].plot(t, sol["v"])
    ax[0, 0].set(xlabel="t [s]", ylabel="v [m/s]", title="speed")
    ax[0, 1].plot(sol["x_c"], sol["y_c"])
    ax[0, 1].set(xlabel="x_c [m]", ylabel="y_c [m]", title="trajectory")
    ax[0, 1].set_aspect("equal", adjustable="datalim")
    ax[0, 2].plot(t, sol["yaw_rate"], label="yaw rate [rad/s]")
    ax[0, 2].plot(t, sol["beta"], label="sideslip [rad]")
    ax[0, 2].plot(t, sol["delta"], label="steer δ [rad]")
    ax[0, 2].set(xlabel="t [s]", title="lateral response")
    ax[0, 2].legend(fontsize=8)
    for i in (1, 2, 3, 4):
        ax[1, 0].plot(t, sol[f"N{i}"], label=f"N{i}")
        ax[1, 1].plot(t, sol[f"Fx{i}"], label=f"Fx{i}")
        ax[1, 1].plot(t, sol[f"Fy{i}"], "--", label=f"Fy{i}")
    ax[1, 0].set(xlabel="t [s]", ylabel="N [N]", title="normal loads")
    ax[1, 0].legend(fontsize=8)
    ax[1, 1].set(xlabel="t [s]", ylabel="[N]", title="tyre forces (wheel axes)")
    ax[1, 1].legend(fontsize=7, ncol=2)
    ax[1, 2].plot(t, sol["M_e"], label="M_e [N·m]")
    ax[1, 2].plot(t, sol["M_c"], label="M_c [N·m]")
    ax2 = ax[1, 2].twinx()
    ax2.plot(t, sol["n_d"], color="C3", alpha=0.6, label="n_d [rpm]")
    ax2.set_ylabel("n_d [rpm]")
    ax[1, 2].set(xlabel="t [s]", title="engine")
    ax[1, 2].legend(fontsize=8, loc="upper left")
    for a in ax.ravel():
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def modes(sols: dict, path: Path) -> Path:
    """Variable-DOF runs: number of DOF, wheel modes and sliding velocities over time."""
    fig, ax = subplots(1, 3, figsize=(14, 3.8))
    for c, (label, sol) in enumerate(sols.items()):
        ax[0].step(sol.t, sol["n_dof"], where="post", color=f"C{c}", label=label)
        for i in (1, 2, 3, 4):
            ax[1].step(sol.t, sol[f"mode{i}"] + 0.03 * (i - 2.5), where="post", color=f"C{c}", alpha=0.4 + 0.15 * i)
            ax[2].plot(sol.t, sol[f"vs{i}"], color=f"C{c}", alpha=0.4 + 0.15 * i, label=f"{label}, wheel {i}")
        for e in sol.meta.get("events", []):
            if e["kind"] != "engage refused":
                ax[0].axvline(e["t"], color=f"C{c}", lw=0.6, ls=":")
    ax[0].set(xlabel="t [s]", ylabel="DOF", title="number of degrees of freedom")
    ax[0].legend(fontsize=8)
    ax[1].set(xlabel="t [s]", ylabel="mode", title="wheel modes (1 rolling, 0 slipping)", yticks=[0, 1])
    ax[2].set(xlabel="t [s]", ylabel="vs [m/s]", title="sliding velocity of the contact points")
    ax[2].legend(fontsize=7, ncol=2)
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)
