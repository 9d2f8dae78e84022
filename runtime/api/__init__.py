"""vehicle-eom: a 12-DOF spatial vehicle model as fast, differentiable simulation code.

The public Python API::

    import vehicle_eom as ve

    sol = ve.simulate("paper", approach="2")      # a Solution
    sol["v"][-1], sol.to_dataframe(), sol.plot()

- `simulate`, `fit`, `sensitivity`, `sweep`: one function per workflow, taking a scenario
  (built-in name, TOML path or `Scenario`) and the model choice as keywords (`ModelChoice`:
  approach, tyre, dof, variant, generated, tir (tyre property files), params as a dict,
  TOML path or `Parameters`, compiled; compiled by default, ``compiled=False`` interprets);
- `gradient`: exact gradients of scalar results of a run, by IDAS adjoints;
- `export_fmu`: the model as an FMI 2.0 Model Exchange FMU;
- `linearise`: the model linearised at a trimmed straight run (a `Linearisation`: A, B, C, D
  with names and units), whose ``.modes()`` are the modes (`Modes`: frequency, damping ratio,
  participation by coordinate, a table and a chart);
- `optimise`: move parameters so that a procedure's KPIs meet targets;
- `procedures`: the standard test procedures (``ve.procedures.step_steer(...)``);
- `load_model`, `Simulator` and `SolverOptions` for repeated runs of one model;
- `Tyre`: a tyre from a .tir file (MF 6.1/6.2, PAC2002) alone: forces, stiffnesses, charts;
  `tyre_parameters`: the model parameters (front.NAME, rear.NAME) tyre files set, which
  every workflow takes as ``tir=`` (the mf61 variants);
- `vehicles`: the vehicle library (a `VehicleTable`: each car's mass, wheelbase, source and
  licence), whose names every workflow takes as ``vehicle=``; `check_vehicles` runs ISO 4138
  on each car (``full=True``: also sine with dwell, ABS braking and the fishhook);
- `Scenario`, `Parameters`, `Solution`, and the exceptions (all derive from `VehicleEOMError`).

This package is the folder runtime/api of the source tree; the implementation lives in
vehicle_eom.runtime (see the README's "Python API" section).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from vehicle_eom.runtime.errors import (
    ArgumentTypeError,
    CompileCacheError,
    DataError,
    FitError,
    ModelFileError,
    ParameterError,
    ScenarioError,
    SimulationError,
    TyreFileError,
    VehicleEOMError,
)

#: public name -> the module that defines it, imported at first use so that ``import
#: vehicle_eom`` (and the command line's ``--help``) do not load CasADi, NumPy or Matplotlib
_LAZY = {
    "Scenario": "vehicle_eom.runtime.inputs.scenario",
    "load_scenario": "vehicle_eom.runtime.inputs.scenario",
    "EventOptions": "vehicle_eom.runtime.integrate",
    "Simulator": "vehicle_eom.runtime.integrate",
    "SolverOptions": "vehicle_eom.runtime.integrate",
    "make_simulator": "vehicle_eom.runtime.integrate",
    "Model": "vehicle_eom.runtime.model",
    "ModelChoice": "vehicle_eom.runtime.choice",
    "load_model": "vehicle_eom.runtime.model",
    "Parameters": "vehicle_eom.runtime.public",
    "export_fmu": "vehicle_eom.runtime.public",
    "fit": "vehicle_eom.runtime.public",
    "gradient": "vehicle_eom.runtime.public",
    "sensitivity": "vehicle_eom.runtime.public",
    "simulate": "vehicle_eom.runtime.public",
    "sweep": "vehicle_eom.runtime.public",
    "Solution": "vehicle_eom.runtime.solution",
    "optimise": "vehicle_eom.runtime.studies.optimise",
    "linearise": "vehicle_eom.runtime.studies.modes",
    "Linearisation": "vehicle_eom.runtime.studies.modes",
    "OperatingPoint": "vehicle_eom.runtime.studies.modes",
    "Mode": "vehicle_eom.runtime.studies.modes_result",
    "Modes": "vehicle_eom.runtime.studies.modes_result",
    "simulate_fmu": "vehicle_eom.runtime.fmu.simulate",
    "Tyre": "vehicle_eom.runtime.tyre",
    "Road": "vehicle_eom.runtime.road.kinds",
    "read_road": "vehicle_eom.runtime.road.kinds",
    "road_model": "vehicle_eom.runtime.road.compose",
    "ride_kpis": "vehicle_eom.runtime.studies.ride",
    "tyre_parameters": "vehicle_eom.runtime.inputs.tyre_params",
    "vehicles": "vehicle_eom.runtime.inputs.vehicles",
    "VehicleTable": "vehicle_eom.runtime.inputs.vehicles",
    "check_vehicles": "vehicle_eom.runtime.studies.vehicle_check",
}

if TYPE_CHECKING:  # what the lazy names are, for type checkers and editors
    from vehicle_eom.runtime import procedures
    from vehicle_eom.runtime.choice import ModelChoice
    from vehicle_eom.runtime.fmu.simulate import simulate_fmu
    from vehicle_eom.runtime.inputs.scenario import Scenario, load_scenario
    from vehicle_eom.runtime.inputs.tyre_params import tyre_parameters
    from vehicle_eom.runtime.inputs.vehicles import VehicleTable, vehicles
    from vehicle_eom.runtime.integrate import EventOptions, Simulator, SolverOptions, make_simulator
    from vehicle_eom.runtime.model import Model, load_model
    from vehicle_eom.runtime.public import Parameters, export_fmu, fit, gradient, sensitivity, simulate, sweep
    from vehicle_eom.runtime.road.compose import road_model
    from vehicle_eom.runtime.road.kinds import Road, read_road
    from vehicle_eom.runtime.solution import Solution
    from vehicle_eom.runtime.studies.modes import Linearisation, OperatingPoint, linearise
    from vehicle_eom.runtime.studies.modes_result import Mode, Modes
    from vehicle_eom.runtime.studies.optimise import optimise
    from vehicle_eom.runtime.studies.ride import ride_kpis
    from vehicle_eom.runtime.studies.vehicle_check import check_vehicles
    from vehicle_eom.runtime.tyre import Tyre


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("vehicle-eom")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "0+unknown"


def __getattr__(name: str):
    if name == "__version__":
        value = _version()
    elif name == "procedures":
        value = import_module("vehicle_eom.runtime.procedures")
    elif name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "ArgumentTypeError",
    "CompileCacheError",
    "DataError",
    "EventOptions",
    "FitError",
    "Linearisation",
    "Mode",
    "Model",
    "ModelChoice",
    "ModelFileError",
    "Modes",
    "OperatingPoint",
    "Parameters",
    "ParameterError",
    "Road",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "Simulator",
    "Solution",
    "SolverOptions",
    "Tyre",
    "TyreFileError",
    "VehicleEOMError",
    "VehicleTable",
    "__version__",
    "check_vehicles",
    "export_fmu",
    "fit",
    "gradient",
    "linearise",
    "load_model",
    "load_scenario",
    "make_simulator",
    "optimise",
    "procedures",
    "read_road",
    "ride_kpis",
    "road_model",
    "sensitivity",
    "simulate",
    "simulate_fmu",
    "sweep",
    "tyre_parameters",
    "vehicles",
]
