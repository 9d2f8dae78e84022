"""The vehicle library: published cars in this model's parameters, chosen by name.

Every car is one TOML file ``runtime/inputs/vehicles/NAME.toml`` or a folder
``runtime/inputs/vehicles/NAME/`` holding ``vehicle.toml`` (and the files it names, such
as tyre property files); NAME is how ``--vehicle NAME``, ``vehicle = "NAME"`` in a
scenario and ``vehicle="NAME"`` in the model choice find it. A vehicle file::

    [vehicle]
    name = "BMW 320i"                       # what the car is
    class = "passenger car, compact"
    source = "CommonRoad vehicle models, parameters_vehicle2 (US DOT data)"
    licence = "BSD-3-Clause"
    tyre = "mf"                             # optional: the tyre law whose coefficients it gives
    aliases = ["bmw320i"]                   # optional: other names

    [parameters]                            # this model's parameters, each with its conversion
    m = 1093.3      # MASS 74.91 slug

    [sources]                               # optional: the source of a value, by name
    m = "parameters_vehicle2.yaml: m"

    [unsprung]                              # optional: what the -hop variants take (and data kept)
    m_u_f = 63.79   # kg per front corner
    k_arb_f = 6915  # the bar alone: its value on the -hop variants (`hop_parameters`)

    [tyres]                                 # optional: tyre property files of the mf61 variants
    front = "chrono_pac2002_185_80R14"      # a path relative to the file, or a shipped tyre's name

Its parameters lie over the model's defaults and under a scenario's [parameters] and
every ``--params`` source (runtime/choice.py). [unsprung] is read, checked for numbers and
kept on the `VehicleData`. Its entries named in `HOP_PARAMETERS` (unsprung masses,
suspension and tyre rates and dampers: parameters only the -hop variants use) join the
car's parameters, so ``--vehicle NAME --variant a1-mf-hop`` runs on them. Those named in
`HOP_OVERRIDES` (the sprung body's inertias, the bars alone) mean on the -hop variants what
[parameters] gives as a lumped value: `VehicleData.hop_parameters` holds both groups, for a
-hop run to take as ``params``. Other entries (CommonRoad's sprung mass, roll inertias of
the unsprung masses, ...) are data the model has no place for.
A vehicle file is also a parameter file (runtime/inputs/params.py reads its [parameters]).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.inputs.params import dotted, read_toml, tyre_table

VEHICLES_DIR = Path(__file__).resolve().parent / "vehicles"
FOLDER_FILE = "vehicle.toml"
TABLES = ("vehicle", "parameters", "sources", "unsprung", "tyres")
REQUIRED = ("name", "class", "source", "licence")
OPTIONAL = ("tyre", "aliases", "description")
#: the parameters only the -hop variants use (README "Unsprung masses"): an [unsprung] entry of
#: one of these names joins the car's parameters (the lumped variants leave them unused)
HOP_PARAMETERS = ("m_u_f", "m_u_r", "c_s_f", "c_s_r", "beta_s_f", "beta_s_r", "c_t_f", "c_t_r", "beta_t_f",
                  "beta_t_r")  # fmt: skip
#: parameters that mean one thing on the lumped variants and another on the -hop ones: the
#: whole car's inertias against the sprung body's, a bar in series with the tyres against the
#: bar alone. [parameters] gives the lumped value, [unsprung] may give the -hop one.
HOP_OVERRIDES = ("I_xx", "I_yy", "I_zz", "I_xz", "k_arb_f", "k_arb_r")


@dataclass(frozen=True)
class VehicleData:
    """One car of the library: its identity, source, licence, parameters and what they rest on."""

    key: str  # the name it is chosen by
    name: str
    vehicle_class: str
    source: str
    licence: str
    path: Path
    parameters: dict[str, float] = field(default_factory=dict)
    sources: dict[str, str] = field(default_factory=dict)
    unsprung: dict[str, float] = field(default_factory=dict)
    tyres: tuple = ()  # (front, rear) .tir paths, or ()
    tyre: str | None = None
    aliases: tuple[str, ...] = ()
    description: str = ""

    @property
    def hop_parameters(self) -> dict[str, float]:
        """The [unsprung] values the -hop variants take over [parameters]: `HOP_PARAMETERS` and
        `HOP_OVERRIDES` (``ve.ModelChoice(variant="a1-mf-hop", vehicle=car, params=[car.hop_parameters])``)."""
        return {n: v for n, v in self.unsprung.items() if n in HOP_PARAMETERS + HOP_OVERRIDES}

    def value(self, name: str, defaults: Mapping[str, float] | None = None) -> float:
        """A parameter of this car: its own value, else the model's default (NaN without one)."""
        if name in self.parameters:
            return float(self.parameters[name])
        return float(defaults[name]) if defaults is not None and name in defaults else math.nan

    def __repr__(self) -> str:
        return f"VehicleData({self.key!r}: {self.name}, {self.vehicle_class}; {self.licence})"


def _vehicle_file(entry: Path) -> Path | None:
    if entry.is_file() and entry.suffix == ".toml":
        return entry
    if entry.is_dir() and (entry / FOLDER_FILE).is_file():
        return entry / FOLDER_FILE
    return None


def _key_of(path: Path) -> str:
    return path.parent.name if path.name == FOLDER_FILE else path.stem


def _numbers(table, where: str, what: str) -> dict[str, float]:
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: '{what}' must be a table ([{what}]), got {table!r}")
    out = {}
    for name, value in dotted(table).items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(f"{where}: [{what}] {name} must be a finite number, got {value!r}")
        out[name] = float(value)
    return out


def read_vehicle(path: Path, key: str | None = None) -> VehicleData:
    """Read a vehicle file (or a folder holding ``vehicle.toml``); a ParameterError names the file and the key."""
    path = Path(path)
    found = _vehicle_file(path)
    if found is None:
        raise ParameterError(f"vehicle {path}: no such file (a vehicle is NAME.toml or a folder NAME/ holding "
                             f"{FOLDER_FILE})")  # fmt: skip
    path = found
    where = f"vehicle file {path}"
    data = read_toml(path, "vehicle file", ParameterError)
    extra = sorted(set(data) - set(TABLES))
    if extra:
        raise ParameterError(f"{where}: unknown table(s) {extra}; a vehicle file has {', '.join(TABLES)}")
    meta = data.get("vehicle")
    if not isinstance(meta, dict):
        raise ParameterError(f'{where}: needs a [vehicle] table with {", ".join(REQUIRED)} (e.g. licence = "MIT")')
    unknown = sorted(set(meta) - set(REQUIRED) - set(OPTIONAL))
    if unknown:
        raise ParameterError(f"{where}: unknown key(s) {unknown} in [vehicle]; it takes "
                             f"{', '.join(REQUIRED + OPTIONAL)}")  # fmt: skip
    for name in REQUIRED:
        if not (isinstance(meta.get(name), str) and meta[name].strip()):
            raise ParameterError(f"{where}: [vehicle] {name} must be given as text (every car names its source "
                                 "and its licence)")  # fmt: skip
    aliases = meta.get("aliases", [])
    if not (isinstance(aliases, list) and all(isinstance(a, str) and a for a in aliases)):
        raise ParameterError(f'{where}: [vehicle] aliases must be a list of names, e.g. ["bmw320i"]')
    tyre = meta.get("tyre")
    if tyre is not None and not (isinstance(tyre, str) and tyre):
        raise ParameterError(f'{where}: [vehicle] tyre must be a tyre law\'s name (e.g. "mf"), got {tyre!r}')
    sources = data.get("sources", {})
    if not (isinstance(sources, dict) and all(isinstance(v, str) for v in dotted(sources).values())):
        raise ParameterError(f'{where}: [sources] gives each value\'s source as text, e.g. m = "MASS, slug"')
    tyres = tyre_table(data["tyres"], where, path.parent) if "tyres" in data else ()
    parameters = _numbers(data.get("parameters", {}), where, "parameters")
    unsprung = _numbers(data.get("unsprung", {}), where, "unsprung")
    twice = sorted(n for n in unsprung if n in HOP_PARAMETERS and n in parameters)
    if twice:
        raise ParameterError(f"{where}: {twice} given in both [parameters] and [unsprung]; give each once "
                             "(in [unsprung], where the -hop variants' values belong)")  # fmt: skip
    parameters.update({n: v for n, v in unsprung.items() if n in HOP_PARAMETERS})
    return VehicleData(
        key=key or _key_of(path),
        name=meta["name"],
        vehicle_class=meta["class"],
        source=meta["source"],
        licence=meta["licence"],
        path=path,
        parameters=parameters,
        sources=dotted(sources),
        unsprung=unsprung,
        tyres=tyres,
        tyre=tyre,
        aliases=tuple(aliases),
        description=str(meta.get("description", "")),
    )


def vehicle_files(folder: Path = VEHICLES_DIR) -> dict[str, Path]:
    """Name -> vehicle file of every car in ``folder`` (files NAME.toml, folders NAME/vehicle.toml)."""
    out = {}
    for entry in sorted(Path(folder).iterdir()) if Path(folder).is_dir() else ():
        found = _vehicle_file(entry)
        if found is not None:
            out[_key_of(found)] = found
    return out


def library(folder: Path = VEHICLES_DIR) -> dict[str, VehicleData]:
    """Name -> `VehicleData` of every car shipped in ``folder``, read and checked."""
    return {key: read_vehicle(path, key) for key, path in vehicle_files(folder).items()}


def find_vehicle(name, folder: Path = VEHICLES_DIR, option: str = "--vehicle (vehicle=)") -> VehicleData:
    """The car of ``name`` (a library name or alias), or of a vehicle file or folder by path.

    A path that exists wins over a name; a name the library lacks raises a ParameterError
    with the closest names.
    """
    if isinstance(name, VehicleData):
        return name
    if not isinstance(name, (str, Path)) or not str(name).strip():
        raise ParameterError(f"{option} must be a vehicle's name or the path of a vehicle file, got {name!r}")
    path = Path(name)
    if path.exists():
        return read_vehicle(path)
    files = vehicle_files(folder)
    if str(name) in files:
        return read_vehicle(files[str(name)], str(name))
    cars = library(folder)
    for car in cars.values():
        if str(name) in car.aliases:
            return car
    from vehicle_eom.runtime.suggest import did_you_mean

    names = list(cars) + [a for car in cars.values() for a in car.aliases]
    hint = did_you_mean(str(name), names)
    raise ParameterError(f"{option} {str(name)!r}: no such vehicle{hint} (the library: {', '.join(cars)}; "
                         "`vehicle-eom vehicles` lists them; or give the path of a vehicle file)")  # fmt: skip


class VehicleTable(Mapping):
    """The cars of the library by name (`VehicleData`), with each one's mass, wheelbase, source and licence.

    A Mapping: ``table["commonroad_bmw320i"]``; ``rows()`` the table as dicts; a short repr
    and ``_repr_html_`` for notebooks.
    """

    COLUMNS = ("name", "car", "class", "mass_kg", "wheelbase_m", "source", "licence")

    def __init__(self, cars: Mapping[str, VehicleData], defaults: Mapping[str, float] | None = None):
        self._cars = dict(cars)
        self._defaults = dict(defaults or {})

    def __getitem__(self, key: str) -> VehicleData:
        if key not in self._cars:
            return find_vehicle(key) if any(key in c.aliases for c in self._cars.values()) else self._missing(key)
        return self._cars[key]

    def _missing(self, key):
        from vehicle_eom.runtime.suggest import did_you_mean

        raise KeyError(f"no vehicle {key!r}{did_you_mean(key, list(self._cars))}")

    def __iter__(self) -> Iterator[str]:
        return iter(self._cars)

    def __len__(self) -> int:
        return len(self._cars)

    def rows(self) -> list[dict]:
        """One dict per car: name, car, class, mass_kg, wheelbase_m, source, licence."""
        out = []
        for key, car in self._cars.items():
            mass = car.value("m", self._defaults)
            wheelbase = car.value("a", self._defaults) + car.value("b", self._defaults)
            out.append({"name": key, "car": car.name, "class": car.vehicle_class, "mass_kg": mass,
                        "wheelbase_m": wheelbase, "source": car.source, "licence": car.licence})  # fmt: skip
        return out

    def __repr__(self) -> str:
        lines = [f"VehicleTable: {len(self)} cars"]
        for r in self.rows():
            lines.append(f"  {r['name']:<22} {r['mass_kg']:7.0f} kg  L {r['wheelbase_m']:.3f} m  {r['licence']}")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        import html

        head = "".join(f"<th>{c}</th>" for c in self.COLUMNS)
        body = []
        for r in self.rows():
            cells = [html.escape(str(r["name"])), html.escape(r["car"]), html.escape(r["class"]),
                     f"{r['mass_kg']:.0f}", f"{r['wheelbase_m']:.3f}", html.escape(r["source"]),
                     html.escape(r["licence"])]  # fmt: skip
            body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


@checked()
def vehicles(generated: Path | None = None) -> VehicleTable:
    """The vehicle library (`VehicleTable`): every shipped car with its mass (kg), wheelbase (m),
    source and licence; a value a car does not give is the model set's default."""
    from vehicle_eom.runtime.model import default_model_dir, read_manifest

    manifest = read_manifest(Path(generated) if generated is not None else default_model_dir())
    defaults = {p["name"]: float(p["default"]) for p in manifest["parameters"]}
    return VehicleTable(library(), defaults)
