"""Parameter sets: the manifest's defaults, overridden by TOML files or dicts.

A parameter file is TOML with the parameters at top level or in a ``[parameters]``
table (as ``vehicle-eom fit`` writes them)::

    [parameters]
    m = 1450.0      # kg
    alpha = 0.8     # 1/s

A TOML table gives dotted names: ``[front]`` with ``PKY1 = -15.3`` under it (or
``[parameters.front]``) is the parameter ``front.PKY1``, as is ``"front.PKY1" = -15.3``.
A ``[tyres]`` table names tyre property files, ``front = "a.tir"`` and ``rear = "b.tir"``
(rear defaults to front; paths relative to the parameter file, or the names of shipped
tyres such as ``externdata_sample_225_50R17``), which the mf61 variants
read before every named value (runtime/choice.py).

Unknown names are errors that suggest the closest known name; NaN, infinite and
non-physical values are errors naming the parameter and its allowed range.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.files import read_text


def parse_assignments(text, option: str, example: str) -> dict[str, float]:
    """``a=1,b=2`` (the text of a command-line option) -> {name: value}; a ParameterError names
    ``option`` and shows ``example`` for an item that is not NAME=NUMBER."""
    out = {}
    for item in str(text or "").split(","):
        if not item.strip():
            continue
        try:
            k, v = item.split("=")
            out[k.strip()] = float(v)
        except ValueError:
            raise ParameterError(f"--{option}: cannot read {item!r}; write NAME=VALUE, e.g. {example}") from None
    return out


def bound_value(x) -> float:
    """A manifest bound as float (the manifest stores infinities as 'inf' and '-inf')."""
    if isinstance(x, str):
        return math.inf if x == "inf" else -math.inf
    return float(x)


def parameter_table(manifest: dict) -> dict[str, dict]:
    """Name -> manifest entry (unit, description, default, source, low, high)."""
    return {p["name"]: p for p in manifest["parameters"]}


def check_value(entry: dict, value, where: str = "") -> float:
    """Validate one value against the manifest entry; return it as float."""
    name = entry["name"]
    loc = f" in {where}" if where else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"parameter {name!r}{loc} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"parameter {name!r}{loc} must be finite, got {value!r}")
    low, high = bound_value(entry["low"]), bound_value(entry["high"])
    strict = entry.get("strict_low", False)
    if (strict and value <= low) or value < low or value > high:
        lo = "(" if strict else "["
        raise ParameterError(
            f"parameter {name!r}{loc} = {value!r} is outside its allowed range {lo}{low}, {high}] "
            f"({entry['unit']}; {entry['description']}); the default is {entry['default']}"
        )
    return value


def unknown_parameter(name, manifest: dict, where: str = "") -> ParameterError:
    """The error for a parameter name the model set does not have, with the closest names
    (by spelling, or by the words of the parameters' descriptions: ``mass`` -> ``m``)."""
    from vehicle_eom.runtime.suggest import did_you_mean

    descriptions = {n: e["description"] for n, e in parameter_table(manifest).items()}
    loc = f" in {where}" if where else ""
    hint = did_you_mean(name, descriptions, descriptions, "`vehicle-eom params`, which lists them")
    return ParameterError(f"unknown parameter {name!r}{loc}{hint}")


def validate_overrides(manifest: dict, overrides: dict, where: str = "") -> dict[str, float]:
    """Check names and values of ``overrides``; return them as floats."""
    table = parameter_table(manifest)
    out = {}
    for name, value in overrides.items():
        if name not in table:
            raise unknown_parameter(name, manifest, where)
        out[name] = check_value(table[name], value, where)
    return out


def read_toml(path: Path, what: str, error: type[Exception]) -> dict:
    """Parse a TOML file; a missing file or bad syntax raises ``error`` naming the file."""
    path = Path(path)
    text = read_text(path, what, error)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise error(f"{what} {path} is not valid TOML: {err}") from err


def dotted(table: dict, prefix: str = "") -> dict:
    """A TOML table's values by dotted name: {"front": {"PKY1": 1.0}} -> {"front.PKY1": 1.0}."""
    out = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(dotted(value, f"{name}."))
        else:
            out[name] = value
    return out


TYRE_KEYS = ("front", "rear")


def tyre_table(table, where: str, base_dir: Path) -> tuple[Path, Path]:
    """A ``[tyres]`` table (front, rear: .tir files relative to ``base_dir``) as (front, rear) paths."""
    import difflib

    if not isinstance(table, dict):
        raise ParameterError(f"{where}: 'tyres' must be a table ([tyres] with front = \"FILE.tir\"), got {table!r}")
    for key, value in table.items():
        if key not in TYRE_KEYS:
            close = difflib.get_close_matches(key, TYRE_KEYS, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ParameterError(f"{where}: [tyres] {key}: unknown key{hint} (front, rear; rear defaults to front)")
        if not (isinstance(value, str) and value.strip()):
            raise ParameterError(f"{where}: [tyres] {key} must be the path of a .tir file, got {value!r}")
    if "front" not in table:
        raise ParameterError(f'{where}: [tyres] needs front = "FILE.tir" (rear defaults to front)')
    from vehicle_eom.runtime.inputs.shipped import shipped_tyre

    paths = {}
    for key, value in table.items():
        paths[key] = Path(base_dir) / value
        if not paths[key].is_file():
            paths[key] = shipped_tyre(value)  # the name of a shipped tyre file
        if paths[key] is None:
            raise ParameterError(f"{where}: [tyres] {key} = {value!r}: no file {Path(base_dir) / value} (a path "
                                 "relative to the file's folder, or absolute, or the name of a shipped tyre: "
                                 "`vehicle-eom vehicles --tyres` lists them)")  # fmt: skip
    return paths["front"], paths.get("rear", paths["front"])


def _parameter_data(path: Path) -> tuple[dict, dict | None]:
    """A parameter file's values by (dotted) name, and its [tyres] table (None without one)."""
    data = dict(read_toml(path, "parameter file", ParameterError))
    tyres = data.pop("tyres", None)
    if "parameters" in data:
        extra = sorted(set(data) - {"parameters", "meta", "vehicle", "sources", "unsprung"})  # a vehicle file too
        if extra:
            raise ParameterError(
                f"parameter file {path}: unexpected top-level keys {extra}; "
                "put every parameter inside the [parameters] table"
            )
        data = data["parameters"]
        if not isinstance(data, dict):
            raise ParameterError(f"parameter file {path}: 'parameters' must be a table ([parameters]), got {data!r}")
    return dotted(data), tyres


def read_parameter_file(path: Path, manifest: dict) -> dict[str, float]:
    """Read a TOML parameter file and validate it against the manifest (its [tyres] apart: `parameter_file_tyres`)."""
    path = Path(path)
    data, _ = _parameter_data(path)
    return validate_overrides(manifest, data, str(path))


def parameter_file_tyres(path: Path) -> tuple[Path, Path] | tuple:
    """The (front, rear) tyre files of a parameter file's [tyres] table, relative to its folder; () without one."""
    path = Path(path)
    _, tyres = _parameter_data(path)
    return () if tyres is None else tyre_table(tyres, f"parameter file {path}", path.parent)


def resolve_parameters(manifest: dict, files=(), overrides: dict | None = None) -> dict[str, float]:
    """Defaults, then each file in order, then ``overrides``; all validated."""
    values = {p["name"]: float(p["default"]) for p in manifest["parameters"]}
    for f in files:
        values.update(read_parameter_file(f, manifest))
    if overrides:
        values.update(validate_overrides(manifest, overrides, "overrides"))
    return values


def format_toml(values: dict[str, float], manifest: dict, header: str = "") -> str:
    """A parameter file `simulate` accepts, with unit and description as comments."""
    table = parameter_table(manifest)
    lines = [f"# {line}" for line in header.splitlines()] + ["[parameters]"]
    for name, value in values.items():
        e = table[name]
        key = f'"{name}"' if "." in name else name  # a tyre's front.NAME is one key, not a table
        lines.append(f"{key} = {float(value)!r}  # {e['unit']}; {e['description']}")
    return "\n".join(lines) + "\n"
