"""Each car of the vehicle library checked: ISO 4138 steady-state figures against the published ranges.

`check_vehicles` runs the steady-state circular procedure (ISO 4138, runtime/procedures/
handling.py) on every car (or the ones named): its understeer, roll and sideslip gradients.
A car with unsprung data (an unsprung mass m_u_f in its [parameters] or [unsprung]) is also
linearised on the -hop variant (`ve.linearise(speed_kmh=RIDE_SPEED_KMH, variant=RIDE_VARIANT).modes()`,
which takes the car's `hop_parameters` over its [parameters]): the body's two heave/pitch modes
and the four wheel hops, the lowest and highest frequency of each. Each figure is compared with the range of its class
(`RANGES`). With ``full=True`` each car also runs the sine with dwell, braking with ABS and the
fishhook (runtime/studies/vehicle_procedures.py, its ranges joined to `RANGES`). The result is the README's
"Vehicles" table (`VehicleChecks.markdown`); ``vehicle-eom vehicles --check --out DIR``
writes it to DIR/vehicles.md and DIR/vehicles.json.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.studies.vehicle_procedures import (
    PROCEDURE_RANGES,
    procedure_cells,
    procedure_figures,
    procedure_headings,
)

#: KPI -> (low, high) of passenger cars, deg/g: roll gradient 2-8 (the README's Vehicles section),
#: understeer gradient positive and of the size road cars are tuned to
#: understeer gradient positive and of the size road cars are tuned to; the body's bounce and
#: pitch about 1-2 Hz and the wheel hop about 8-16 Hz (Gillespie, Fundamentals of Vehicle
#: Dynamics, 1992, ch. 5: ride frequencies of passenger cars 1-1.5 Hz, wheel hop 10-12 Hz)
RANGES = {"understeer_gradient_deg_per_g": (0.5, 6.0), "roll_gradient_deg_per_g": (2.0, 8.0),
          "body_frequency_low_hz": (1.0, 2.0), "body_frequency_high_hz": (1.0, 2.0),
          "wheel_hop_low_hz": (8.0, 16.0), "wheel_hop_high_hz": (8.0, 16.0)}  # fmt: skip
KPIS = ("understeer_gradient_deg_per_g", "roll_gradient_deg_per_g", "sideslip_gradient_deg_per_g")
RIDE_KPIS = ("body_frequency_low_hz", "body_frequency_high_hz", "wheel_hop_low_hz", "wheel_hop_high_hz")
#: the ride modes' operating point and variant (straight ahead)
RIDE_SPEED_KMH = 60.0
RIDE_VARIANT = "a1-mf-hop"
#: the table's figure columns: KPI -> (heading, format)
COLUMNS = {"understeer_gradient_deg_per_g": ("understeer gradient (deg/g)", "{:.2f}"),
           "roll_gradient_deg_per_g": ("roll gradient (deg/g)", "{:.2f}"),
           "sideslip_gradient_deg_per_g": ("sideslip gradient (deg/g)", "{:.2f}"),
           "body_frequency_low_hz": ("body heave/pitch (Hz)", "{:.2f}"),
           "wheel_hop_low_hz": ("wheel hop (Hz)", "{:.1f}")}  # fmt: skip
#: a column showing a range low-high: the low KPI -> the high one
PAIRS = {"body_frequency_low_hz": "body_frequency_high_hz", "wheel_hop_low_hz": "wheel_hop_high_hz"}
RANGES = {**RANGES, **PROCEDURE_RANGES}  # the procedures' (`check_vehicle(full=True)`)


@dataclass(frozen=True)
class VehicleCheck:
    """One car's steady-state figures (deg/g) and which lie outside `RANGES`."""

    name: str
    car: str
    vehicle_class: str
    mass_kg: float
    wheelbase_m: float
    kpis: dict
    source: str
    licence: str

    @property
    def outside(self) -> list[str]:
        """The KPIs outside their range (a NaN is outside; a figure the car has no data for is not checked)."""
        out = []
        for key, (low, high) in RANGES.items():
            if key not in self.kpis:
                continue
            value = self.kpis[key]
            if not (math.isfinite(value) and low <= value <= high):
                out.append(key)
        return out

    @property
    def ok(self) -> bool:
        return not self.outside


@dataclass(frozen=True)
class VehicleChecks:
    """The checks of the cars, in library order."""

    checks: tuple[VehicleCheck, ...]

    def __repr__(self) -> str:
        bad = [c.name for c in self.checks if not c.ok]
        return f"VehicleChecks({len(self.checks)} cars; outside the ranges: {', '.join(bad) or 'none'})"

    def markdown(self) -> str:
        """The README's table: car, class, mass, wheelbase, the figures of `COLUMNS`, source, licence.

        A figure outside its range is marked "(outside)"; one the car has no data for is "-".
        """
        procedures = procedure_headings(self.checks)  # none unless a check ran them
        head = ["name", "car", "class", "mass (kg)", "wheelbase (m)", *(h for h, _ in COLUMNS.values()), "source",
                "licence"]  # fmt: skip
        head[-2:-2] = procedures
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for c in self.checks:
            cells = [f"`{c.name}`", c.car, c.vehicle_class, f"{c.mass_kg:.0f}", f"{c.wheelbase_m:.3f}"]
            cells += [_cell(c, key, fmt) for key, (_, fmt) in COLUMNS.items()]
            cells += procedure_cells(c, procedures)
            lines.append("| " + " | ".join(cells + [c.source, c.licence]) + " |")
        return "\n".join(lines) + "\n"

    def to_json(self) -> dict:
        """The table as JSON data; a NaN or infinite figure (none, or a run that ended early) is null."""
        return {"ranges": {k: list(v) for k, v in RANGES.items()},
                "vehicles": [{"name": c.name, "car": c.car, "class": c.vehicle_class, "mass_kg": c.mass_kg,
                              "wheelbase_m": c.wheelbase_m,
                              **{k: v if not isinstance(v, float) or math.isfinite(v) else None
                                 for k, v in c.kpis.items()}, "outside": c.outside, "source": c.source,
                              "licence": c.licence} for c in self.checks]}  # fmt: skip


def _cell(check: VehicleCheck, key: str, fmt: str) -> str:
    if key not in check.kpis:
        return "-"
    keys = (key, PAIRS[key]) if key in PAIRS else (key,)
    text = "-".join(fmt.format(check.kpis[k]) for k in keys)
    return text + (" (outside)" if any(k in check.outside for k in keys) else "")


def ride_frequencies(car, speed_kmh: float = RIDE_SPEED_KMH, variant: str = RIDE_VARIANT, **model) -> dict:
    """The body's heave/pitch and the wheel-hop frequencies (Hz) of ``car`` (a `VehicleData`)
    on the -hop ``variant`` at ``speed_kmh``, straight: the lowest and highest of each group."""
    from vehicle_eom.runtime.studies.modes import linearise

    model = {k: v for k, v in model.items() if k not in ("variant", "tyre", "approach", "tir")}
    modes = linearise(speed_kmh=speed_kmh, variant=variant, vehicle=car.key, **model).modes()
    body = [m.frequency for m in modes.find("z_c", "theta", n=2)]
    hops = [m.frequency for m in modes.find("z_u1", "z_u2", "z_u3", "z_u4", n=4)]
    return {"body_frequency_low_hz": min(body), "body_frequency_high_hz": max(body), "wheel_hop_low_hz": min(hops),
            "wheel_hop_high_hz": max(hops)}  # fmt: skip


def check_vehicle(name: str, full: bool = False, **model) -> VehicleCheck:
    """The steady-state circular test (ISO 4138, its default 100 m circle) of the car ``name`` and,
    for a car with unsprung data, its ride frequencies (`ride_frequencies`); with ``full``, also the
    sine with dwell, braking with ABS and the fishhook (`vehicle_procedures.procedure_figures`)."""
    from vehicle_eom.runtime.inputs.vehicles import vehicles
    from vehicle_eom.runtime.procedures.handling import steady_state_circular

    table = vehicles(model.get("generated"))
    car = table[name]
    row = next(r for r in table.rows() if r["name"] == car.key)
    res = steady_state_circular(vehicle=car.key, **model)
    kpis = {k: float(res.kpis[k]) for k in KPIS}
    if "m_u_f" in car.unsprung or "m_u_f" in car.parameters:
        kpis.update(ride_frequencies(car, **model))
    if full:
        kpis.update(procedure_figures(car.key, **model))
    return VehicleCheck(car.key, car.name, car.vehicle_class, row["mass_kg"], row["wheelbase_m"], kpis, car.source,
                        car.licence)  # fmt: skip


@checked()
def check_vehicles(names: list[str] | None = None, out: Path | None = None, full: bool = False,
                   **model) -> VehicleChecks:
    """`check_vehicle` of every car of the library (or of ``names``), with ``full`` the procedures too;
    with ``out``, write ``out``/vehicles.md (the table) and ``out``/vehicles.json, each whole or not at all."""
    from vehicle_eom.runtime.files import atomic_write_text, output_path
    from vehicle_eom.runtime.inputs.vehicles import vehicles

    names = list(vehicles(model.get("generated"))) if names is None else list(names)
    result = VehicleChecks(tuple(check_vehicle(n, full=full, **model) for n in names))
    if out is not None:
        out = output_path(out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "vehicles.md", result.markdown())
        atomic_write_text(out / "vehicles.json", json.dumps(result.to_json(), indent=2) + "\n")
    return result
