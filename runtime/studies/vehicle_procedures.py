"""Each car of the vehicle library through the handling and safety procedures: the figures of
``vehicle-eom vehicles --check --full`` (`check_vehicles(full=True)`).

`procedure_figures` runs, on one car, the procedures' own functions (runtime/procedures/,
each the function of its `PROCEDURES` record):

- sine with dwell (FMVSS 126, `avoidance.sine_with_dwell`) with ESC and, in the same call,
  without: pass/fail, the yaw-rate ratios 1 s and 1.75 s after the completion of steer (worst
  of the series), and the smallest amplitude (in A) at which both wheels of a side leave the
  road (`rollover.side_lifted`; a ratio after that is a yaw rate of a car on its side);
- braking with ABS (`longitudinal.braking`) from `BRAKE_SPEED_KMH`, the brake torque set for
  `BRAKE_DEMAND` m/s^2, above every car's grip, so the ABS holds the wheels at their peak slip:
  the stopping distance and the mean fully developed deceleration (MFDD, UN R13-H);
- the NHTSA fishhook (`rollover.fishhook`) with and without ESC: the lowest entry speed at
  which a side lifts (none: no lift from 56 to 80 km/h) and the peak roll angle.

`PROCEDURE_RANGES` holds the ranges of passenger cars these are held to, `PROCEDURE_COLUMNS`
the table's columns; runtime/studies/vehicle_check.py joins both to its own.
"""

from __future__ import annotations

import math

#: the braking run: initial speed (km/h) and the deceleration (m/s^2) the brake torque m r_w a is set for
BRAKE_SPEED_KMH = 100.0
BRAKE_DEMAND = 12.0  # the braking procedure's largest: above mu g of every car, so the ABS works

#: figure -> (low, high) of a passenger car. A pass/fail is held to (1, 1): it must pass.
#: - FMVSS 126 S7.6: a car with ESC passes the sine with dwell (without ESC no range: cars
#:   without it are allowed to fail, which is why the rule asks for ESC);
#: - braking with ABS on dry asphalt (mu 0.9-1.1): MFDD 8-11 m/s^2 (at least about 0.8 mu g),
#:   hence a stop from 100 km/h in 35-50 m (the MFDD range plus the 0.2 s of the brake's rise);
#: - NHTSA fishhook: a passenger car lifts no side at any entry speed, with or without ESC.
PROCEDURE_RANGES = {"swd_passed_esc": (1.0, 1.0), "braking_mfdd_m_per_s2": (8.0, 11.0),
                    "braking_stopping_distance_m": (35.0, 50.0), "fishhook_passed_esc": (1.0, 1.0),
                    "fishhook_passed_no_esc": (1.0, 1.0)}  # fmt: skip
PROCEDURE_KPIS = ("swd_passed_esc", "swd_ratio_1s_esc", "swd_ratio_1_75s_esc", "swd_side_lift_factor_esc",
                  "swd_passed_no_esc", "swd_ratio_1s_no_esc", "swd_ratio_1_75s_no_esc", "swd_side_lift_factor_no_esc",
                  "braking_stopping_distance_m", "braking_mfdd_m_per_s2", "fishhook_passed_esc",
                  "fishhook_wheel_lift_kmh_esc", "fishhook_peak_roll_deg_esc", "fishhook_passed_no_esc",
                  "fishhook_wheel_lift_kmh_no_esc", "fishhook_peak_roll_deg_no_esc")  # fmt: skip
RUNS = ("esc", "no_esc")


def _number(value: float, fmt: str) -> str:
    """``value`` by ``fmt``; ``-`` for NaN, ``∞`` for an infinite ratio (a run that ended early), no sign on a zero."""
    if math.isnan(value):
        return "-"
    if math.isinf(value):
        return "∞"
    text = fmt.format(value)
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def _swd(kpis: dict, key: str) -> str:
    """``pass 0.00 / 0.00``: the result and the ratios at 1 s and 1.75 s, and where a side lifts."""
    text = ("pass " if kpis[f"swd_passed_{key}"] else "fail ") + " / ".join(
        _number(kpis[f"swd_ratio_{t}_{key}"], "{:.2f}") for t in ("1s", "1_75s"))  # fmt: skip
    lift = kpis[f"swd_side_lift_factor_{key}"]
    return text + ("" if math.isnan(lift) else f", side lifts from {lift:g} A")


def _lift(kpis: dict) -> str:
    """``none / 64``: the fishhook's wheel-lift speed with ESC / without."""
    return " / ".join("none" if math.isnan(v) else f"{v:g}" for v in
                      (kpis[f"fishhook_wheel_lift_kmh_{k}"] for k in RUNS))  # fmt: skip


#: the table's columns: heading -> (the figures it shows, its text from the check's kpis)
PROCEDURE_COLUMNS = {
    "sine with dwell, ESC (ratio 1 s / 1.75 s)": (("swd_passed_esc",), lambda k: _swd(k, "esc")),
    "sine with dwell, no ESC (ratio 1 s / 1.75 s)": (("swd_passed_no_esc",), lambda k: _swd(k, "no_esc")),
    "ABS stop from 100 km/h (m)": (("braking_stopping_distance_m",),
                                   lambda k: _number(k["braking_stopping_distance_m"], "{:.1f}")),
    "MFDD (m/s²)": (("braking_mfdd_m_per_s2",), lambda k: _number(k["braking_mfdd_m_per_s2"], "{:.2f}")),
    "fishhook wheel lift, ESC / no ESC (km/h)": (("fishhook_passed_esc", "fishhook_passed_no_esc"), _lift),
    "fishhook peak roll, ESC / no ESC (deg)": (("fishhook_passed_esc", "fishhook_passed_no_esc"),
                                               lambda k: " / ".join(_number(k[f"fishhook_peak_roll_deg_{r}"], "{:.1f}")
                                                                    for r in RUNS)),
}  # fmt: skip


def procedure_headings(checks) -> list[str]:
    """The headings of `PROCEDURE_COLUMNS` when one of ``checks`` (`VehicleCheck`) ran the procedures, else none."""
    return list(PROCEDURE_COLUMNS) if any(PROCEDURE_KPIS[0] in c.kpis for c in checks) else []


def procedure_cells(check, headings: list[str]) -> list[str]:
    """The cells of ``headings`` for ``check``: "-" where it did not run the procedures, and
    "(outside)" after a cell one of whose figures lies outside `PROCEDURE_RANGES`."""
    if PROCEDURE_KPIS[0] not in check.kpis:
        return ["-"] * len(headings)
    out = []
    for heading in headings:
        keys, text = PROCEDURE_COLUMNS[heading]
        out.append(text(check.kpis) + (" (outside)" if set(keys) & set(check.outside) else ""))
    return out


def side_lift_factor(res) -> dict[str, float]:
    """{esc, no_esc: the smallest factor of A whose run lifts both wheels of a side (NaN: none)} of a
    sine-with-dwell result ``res`` run with ESC and compared without (runs ``1.5A``, ``1.5A without ESC``)."""
    from vehicle_eom.runtime.procedures.rollover import side_lifted, static_loads

    static = static_loads(res.data["car"].values)
    out = {}
    for key, tail in (("esc", "A"), ("no_esc", "A without ESC")):
        lifted = [float(run.removesuffix(tail)) for run, sol in res.runs.items()
                  if run.endswith(tail) and run[0].isdigit() and side_lifted(sol, static)]  # fmt: skip
        out[key] = min(lifted) if lifted else math.nan
    return out


def procedure_figures(name: str, **model) -> dict:
    """The figures of `PROCEDURE_KPIS` of the car ``name`` (module docstring); ``model`` as the
    procedures take it (e.g. ``compiled=True``), but ``esc`` and ``abs``, which each run sets."""
    from vehicle_eom.runtime.procedures.avoidance import sine_with_dwell
    from vehicle_eom.runtime.procedures.longitudinal import braking
    from vehicle_eom.runtime.procedures.rollover import fishhook

    model = {k: v for k, v in model.items() if k not in ("esc", "abs", "vehicle")}
    swd_res = sine_with_dwell(vehicle=name, esc=True, compare=True, **model)
    swd, lift = swd_res.kpis, side_lift_factor(swd_res)
    stop = braking(vehicle=name, abs=True, speed_kmh=BRAKE_SPEED_KMH, deceleration=BRAKE_DEMAND, **model).kpis
    hook = fishhook(vehicle=name, **model).kpis
    out = {}
    for key, tail in (("esc", ""), ("no_esc", "_without_esc")):
        out[f"swd_passed_{key}"] = bool(swd[f"passed{tail}"])
        out[f"swd_ratio_1s_{key}"] = float(swd[f"yaw_rate_ratio_1s{tail}"])
        out[f"swd_ratio_1_75s_{key}"] = float(swd[f"yaw_rate_ratio_1_75s{tail}"])
        out[f"swd_side_lift_factor_{key}"] = lift[key]
    out["braking_stopping_distance_m"] = float(stop["stopping_distance"])
    out["braking_mfdd_m_per_s2"] = float(stop["mean_fully_developed_deceleration"])
    for key in RUNS:
        out[f"fishhook_passed_{key}"] = bool(hook[f"passed_{key}"])
        out[f"fishhook_wheel_lift_kmh_{key}"] = float(hook[f"wheel_lift_speed_kmh_{key}"])
        out[f"fishhook_peak_roll_deg_{key}"] = float(hook[f"max_roll_deg_{key}"])
    return out
