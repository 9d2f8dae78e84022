"""Each car of the vehicle library checked: ISO 4138 steady-state figures against the published ranges.

`check_vehicles` runs the steady-state circular procedure (ISO 4138, runtime/procedures/
handling.py) on every car (or the ones named) and compares its understeer and roll
gradients with the ranges of passenger cars (`RANGES`). The result is the README's
"Vehicles" table (`VehicleChecks.markdown`); ``vehicle-eom vehicles --check --out DIR``
writes it to DIR/vehicles.md and DIR/vehicles.json.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from vehicle_eom.runtime.arguments import checked

#: KPI -> (low, high) of passenger cars, deg/g: roll gradient 2-8 (the README's Vehicles section),
#: understeer gradient positive and of the size road cars are tuned to
RANGES = {"roll_gradient_deg_per_g": (2.0, 8.0), "understeer_gradient_deg_per_g": (0.5, 6.0)}
KPIS = ("understeer_gradient_deg_per_g", "roll_gradient_deg_per_g", "sideslip_gradient_deg_per_g")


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
        """The KPIs outside their range (a NaN is outside)."""
        out = []
        for key, (low, high) in RANGES.items():
            value = self.kpis.get(key, math.nan)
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
        """The README's table: car, class, mass, wheelbase, understeer and roll gradient, source, licence."""
        lines = ["| name | car | class | mass (kg) | wheelbase (m) | understeer gradient (deg/g) | "
                 "roll gradient (deg/g) | source | licence |", "|" + "---|" * 9]  # fmt: skip
        for c in self.checks:
            flag = {k: " (outside)" if k in c.outside else "" for k in RANGES}
            lines.append(f"| `{c.name}` | {c.car} | {c.vehicle_class} | {c.mass_kg:.0f} | {c.wheelbase_m:.3f} | "
                         f"{c.kpis['understeer_gradient_deg_per_g']:.2f}{flag['understeer_gradient_deg_per_g']} | "
                         f"{c.kpis['roll_gradient_deg_per_g']:.2f}{flag['roll_gradient_deg_per_g']} | {c.source} | "
                         f"{c.licence} |")  # fmt: skip
        return "\n".join(lines) + "\n"

    def to_json(self) -> dict:
        return {"ranges": {k: list(v) for k, v in RANGES.items()},
                "vehicles": [{"name": c.name, "car": c.car, "class": c.vehicle_class, "mass_kg": c.mass_kg,
                              "wheelbase_m": c.wheelbase_m, **c.kpis, "outside": c.outside, "source": c.source,
                              "licence": c.licence} for c in self.checks]}  # fmt: skip


def check_vehicle(name: str, **model) -> VehicleCheck:
    """The steady-state circular test (ISO 4138, its default 100 m circle) of the car ``name``."""
    from vehicle_eom.runtime.inputs.vehicles import vehicles
    from vehicle_eom.runtime.procedures.handling import steady_state_circular

    table = vehicles(model.get("generated"))
    car = table[name]
    row = next(r for r in table.rows() if r["name"] == car.key)
    res = steady_state_circular(vehicle=car.key, **model)
    kpis = {k: float(res.kpis[k]) for k in KPIS}
    return VehicleCheck(car.key, car.name, car.vehicle_class, row["mass_kg"], row["wheelbase_m"], kpis, car.source,
                        car.licence)  # fmt: skip


@checked()
def check_vehicles(names: list[str] | None = None, out: Path | None = None, **model) -> VehicleChecks:
    """`check_vehicle` of every car of the library (or of ``names``); with ``out``, write
    ``out``/vehicles.md (the table) and ``out``/vehicles.json, each whole or not at all."""
    from vehicle_eom.runtime.files import atomic_write_text, output_path
    from vehicle_eom.runtime.inputs.vehicles import vehicles

    names = list(vehicles(model.get("generated"))) if names is None else list(names)
    result = VehicleChecks(tuple(check_vehicle(n, **model) for n in names))
    if out is not None:
        out = output_path(out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "vehicles.md", result.markdown())
        atomic_write_text(out / "vehicles.json", json.dumps(result.to_json(), indent=2) + "\n")
    return result
