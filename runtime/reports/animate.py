"""An animation of a run: the car from above on its path, and from behind with roll and
pitch exaggerated (matplotlib's Pillow writer for GIF, ffmpeg for MP4 where installed).

Needs the columns x_c, y_c, psi, phi, theta and z_c (every run's output vocabulary has them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.files import atomic_path

NEEDED = ("t", "x_c", "y_c", "psi", "phi", "theta", "z_c")


def animate(
    columns: dict,
    path: Path,
    *,
    length: float = 4.4,
    width: float = 1.75,
    rear: float = 2.4,
    exaggerate: float = 5.0,
    fps: int = 20,
    speedup: float = 1.0,
    cones=None,
    title: str = "",
) -> Path:
    """Write an animation of the run in ``columns`` (name -> array) to ``path`` (.gif or .mp4).

    ``length``, ``width``: the body rectangle; ``rear``: centre of mass to its rear end (m).
    ``exaggerate``: factor on roll and pitch in the rear view. ``speedup``: simulated seconds
    per second of animation. ``cones``: (x, y_left, y_right) rows drawn in the top view.
    """
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Polygon

    from vehicle_eom.runtime.reports.plots import subplots

    missing = [n for n in NEEDED if n not in columns]
    if missing:
        raise ParameterError(f"animate: the run has no column(s) {missing}; animate a run written by simulate")
    path = Path(path)
    if path.suffix not in (".gif", ".mp4"):
        raise ParameterError(f"animate: {path} must end in .gif or .mp4")
    t = np.asarray(columns["t"], float)
    if len(t) < 2:
        raise ParameterError("animate: the run has fewer than two output times")
    want = np.arange(t[0], t[-1] + 1e-9 * max(1.0, t[-1]), speedup / fps)
    frames = np.unique(np.rint(np.interp(want, t, np.arange(len(t)))).astype(int))  # the nearest output time
    x, y, psi = (np.asarray(columns[n], float) for n in ("x_c", "y_c", "psi"))
    phi, theta, z = (np.asarray(columns[n], float) for n in ("phi", "theta", "z_c"))

    fig, (top, back) = subplots(1, 2, figsize=(11, 4.6), width_ratios=(2.2, 1))
    top.plot(x, y, color="0.6", lw=1, label="path of the centre of mass")
    if cones is not None:
        c = np.asarray(cones, float)
        top.plot(c[:, 0], c[:, 1], "^", color="tab:orange", ms=5, label="cones")
        top.plot(c[:, 0], c[:, 2], "^", color="tab:orange", ms=5)
    pad = max(length, 3.0)
    top.plot([x.min() - pad, x.max() + pad], [y.min() - pad, y.max() + pad], alpha=0)  # room for the body
    top.set_aspect("equal", adjustable="datalim")
    top.set(xlabel="x [m]", ylabel="y [m]", title="from above")
    top.legend(loc="upper left", fontsize=8)
    body = Polygon(np.zeros((4, 2)), closed=True, fc="tab:blue", ec="k", alpha=0.8)
    top.add_patch(body)
    back.set(xlim=(-1.6, 1.6), ylim=(-0.2, 2.0), xlabel="lateral [m]", ylabel="height [m]",
             title=f"from behind (roll and pitch x{exaggerate:g})")  # fmt: skip
    back.set_aspect("equal")
    back.axhline(0, color="0.3", lw=2)
    shell = Polygon(np.zeros((4, 2)), closed=True, fc="tab:blue", ec="k", alpha=0.8)
    back.add_patch(shell)
    label = back.text(0.02, 0.95, "", transform=back.transAxes, va="top", fontsize=9)
    fig.suptitle(title)
    fig.tight_layout()
    front = length - rear

    def draw(k):
        c, s = np.cos(psi[k]), np.sin(psi[k])
        pts = [(front, width / 2), (front, -width / 2), (-rear, -width / 2), (-rear, width / 2)]
        body.set_xy([(x[k] + a * c - b * s, y[k] + a * s + b * c) for a, b in pts])
        r = -exaggerate * phi[k]  # phi > 0 rolls the right side down: clockwise seen from behind
        h0 = z[k] - 0.3  # body floor at 0.3 m below the centre of mass
        corners = np.array([(-width / 2, 0.0), (width / 2, 0.0), (width / 2, 1.2), (-width / 2, 1.2)])
        rot = np.array([[np.cos(r), -np.sin(r)], [np.sin(r), np.cos(r)]])
        shell.set_xy(corners @ rot.T + [0, h0])
        label.set_text(f"t = {t[k]:5.2f} s\nroll {np.degrees(phi[k]):+.2f} deg, pitch {np.degrees(theta[k]):+.2f} deg")
        return body, shell, label

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    with atomic_path(path) as tmp:
        if path.suffix == ".gif":
            anim.save(tmp, writer=PillowWriter(fps=fps))
        else:
            from matplotlib.animation import FFMpegWriter

            if not FFMpegWriter.isAvailable():
                raise ParameterError("animate: MP4 needs ffmpeg on the PATH; write a .gif instead")
            anim.save(tmp, writer=FFMpegWriter(fps=fps))
    return path
