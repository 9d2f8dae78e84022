"""The standard charts of a tyre alone: pure-slip curves, the combined-slip envelope, load dependence."""

from __future__ import annotations

import numpy as np

from vehicle_eom.runtime.reports.plots import save_figure, subplots


def _pure_slip(ax, tyre, loads) -> None:
    alpha = np.radians(np.linspace(-15, 15, 121))
    kappa = np.linspace(-0.5, 0.5, 121)
    for i, Fz in enumerate(loads):
        label = f"Fz = {Fz / 1e3:.1f} kN"
        lat = tyre.forces(0.0, alpha, Fz)
        ax[0].plot(np.degrees(alpha), lat.Fy / 1e3, color=f"C{i}", label=label)
        ax[1].plot(np.degrees(alpha), lat.Mz, color=f"C{i}", label=label)
        ax[2].plot(kappa, tyre.forces(kappa, 0.0, Fz).Fx / 1e3, color=f"C{i}", label=label)
    ax[0].set(xlabel="slip angle alpha [deg]", ylabel="lateral force Fy [kN]", title="(a) lateral force, kappa = 0")
    ax[1].set(
        xlabel="slip angle alpha [deg]", ylabel="aligning moment Mz [N·m]", title="(b) aligning moment, kappa = 0"
    )
    ax[2].set(xlabel="slip ratio kappa [-]", ylabel="longitudinal force Fx [kN]",
              title="(c) longitudinal force, alpha = 0")  # fmt: skip


def _envelope(ax, tyre) -> None:
    kappa = np.linspace(-0.6, 0.6, 241)
    for i, deg in enumerate((0, 1, 2, 4, 8)):
        f = tyre.forces(kappa, np.radians(deg), tyre.nominal_load)
        ax.plot(f.Fy / 1e3, f.Fx / 1e3, color=f"C{i}", label=f"alpha = {deg} deg")
    ax.set(xlabel="lateral force Fy [kN]", ylabel="longitudinal force Fx [kN]",
           title=f"(d) combined slip, kappa -0.6..0.6, Fz = {tyre.nominal_load / 1e3:.1f} kN")  # fmt: skip
    ax.set_aspect("equal", adjustable="datalim")


def _load_dependence(ax, tyre) -> None:
    Fz = np.linspace(0.05, 2.5, 100) * tyre.nominal_load
    ax[0].plot(Fz / 1e3, -tyre.cornering_stiffness(Fz) / 1e3, color="C0", label="-K_yalpha (cornering)")
    ax[0].plot(Fz / 1e3, tyre.longitudinal_stiffness(Fz) / 1e3, color="C1", label="K_xkappa (longitudinal)")
    ax[0].set(xlabel="normal load Fz [kN]", ylabel="slip stiffness [kN/rad, kN/unit slip]",
              title="(e) slip stiffness against load")  # fmt: skip
    mu = tyre.peak_friction(Fz)
    ax[1].plot(Fz / 1e3, mu.mu_x, color="C1", label="mu_x = Dx / Fz")
    ax[1].plot(Fz / 1e3, mu.mu_y, color="C0", label="mu_y = Dy / Fz")
    ax[1].set(xlabel="normal load Fz [kN]", ylabel="peak friction coefficient [-]", title="(f) peak friction")
    for a in ax:
        a.axvline(tyre.nominal_load / 1e3, color="0.6", lw=0.8, ls="--")


def tyre_figure(tyre, loads, path=None):
    """Six panels: Fy, Mz against alpha and Fx against kappa at ``loads`` (N), the combined-slip
    envelope at nominal load, slip stiffnesses and peak friction against load (ISO 8855 axes, left side)."""
    fig, ax = subplots(2, 3, figsize=(15, 8.5))
    ax = ax.ravel()
    _pure_slip(ax[:3], tyre, loads)
    _envelope(ax[3], tyre)
    _load_dependence(ax[4:], tyre)
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(
        f"{tyre.data.path.name}: {tyre.fmt}, left wheel, ISO 8855 axes, the file's inflation pressure, no camber"
    )
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig
