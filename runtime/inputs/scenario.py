"""Scenarios: what a run does (duration, output step, initial speed, inputs).

A scenario is a TOML file::

    [scenario]
    name = "my-test"
    duration = 10.0        # s
    output_step = 0.02     # s
    initial_speed = 5.0    # m/s
    approach = "1"         # engine approach (1, 1l, 2, 2s); --approach overrides
    tyre = "mf"            # tyre law (mf, tanh); --tyre overrides
    dof = "smooth"         # smooth (12 DOF, slip law) or variable (rolling constraints)
    vehicle = "commonroad_bmw320i"  # optional: a car of the vehicle library, or a vehicle file's path

    [inputs]
    gear = 2               # a number is a constant input
    [inputs.delta_sw]      # or a maneuver table: constant, ramp, step, pulse, staircase,
    kind = "ramp"          # sine, sine_with_dwell, table (file = "x.csv", column = "...")
    t_start = 0.0
    t_end = 1.0
    start_value = 0.0
    end_value = 0.5

    [parameters]           # optional parameter overrides of this scenario
    mu = 0.9

    [tyres]                # optional tyre property files (the mf61 tyre; paths relative to this file)
    front = "front.tir"    # rear defaults to front

    [road]                 # optional: the road under the wheels (runtime/road/kinds.py), the keys of
    kind = "split_mu"      # ve.Road.of; --road FILE (road=) wins over it
    mu_left = 0.8
    mu_right = 0.2

Built-in scenarios live in runtime/inputs/scenarios/ and are named without the extension
(``paper`` is the paper's experiment).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path

from vehicle_eom.derive.variants import variant_name  # SymPy-free
from vehicle_eom.derive.vocabulary import INPUTS
from vehicle_eom.runtime.arguments import annotated_kinds, check_fields, checked
from vehicle_eom.runtime.errors import ParameterError, ScenarioError
from vehicle_eom.runtime.inputs.maneuvers import Maneuver, maneuver_from_dict
from vehicle_eom.runtime.inputs.params import dotted, read_toml, tyre_table

BUILTIN_DIR = Path(__file__).resolve().parent / "scenarios"
SCENARIO_KEYS = {"name", "description", "duration", "output_step", "initial_speed", "approach", "tyre", "dof",
                 "vehicle"}
INPUT_NAMES = tuple(name for name, _, _ in INPUTS)


@dataclass(frozen=True, kw_only=True)
class Scenario:
    name: str
    duration: float
    output_step: float = 0.02
    initial_speed: float = 5.0
    approach: str = "1"
    tyre: str = "mf"
    dof: str = "smooth"
    inputs: dict[str, Maneuver] = field(default_factory=dict)
    parameters: dict[str, float] = field(default_factory=dict)
    tyres: tuple = ()  # (front, rear) .tir paths of a [tyres] table, or ()
    vehicle: str = ""  # a car of the vehicle library by name, or a vehicle file's path; "" for none
    road: object = None  # the `road.Road` of a [road] table, or None (the model's plane)
    description: str = ""
    source: str = ""

    def __post_init__(self):
        for key in ("approach", "tyre"):  # approach=1 as the paper writes it
            v = getattr(self, key)
            if isinstance(v, int) and not isinstance(v, bool):
                object.__setattr__(self, key, str(v))
        check_fields(self, {**annotated_kinds(Scenario), "inputs": "mapping", "parameters": "mapping"})
        for key in ("duration", "output_step"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ScenarioError(f"scenario {self.name!r}: {key} must be a positive number of seconds, got {v!r}")
        if not (math.isfinite(self.initial_speed) and self.initial_speed >= 0):
            raise ScenarioError(f"scenario {self.name!r}: initial_speed must be >= 0 m/s, got {self.initial_speed!r}")
        if self.road is not None and not callable(getattr(self.road, "surface", None)):
            raise ScenarioError(f"scenario {self.name!r}: road must be a Road (ve.Road.of(kind=..., ...)), got "
                                f"{type(self.road).__name__}")  # fmt: skip
        if self.dof not in ("smooth", "variable"):
            raise ScenarioError(f"scenario {self.name!r}: dof must be 'smooth' or 'variable', got {self.dof!r}")

    def variant(self, approach: str | None = None, tyre: str | None = None, dof: str | None = None) -> str:
        """The variant name of this scenario's choices, each overridden where given."""
        return variant_name(approach or self.approach, tyre or self.tyre, dof=dof or self.dof)


def builtin_names() -> list[str]:
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """The TOML file of a built-in scenario's name, or the path given."""
    path = Path(name_or_path)
    if not path.suffix and not path.exists():
        candidate = BUILTIN_DIR / f"{name_or_path}.toml"
        if not candidate.exists():
            close = difflib.get_close_matches(str(name_or_path), builtin_names(), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ScenarioError(
                f"no built-in scenario {str(name_or_path)!r} (built-in: {', '.join(builtin_names())})"
                f"{hint}; or give the path of a scenario TOML file"
            )
        path = candidate
    return path


@checked()
def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name, or a scenario TOML file by path."""
    path = scenario_path(name_or_path)
    data = read_toml(path, "scenario file", ScenarioError)
    return scenario_from_dict(data, str(path), path.parent)


def _number(table: dict, key: str, default: float, where: str) -> float:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: [scenario] {key} must be a number, got {value!r}")
    return float(value)


def scenario_from_dict(data: dict, where: str = "scenario", base_dir: Path | None = None) -> Scenario:
    extra = sorted(set(data) - {"scenario", "inputs", "parameters", "tyres", "road"})
    if extra:
        raise ScenarioError(f"{where}: unknown top-level table(s) {extra}; expected [scenario], [inputs], "
                            "[parameters], [tyres], [road]")  # fmt: skip
    for table in ("scenario", "inputs", "parameters", "tyres", "road"):
        if not isinstance(data.get(table, {}), dict):
            raise ScenarioError(f"{where}: '{table}' must be a table ([{table}]), got {data[table]!r}")
    sc = dict(data.get("scenario", {}))
    unknown = sorted(set(sc) - SCENARIO_KEYS)
    if unknown:
        hints = [
            f"{k!r} (did you mean {difflib.get_close_matches(k, SCENARIO_KEYS, n=1)[0]!r}?)"
            if difflib.get_close_matches(k, SCENARIO_KEYS, n=1)
            else repr(k)
            for k in unknown
        ]
        raise ScenarioError(f"{where}: unknown key(s) in [scenario]: {', '.join(hints)}")
    if "duration" not in sc:
        raise ScenarioError(f"{where}: [scenario] needs duration (s)")
    inputs = {}
    for name, spec in data.get("inputs", {}).items():
        if name not in INPUT_NAMES:
            close = difflib.get_close_matches(name, INPUT_NAMES, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ScenarioError(f"{where}: unknown input {name!r} (inputs: {', '.join(INPUT_NAMES)}){hint}")
        inputs[name] = maneuver_from_dict(spec, f"{where}: inputs.{name}", base_dir)
    params = dotted(data.get("parameters", {}))
    tyres = ()
    if "tyres" in data:
        try:
            tyres = tyre_table(data["tyres"], where, base_dir if base_dir is not None else Path("."))
        except ParameterError as err:
            raise ScenarioError(str(err)) from None
        if "tyre" in sc and str(sc["tyre"]) != "mf61":
            raise ScenarioError(f"{where}: [tyres] gives tyre files, which need tyre = \"mf61\", not "
                                f"{sc['tyre']!r}; remove the tyre key or set it to \"mf61\"")  # fmt: skip
    vehicle = sc.get("vehicle", "")
    if not isinstance(vehicle, str):
        raise ScenarioError(f'{where}: [scenario] vehicle must be a vehicle\'s name, e.g. "commonroad_bmw320i"')
    if vehicle and base_dir is not None and (Path(base_dir) / vehicle).exists():
        vehicle = str(Path(base_dir) / vehicle)  # a vehicle file beside the scenario
    if vehicle:
        from vehicle_eom.runtime.inputs.vehicles import find_vehicle

        try:
            find_vehicle(vehicle, option=f"{where}: [scenario] vehicle")
        except ParameterError as err:
            raise ScenarioError(str(err)) from None
    road = None
    if "road" in data:
        from vehicle_eom.runtime.road import road_from_dict

        try:
            road = road_from_dict(data["road"], f"{where}: [road]", base_dir)
        except ParameterError as err:  # its message names the file and the key
            raise ScenarioError(str(err)) from None
    return Scenario(
        road=road,
        name=str(sc.get("name", Path(where).stem)),
        vehicle=vehicle,
        description=str(sc.get("description", "")),
        duration=_number(sc, "duration", None, where),
        output_step=_number(sc, "output_step", 0.02, where),
        initial_speed=_number(sc, "initial_speed", 5.0, where),
        approach=str(sc.get("approach", "1")),
        tyre=str(sc.get("tyre", "mf61" if tyres else "mf")),
        dof=str(sc.get("dof", "smooth")),
        inputs=inputs,
        parameters=dict(params),
        tyres=tyres,
        source=where,
    )
