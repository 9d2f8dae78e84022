"""modelDescription.xml of an FMI 2.0 Model Exchange FMU (the README's section on FMUs).

The variables and their value references follow the numbering of fmi2_model.c:
states, their derivatives, the real inputs, the outputs, the parameters, initial_speed,
then gear (Integer) and trim (Boolean). Units are declared with their SI base units.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

#: SI base-unit exponents (kg, m, s, rad) and factor of each unit symbol the manifest uses
_SYMBOLS = {
    "kg": ({"kg": 1}, 1.0),
    "m": ({"m": 1}, 1.0),
    "s": ({"s": 1}, 1.0),
    "rad": ({"rad": 1}, 1.0),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "W": ({"kg": 1, "m": 2, "s": -3}, 1.0),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, 1.0),
    "min": ({"s": 1}, 60.0),
    "rpm": ({"rad": 1, "s": -1}, 2 * math.pi / 60),
    "1": ({}, 1.0),
}


def base_units(unit: str) -> tuple[dict[str, int], float]:
    """Exponents of kg, m, s, rad and the factor of a unit such as ``N*m*s/(kg*rad)``."""
    exps: dict[str, int] = {}
    factor = 1.0
    text = unit.replace(" ", "")
    num, _, den = text.partition("/")
    den = den.strip("()")
    for part, sign in ((num, 1), (den, -1)):
        if not part:
            continue
        for token in part.split("*"):
            sym, _, power = token.partition("^")
            if sym not in _SYMBOLS:
                raise ValueError(f"unit {unit!r}: unknown symbol {sym!r}")
            e, f = _SYMBOLS[sym]
            n = int(power or 1) * sign
            factor *= f**n
            for k, v in e.items():
                exps[k] = exps.get(k, 0) + v * n
    return {k: v for k, v in exps.items() if v}, factor


def derivative_unit(unit: str | None) -> str:
    if not unit:
        return "1/s"
    if re.fullmatch(r"[A-Za-z]+/s", unit):
        return unit + "^2"
    return unit + "/s"


@dataclass
class Variable:
    name: str
    vr: int
    kind: str  # Real, Integer, Boolean
    causality: str
    variability: str
    initial: str | None = None
    start: float | int | bool | None = None
    unit: str | None = None
    description: str = ""
    derivative: int | None = None  # 1-based index of the state
    minimum: float | None = None
    maximum: float | None = None
    dependencies: list[int] | None = field(default=None)


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))


def model_description(
    *,
    model_name: str,
    identifier: str,
    guid: str,
    description: str,
    tool: str,
    variables: list[Variable],
    outputs: list[int],
    derivatives: list[int],
    initial_unknowns: list[int],
    sources: list[str],
    stop_time: float,
    tolerance: float,
    generated: str | None = None,
) -> bytes:
    """The XML document; ``outputs``, ``derivatives`` and ``initial_unknowns`` are 1-based indices;
    ``generated``: generationDateAndTime (ISO 8601 UTC, e.g. 2026-12-25T10:00:00Z), left out if None."""
    attrs = {
        "fmiVersion": "2.0",
        "modelName": model_name,
        "guid": guid,
        "description": description,
        "generationTool": tool,
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    }
    if generated is not None:
        if not re.fullmatch(r"\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}Z", generated):
            raise ValueError(f"generationDateAndTime {generated!r}: write ISO 8601 UTC, e.g. 2026-12-25T10:00:00Z")
        attrs["generationDateAndTime"] = generated
    root = ET.Element("fmiModelDescription", attrs)
    me = ET.SubElement(
        root,
        "ModelExchange",
        {
            "modelIdentifier": identifier,
            "providesDirectionalDerivative": "true",
            "canGetAndSetFMUstate": "false",
            "canSerializeFMUstate": "false",
            "canNotUseMemoryManagementFunctions": "false",
        },
    )
    files = ET.SubElement(me, "SourceFiles")
    for s in sources:
        ET.SubElement(files, "File", {"name": s})
    units = sorted({v.unit for v in variables if v.unit})
    ud = ET.SubElement(root, "UnitDefinitions")
    for u in units:
        el = ET.SubElement(ud, "Unit", {"name": u})
        exps, factor = base_units(u)
        attrs = {k: str(v) for k, v in exps.items()}
        if factor != 1.0:
            attrs["factor"] = repr(factor)
        ET.SubElement(el, "BaseUnit", attrs)
    cats = ET.SubElement(root, "LogCategories")
    for c in ("logStatusError", "logStatusFatal"):
        ET.SubElement(cats, "Category", {"name": c})
    ET.SubElement(
        root,
        "DefaultExperiment",
        {"startTime": "0.0", "stopTime": repr(float(stop_time)), "tolerance": repr(tolerance)},
    )
    mv = ET.SubElement(root, "ModelVariables")
    for v in variables:
        attrs = {"name": v.name, "valueReference": str(v.vr), "causality": v.causality, "variability": v.variability}
        if v.description:
            attrs["description"] = v.description
        if v.initial:
            attrs["initial"] = v.initial
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        t = {}
        if v.unit:
            t["unit"] = v.unit
        if v.derivative is not None:
            t["derivative"] = str(v.derivative)
        if v.minimum is not None and math.isfinite(v.minimum):
            t["min"] = _fmt(v.minimum)
        if v.maximum is not None and math.isfinite(v.maximum):
            t["max"] = _fmt(v.maximum)
        if v.start is not None:
            t["start"] = _fmt(v.start)
        ET.SubElement(sv, v.kind, t)
    ms = ET.SubElement(root, "ModelStructure")
    for tag, idx in (("Outputs", outputs), ("Derivatives", derivatives), ("InitialUnknowns", initial_unknowns)):
        el = ET.SubElement(ms, tag)
        for i in idx:
            deps = variables[i - 1].dependencies if tag != "InitialUnknowns" else None
            attrs = {"index": str(i)}
            if deps is not None:
                attrs["dependencies"] = " ".join(str(d) for d in deps)
            ET.SubElement(el, "Unknown", attrs)
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"
