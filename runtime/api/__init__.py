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
- `optimise`: move parameters so that a procedure's KPIs meet targets;
- `procedures`: the standard test procedures (``ve.procedures.step_steer(...)``);
- `load_model`, `Simulator` and `SolverOptions` for repeated runs of one model;
- `Tyre`: a tyre from a .tir file (MF 6.1/6.2, PAC2002) alone: forces, stiffnesses, charts;
  `tyre_parameters`: the model parameters (front.NAME, rear.NAME) tyre files set, which
  every workflow takes as ``tir=`` (the mf61 variants);
- `Scenario`, `Parameters`, `Solution`, and the exceptions (all derive from `VehicleEOMError`).

This package is the folder runtime/api of the source tree; the implementation lives in
vehicle_eom.runtime (see the README's "Python API" section).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from vehicle_eom.runtime.errors import (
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
    "simulate_fmu": "vehicle_eom.runtime.fmu.simulate",
    "Tyre": "vehicle_eom.runtime.tyre",
    "tyre_parameters": "vehicle_eom.runtime.inputs.tyre_params",
}

if TYPE_CHECKING:  # what the lazy names are, for type checkers and editors
    from vehicle_eom.runtime import procedures
    from vehicle_eom.runtime.choice import ModelChoice
    from vehicle_eom.runtime.fmu.simulate import simulate_fmu
    from vehicle_eom.runtime.inputs.scenario import Scenario, load_scenario
    from vehicle_eom.runtime.inputs.tyre_params import tyre_parameters
    from vehicle_eom.runtime.integrate import EventOptions, Simulator, SolverOptions, make_simulator
    from vehicle_eom.runtime.model import Model, load_model
    from vehicle_eom.runtime.public import Parameters, export_fmu, fit, gradient, sensitivity, simulate, sweep
    from vehicle_eom.runtime.solution import Solution
    from vehicle_eom.runtime.studies.optimise import optimise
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
    "CompileCacheError",
    "DataError",
    "EventOptions",
    "FitError",
    "Model",
    "ModelChoice",
    "ModelFileError",
    "Parameters",
    "ParameterError",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "Simulator",
    "Solution",
    "SolverOptions",
    "Tyre",
    "TyreFileError",
    "VehicleEOMError",
    "__version__",
    "export_fmu",
    "fit",
    "gradient",
    "load_model",
    "load_scenario",
    "make_simulator",
    "optimise",
    "procedures",
    "sensitivity",
    "simulate",
    "simulate_fmu",
    "sweep",
    "tyre_parameters",
]
