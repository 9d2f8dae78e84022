"""OpenCRG road files: ``kind = "crg"``, ``ve.read_road(FILE.crg)``, ``--road FILE.crg`` (README "Roads").

An OpenCRG file (ASAM OpenCRG 1.x/2.0, every data format: KRBI, KDBI, LRFI, LDFI) holds a
road's heights on a grid in road co-ordinates: u along a reference line, v to its left.
It is read by pycrg, the Python binding of the ASAM OpenCRG C library, and its heights
are evaluated by that library (``crgEvalxy2z``: linear in u and v, the reference line's
slope, banking and height included) at the nodes of an even grid over x, y, which
becomes the road's `Surface` (runtime/road/surface.py: a spline along x through those
heights, linear across y).

- Placement: the reference line starts where the file puts it (``REFERENCE_LINE_START_X``,
  ``_Y``, ``_PHI``; x, y of the road plane, y to the left, as v). A file with a
  ``$ROAD_CRG_MODS`` block gets its modifiers applied; one without keeps its placement
  in x, y and heading (OpenCRG's default modifiers would move the start to the origin);
  its heights are taken from the reference line's start height (``REFERENCE_LINE_START_Z``
  0: heights above the model's road plane) and its missing values (NaN) are filled, each
  from the last valid value of its cross section (OpenCRG's ``GRID_NAN_KEEP_LAST``).
- A straight reference line at any heading: the grid covers the road's bounding box in
  x, y at ``step`` m (the file's u increment by default, and its v increment across);
  with heading 0 the nodes are the file's own. Beyond the file's data the edge values
  hold (``BORDER_MODE_EX_KEEP``). Curved reference lines are refused.
- Friction: OpenCRG carries heights only; ``mu`` is the surface's friction (left out: the
  tyre's own).
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.errors import ArgumentTypeError, ParameterError
from vehicle_eom.runtime.road.surface import Surface, even_grid

#: the shipped OpenCRG files (runtime/inputs/roads/SOURCES.md), found by their file name
ROADS_DIR = Path(__file__).resolve().parent.parent / "inputs" / "roads"
STRAIGHT_TOLERANCE = 1e-6  # rad: a reference line whose heading varies by less is straight
MAX_GRID_POINTS = 4_000_000  # nodes of the resampled grid


def shipped_roads() -> dict[str, Path]:
    """File name -> path of every shipped OpenCRG file, sorted by name."""
    return {p.name: p for p in sorted(ROADS_DIR.glob("*.crg"))}


def locate_crg(file, base_dir=None) -> Path:
    """The path of an OpenCRG file: as given (relative to ``base_dir``, the folder of the TOML
    file that names it) when it exists, else a shipped road of that file name."""
    if isinstance(file, bool) or not isinstance(file, (str, Path)) or str(file).strip() == "":
        raise ArgumentTypeError(f"crg road: file must be the path of an OpenCRG file (.crg), got {file!r}")
    path = Path(file)
    if not path.is_absolute() and base_dir is not None and (Path(base_dir) / path).exists():
        return Path(base_dir) / path
    if path.exists():
        return path
    name = path.name if path.name.endswith(".crg") else path.name + ".crg"
    if Path(file).name == str(file) and name in shipped_roads():
        return shipped_roads()[name]
    raise ParameterError(f"crg road: no such file {str(file)!r} (shipped roads: {', '.join(shipped_roads())}; or "
                         "give the path of a .crg file)")  # fmt: skip


def crg_surface(file, step: float | None = None, mu: float | None = None) -> Surface:
    """The `Surface` of the OpenCRG file ``file``, resampled at ``step`` m (None: the file's
    increments), of friction ``mu`` (None: the tyre's own). Cached by the file's path,
    modification time and size."""
    path = locate_crg(file).resolve()
    stat = path.stat()
    return _surface(str(path), stat.st_mtime_ns, stat.st_size, step, mu)


def _pycrg():
    try:
        import pycrg
    except ImportError:
        raise ParameterError("crg road: reading OpenCRG files needs pycrg; pip install 'vehicle-eom[road]'") from None
    return pycrg


def _reason(err) -> str:
    """The first line of an OpenCRG failure's reason."""
    texts = [t for _, t in getattr(err, "messages", ()) if str(t).strip()]
    text = texts[0] if texts else str(err)
    return " ".join(str(text).split())


def open_dataset(path: Path):
    """The pycrg DataSet of ``path``, placed as the file says (the module docstring), NaNs at the borders filled."""
    pycrg = _pycrg()
    where = str(path)
    try:
        header = pycrg.read_header(path)
        ds = pycrg.DataSet.open(path, apply_modifiers=False)
    except (pycrg.OpenCRGError, OSError, ValueError) as err:
        raise ParameterError(f"{where}: not a readable OpenCRG file ({_reason(err)}); give a .crg file of ASAM "
                             "OpenCRG (KRBI, KDBI, LRFI or LDFI)") from None  # fmt: skip
    try:
        if header.modifiers is None:  # no $ROAD_CRG_MODS: keep the file's placement, fill NaNs
            start_z = float(ds.grid().ref_z[0])
            ds.modifier_remove_all()
            ds.modifier_set_int(pycrg.MOD_GRID_NAN_MODE, pycrg.GRID_NAN_KEEP_LAST)
            if start_z != 0.0:  # heights above the model's road plane: the reference line starts at 0
                ds.modifier_set_double(pycrg.MOD_REF_LINE_OFFSET_Z, -start_z)
        ds.modifiers_apply()
    except pycrg.OpenCRGError as err:
        ds.close()
        raise ParameterError(f"{where}: its $ROAD_CRG_MODS modifiers cannot be applied ({_reason(err)})") from None
    return ds


@lru_cache(maxsize=4)
def _surface(path: str, mtime_ns: int, size: int, step: float | None, mu: float | None) -> Surface:
    """The Surface of the file at ``path`` (its modification time and size key the cache)."""
    pycrg = _pycrg()
    with open_dataset(Path(path)) as ds:
        grid = ds.grid()
        phi = np.asarray(grid.phi, float)
        if np.ptp(phi) > STRAIGHT_TOLERANCE:
            raise ParameterError(f"{path}: its reference line curves (heading {phi.min():.4g} .. {phi.max():.4g} rad); "
                                 "only straight reference lines are read: give a file with a straight one")  # fmt: skip
        (u0, u1), (v0, v1) = ds.u_range(), ds.v_range()
        du, dv = ds.increments()
        dv = dv if dv > 0 else float(np.min(np.diff(np.asarray(grid.v, float))))
        hx, hy = (du, dv) if step is None else (step, step)
        x, y = _bounding_grid(path, float(grid.x[0]), float(grid.y[0]), float(phi[0]), (u0, u1, v0, v1), hx, hy)
        cp = ds.create_contact_point()
        for option in (pycrg.CP_OPTION_BORDER_MODE_U, pycrg.CP_OPTION_BORDER_MODE_V):
            cp.option_set_int(option, pycrg.BORDER_MODE_EX_KEEP)
        X, Y = np.meshgrid(x, y, indexing="ij")
        z = cp.xy_to_z_many(X, Y)
    if not np.all(np.isfinite(z)):
        bad = np.argwhere(~np.isfinite(z))[0]
        raise ParameterError(f"{path}: no height at x = {x[bad[0]]:.3f} m, y = {y[bad[1]]:.3f} m (missing values "
                             "inside the road); fill them or give the file a GRID_NAN_MODE modifier")  # fmt: skip
    m = 1.0 if mu is None else mu
    return Surface(float(x[0]), float(x[1] - x[0]), float(y[0]), float(y[1] - y[0]), z, np.full_like(z, m), True,
                   mu is not None)  # fmt: skip


def _bounding_grid(path, xs, ys, phi, extent, hx, hy) -> tuple[np.ndarray, np.ndarray]:
    """Even x and y (m) over the bounding box of a straight road from (xs, ys) at heading phi (rad)."""
    u0, u1, v0, v1 = extent
    c, s = math.cos(phi), math.sin(phi)
    if abs(s) < 1e-12:  # along +x or -x: the nodes are the file's own
        s = 0.0
        c = math.copysign(1.0, c)
    corners = [(xs + (u - u0) * c - v * s, ys + (u - u0) * s + v * c) for u in (u0, u1) for v in (v0, v1)]
    cx, cy = zip(*corners)
    x = even_grid(min(cx), max(cx), hx, f"{path}: crg road")
    y = even_grid(min(cy), max(cy), hy, f"{path}: crg road")
    if len(x) * len(y) > MAX_GRID_POINTS:
        raise ParameterError(f"{path}: {len(x)} x {len(y)} grid points over the road's {max(cx) - min(cx):.0f} x "
                             f"{max(cy) - min(cy):.0f} m; give a larger step (m) in the [road] table")  # fmt: skip
    return x, y
