"""One call from a scenario to a Solution: resolve the model choice, run, record what ran."""

from __future__ import annotations

from pathlib import Path

from vehicle_eom.runtime.choice import ModelChoice, ResolvedModel
from vehicle_eom.runtime.inputs.scenario import Scenario, load_scenario
from vehicle_eom.runtime.integrate.simulator import SolverOptions
from vehicle_eom.runtime.model import Model
from vehicle_eom.runtime.solution import Solution
from vehicle_eom.runtime.tyre_ranges import run_tyres


def choose(param_files=(), overrides: dict | None = None, model_dir: Path | None = None, **model) -> ModelChoice:
    """The `ModelChoice` of ``model`` (its keywords) with parameter files, then ``overrides``,
    and the model set ``model_dir`` under their older names."""
    sources = [*param_files, *([overrides] if overrides else [])]
    return ModelChoice.of(generated=model_dir, params=sources or None, **model)


def prepare(scenario: Scenario | str, *, param_files=(), overrides: dict | None = None,
            model_dir: Path | None = None, model: Model | None = None, **choice):  # fmt: skip
    """Return (scenario, model, packed parameters, parameter dict) for a run.

    ``choice``: the keywords of `ModelChoice`; its ``variant`` (e.g. ``a1-mf-ackermann``)
    wins over the approach, tyre and dof of the scenario and of the arguments, and an
    already loaded ``model`` wins over both.
    """
    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    return choose(param_files, overrides, model_dir, **choice).resolve(sc, model=model).as_tuple()


def run_resolved(resolved: ResolvedModel, *, options: SolverOptions | None = None, events=None, throw: bool = True,
                 progress=None) -> Solution:  # fmt: skip
    """Run the scenario of a resolved choice on its (kept) simulator and record what ran in ``meta``.

    A variable-DOF variant runs with `VariableDofSimulator` (``events``: its `EventOptions`).
    """
    sim = resolved.simulator(options, events)
    sol = sim.run_scenario(resolved.scenario, resolved.parameters, throw=throw, progress=progress)
    sol.meta.update({"scenario": resolved.scenario.name, "variant": resolved.variant,
                     "compiled": bool(sim.options.compiled), "compile_message": sim.compile_message})  # fmt: skip
    tyres = run_tyres(resolved)
    if tyres is not None:  # the tyre files and their ranges, for the range warnings of the summary
        sol.meta["tyres"] = tyres
    return sol


def simulate_scenario(scenario: Scenario | str, *, options: SolverOptions | None = None, throw: bool = True,
                      progress=None, events=None, param_files=(), overrides: dict | None = None,
                      model_dir: Path | None = None, **choice) -> Solution:  # fmt: skip
    """Run a scenario (built-in name, path, or Scenario) and return its Solution.

    ``choice``: the keywords of `ModelChoice` (compiled unless ``compiled=False``; the
    mode of ``options`` is replaced by the choice's).
    """
    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    resolved = choose(param_files, overrides, model_dir, **choice).resolve(sc)
    return run_resolved(resolved, options=options, events=events, throw=throw, progress=progress)
