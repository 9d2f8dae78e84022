"""An animation of a run: the car from above on its path, and from behind with roll and
pitch exaggerated (Pillow for GIF, ffmpeg for MP4 where installed).

Needs the columns x_c, y_c, psi, phi, theta and z_c (every run's output vocabulary has them).

Speed: the figure's static part (axes, path, cones) is drawn once; each frame restores it
and draws only the moving artists (blitting), and GIF frames are kept as 8-bit palette
images on one shared palette. The default 12.5 frames per simulated second (at speedup 1)
is smooth enough for a car body and keeps a 10 s run's GIF small (a full redraw and an RGBA
copy of every frame at 20 fps took minutes and hundreds of MB).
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
    fps: float = 12.5,
    speedup: float = 1.0,
    cones=None,
    title: str = "",
    dpi: int = 80,
    progress: bool = True,
) -> Path:
    """Write an animation of the run in ``columns`` (name -> array) to ``path`` (.gif or .mp4).

    ``length``, ``width``: the body rectangle; ``rear``: centre of mass to its rear end (m).
    ``exaggerate``: factor on roll and pitch in the rear view. ``speedup``: simulated seconds
    per second of animation. ``fps``: frames per second of animation; ``dpi``: pixels per inch
    of the 11 x 4.6 in figure. ``cones``: (x, y_left, y_right) rows drawn in the top view.
    ``progress``: a progress bar of the frames on stderr.
    """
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
    top.set(xlabel="x_c [m]", ylabel="y_c [m]", title="from above")
    top.legend(loc="upper left", fontsize=8)
    body = Polygon(np.zeros((4, 2)), closed=True, fc="tab:blue", ec="k", alpha=0.8, animated=True)
    top.add_patch(body)
    back.set(xlim=(-1.6, 1.6), ylim=(-0.2, 2.0), xlabel="lateral [m]", ylabel="height [m]",
             title=f"from behind (roll and pitch x{exaggerate:g})")  # fmt: skip
    back.set_aspect("equal")
    back.axhline(0, color="0.3", lw=2)
    shell = Polygon(np.zeros((4, 2)), closed=True, fc="tab:blue", ec="k", alpha=0.8, animated=True)
    back.add_patch(shell)
    label = back.text(0.02, 0.95, "", transform=back.transAxes, va="top", fontsize=9, animated=True)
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

    from tqdm import tqdm

    from vehicle_eom.runtime.progress import shown

    fig.set_dpi(dpi)
    bar = tqdm(total=len(frames), desc=f"animate {path.name}", unit="frame", disable=not (progress and shown()),
               leave=False)  # fmt: skip
    try:
        with atomic_path(path) as tmp:
            if path.suffix == ".gif":
                _write_gif(fig, draw, frames, tmp, fps, bar)
            else:
                _write_mp4(fig, draw, frames, tmp, fps, dpi, bar)
    finally:
        bar.close()
    return path


def _blitted_frames(fig, draw, frames):
    """RGB arrays of the frames: the static figure drawn once, the moving artists over it."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # the figure is made outside pyplot: give it a raster canvas
    canvas.draw()  # everything but the animated artists
    background = canvas.copy_from_bbox(fig.bbox)
    for k in frames:
        canvas.restore_region(background)
        for artist in draw(k):
            artist.axes.draw_artist(artist)
        yield np.asarray(canvas.buffer_rgba())[..., :3]


def _write_gif(fig, draw, frames, tmp: Path, fps: float, bar) -> None:
    from PIL import Image

    images, palette = [], None
    for rgb in _blitted_frames(fig, draw, frames):
        image = Image.fromarray(rgb)  # copies the canvas's buffer
        if palette is None:  # one palette for every frame: no flicker, and quantising against it is fast
            palette = image.quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        images.append(image.quantize(palette=palette, dither=Image.Dither.NONE))
        bar.update()
    images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)


def _write_mp4(fig, draw, frames, tmp: Path, fps: float, dpi: int, bar) -> None:
    from matplotlib.animation import FFMpegWriter

    if not FFMpegWriter.isAvailable():
        raise ParameterError("animate: MP4 needs ffmpeg on the PATH; write a .gif instead")
    for artist in draw(frames[0]):  # the writer grabs whole figures: the moving artists drawn with them
        artist.set_animated(False)
    writer = FFMpegWriter(fps=fps)
    with writer.saving(fig, str(tmp), dpi):
        for k in frames:
            draw(k)
            writer.grab_frame()
            bar.update()
