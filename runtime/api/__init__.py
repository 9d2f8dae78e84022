"""vehicle-eom: a 12-DOF spatial vehicle model as fast, differentiable simulation code.

The public Python API::

    import vehicle_eom as ve

    sol = ve.simulate("paper", approach="2")      # a Solution
    sol["v"][-1], sol.to_dataframe(), sol.plot()

- `simulate`, `fit`, `sensitivity`, `sweep`: one function per workflow, taking a scenario
  (built-in name, TOML path or `Scenario`) and the model choice as keywords (`ModelChoice`:
  approach, tyre, dof, variant, generated, params as a dict, TOML path or `Parameters`,
  compiled; compiled by default, ``compiled=False`` interprets);
- `gradient`: exact gradients of scalar results of a run, by IDAS adjoints;
- `export_fmu`: the model as an FMI 2.0 Model Exchange FMU;
- `optimise`: move parameters so that a procedure's KPIs meet targets;
- `procedures`: the standard test procedures (``ve.procedures.step_steer(...)``);
- `load_model`, `Simulator` and `SolverOptions` for repeated runs of one model;
- `Scenario`, `Parameters`, `Solution`, and the exceptions (all derive from `VehicleEOMError`).

This package is the folder runtime/api of the source tree; the implementation lives in
vehicle_eom.runtime (see the README's "Python API" section).
"""

from importlib.metadata import PackageNotFoundError, version

from vehicle_eom.runtime import procedures
from vehicle_eom.runtime.choice import ModelChoice
from vehicle_eom.runtime.errors import (
    DataError,
    FitError,
    ModelFileError,
    ParameterError,
    ScenarioError,
    SimulationError,
    VehicleEOMError,
)
from vehicle_eom.runtime.inputs.scenario import Scenario, load_scenario
from vehicle_eom.runtime.integrate import EventOptions, Simulator, SolverOptions, make_simulator
from vehicle_eom.runtime.model import Model, load_model
from vehicle_eom.runtime.public import Parameters, export_fmu, fit, gradient, sensitivity, simulate, sweep
from vehicle_eom.runtime.solution import Solution
from vehicle_eom.runtime.studies.optimise import optimise

try:
    __version__ = version("vehicle-eom")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = [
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
    "sweep",
]
