"""The public Python API (``import vehicle_eom as ve``): one function per workflow.

Every function takes the same objects: a scenario (a built-in name, a TOML path or a
`Scenario`), parameters (a dict of name -> value, a TOML path or a `Parameters`), and the
model choices approach, tyre, dof and generated (a model set folder). The command line
(`vehicle-eom`) is a thin layer over these functions.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.files import atomic_write_text
from vehicle_eom.runtime.inputs.params import (
    format_toml,
    parameter_table,
    read_parameter_file,
    resolve_parameters,
    validate_overrides,
)
from vehicle_eom.runtime.inputs.scenario import Scenario, load_scenario
from vehicle_eom.runtime.integrate import SolverOptions, make_simulator
from vehicle_eom.runtime.model import Model, load_model, read_manifest
from vehicle_eom.runtime.solution import Solution


@dataclass(frozen=True, eq=False)
class Parameters(Mapping):
    """A complete, validated parameter set: name -> value in SI units, with units and sources.

    Build with `Parameters.defaults()` or `Parameters.from_toml(path)`; change with
    `updated({...})`, which validates names and values and returns a new set.
    """

    mapping: Mapping[str, float]
    manifest: dict

    @classmethod
    def defaults(cls, generated: Path | None = None) -> Parameters:
        """The defaults of a model set (the package's generated/ unless ``generated``)."""
        manifest = read_manifest(generated)
        return cls(resolve_parameters(manifest), manifest)

    @classmethod
    def from_toml(cls, path: Path, generated: Path | None = None) -> Parameters:
        """The defaults overridden by a parameter file (top level or a [parameters] table)."""
        base = cls.defaults(generated)
        return base.updated(read_parameter_file(path, base.manifest))

    def updated(self, changes: Mapping[str, float]) -> Parameters:
        """A new set with ``changes`` applied (unknown names and bad values are errors)."""
        values = dict(self.mapping)
        values.update(validate_overrides(self.manifest, dict(changes), "Parameters.updated"))
        return Parameters(values, self.manifest)

    def to_toml(self, path: Path) -> Path:
        """Write the set as a parameter file every command accepts (atomically)."""
        atomic_write_text(Path(path), format_toml(dict(self.mapping), self.manifest, "vehicle-eom parameters"))
        return Path(path)

    def info(self, name: str) -> dict:
        """Unit, description, source, default and allowed range of a parameter."""
        return dict(parameter_table(self.manifest)[name])

    def unit(self, name: str) -> str:
        return self.info(name)["unit"]

    def __getitem__(self, name: str) -> float:
        try:
            return self.mapping[name]
        except KeyError:
            import difflib

            close = difflib.get_close_matches(name, list(self.mapping), n=1)
            raise KeyError(f"no parameter {name!r}" + (f"; did you mean {close[0]!r}?" if close else "")) from None

    def __iter__(self):
        return iter(self.mapping)

    def __len__(self) -> int:
        return len(self.mapping)

    def __repr__(self) -> str:
        shown = ", ".join(f"{n}={v:.4g}" for n, v in list(self.mapping.items())[:6])
        return f"Parameters({len(self)} values: {shown}, ...)"


def _scenario(scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, Path)):
        return load_scenario(scenario)
    raise ParameterError(f"scenario must be a built-in name, a TOML path or a Scenario, got {type(scenario).__name__}")


def _parameter_sources(params) -> tuple[tuple[Path, ...], dict | None]:
    """(parameter files, overrides) of the ``params`` argument of the API functions."""
    if params is None:
        return (), None
    if isinstance(params, Parameters):
        return (), dict(params.mapping)
    if isinstance(params, Mapping):
        return (), dict(params)
    if isinstance(params, (str, Path)):
        return (Path(params),), None
    if isinstance(params, (list, tuple)) and all(isinstance(f, (str, Path)) for f in params):
        return tuple(Path(f) for f in params), None  # several files, later ones win
    raise ParameterError(
        f"params must be a dict, a TOML path (or a list of them) or a Parameters, got {type(params).__name__}"
    )


def resolve(scenario, *, approach=None, tyre=None, dof=None, params=None, generated=None, variant=None):
    """(Scenario, Model, packed parameters, parameter dict) of a run.

    Parameters are the defaults, then the scenario's own [parameters], then ``params``.
    """
    from vehicle_eom.runtime.run import prepare

    files, overrides = _parameter_sources(params)
    return prepare(
        _scenario(scenario),
        approach=approach,
        tyre=tyre,
        dof=dof,
        param_files=files,
        overrides=overrides,
        model_dir=Path(generated) if generated is not None else None,
        variant=variant,
    )


def simulate(
    scenario,
    *,
    approach: str | None = None,
    tyre: str | None = None,
    dof: str | None = None,
    params=None,
    compiled: bool = False,
    generated: Path | None = None,
    options: SolverOptions | None = None,
    throw: bool = True,
) -> Solution:
    """Run a scenario and return its Solution.

    Parameters
    ----------
    scenario : str, Path or Scenario
        A built-in scenario (``"paper"``, ``"launch_low_mu"``), a scenario TOML file, or a Scenario.
    approach, tyre, dof : str, optional
        Engine approach (1, 1l, 2, 2s), tyre law (mf, tanh, or one of the model set's) and
        ``smooth`` or ``variable`` DOF; the scenario's own choices by default.
    params : dict, Path or Parameters, optional
        Parameter values on top of the defaults and the scenario's [parameters].
    compiled : bool
        Run the compiled C code of the model (built once with the system C compiler).
    generated : Path, optional
        A model set written by ``vehicle-eom derive --out DIR``.
    throw : bool
        Raise SimulationError on failure (default), else return the partial Solution.
    """
    from vehicle_eom.runtime.run import simulate_scenario

    files, overrides = _parameter_sources(params)
    return simulate_scenario(
        _scenario(scenario),
        approach=approach,
        tyre=tyre,
        dof=dof,
        param_files=files,
        overrides=overrides,
        model_dir=Path(generated) if generated is not None else None,
        options=options or SolverOptions(compiled=compiled),
        throw=throw,
    )


def sensitivity(
    scenario,
    *,
    free: list[str] | None = None,
    outputs=("v", "y_c", "yaw_rate"),
    output_step: float | None = None,
    approach: str | None = None,
    tyre: str | None = None,
    dof: str | None = None,
    variant: str | None = None,
    params=None,
    generated: Path | None = None,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    method: str = "auto",
):
    """Local normalised sensitivities (p/y) dy/dp of ``outputs`` over time.

    ``free``: parameter names (default every parameter the variant uses). ``method``:
    "forward" (IDAS forward sensitivities), "adjoint" (IDAS backwards, once for all outputs
    and times) or "auto" (adjoint when outputs x times are fewer than the parameters).
    Returns a `SensitivityResult`: ``t`` (s), ``names``, per output ``y``, ``dy_dp`` and
    ``S``, with units, ``ranking(output)``, ``plot()`` and ``to_xarray()``; it reads as a
    dict of those keys too (``result["S"]["v"]``).
    """
    from vehicle_eom.runtime.studies.sensitivity import local_sensitivities

    sc, model, p, _ = resolve(
        scenario, approach=approach, tyre=tyre, dof=dof, params=params, generated=generated, variant=variant
    )
    refuse_variable_dof(model, "sensitivity")
    names = list(free) if free else used_parameters(model)
    sim = make_simulator(model, SolverOptions(rtol=rtol, atol=atol))
    return local_sensitivities(sim, sc, p, list(outputs), names, output_step, method=method)


def gradient(
    scenario,
    of,
    *,
    free: list[str] | None = None,
    approach: str | None = None,
    tyre: str | None = None,
    variant: str | None = None,
    params=None,
    generated: Path | None = None,
    method: str = "adjoint",
    output_step: float | None = None,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    compiled: bool = True,
):
    """Exact gradients of scalar results of a run by IDAS adjoints (README: "Gradients by adjoints").

    ``of``: results such as ``"v@10,y_c@10"`` or ``["mean(ay_b)", "final(v)"]`` (NAME@T, final,
    mean, rms, integral, max, min, peak); ``free``: parameter names (default every parameter
    the variant uses). Returns a `GradientResult` (``.gradients[result][parameter]``,
    ``.normalised``, ``.save(folder)``). The gradient is exact up to the integration
    tolerances (tighten ``rtol``/``atol`` for more digits).
    """
    from vehicle_eom.runtime.studies.gradient import gradients, parse_results

    sc, model, p, _ = resolve(scenario, approach=approach, tyre=tyre, params=params, generated=generated,
                              variant=variant)  # fmt: skip
    refuse_variable_dof(model, "gradient")
    results = parse_results(of, model.output_names, sc.duration)
    names = model.check_free(list(free), "--free", used=False) if free else used_parameters(model)
    sim = make_simulator(model, SolverOptions(rtol=rtol, atol=atol, compiled=compiled))
    return gradients(sim, sc, p, results, names, dt=output_step, method=method, compiled=compiled)


def fit(
    data,
    scenario,
    free: list[str],
    *,
    bounds: dict | None = None,
    sigma: dict | None = None,
    signals: list[str] | None = None,
    approach: str | None = None,
    tyre: str | None = None,
    dof: str | None = None,
    variant: str | None = None,
    params=None,
    generated: Path | None = None,
    max_iterations: int = 50,
    progress=print,
):
    """Fit ``free`` parameters to measured runs (CSV files with a ``t`` column); returns a FitResult.

    ``bounds``: name -> (low, high); ``sigma``: noise level per signal (estimated from the
    residuals where not given); ``signals``: which measured columns to fit (default all).
    """
    from vehicle_eom.runtime.studies.fit import fit as run_fit

    sc, model, p, _ = resolve(
        scenario, approach=approach, tyre=tyre, dof=dof, params=params, generated=generated, variant=variant
    )
    refuse_variable_dof(model, "fit")
    exps = experiments(data, sc, model, sigma, signals)
    sims = [make_simulator(model) for _ in exps]
    return run_fit(sims, exps, p, list(free), bounds or {}, max_iterations, progress=progress)


def experiments(data, scenario: Scenario, model: Model, sigma: dict | None = None, signals=None) -> list:
    """One `Experiment` per measured CSV file (``data``: a path or a list of paths) of a scenario."""
    from vehicle_eom.runtime.inputs.data import read_measurement
    from vehicle_eom.runtime.studies.fit import Experiment

    files = [data] if isinstance(data, (str, Path)) else list(data)
    return [
        Experiment(read_measurement(f, model.output_names, scenario.duration, sigma or {}, signals),
                   scenario.inputs, scenario.initial_speed, str(f))
        for f in files
    ]  # fmt: skip


def sweep(
    scenario,
    ranges,
    *,
    design: str = "lhs",
    n: int = 64,
    out: Path,
    seed: int = 0,
    workers: int = 1,
    scheduler=None,
    batch_size: int = 16,
    output_step: float = 0.1,
    compiled: bool = False,
    approach: str | None = None,
    tyre: str | None = None,
    dof: str | None = None,
    variant: str | None = None,
    params=None,
    generated: Path | None = None,
    progress: bool = True,
):
    """A global sweep over parameter ranges; returns a `SweepResult`, its Dataset also in ``out/sweep.nc``.

    ``ranges``: a ranges TOML file or a dict name -> (low, high). ``design``: grid, random,
    lhs, sobol or morris. Runs on ``workers`` local processes or a Dask ``scheduler``
    (address or Client). Every finished batch is on disk at once; calling again with the
    same settings resumes, other settings on the same ``out`` are refused. The result
    unpacks as ``design, ds``; ``ds`` (``result.dataset``) is None if the sweep stopped
    before every batch was done. ``result.indices(metric)``, ``.plot(metric)``,
    ``.to_xarray()``.
    """
    from vehicle_eom.runtime.studies.sweep import Task, make_design, read_ranges, run_sweep
    from vehicle_eom.runtime.studies.sweep_result import SweepResult

    if not isinstance(scenario, (str, Path)):
        raise ParameterError("sweep: scenario must be a built-in name or a TOML path (workers load it themselves)")
    if not (isinstance(output_step, (int, float)) and output_step > 0):
        raise ParameterError(f"--output-step must be a positive number of seconds, got {output_step!r}")
    sc = _scenario(scenario)
    files, overrides = _parameter_sources(params)
    if overrides:
        raise ParameterError("sweep: params must be parameter files (the workers read them); got values")
    variant = variant or sc.variant(approach, tyre, dof)
    model = load_model(variant, generated)
    rng = read_ranges(ranges, model.manifest) if isinstance(ranges, (str, Path)) else dict(ranges)
    for end in (0, 1):  # both ends of every range inside the parameter's allowed range
        validate_overrides(model.manifest, {k: v[end] for k, v in rng.items()}, "ranges")
    dsg = make_design(design, rng, n, seed)
    task = Task(
        str(scenario), approach, tyre, tuple(map(str, files)), str(generated) if generated else None,
        tuple(rng), compiled, output_step, variant,
    )  # fmt: skip
    ds = run_sweep(dsg, task, Path(out), workers=workers, scheduler=scheduler, batch_size=batch_size,
                   progress=progress)  # fmt: skip
    return SweepResult(dsg, ds, Path(out))


def used_parameters(model: Model) -> list[str]:
    """The parameters a variant's equations use."""
    unused = set(model.info.get("unused_parameters", ()))
    return [n for n in model.parameter_names if n not in unused]


def refuse_variable_dof(model: Model, what: str) -> None:
    """ParameterError for a study that differentiates the run (fit, sensitivity) on a variable-DOF variant."""
    if model.variable_dof:
        raise ParameterError(
            f"{what} differentiates the run, and the mode switches of the variable-DOF variant "
            f"{model.variant} are not differentiable; use --dof smooth (dof='smooth')"
        )


def export_fmu(
    out: Path,
    *,
    scenario="paper",
    approach: str | None = None,
    tyre: str | None = None,
    variant: str | None = None,
    params=None,
    generated: Path | None = None,
    initial_speed: float | None = None,
    fmi: str = "2",
    kind: str = "me",
):
    """Write the model as an FMI 2.0 Model Exchange FMU and return its `FMUInfo`.

    The variant is the scenario's (or ``approach``/``tyre``, or ``variant`` by name). Start
    values come from the scenario: its parameters (with ``params`` on top) as the tunable
    parameters' defaults, its inputs at t = 0, its initial speed (or ``initial_speed``, m/s)
    and the trimmed state there. The FMU trims itself again when its initialisation ends
    (FMU parameter ``trim``), so parameters changed through FMI start trimmed too.
    See the README's section "Using the model in Simulink, Modelica or FMPy".
    """
    import math

    from vehicle_eom.runtime.fmu.export import export_fmu as write_fmu

    sc, model, p, _ = resolve(scenario, approach=approach, tyre=tyre, params=params, generated=generated,
                              variant=variant)  # fmt: skip
    speed = sc.initial_speed if initial_speed is None else initial_speed
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed >= 0):
        raise ParameterError(f"--initial-speed must be a speed >= 0 m/s, got {speed!r}")
    from vehicle_eom.runtime.integrate.plan import input_list

    names = [n for n in model.input_names if n in model.driver_inputs]
    inputs0 = {n: float(m(0.0)[0]) for n, m in zip(names, input_list(names, sc.inputs))}
    from importlib.metadata import PackageNotFoundError, version

    try:
        ver = version("vehicle-eom")
    except PackageNotFoundError:
        ver = ""
    return write_fmu(model, Path(out), parameters=p, inputs0=inputs0, initial_speed=float(speed),
                     stop_time=sc.duration, version=ver, fmi=str(fmi), kind=kind)  # fmt: skip
