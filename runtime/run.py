"""One call from a scenario to a Solution: load the variant, resolve parameters, run."""

from __future__ import annotations

from pathlib import Path

from vehicle_eom.runtime.inputs.params import read_parameter_file, resolve_parameters, validate_overrides
from vehicle_eom.runtime.inputs.scenario import Scenario, load_scenario
from vehicle_eom.runtime.integrate import make_simulator
from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
from vehicle_eom.runtime.model import Model, check_choices, load_model, read_manifest
from vehicle_eom.runtime.solution import Solution


def prepare(
    scenario: Scenario | str,
    *,
    approach: str | None = None,
    tyre: str | None = None,
    param_files=(),
    overrides: dict | None = None,
    model_dir: Path | None = None,
    variant: str | None = None,
    model: Model | None = None,
    dof: str | None = None,
):
    """Return (scenario, model, packed parameters, parameter dict) for a run.

    ``variant`` (e.g. ``a1-mf-ackermann``, a model derived with ``derive --out``) wins over
    the approach, tyre and dof of the scenario and of the arguments; an already loaded
    ``model`` wins over both (repeated runs need not read generated/ again).
    """
    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    if model is None:
        if variant is None:
            check_choices(read_manifest(model_dir), approach=approach or sc.approach, tyre=tyre or sc.tyre)
        model = load_model(variant or sc.variant(approach, tyre, dof), model_dir)
    # defaults, then the scenario's own overrides, then the user's files, then overrides
    values = resolve_parameters(model.manifest)
    values.update(validate_overrides(model.manifest, sc.parameters, f"scenario {sc.name!r} [parameters]"))
    for f in param_files:
        values.update(read_parameter_file(f, model.manifest))
    if overrides:
        values.update(validate_overrides(model.manifest, overrides, "overrides"))
    return sc, model, model.pack_parameters(values), values


def simulate_scenario(
    scenario: Scenario | str,
    *,
    approach: str | None = None,
    tyre: str | None = None,
    param_files=(),
    overrides: dict | None = None,
    model_dir: Path | None = None,
    options: SolverOptions | None = None,
    simulator: Simulator | None = None,
    throw: bool = True,
    variant: str | None = None,
    progress=None,
    dof: str | None = None,
    events=None,
) -> Solution:
    """Run a scenario (built-in name, path, or Scenario) and return its Solution.

    A variable-DOF variant (``dof="variable"``, or a ``-vdof`` variant) runs with
    `VariableDofSimulator` (``events``: its `EventOptions`).
    """
    sc, model, p, values = prepare(
        scenario,
        approach=approach,
        tyre=tyre,
        param_files=param_files,
        overrides=overrides,
        model_dir=model_dir,
        variant=variant,
        dof=dof,
    )
    if simulator is not None and simulator.model.variant == model.variant:
        sim = simulator
    else:
        sim = make_simulator(model, options, events)
    sol = sim.run_scenario(sc, p, throw=throw, progress=progress)
    sol.meta.update(
        {
            "scenario": sc.name,
            "variant": model.variant,
            "compiled": bool(sim.options.compiled),
            "compile_message": sim.compile_message,
        }
    )
    return sol
