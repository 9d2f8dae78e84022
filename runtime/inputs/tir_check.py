"""Checks of a tyre property file once read: the values the equations divide by, and the forces.

A file can hold numbers that read well and still poison every result: a nominal load of 0
(the equations divide by it), or a coefficient that makes the forces overflow or exceed any
friction a tyre has. ``read_tir`` (tir.py) runs both checks; each raises one
``TyreFileError`` naming the file (and the line and key where one value is at fault):

- `check_values`: each coefficient the equations of derive/mf61.py divide by, or raise to a
  power, lies in its range (`tir_keys.VALUE_RANGES`), and each of the file's ranges has its
  minimum below its maximum;
- `check_forces`: the tyre, evaluated once on a small grid over the file's own load, slip
  ratio, slip angle, inclination and pressure ranges (the equations with NumPy, a few ms),
  gives finite forces and moments, friction coefficients |Fx| / Fz, |Fy| / Fz at most
  `MU_MAX` and moments at most `MU_MAX` Fz R0. The message names the coefficients whose
  values make it so: found by putting back, one at a time, the value the shipped sample
  file of the same format has (runtime/inputs/tyres/), and keeping the one that helps most.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from vehicle_eom.derive import mf61
from vehicle_eom.runtime.errors import TyreFileError
from vehicle_eom.runtime.inputs import tir_keys as K

NUMPY = mf61.Math.of(np)
#: largest friction coefficient |F| / Fz a tyre may show (road tyres reach about 1.5, race tyres 2)
MU_MAX = 5.0
#: the grid: loads, slip ratios, slip angles, inclinations (and the pressures INFLPRES, PRESMIN, PRESMAX)
GRID = (5, 9, 9, 3)
#: ranges of a file without them: load as multiples of FNOMIN, slip ratio (-), slip angle, inclination (rad)
DEFAULT_RANGES = {"load": (0.25, 2.0), "slip_ratio": (-1.0, 1.0), "slip_angle": (-0.5, 0.5), "camber": (-0.1, 0.1)}
#: lowest load of the grid as a multiple of FNOMIN (friction is a ratio to the load), largest |slip angle| (rad)
LOAD_FLOOR, ALPHA_MAX = 0.05, 1.4
#: the section of each quantity's coefficients, for a message that finds no single culprit
SECTION_OF = {"Fx": "LONGITUDINAL", "Fy": "LATERAL", "Mz": "ALIGNING", "Mx": "OVERTURNING", "My": "ROLLING"}
#: coefficients tried at most when looking for the culprits, and how many are named
MAX_CULPRITS = 3
SAMPLE_DIR = Path(__file__).resolve().parent / "tyres"
REFERENCE = {mf61.MF61: "externdata_sample_225_50R17.tir", mf61.PAC2002: "chrono_pac2002_185_80R14.tir"}


def _fail(tir, key, message) -> TyreFileError:
    line = tir.lines.get(key)
    return TyreFileError(f"{tir.path}:{line}: {key}: {message}" if line else f"{tir.path}: {key}: {message}")


def _raw(tir, key) -> str:
    return f"{tir.values[key]:g}" if key not in tir.raw else tir.raw[key]


def check_values(tir) -> None:
    """Each value of ``tir`` (a `TirFile`) the equations divide by in its range; each range ordered."""
    for key, (bound, unit, why) in K.VALUE_RANGES.items():
        if key not in tir.values:
            continue  # a default (1 or 0) is in range
        v = tir.values[key]
        ok = v > 0 if bound == "> 0" else v >= 0 if bound == ">= 0" else v != 0
        if not ok:
            shown = {"> 0": "(0, inf)", ">= 0": "[0, inf)", "!= 0": "(-inf, 0) or (0, inf)"}[bound]
            unit = "" if unit == "-" else f" {unit}"
            raise _fail(tir, key, f"{_raw(tir, key)} is out of range: it must be {bound} (range {shown}{unit}); {why}")
    for lo, hi in K.RANGE_PAIRS:
        if lo in tir.values and hi in tir.values and not tir.values[lo] < tir.values[hi]:
            raise _fail(tir, lo, f"{_raw(tir, lo)} is not below {hi} = {_raw(tir, hi)} (line {tir.lines.get(hi)}); "
                        f"a range is {lo} < {hi}")  # fmt: skip


def _axis(tir, name: str, n: int) -> np.ndarray:
    lo, hi = tir.ranges.get(name, DEFAULT_RANGES[name])
    if name == "load":
        fz0 = tir.coefficients["FNOMIN"]
        lo, hi = (lo, hi) if name in tir.ranges else (lo * fz0, hi * fz0)
        lo = max(lo, LOAD_FLOOR * fz0)
        return np.linspace(lo, max(hi, lo), n)
    if name == "slip_angle":
        lo, hi = max(lo, -ALPHA_MAX), min(hi, ALPHA_MAX)
    points = np.linspace(lo, hi, n)
    return np.union1d(points, [0.0]) if lo < 0 < hi else points


def grid(tir) -> dict:
    """The points the forces are checked at: ``Fz``, ``kappa``, ``alpha``, ``gamma``, ``p`` (arrays, SI units)."""
    axes = [_axis(tir, name, n) for name, n in zip(("load", "slip_ratio", "slip_angle", "camber"), GRID)]
    if tir.fmt == mf61.PAC2002:
        pressures = [np.nan]  # PAC2002 has no pressure terms
    else:
        pressures = sorted({float(tir.inflation_pressure), *tir.ranges.get("pressure", ())})
    mesh = np.meshgrid(*axes, np.asarray(pressures), indexing="ij")
    return dict(zip(("Fz", "kappa", "alpha", "gamma", "p"), (m.ravel() for m in mesh)))


def _evaluate(fmt: str, c: dict, g: dict) -> dict:
    p = None if fmt == mf61.PAC2002 else g["p"]
    with np.errstate(all="ignore"):
        return mf61.steady_state(NUMPY, c, g["kappa"], g["alpha"], g["Fz"], g["gamma"], p, None, fmt)


def _faults(out: dict, g: dict, c: dict) -> dict[str, np.ndarray]:
    """Per quantity, where it is not finite or beyond what a tyre can do (boolean arrays)."""
    Fz = g["Fz"]
    lever = MU_MAX * abs(c["UNLOADED_RADIUS"]) * np.maximum(Fz, c["FNOMIN"])
    faults = {}
    with np.errstate(all="ignore"):
        for k in ("Fx", "Fy"):
            faults[k] = ~np.isfinite(out[k]) | (np.abs(out[k]) > MU_MAX * Fz)
        for k, mu in (("Fx", "mux"), ("Fy", "muy")):
            faults[k] |= ~np.isfinite(out[mu]) | (np.abs(out[mu]) > MU_MAX)
        for k in ("Mz", "Mx", "My"):
            faults[k] = ~np.isfinite(out[k]) | (np.abs(out[k]) > lever)
    return faults


def _describe(out: dict, g: dict, faults: dict) -> tuple[str, str]:
    """What is wrong at the first faulty point, in words, and the quantity."""
    name = next(k for k, f in faults.items() if f.any())
    i = int(np.flatnonzero(faults[name])[0])
    value = float(np.asarray(out[name])[i])
    Fz = float(g["Fz"][i])
    if not np.isfinite(value):
        what = f"{name} is {value}"
    elif name in ("Fx", "Fy"):
        mu = float(np.asarray(out["mux" if name == "Fx" else "muy"])[i])
        ratio = abs(value) / Fz
        what = f"{name} = {value:.4g} N (|{name}| / Fz = {max(ratio, abs(mu)):.3g}, above {MU_MAX:g})"
        if not np.isfinite(mu):
            what = f"the friction coefficient mu_{name[1]} is {mu}"
    else:
        what = f"{name} = {value:.4g} N*m (more than {MU_MAX:g} Fz R0)"
    at = f"Fz = {Fz:.5g} N, kappa = {g['kappa'][i]:.3g}, alpha = {g['alpha'][i]:.3g} rad, "
    at += f"gamma = {g['gamma'][i]:.3g} rad"
    if np.isfinite(g["p"][i]):
        at += f", p = {g['p'][i]:.5g} Pa"
    count = int(np.logical_or.reduce(list(faults.values())).sum())
    return f"{what} at {at} (and so at {count} of the {len(g['Fz'])} points checked)", name


def culprits(tir, g: dict, bad: np.ndarray, ref: dict) -> list[str]:
    """The file's coefficients that make the points ``bad`` of ``g`` fail: greedily, the one whose
    sample value ``ref`` (the coefficients of `REFERENCE`) put back removes most failures, at most
    `MAX_CULPRITS` of them."""
    c = dict(tir.coefficients)
    idx = np.flatnonzero(bad)
    pts = {k: v[idx[:: max(1, len(idx) // 32)]] for k, v in g.items()}  # at most ~32 of the failing points

    def count(coeffs) -> int:
        return int(sum(f.sum() for f in _faults(_evaluate(tir.fmt, coeffs, pts), pts, coeffs).values()))

    candidates = [n for n in c if n in tir.lines and n in ref and c[n] != ref[n]]
    found, left = [], count(c)
    while left and len(found) < MAX_CULPRITS:
        trials = {n: count({**c, n: ref[n]}) for n in candidates if n not in found}
        best = min(trials, key=trials.get, default=None)
        if best is None or trials[best] >= left:
            break
        found.append(best)
        c[best], left = ref[best], trials[best]
    return found if not left else []


def check_forces(tir, reference: Callable[[str], dict]) -> None:
    """The tyre of ``tir`` (a `TirFile`) on `grid`: finite and within what a tyre can do.

    ``reference(fmt)`` gives the coefficients of the shipped sample of that format
    (`REFERENCE`), read only when the check fails, to name the culprits.
    """
    g = grid(tir)
    out = _evaluate(tir.fmt, tir.coefficients, g)
    faults = _faults(out, g, tir.coefficients)
    if not any(f.any() for f in faults.values()):
        return
    described, name = _describe(out, g, faults)
    ref = reference(tir.fmt)
    found = culprits(tir, g, np.logical_or.reduce(list(faults.values())), ref)
    if found:
        named = " and ".join(f"{n} = {_raw(tir, n)} (line {tir.lines[n]})" for n in found)
        had = ", ".join(f"{n} = {ref[n]:g}" for n in found)
        cause = (f"{named} {'makes' if len(found) == 1 else 'make'} it so ({REFERENCE[tir.fmt]} has {had}); check "
                 f"{'that value' if len(found) == 1 else 'those values'} against the fit")  # fmt: skip
    else:
        cause = f"no single coefficient explains it; check the [{SECTION_OF[name]}_COEFFICIENTS] and the ranges"
    raise TyreFileError(f"{tir.path}: the tyre's forces over the file's own ranges are not plausible: {described}; "
                        f"{cause}")  # fmt: skip
