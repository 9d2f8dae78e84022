"""Ride comfort and road holding on a rough road (``ride``) and over an obstacle (``bump``).

``ride``: the car drives straight at ``speed_kmh`` over ``length`` m of an ISO 8608 random
road of class ``road_class`` (runtime/road/iso8608.py, both tracks, seed ``seed``), which
begins `ROAD_START` m ahead of the car's centre and fades in over `LEAD_IN` m, so the car is
trimmed on level ground whatever the profile;
``bump``: over a cosine bump of ``height`` and ``length`` across both tracks, 10 m ahead
(or farther, so that the front wheels meet it half a second after ``T_SETTLE``).
The road is composed into the DAE (runtime/road/compose.py: the road's height under each
wheel deflects the corner spring, or the -hop tyre), the path-following driver holds the
line and the speed. The KPIs are those of runtime/studies/ride.py from ``T_SETTLE`` s on
(the start's transient left out): ISO 2631-1 frequency-weighted r.m.s. and vibration dose
values at the seat point (x_s, y_s, z_s) (m, body axes from the centre of mass), the
dynamic load coefficient and least contact force per wheel, and the suspension travel's
r.m.s. and peak about its mean per wheel (the -hop variants: the carriers' travel z_u; the
lumped variants: the corner's compression over the road). Charts: the seat acceleration's
PSD (``ride``), the run over the bump (``bump``). `ride_gradient`: every KPI's gradient with
respect to the car's parameters, by one adjoint sweep through the run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.driver import ClosedLoop
from vehicle_eom.runtime.driver.closed_loop import gear_for_speed
from vehicle_eom.runtime.driver.paths import Straight
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.inputs.maneuvers import Constant
from vehicle_eom.runtime.procedures.common import ProcedureResult, check_range, kpi_gradient, run, vehicle
from vehicle_eom.runtime.procedures.record import PROCEDURES, gradient_parameters
from vehicle_eom.runtime.road.iso8608 import CLASSES
from vehicle_eom.runtime.road.kinds import ISO8608, Bump
from vehicle_eom.runtime.studies import ride as ride_study

#: s: the KPIs start here, after the trimmed start has met the road
T_SETTLE = 2.0
#: m: the ride's profile begins this far ahead of the centre of mass at t = 0 (beyond the front
#: wheels of a passenger car) and fades in from the level road over `LEAD_IN` m
ROAD_START = 3.0
LEAD_IN = 5.0
#: m: where the bump starts ahead of the front axle at t = 0
BUMP_AHEAD = 10.0
#: s: output step of the runs (the weighting filters resample to 500 Hz)
STEP = 0.005
WHEEL = {1: "fl", 2: "fr", 3: "rl", 4: "rr"}
#: (rtol, atol) of the ride's run: on a random profile IDAS takes several steps per grid cell
#: of the heights' spline, fewer the looser the test; at these the KPIs of 100 m of class C at
#: 72 km/h differ from those at the solver's default (1e-6, 1e-6) by less than 3e-5 of their
#: values, at 0.38 of the steps (README "Roads"). The bump keeps the default: its wheels leave
#: the road, and its KPIs move by 3e-4 of their values at these; `ride_gradient`'s adjoint
#: sweep keeps the default too.
RIDE_TOLERANCES = (1e-4, 1e-4)


def _travel(sol, car) -> dict[int, np.ndarray]:
    """Suspension travel per wheel about its mean (m, positive in bump), from ``T_SETTLE`` s on."""
    on = sol.t >= T_SETTLE
    if "z_u1" in sol.columns:
        return {i: sol[f"z_u{i}"][on] - np.mean(sol[f"z_u{i}"][on]) for i in WHEEL}
    P = car.values
    corner = {1: (P["a"], P["t_f"] / 2), 2: (P["a"], -P["t_f"] / 2), 3: (-P["b"], P["t_r"] / 2),
              4: (-P["b"], -P["t_r"] / 2)}  # fmt: skip
    z, theta, phi = sol["z_c"], sol["theta"], sol["phi"]
    out = {}
    for i, (x, y) in corner.items():
        height = z - x * np.sin(theta) + y * np.cos(theta) * np.sin(phi)  # the corner point above G's level
        compression = sol[f"z_road{i}"] - height
        out[i] = compression[on] - np.mean(compression[on])
    return out


def _kpis(sol, car, seat) -> dict:
    kpis = ride_study.ride_kpis(sol, *seat, t_start=T_SETTLE)
    for i, travel in _travel(sol, car).items():
        kpis[f"travel_rms{i}"] = float(np.sqrt(np.mean(travel**2)))
        kpis[f"travel_peak{i}"] = float(np.max(np.abs(travel)))
    return kpis


def _seat(x_s, y_s, z_s) -> tuple[float, float, float]:
    return tuple(check_range(n, v, -5.0, 5.0, "m") for n, v in (("x_s", x_s), ("y_s", y_s), ("z_s", z_s)))


def _drive(car, road_len: float, v: float, feature: float, seat, tolerances: tuple | None = None) -> tuple:
    """(the run over ``road_len`` m at ``v`` m/s, what it came from: `ride_gradient` runs it again);
    the integrator's steps at most a quarter of the time a wheel takes over ``feature`` m (the
    road's shortest feature), so no step passes over it; ``tolerances`` (rtol, atol), None: the
    solver's defaults."""
    P = car.values
    loop = ClosedLoop(path=Straight(), speed_control=True)
    inputs = {"gear": Constant(gear_for_speed(P, v)), "v_ref": Constant(v)}
    max_step = min(0.25 * feature / v, 0.01)
    sol = run(car, loop, inputs, road_len / v, v, dt=STEP, max_step=max_step, tolerances=tolerances)
    return sol, {"car": car, "loop": loop, "inputs": inputs, "speed": v, "duration": road_len / v,
                 "max_step": max_step, "tolerances": tolerances, "seat": seat}  # fmt: skip


@checked()
def ride(*, road_class: str = "C", speed_kmh: float = 72.0, length: float = 200.0, seed: int = 1,
         x_s: float = 0.0, y_s: float = 0.0, z_s: float = 0.0, out: Path | None = None,
         **model) -> ProcedureResult:  # fmt: skip
    """Straight run at ``speed_kmh`` over ``length`` m of ISO 8608 class ``road_class`` (module docstring)."""
    if not (isinstance(road_class, str) and road_class.upper() in CLASSES):
        raise ParameterError(f"--class (road_class) must be an ISO 8608 class, one of {', '.join(CLASSES)}; "
                             f"got {road_class!r}")  # fmt: skip
    road_class = road_class.upper()
    speed_kmh = check_range("speed_kmh", speed_kmh, 5.0, 200.0, "km/h")
    length = check_range("length", length, 20.0, 20000.0, "m")
    if model.get("road") is not None:
        raise ParameterError("ride lays its own ISO 8608 road from --class and --length; leave --road (road=) out")
    seat, v = _seat(x_s, y_s, z_s), speed_kmh / 3.6
    if length / v < T_SETTLE + 2.0:
        least = np.ceil((T_SETTLE + 2.0) * v)
        raise ParameterError(f"--length {length:g} m lasts {length / v:.3g} s at {speed_kmh:g} km/h; give at least "
                             f"{least:.0f} m (the KPIs start after {T_SETTLE:g} s)")  # fmt: skip
    road = ISO8608(class_=road_class, length=length + 20.0, seed=int(seed), start=ROAD_START, lead_in=LEAD_IN)
    car = vehicle(**model, road=road)
    sol, data = _drive(car, length, v, np.inf, seat, RIDE_TOLERANCES)  # a continuous profile: steps only capped
    res = ProcedureResult("ride", PROCEDURES["ride"].standard,
                          {"road_class": road_class, "speed_kmh": speed_kmh, "length_m": length, "seed": int(seed),
                           "seat_m": list(seat), "kpis_from_s": T_SETTLE, "variant": car.model.variant},
                          _kpis(sol, car, seat), runs={"ride": sol}, data=data)  # fmt: skip
    res.notes.append(f"ISO 8608 class {road_class} (both tracks, seed {seed}); KPIs from {T_SETTLE:g} s on")
    res.charts["seat_acceleration_psd.png"] = lambda path: ride_study.psd_chart(sol, path, *seat, t_start=T_SETTLE)
    if out is not None:
        res.save(out)
    return res


@checked()
def bump(*, height: float = 0.05, length: float = 0.5, speed_kmh: float = 30.0, x_s: float = 0.0,
         y_s: float = 0.0, z_s: float = 0.0, out: Path | None = None, **model) -> ProcedureResult:  # fmt: skip
    """Straight run at ``speed_kmh`` over a cosine bump of ``height`` and ``length`` (module docstring)."""
    height = check_range("height", height, -0.3, 0.3, "m")
    length = check_range("length", length, 0.05, 20.0, "m")
    speed_kmh = check_range("speed_kmh", speed_kmh, 5.0, 200.0, "km/h")
    if model.get("road") is not None:
        raise ParameterError("bump lays its own bump from --height and --length; leave --road (road=) out")
    seat, v = _seat(x_s, y_s, z_s), speed_kmh / 3.6
    probe = vehicle(**model)
    start = probe.values["a"] + max(BUMP_AHEAD, (T_SETTLE + 0.5) * v)  # met after the KPIs' start
    road = Bump(height=height, length=length, position=start, track="both")
    car = vehicle(**model, road=road)
    travelled = start + length + probe.wheelbase + 2.0 * v  # and 2 s to settle after the rear axle
    sol, data = _drive(car, travelled, v, length, seat)
    res = ProcedureResult("bump", PROCEDURES["bump"].standard,
                          {"height_m": height, "length_m": length, "speed_kmh": speed_kmh, "bump_at_m": start,
                           "seat_m": list(seat), "kpis_from_s": T_SETTLE, "variant": car.model.variant},
                          _kpis(sol, car, seat), runs={"bump": sol}, data=data)  # fmt: skip
    res.notes.append(f"cosine bump {height:g} m high, {length:g} m long across both tracks, {start:g} m ahead")
    res.charts["bump.png"] = lambda path: _bump_chart(path, sol, car, seat)
    if out is not None:
        res.save(out)
    return res


def _bump_chart(path, sol, car, seat):
    from vehicle_eom.runtime.reports.plots import subplots

    a = ride_study.seat_acceleration(sol, *seat, t_start=0.0)
    fig, axes = subplots(3, 1, figsize=(8, 9), sharex=True)
    for i, w in WHEEL.items():
        axes[0].plot(sol.t, sol[f"z_road{i}"] * 1e3, label=f"road under {w}")
        axes[2].plot(sol.t, sol[f"N{i}"] / 1e3, label=f"N{i} ({w})")
    axes[0].plot(sol.t, (sol["z_c"] - sol["z_c"][0]) * 1e3, color="k", lw=1.5, label="body heave z_c")
    axes[1].plot(a["t"], a["z"], color="tab:red", label="vertical")
    axes[1].plot(a["t"], a["x"], color="tab:blue", label="longitudinal")
    axes[0].set_ylabel("height [mm]")
    axes[1].set_ylabel(f"seat acceleration [m/s²]\nat ({seat[0]:g}, {seat[1]:g}, {seat[2]:g}) m")
    axes[2].set_ylabel("normal load [kN]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8, frameon=True)
    fig.suptitle(f"over a bump at {sol['v'][0] * 3.6:.0f} km/h ({car.model.variant})")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=110, format="png")


@checked(res=ProcedureResult)
def ride_gradient(res: ProcedureResult, free: list[str] | None = None, kpis: list[str] | None = None) -> dict:
    """Gradients of the KPIs of `ride` or `bump` (``res``; all, or those of ``kpis``) with respect
    to the vehicle's parameters ``free`` (default: every one the variant uses but g, the road
    slopes and the road's own data ``road_*``, `record.gradient_parameters`).

    The run is repeated as one CasADi graph of the parameters, with the outputs and states the
    KPIs read on its output grid; the KPI pipeline (the spline to the weighting filters' grid,
    the ISO 2631-1 filters as their recursion, r.m.s., VDV, DLC, least force, travel) is written
    on those samples (runtime/studies/ride_graph.py), so one IDAS adjoint sweep gives every
    KPI's gradient. The least force and the travel's peak: the derivative of the extreme
    sample (exact unless two samples tie). The sweep runs at the solver's default tolerances,
    whatever the run's (`RIDE_TOLERANCES`): at the ride's looser ones the KPIs of its
    forward pass move by 1e-3. Returns {kpi: gradient record} (`kpi_gradient`).
    """
    from vehicle_eom.runtime.inputs.scenario import Scenario
    from vehicle_eom.runtime.studies import ride_graph
    from vehicle_eom.runtime.studies.gradient import SeriesResults, series_gradients

    if res.name not in ("ride", "bump") or "loop" not in res.data:
        raise ParameterError("ride_gradient: give the result of ride or bump (ve.procedures.ride(...) or .bump(...))")
    data, car = res.data, res.data["car"]
    names = tuple(kpis) if kpis else tuple(res.kpis)
    hop = "z_u1" in car.model.output_names
    outputs, states = ride_graph.series_needed(names, hop)
    seat = tuple(data["seat"])

    def expressions(t, series, parameter):
        return ride_graph.kpi_expressions(t, series, parameter, seat, T_SETTLE, names, hop)

    series = SeriesResults(names, outputs, states, expressions, key=("ride", seat, T_SETTLE, hop))
    sim, p = car.simulator(data["loop"], data["max_step"])  # the adjoint sweep at the solver's own tolerances
    free_names = gradient_parameters(car, free)
    sc = Scenario(name=res.name, duration=data["duration"], output_step=STEP, initial_speed=data["speed"],
                  inputs=data["inputs"])  # fmt: skip
    g = series_gradients(sim, sc, p, series, free_names, dt=STEP)
    how = f"IDAS adjoints through the run and the KPI pipeline on its samples ({g.method})"
    return {k: kpi_gradient(k, g.values[k], [g.gradients[k][n] for n in free_names], free_names, car, g.reference,
                            how) for k in names}  # fmt: skip
