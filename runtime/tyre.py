"""A tyre from a property file (.tir), on its own: steady forces, stiffnesses, charts, a summary.

``Tyre.from_tir(path)`` reads a Magic Formula 6.1/6.2 or PAC2002 file (runtime/inputs/tir.py)
and evaluates the equations of derive/mf61.py with NumPy, in the model's ISO 8855 axes
(x forward, y left, z up, in the wheel's own heading; kappa > 0 driving, alpha =
atan(v_y / |v_x|) of the wheel centre, camber a right-handed rotation about x, i.e. top of
the wheel towards -y). A tyre on the other side than the file's TYRESIDE is the file's
mirror image (``mf61.iso8855``).

``tyre_report(path, out)`` is what ``vehicle-eom tyre --tir FILE --out DIR`` runs: the
charts (tyre.png) and the summary (tyre.json).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import numpy as np

from vehicle_eom.derive import mf61
from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.files import atomic_write_text
from vehicle_eom.runtime.inputs.tir import TirFile, read_tir

#: The shipped tyre property files (runtime/inputs/tyres/, with their sources and licences).
SAMPLE_DIR = Path(__file__).resolve().parent / "inputs" / "tyres"
SAMPLES = ("externdata_sample_225_50R17", "chrono_pac2002_185_80R14")

NUMPY = mf61.Math.of(np)
SIDES = ("left", "right")
#: loads of the charts and the summary, as multiples of FNOMIN
LOAD_FACTORS = (0.5, 1.0, 1.5, 2.0)
FORCE_NAMES = ("Fx", "Fy", "Mz", "Mx", "My")


def _shown(value, unit: str) -> str:
    """A number or an array as plain floats (no ``np.float64(...)``), with its unit."""
    a = np.asarray(value, dtype=float)
    text = (
        f"{float(a):.6g}"
        if a.ndim == 0
        else np.array2string(a, separator=", ", threshold=8, formatter={"float_kind": lambda x: f"{x:.6g}"})
    )
    return f"{text} {unit}" if unit else text


class TyreForces(NamedTuple):
    """Steady forces (N) and moments (N*m) of the tyre alone in ISO 8855 wheel axes."""

    Fx: np.ndarray
    Fy: np.ndarray
    Mz: np.ndarray
    Mx: np.ndarray
    My: np.ndarray

    def __repr__(self) -> str:
        units = {"Fx": "N", "Fy": "N", "Mz": "N*m", "Mx": "N*m", "My": "N*m"}
        return f"TyreForces({', '.join(f'{k}={_shown(getattr(self, k), u)}' for k, u in units.items())})"


class PeakFriction(NamedTuple):
    """The peak friction coefficients mu_x = Dx / Fz and mu_y = Dy / Fz (4.E13, 4.E23), dimensionless."""

    mu_x: np.ndarray
    mu_y: np.ndarray

    def __repr__(self) -> str:
        return f"PeakFriction(mu_x={_shown(self.mu_x, '(-)')}, mu_y={_shown(self.mu_y, '(-)')})"


class Tyre:
    """A tyre of a .tir file, its steady Magic Formula forces in the model's axes.

    Build it with ``Tyre.from_tir(path)``. Every method broadcasts its array arguments
    and works in SI units (N, rad, Pa, m/s).
    """

    @checked(data=TirFile)
    def __init__(self, data: TirFile):
        self.data = data

    @classmethod
    @checked(path="path")
    def from_tir(cls, path) -> Tyre:
        """Read a .tir file (MF 6.1, 6.2 or PAC2002), or a shipped one by name
        (``"externdata_sample_225_50R17"``; a path that exists wins); raises ``TyreFileError``
        naming file, line and key."""
        from vehicle_eom.runtime.inputs.shipped import locate_tyre

        return cls(read_tir(locate_tyre(path, "tir")))

    @classmethod
    @checked()
    def sample(cls, name: str = "externdata_sample_225_50R17") -> Tyre:
        """A tyre property file shipped with the package (`SAMPLES`; sources and licences in their SOURCES.md)."""
        if name not in SAMPLES:
            raise ParameterError(f"no sample tyre {name!r}; the samples are {', '.join(SAMPLES)}")
        return cls.from_tir(SAMPLE_DIR / f"{name}.tir")

    @property
    def path(self) -> Path:
        """The .tir file (what ``tir=`` and ``--tir`` take to put this tyre on a car)."""
        return self.data.path

    @property
    def fmt(self) -> str:
        """``"MF61"`` or ``"PAC2002"``."""
        return self.data.fmt

    @property
    def nominal_load(self) -> float:
        """FNOMIN (N)."""
        return self.data.coefficients["FNOMIN"]

    @property
    def coefficients(self) -> dict:
        """A copy of the coefficients the equations read, SI units."""
        return dict(self.data.coefficients)

    @property
    def notes(self) -> tuple:
        """Defaults used and what the file has that the equations do not use."""
        return self.data.notes

    def __repr__(self) -> str:
        c = self.data.coefficients
        return (
            f"Tyre({self.data.path.name}: {self.fmt}, {self.data.side} side, FNOMIN {c['FNOMIN']:g} N, "
            f"R0 {c['UNLOADED_RADIUS']:g} m, K_yalpha {self.cornering_stiffness(c['FNOMIN']) / 1e3:.1f} kN/rad, "
            f"mu_y {float(self.peak_friction(c['FNOMIN']).mu_y):.3f})"
        )

    def _evaluate(self, slip_ratio, slip_angle, load, camber, pressure, side, speed) -> dict:
        if side not in SIDES:
            raise ParameterError(f"side must be 'left' or 'right', got {side!r}")
        if pressure is not None and self.fmt == mf61.PAC2002:
            raise ParameterError(
                f"{self.data.path.name} is a PAC2002 file: it has no pressure terms; leave pressure out"
            )
        p = self.data.inflation_pressure if pressure is None else pressure
        args = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (slip_ratio, slip_angle, load, camber)))
        vx = None if speed is None else np.asarray(speed, dtype=float)
        with np.errstate(invalid="ignore", divide="ignore"):
            return mf61.iso8855(NUMPY, self.data.coefficients, *args, p, vx, mirrored=side != self.data.side,
                                fmt=self.fmt)  # fmt: skip

    def forces(self, slip_ratio, slip_angle, load, camber=0.0, pressure=None, side="left", speed=None) -> TyreForces:
        """Steady Fx, Fy, Mz, Mx, My of the tyre alone (combined slip), ISO 8855 wheel axes.

        Parameters
        ----------
        slip_ratio : array_like
            Longitudinal slip ratio kappa (-), > 0 driving (eq 8).
        slip_angle : array_like
            Slip angle alpha (rad), atan(v_y / |v_x|) of the wheel centre (eq 9).
        load : array_like
            Normal load Fz (N).
        camber : array_like
            Inclination gamma (rad), right-handed about the wheel's x axis (top towards -y).
        pressure : float, optional
            Inflation pressure (Pa); default the file's INFLPRES. Not for PAC2002 files.
        side : {"left", "right"}
            Side of the car the wheel is on; the other side than the file's is its mirror image.
        speed : array_like, optional
            Longitudinal speed of the wheel centre (m/s): fades shifts in below VXLOW and
            sets My's speed terms; default the file's LONGVL.
        """
        out = self._evaluate(slip_ratio, slip_angle, load, camber, pressure, side, speed)
        return TyreForces(*(np.asarray(out[k]) for k in FORCE_NAMES))

    def terms(self, slip_ratio, slip_angle, load, camber=0.0, pressure=None, side="left", speed=None) -> dict:
        """Every term of ``mf61.steady_state`` (G_xalpha, G_ykappa, the shifts, ...), as ``forces``."""
        return self._evaluate(slip_ratio, slip_angle, load, camber, pressure, side, speed)

    def cornering_stiffness(self, load, camber=0.0, pressure=None):
        """K_yalpha = dFy/dalpha at alpha_y = 0 (N/rad, 4.E25), signed as in ISO 8855 (negative)."""
        return np.asarray(self.terms(0.0, 0.0, load, camber, pressure)["Kya"])[()]

    def longitudinal_stiffness(self, load, camber=0.0, pressure=None):
        """K_xkappa = dFx/dkappa at kappa_x = 0 (N per unit slip, 4.E15)."""
        return np.asarray(self.terms(0.0, 0.0, load, camber, pressure)["Kxk"])[()]

    def peak_friction(self, load, camber=0.0, pressure=None) -> PeakFriction:
        """mu_x and mu_y, the peaks of the pure-slip curves over the load (4.E13, 4.E23)."""
        t = self.terms(0.0, 0.0, load, camber, pressure)
        return PeakFriction(np.asarray(t["mux"])[()], np.asarray(t["muy"])[()])

    def to_json(self) -> dict:
        """The summary at nominal load: stiffnesses, friction and their load dependence, units, notes."""
        return tyre_summary(self)

    def plot(self, path=None):
        """The standard charts (a matplotlib Figure); written to ``path`` (PNG) if given."""
        from vehicle_eom.runtime.reports.tyre_charts import tyre_figure

        return tyre_figure(self, [f * self.nominal_load for f in LOAD_FACTORS], path)


def _per_load(fn, Fz0: float) -> tuple[float, float, float]:
    """Value at Fz0, its derivative d/dFz (central difference) and the normalised (Fz0/y) dy/dFz."""
    h = 1e-4 * Fz0
    y, dy = float(fn(Fz0)), (float(fn(Fz0 + h)) - float(fn(Fz0 - h))) / (2 * h)
    return y, dy, dy * Fz0 / y if y else float("nan")


def tyre_summary(tyre: Tyre) -> dict:
    """What ``Tyre.to_json`` returns; see there."""
    Fz0 = tyre.nominal_load
    rows = {
        "cornering_stiffness": (tyre.cornering_stiffness, "N/rad", "N/rad/N"),
        "longitudinal_stiffness": (tyre.longitudinal_stiffness, "N", "N/N"),
        "peak_friction_x": (lambda fz: tyre.peak_friction(fz).mu_x, "-", "1/N"),
        "peak_friction_y": (lambda fz: tyre.peak_friction(fz).mu_y, "-", "1/N"),
    }
    at_nominal, units = {}, {"nominal_load": "N", "loads": "N"}
    for name, (fn, unit, dunit) in rows.items():
        y, dy, norm = _per_load(fn, Fz0)
        at_nominal[name] = {"value": y, "per_load": dy, "normalised": norm}
        units[name] = {"value": unit, "per_load": dunit, "normalised": "-"}
    loads = [f * Fz0 for f in LOAD_FACTORS]
    return {
        "file": str(tyre.data.path),
        "format": tyre.fmt,
        "file_side": tyre.data.side,
        "axes": "ISO 8855 wheel axes (x forward, y left, z up); cornering stiffness negative: Fy opposes alpha",
        "nominal_load": Fz0,
        "at_nominal_load": at_nominal,
        "loads": loads,
        "by_load": {name: [float(fn(fz)) for fz in loads] for name, (fn, _, _) in rows.items()},
        "ranges": {k: list(v) for k, v in tyre.data.ranges.items()},
        "units": units,
        "notes": list(tyre.notes),
    }


def tyre_report(tir, out) -> list[Path]:
    """Read ``tir`` and write ``out``/tyre.png (the charts) and ``out``/tyre.json (``Tyre.to_json``)."""
    tyre = Tyre.from_tir(tir)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    png = out / "tyre.png"
    tyre.plot(png)
    summary = out / "tyre.json"
    atomic_write_text(summary, json.dumps(tyre.to_json(), indent=2) + "\n")
    return [png, summary]
