"""Where a run leaves the ranges its tyre property files were measured over: warnings with the time.

A .tir file states the loads, slips, inclinations and pressures its coefficients were
fitted over ([VERTICAL_FORCE_RANGE] FZMIN/FZMAX, [LONG_SLIP_RANGE] KPUMIN/KPUMAX,
[SLIP_ANGLE_RANGE] ALPMIN/ALPMAX, [INCLINATION_ANGLE_RANGE] CAMMIN/CAMMAX,
[INFLATION_PRESSURE_RANGE] PRESMIN/PRESMAX). The equations do not clip to them (derive/mf61.py:
clipping is not smooth); outside them the forces are an extrapolation. `range_warnings`
reports, per wheel and range, the first output time outside it and the extreme value, beside
the run's other physics warnings (`solution.plausibility_warnings`: summary.json, the
``warning:`` lines of ``vehicle-eom simulate``).

Slip angle and inclination ranges are in the file's axes, which are the model's ISO 8855 axes
on the file's own side; on the other side the wheel is the file's mirror image (``mf61.iso8855``),
so its range in the model's axes is [-MAX, -MIN]. The signals are the model's outputs N1..N4,
kappa1..kappa4, alpha1..alpha4 and incl1..incl4; the pressure, a parameter per axle
(front.INFLPRES, rear.INFLPRES), is checked once, at the start.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

#: (range key of TirFile.ranges, output prefix, quantity, file keys, unit, mirrored on the other side)
RANGES = (
    ("load", "N", "normal load", ("FZMIN", "FZMAX"), "N", False),
    ("slip_ratio", "kappa", "slip ratio", ("KPUMIN", "KPUMAX"), "-", False),
    ("slip_angle", "alpha", "slip angle", ("ALPMIN", "ALPMAX"), "rad", True),
    ("camber", "incl", "inclination", ("CAMMIN", "CAMMAX"), "rad", True),
)
WHEELS = {1: ("front", "front left", 1.0), 2: ("front", "front right", -1.0),
          3: ("rear", "rear left", 1.0), 4: ("rear", "rear right", -1.0)}  # fmt: skip


@lru_cache(maxsize=1)
def _default_setup():
    from vehicle_eom.runtime.inputs.tyre_params import DEFAULT_FILE, tyre_setup

    return tyre_setup(DEFAULT_FILE)


def run_tyres(resolved) -> dict | None:
    """What a run records of its tyre files (``Solution.meta["tyres"]``): per axle the file, the
    side its coefficients describe (the run's ``side``), the pressure and the file's ranges.

    None for a variant without the mf61 tyre; the mf61 defaults are the ExternData sample's.
    """
    from vehicle_eom.runtime.inputs.tyre_params import uses_tyre_files

    values = resolved.values
    if not uses_tyre_files(resolved.model):
        return None
    setup = resolved.tyres if resolved.tyres is not None else _default_setup()
    out = {}
    for axle in ("front", "rear"):
        ranges = setup.ranges(axle)
        out[axle] = {
            "file": str(setup.files[axle]),
            "side": float(values.get(f"{axle}.side", 1.0)),
            "pressure": float(values[f"{axle}.INFLPRES"]) if f"{axle}.INFLPRES" in values else None,
            "ranges": {k: [float(lo), float(hi)] for k, (lo, hi) in ranges.items()},
        }
    return out


def _name(path: str) -> str:
    return path.replace("\\", "/").rsplit("/", 1)[-1]


def _wheel_warning(t, y, lo, hi, wheel, what, keys, unit, mirrored, file) -> dict | None:
    outside = (y < lo) | (y > hi)
    if not outside.any():
        return None
    k = int(np.flatnonzero(outside)[0])
    excess = np.maximum(lo - y, y - hi)  # how far outside, > 0 outside
    extreme = float(y[int(np.argmax(excess))])
    axle, label, _ = WHEELS[wheel]
    keyed = f"{keys[0]}..{keys[1]}" + (", mirrored for this side" if mirrored else "")
    return {
        "kind": f"wheel {wheel} {what} outside the tyre file's range",
        "t": float(t[k]),
        "wheel": wheel,
        "quantity": what,
        "extreme": extreme,
        "range": [float(lo), float(hi)],
        "file": file,
        "message": f"wheel {wheel} ({label}): {what} outside the range of {_name(file)}, [{lo:.4g}, {hi:.4g}] {unit} "
        f"({keyed}), from t = {t[k]:.3f} s; extreme {extreme:.4g} {unit}",
    }


def range_warnings(t: np.ndarray, c: dict, tyres: dict | None) -> list[dict]:
    """One warning per wheel and range the run leaves (first time, extreme value), and per axle
    for a pressure outside PRESMIN..PRESMAX; ``tyres`` as `run_tyres` records it (None: none)."""
    if not tyres or not len(t):
        return []
    out = []
    for wheel, (axle, _, wheel_side) in WHEELS.items():
        tyre = tyres.get(axle)
        if not tyre:
            continue
        mirror = np.sign(tyre["side"]) != wheel_side
        for key, prefix, what, keys, unit, mirrors in RANGES:
            column = f"{prefix}{wheel}"
            if key not in tyre["ranges"] or column not in c:
                continue
            lo, hi = tyre["ranges"][key]
            if mirrors and mirror:
                lo, hi = -hi, -lo
            w = _wheel_warning(t, np.asarray(c[column], dtype=float), lo, hi, wheel, what, keys, unit,
                               mirrors and mirror, tyre["file"])  # fmt: skip
            if w is not None:
                out.append(w)
    for axle, tyre in tyres.items():
        p, rng = tyre.get("pressure"), tyre["ranges"].get("pressure")
        if p is None or rng is None or rng[0] <= p <= rng[1]:
            continue
        out.append({
            "kind": f"{axle} tyre pressure outside the tyre file's range",
            "t": float(t[0]),
            "axle": axle,
            "quantity": "inflation pressure",
            "extreme": p,
            "range": list(rng),
            "file": tyre["file"],
            "message": f"{axle} tyres: inflation pressure {axle}.INFLPRES = {p:.6g} Pa outside the range of "
            f"{_name(tyre['file'])}, [{rng[0]:.6g}, {rng[1]:.6g}] Pa (PRESMIN..PRESMAX), from t = {t[0]:.3f} s",
        })  # fmt: skip
    return out
