"""Road kinds: each a small value that builds its `Surface` (the README's "Roads").

One table, `KINDS`, maps a ``kind`` name of a ``[road]`` table to its class; each class
takes the table's keys as keyword arguments (lengths in m, slopes and frictions as
plain numbers) and checks them. Tracks: the left wheels run on y > 0, the right ones on
y < 0; a kind "across a track" changes y > 0 (``left``), y < 0 (``right``) or both,
blending over ``TRACK_BLEND`` m either side of y = 0.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, fields

import numpy as np

from vehicle_eom.runtime.arguments import check
from vehicle_eom.runtime.errors import ArgumentTypeError, ParameterError
from vehicle_eom.runtime.road.crg import crg_surface, locate_crg
from vehicle_eom.runtime.road.iso8608 import profiles as iso8608_profiles
from vehicle_eom.runtime.road.surface import Surface, even_grid

TRACK_BLEND = 0.25  # m: half-width of the blend between the tracks at y = 0
HALF_WIDTH = 10.0  # m: the road's half-width for kinds without a y table
TRACKS = ("both", "left", "right")
OBSTACLE_SAMPLES = 241  # grid points of a bump, pothole or step: from 1 m before it to 1 m after


def _num(kind: str, key: str, value, low=-math.inf, high=math.inf, strict=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ArgumentTypeError(f"{kind} road: {key} must be a number, got {value!r} ({type(value).__name__})")
    if not math.isfinite(value):
        raise ParameterError(f"{kind} road: {key} must be a finite number, got {value!r}")
    if value < low or value > high or (strict and value == low):
        rel = ">" if strict else ">="
        raise ParameterError(f"{kind} road: {key} must be {rel} {low:g}" + (f" and <= {high:g}" if high < math.inf
                                                                          else "") + f", got {value!r}")  # fmt: skip
    return float(value)


#: the y rows of a kind across the tracks: right track below -TRACK_BLEND, left above +TRACK_BLEND
TRACK_ROWS = np.array([-3 * TRACK_BLEND, -TRACK_BLEND, TRACK_BLEND, 3 * TRACK_BLEND])


def _track_rows(track: str, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(y grid, weight of the profile at each y) of a change across ``track``."""
    if track not in TRACKS:
        raise ParameterError(f"{kind} road: track must be one of {', '.join(TRACKS)}, got {track!r}")
    ys = TRACK_ROWS
    w = {"both": [1, 1, 1, 1], "left": [0, 0, 1, 1], "right": [1, 1, 0, 0]}[track]
    return ys, np.asarray(w, float)


def _even_y(ys: np.ndarray) -> tuple[float, float]:
    d = np.diff(ys)
    if not np.allclose(d, d[0]):
        raise AssertionError("internal: uneven y grid")
    return float(ys[0]), float(d[0])


class Road:
    """A road: `surface()` gives its grid of heights and frictions (runtime/road/surface.py)."""

    kind = "road"

    @staticmethod
    def of(**table) -> Road:
        """The road of a ``[road]`` table's keys: ``Road.of(kind="bump", height=0.05, length=0.5)``."""
        return road_from_dict(table, "Road.of")

    def surface(self) -> Surface:  # pragma: no cover - abstract
        raise NotImplementedError

    def key(self) -> tuple:
        """What a composed model's graph depends on: the kind and the grid's size."""
        return (self.kind, *self.surface().key())

    def at(self, x, y) -> dict:
        """Height z (m), slopes dz_dx, dz_dy (-) and friction mu (-) at points (x, y) (m)."""
        return self.surface().at(x, y)

    @property
    def relief(self) -> bool:
        return self.surface().relief

    def under_wheels(self, solution, params: dict | None = None) -> dict[str, np.ndarray]:
        """``z_road1..4`` and ``mu_road1..4`` along a run (runtime/road/compose.py)."""
        from vehicle_eom.runtime.road.compose import under_wheels

        return under_wheels(self, solution, params)


def _profile_surface(x: np.ndarray, profile_left, profile_right, track_w, mu, kind: str) -> Surface:
    """Left and right profiles along an even x on the `TRACK_ROWS` (the track weights ``track_w``);
    across both tracks the two inner rows alone (beyond them the edge's values hold: the same road
    on half the data)."""
    z = np.column_stack([profile_right * track_w[0], profile_right * track_w[1], profile_left * track_w[2],
                         profile_left * track_w[3]])  # fmt: skip
    m = 1.0 if mu is None else _num(kind, "mu", mu, 0.0)
    y0, dy = _even_y(TRACK_ROWS)
    if np.all(np.asarray(track_w) == 1.0):
        z, y0, dy = z[:, 1:3], y0 + dy, 2 * dy
    return Surface(float(x[0]), float(x[1] - x[0]), y0, dy, z, np.full_like(z, m), True, mu is not None)


def _on_even_y(x, ys, z, mu, relief, friction) -> Surface:
    """A Surface over x (even) and the given y rows, resampled onto an even y grid (linear across y)."""
    step = float(np.min(np.diff(ys)))
    y_even = np.arange(ys[0], ys[-1] + step / 2, step)
    zi = np.array([np.interp(y_even, ys, row) for row in z])
    mi = np.array([np.interp(y_even, ys, row) for row in mu])
    return Surface(float(x[0]), float(x[1] - x[0]), float(y_even[0]), step, zi, mi, relief, friction)


@dataclass(frozen=True)
class Flat(Road):
    """The plane z = 0 of friction ``mu`` (None: the tyre's own)."""

    mu: float | None = None
    kind = "flat"

    def surface(self):
        x = np.linspace(-1.0, 1.0, 4)
        mu = 1.0 if self.mu is None else _num(self.kind, "mu", self.mu, 0.0)
        return _on_even_y(x, np.array([-1.0, 1.0]), np.zeros((4, 2)), np.full((4, 2), mu), False, self.mu is not None)


@dataclass(frozen=True)
class Grade(Road):
    """Grade dz/dx (-, uphill along +x positive) and bank dz/dy (-, rising to the left positive) along x.

    ``distance`` (m, increasing) with ``grade`` and ``bank`` at each (linear between, held
    beyond); the height is the grade's integral plus bank times y, on ``samples`` points.
    A constant grade g is the model's plane slope alpha_x = -atan(g) (alpha_x is positive
    downhill), a constant bank b is alpha_y = -atan(b).
    """

    distance: tuple = (0.0, 1.0)
    grade: tuple = (0.0, 0.0)
    bank: tuple | None = None
    mu: float | None = None
    samples: int = 201
    kind = "grade"

    def surface(self):
        d = np.asarray(self.distance, float)
        g = np.asarray(self.grade, float)
        b = np.zeros_like(d) if self.bank is None else np.asarray(self.bank, float)
        if d.ndim != 1 or len(d) < 2 or g.shape != d.shape or b.shape != d.shape:
            raise ParameterError("grade road: give at least 2 distances and as many grade (and bank) values")
        if np.any(np.diff(d) <= 0):
            raise ParameterError(f"grade road: distance must increase strictly, got {list(d)}")
        if not (np.all(np.abs(g) < 1) and np.all(np.abs(b) < 1)):
            raise ParameterError("grade road: grade and bank are slopes dz/dx, dz/dy (0.05 is 5 %): give |value| < 1")
        x = np.linspace(d[0], d[-1], int(self.samples))
        gi, bi = np.interp(x, d, g), np.interp(x, d, b)
        H = np.concatenate([[0.0], np.cumsum(0.5 * (gi[1:] + gi[:-1]) * np.diff(x))])
        ys = np.array([-HALF_WIDTH, HALF_WIDTH])
        z = H[:, None] + bi[:, None] * ys[None, :]
        mu = 1.0 if self.mu is None else _num(self.kind, "mu", self.mu, 0.0)
        return Surface(float(x[0]), float(x[1] - x[0]), -HALF_WIDTH, 2 * HALF_WIDTH, z, np.full_like(z, mu),
                       False, self.mu is not None)  # fmt: skip


@dataclass(frozen=True)
class HeightMap(Road):
    """Heights ``z`` (m, a table of len(x) rows of len(y)) over an even grid ``x``, ``y`` (m)."""

    x: tuple = ()
    y: tuple = ()
    z: tuple = ()
    mu: float | None = None
    kind = "height_map"

    def surface(self):
        x, y, z = np.asarray(self.x, float), np.asarray(self.y, float), np.asarray(self.z, float)
        if z.shape != (len(x), len(y)) or len(x) < 4 or len(y) < 2:
            raise ParameterError(f"height_map road: z must be len(x) = {len(x)} rows (>= 4) of len(y) = {len(y)} "
                                 f"values (>= 2), got shape {z.shape}")  # fmt: skip
        for name, v in (("x", x), ("y", y)):
            if not np.allclose(np.diff(v), v[1] - v[0]) or v[1] <= v[0]:
                raise ParameterError(f"height_map road: {name} must be evenly spaced and increasing")
        mu = 1.0 if self.mu is None else _num(self.kind, "mu", self.mu, 0.0)
        return Surface(x[0], x[1] - x[0], y[0], y[1] - y[0], z, np.full_like(z, mu), True, self.mu is not None)


@dataclass(frozen=True)
class ISO8608(Road):
    """A random profile of ISO 8608 class ``class_`` (``class`` in a file) over ``length`` m from
    ``start``, seed ``seed``, tracks of coherence ``coherence`` (runtime/road/iso8608.py).

    ``lead_in`` (m, 0: none): the profile fades in from the level road over its first
    ``lead_in`` metres by a raised cosine, so a car standing before ``start`` starts on
    level ground (beyond the grid the edge's height, here 0, holds).
    """

    class_: str = "C"
    length: float = 100.0
    seed: int = 0
    coherence: float = 0.0
    step: float = 0.05
    start: float = 0.0
    mu: float | None = None
    lead_in: float = 0.0
    kind = "iso8608"

    def surface(self):
        x, zl, zr = iso8608_profiles(self.class_, self.length, self.step, self.seed, self.coherence)
        lead = _num(self.kind, "lead_in", self.lead_in, 0.0)
        if lead > 0:
            if lead >= self.length:
                raise ParameterError(f"iso8608 road: lead_in ({lead:g} m) must be shorter than its length "
                                     f"({self.length:g} m)")  # fmt: skip
            fade = 0.5 * (1.0 - np.cos(np.pi * np.clip((x - x[0]) / lead, 0.0, 1.0)))
            zl, zr = zl * fade, zr * fade
        _, w = _track_rows("both", self.kind)
        return _profile_surface(x + _num(self.kind, "start", self.start), zl, zr, w, self.mu, self.kind)


@dataclass(frozen=True)
class Obstacle(Road):
    """An obstacle at ``position`` (m along x) across ``track``; its profile is `profile`.

    ``envelope`` (m, 0: none, at most 2 m): the tyre's contact length, over which the
    profile is averaged (`enveloped`), so the road a wheel meets is the one its footprint
    envelops and a short step is no knife edge.
    """

    position: float = 10.0
    track: str = "both"
    mu: float | None = None
    step: float | None = None  # m: grid step (None: OBSTACLE_SAMPLES points, so one graph per kind)
    envelope: float = 0.0

    def extent(self) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def profile(self, s: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def surface(self):
        ys, w = _track_rows(self.track, self.kind)
        pos, ext = _num(self.kind, "position", self.position), self.extent()
        if self.step is None:
            x = np.linspace(pos - 1.0, pos + ext + 1.0, OBSTACLE_SAMPLES)
        else:
            x = even_grid(pos - 1.0, pos + ext + 1.0, _num(self.kind, "step", self.step, 0.0, strict=True), self.kind)
        p = self.profile(x - pos)
        length = _num(self.kind, "envelope", self.envelope, 0.0, 2.0)
        if length > 0:
            p = enveloped(p, float(x[1] - x[0]), length)
        return _profile_surface(x, p, p, w, self.mu, self.kind)


def enveloped(profile: np.ndarray, dx: float, length: float) -> np.ndarray:
    """The moving average of ``profile`` (m, on an even grid of step ``dx``) over ``length`` m.

    The fixed-footprint tyre of Captain, Boghani and Wormley (Vehicle System Dynamics 8,
    1979, "Analytical tire models for dynamic vehicle simulation"): the radial force of a
    tyre over an obstacle follows the mean penetration over its contact length, i.e. the
    road's height averaged over the footprint. Held at the ends' values beyond the grid.
    """
    n = max(1, int(round(length / dx)))
    if n == 1:
        return profile
    padded = np.concatenate([np.full(n, profile[0]), profile, np.full(n, profile[-1])])
    box = np.convolve(padded, np.full(n, 1.0 / n), mode="same")
    return box[n:-n]


@dataclass(frozen=True)
class Bump(Obstacle):
    """A cosine bump: z = height (1 - cos(2 pi s / length)) / 2 for 0 <= s <= length."""

    height: float = 0.05
    length: float = 0.5
    kind = "bump"

    def extent(self):
        return _num(self.kind, "length", self.length, 0.0, strict=True)

    def profile(self, s):
        h, L = _num(self.kind, "height", self.height), self.extent()
        return np.where((s >= 0) & (s <= L), 0.5 * h * (1 - np.cos(2 * np.pi * s / L)), 0.0)


@dataclass(frozen=True)
class Pothole(Bump):
    """A cosine pothole of ``depth`` (m, > 0) and ``length``."""

    depth: float = 0.05
    height: float = 0.0
    kind = "pothole"

    def profile(self, s):
        d = _num(self.kind, "depth", self.depth, 0.0, strict=True)
        return -Bump(height=d, length=self.length).profile(s)


@dataclass(frozen=True)
class Step(Obstacle):
    """A step of ``height`` reached over a linear ``ramp`` (m, > 0) from ``position``; held after."""

    height: float = 0.05
    ramp: float = 0.1
    kind = "step"

    def extent(self):
        return _num(self.kind, "ramp", self.ramp, 0.0, strict=True)

    def profile(self, s):
        return _num(self.kind, "height", self.height) * np.clip(s / self.extent(), 0.0, 1.0)


@dataclass(frozen=True)
class Sine(Obstacle):
    """z = amplitude sin(2 pi s / wavelength) over ``length`` m from ``position`` (whole waves)."""

    amplitude: float = 0.01
    wavelength: float = 5.0
    length: float = 100.0
    kind = "sine"

    def extent(self):
        lam = _num(self.kind, "wavelength", self.wavelength, 0.0, strict=True)
        return lam * max(1, round(_num(self.kind, "length", self.length, 0.0, strict=True) / lam))

    def profile(self, s):
        lam = _num(self.kind, "wavelength", self.wavelength, 0.0, strict=True)
        a = _num(self.kind, "amplitude", self.amplitude)
        return np.where((s >= 0) & (s <= self.extent()), a * np.sin(2 * np.pi * s / lam), 0.0)

    def surface(self):
        if self.step is None:
            return Sine(**{**{f.name: getattr(self, f.name) for f in fields(self)},
                           "step": float(self.wavelength) / 40}).surface()  # fmt: skip
        return super().surface()


@dataclass(frozen=True)
class SplitMu(Road):
    """Friction ``mu_left`` on y > 0 and ``mu_right`` on y < 0 from ``start`` (m) on; ``mu_before``
    until 1 m before ``start`` (None: the split everywhere)."""

    mu_left: float = 0.8
    mu_right: float = 0.2
    start: float = 0.0
    mu_before: float | None = None
    kind = "split_mu"

    def surface(self):
        ml, mr = (_num(self.kind, k, getattr(self, k), 0.0) for k in ("mu_left", "mu_right"))
        x0 = _num(self.kind, "start", self.start)
        before = 0.5 * (ml + mr) if self.mu_before is None else _num(self.kind, "mu_before", self.mu_before, 0.0)
        # held beyond the grid: mu_before before x0 - 1 m, the split from x0 on (linear between)
        x = x0 + np.arange(-1.0, 3.0)
        mu = np.tile(np.array([mr, mr, ml, ml]), (4, 1))
        if self.mu_before is not None:
            mu[0] = before
        y0, dy = _even_y(TRACK_ROWS)
        return Surface(float(x[0]), float(x[1] - x[0]), y0, dy, np.zeros((4, 4)), mu, False, True)


@dataclass(frozen=True)
class MuJump(Road):
    """Friction ``mu_before`` until ``position`` (m along x), ``mu_after`` from ``position + transition`` on."""

    position: float = 50.0
    mu_before: float = 1.0
    mu_after: float = 0.3
    transition: float = 0.5
    kind = "mu_jump"

    def surface(self):
        p = _num(self.kind, "position", self.position)
        t = _num(self.kind, "transition", self.transition, 0.0, strict=True)
        a, b = (_num(self.kind, k, getattr(self, k), 0.0) for k in ("mu_before", "mu_after"))
        x = even_grid(p - 3 * t, p + 4 * t, t, self.kind)
        mu = np.interp(x, [p, p + t], [a, b])
        return _on_even_y(x, np.array([-HALF_WIDTH, HALF_WIDTH]), np.zeros((len(x), 2)),
                          np.column_stack([mu, mu]), False, True)  # fmt: skip


@dataclass(frozen=True)
class FrictionMap(Road):
    """Friction ``mu`` (a table of len(x) rows of len(y)) over an even grid ``x``, ``y`` (m), linear between.

    ``patches``: or give a base ``mu`` (a number) and patches, each a table with ``x = [x0, x1]``,
    ``y = [y0, y1]`` and ``mu``, rasterised at ``step`` m (the last patch wins where they overlap).
    """

    x: tuple = ()
    y: tuple = ()
    mu: object = 1.0
    patches: tuple = ()
    step: float = 0.25
    kind = "friction_map"

    def surface(self):
        if self.patches:
            base = _num(self.kind, "mu", self.mu, 0.0)
            xs = [v for p in self.patches for v in _pair(p, "x")]
            ys = [v for p in self.patches for v in _pair(p, "y")]
            x = even_grid(min(xs) - 1.0, max(xs) + 1.0, self.step, self.kind)
            y = even_grid(min(ys) - 1.0, max(ys) + 1.0, self.step, self.kind)
            mu = np.full((len(x), len(y)), base)
            for p in self.patches:
                (x0, x1), (y0, y1) = _pair(p, "x"), _pair(p, "y")
                m = _num(self.kind, "patch mu", p.get("mu"), 0.0)
                mu[np.ix_((x >= x0) & (x <= x1), (y >= y0) & (y <= y1))] = m
        else:
            x, y, mu = np.asarray(self.x, float), np.asarray(self.y, float), np.asarray(self.mu, float)
            if mu.shape != (len(x), len(y)) or len(x) < 4 or len(y) < 2:
                raise ParameterError(f"friction_map road: mu must be len(x) = {len(x)} rows (>= 4) of len(y) = "
                                     f"{len(y)} values (>= 2), or give patches; got shape {mu.shape}")  # fmt: skip
            for name, v in (("x", x), ("y", y)):
                if not np.allclose(np.diff(v), v[1] - v[0]) or v[1] <= v[0]:
                    raise ParameterError(f"friction_map road: {name} must be evenly spaced and increasing")
        return Surface(x[0], x[1] - x[0], y[0], y[1] - y[0], np.zeros_like(mu), mu, False, True)


def _pair(patch: dict, key: str) -> tuple[float, float]:
    v = patch.get(key) if isinstance(patch, dict) else None
    if not (isinstance(v, (list, tuple)) and len(v) == 2 and v[1] > v[0]):
        raise ParameterError(f"friction_map road: each patch needs {key} = [start, end] (m, start < end), got {v!r}")
    return float(v[0]), float(v[1])


@dataclass(frozen=True)
class CRG(Road):
    """The road of an OpenCRG file ``file``, resampled at ``step`` m (None: the file's increments);
    a straight reference line placed as the file says (runtime/road/crg.py)."""

    file: str = ""
    step: float | None = None
    mu: float | None = None
    kind = "crg"

    def surface(self):
        step = None if self.step is None else _num(self.kind, "step", self.step, 0.0, strict=True)
        mu = None if self.mu is None else _num(self.kind, "mu", self.mu, 0.0)
        return crg_surface(self.file, step, mu)


KINDS = {c.kind: c for c in (Flat, Grade, HeightMap, ISO8608, Bump, Pothole, Step, Sine, SplitMu, MuJump,
                             FrictionMap, CRG)}  # fmt: skip
#: keys of a [road] table spelt otherwise in Python
RENAMED = {"class": "class_"}


def road_from_dict(table: dict, where: str = "[road]", base_dir=None) -> Road:
    """The road of a ``[road]`` table: ``kind`` and that kind's keys; a file it names (``crg``)
    is read relative to ``base_dir`` (the table's TOML file's folder) first."""
    if not isinstance(table, dict) or "kind" not in table:
        raise ParameterError(f"{where}: a road table needs kind = one of {', '.join(KINDS)}")
    if not isinstance(table["kind"], str):
        raise ArgumentTypeError(f"{where}: kind must be a name (one of {', '.join(KINDS)}), got {table['kind']!r} "
                                f"({type(table['kind']).__name__})")  # fmt: skip
    kind = table["kind"]
    if kind not in KINDS:
        close = difflib.get_close_matches(kind, KINDS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ParameterError(f"{where}: unknown road kind {kind!r} (kinds: {', '.join(KINDS)}){hint}")
    cls = KINDS[kind]
    names = {f.name for f in fields(cls)}
    args = {}
    for key, value in table.items():
        if key == "kind":
            continue
        name = RENAMED.get(key, key)
        if name not in names:
            known = sorted({k for k in (n if n not in RENAMED.values() else "class" for n in names)})
            raise ParameterError(f"{where}: the {kind} road has no key {key!r} (keys: {', '.join(known)})")
        args[name] = tuple(tuple(v) if isinstance(v, list) else v for v in value) if isinstance(value, list) \
            else value  # fmt: skip
    try:
        if cls is CRG and "file" in args:
            args["file"] = str(locate_crg(args["file"], base_dir))
        road = cls(**args)
        road.surface()  # every check now, with the file's name
    except ParameterError as err:
        raise type(err)(f"{where}: {err}") from None
    return road


def read_road(path) -> Road:
    """The road of a TOML file's ``[road]`` table, or of an OpenCRG file (``.crg``; ``--road FILE``)."""
    from pathlib import Path

    from vehicle_eom.runtime.inputs.params import read_toml

    check("read_road", "path", path, "path")
    path = Path(path)
    if path.suffix.lower() == ".crg":  # its messages name the file
        road = CRG(file=str(locate_crg(path)))
        road.surface()
        return road
    data = read_toml(path, "road file", ParameterError)
    if "road" not in data:
        raise ParameterError(f"{path}: no [road] table; give [road] with kind = one of {', '.join(KINDS)}")
    return road_from_dict(data["road"], str(path), path.parent)
