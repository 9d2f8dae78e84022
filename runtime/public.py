"""The public Python API (``import vehicle_eom as ve``): one function per workflow.

Every function takes the same objects: a scenario (a built-in name, a TOML path or a
`Scenario`) and the model choice, the keywords of `ModelChoice` (approach, tyre, dof,
variant, generated, params, compiled), resolved once per call (runtime/choice.py). The
command line (`vehicle-eom`) is a thin layer over these functions.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.choice import ModelChoice, as_scenario
from vehicle_eom.runtime.errors import ArgumentTypeError, ParameterError
from vehicle_eom.runtime.files import atomic_write_text, output_path
from vehicle_eom.runtime.inputs.params import (
    format_toml,
    parameter_table,
    read_parameter_file,
    resolve_parameters,
    validate_overrides,
)
from vehicle_eom.runtime.inputs.scenario import Scenario
from vehicle_eom.runtime.integrate import SolverOptions, make_simulator
from vehicle_eom.runtime.model import Model, read_manifest
from vehicle_eom.runtime.solution import Solution


@dataclass(frozen=True, eq=False)
class Parameters(Mapping):
    """Validated parameter values set by the user (`overrides`), with the model set's defaults
    behind them for reading: name -> value in SI units, with units and sources.

    Build with `Parameters.defaults()` (nothing set) or `Parameters.from_toml(path)` (the
    file's values set); change with `updated({...})`, which validates names and values and
    returns a new value with them set too. Reading (``params["q0"]``, iterating, ``len``) sees
    every parameter; passed as ``params=`` only `overrides` go on top of the defaults, the
    tyre files and the scenario's own [parameters], so the defaults behind a `Parameters`
    never undo a scenario's calibrated values.
    """

    overrides: Mapping[str, float]
    manifest: dict

    def __post_init__(self):
        overrides = validate_overrides(self.manifest, dict(self.overrides), "Parameters")
        object.__setattr__(self, "overrides", MappingProxyType(overrides))
        object.__setattr__(self, "_values", {**resolve_parameters(self.manifest), **overrides})

    @classmethod
    @checked(generated=("path", None))
    def defaults(cls, generated: Path | None = None) -> Parameters:
        """The defaults of a model set (the package's generated/ unless ``generated``), nothing set."""
        return cls({}, read_manifest(generated))

    @classmethod
    @checked(path="path", generated=("path", None))
    def from_toml(cls, path: Path, generated: Path | None = None) -> Parameters:
        """The values of a parameter file (top level or a [parameters] table) set on the defaults."""
        manifest = read_manifest(generated)
        return cls(read_parameter_file(path, manifest), manifest)

    @checked(changes="mapping")
    def updated(self, changes: Mapping[str, float]) -> Parameters:
        """A new value with ``changes`` set too (unknown names and bad values are errors)."""
        if isinstance(changes, Parameters):
            changes = changes.overrides
        changed = validate_overrides(self.manifest, dict(changes), "Parameters.updated")
        return Parameters({**self.overrides, **changed}, self.manifest)

    @checked(path="path")
    def to_toml(self, path: Path) -> Path:
        """Write the values set (`overrides`) as a parameter file every command accepts (atomically)."""
        atomic_write_text(Path(path), format_toml(dict(self.overrides), self.manifest, "vehicle-eom parameters"))
        return Path(path)

    @checked(name="name")
    def info(self, name: str) -> dict:
        """Unit, description, source, default and allowed range of a parameter."""
        self[name]  # an unknown name: a KeyError with suggestions
        return dict(parameter_table(self.manifest)[name])

    def unit(self, name: str) -> str:
        return self.info(name)["unit"]

    def __getitem__(self, name: str) -> float:
        try:
            return self._values[name]
        except (KeyError, TypeError):
            from vehicle_eom.runtime.suggest import did_you_mean

            if not isinstance(name, str):
                raise TypeError(f"Parameters are indexed by name, e.g. params['m'], not by {name!r}") from None
            descriptions = {n: e["description"] for n, e in parameter_table(self.manifest).items()}
            hint = did_you_mean(name, list(self._values), descriptions, "`vehicle-eom params`")
            raise KeyError(f"no parameter {name!r}{hint}") from None

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        shown = ", ".join(f"{n}={v:.4g}" for n, v in list(self.overrides.items())[:6])
        more = ", ..." if len(self.overrides) > 6 else ""
        return f"Parameters({len(self.overrides)} set: {shown or 'none'}{more}; defaults behind, {len(self)} in all)"


def _scenario(scenario) -> Scenario:
    if scenario is None:
        raise ArgumentTypeError("scenario must be a built-in name, a TOML path or a Scenario, got None")
    return as_scenario(scenario)


def _resolve(scenario, model: dict):
    """The `ResolvedModel` of ``scenario`` and the model-choice keywords ``model`` (`ModelChoice.resolve`)."""
    return ModelChoice.of(**model).resolve(_scenario(scenario))


def resolve(scenario, **model):
    """(Scenario, Model, packed parameters, parameter dict) of a run.

    ``model``: the model choice, the keywords of `ModelChoice` (approach, tyre, dof,
    variant, generated, params, compiled) or ``choice=ModelChoice(...)`` with keywords on
    top. Parameters are the defaults, then the scenario's own [parameters], then ``params``.
    """
    return _resolve(scenario, model).as_tuple()


@checked(scenario=(Scenario, "path"), options=(SolverOptions, None))
def simulate(scenario, *, options: SolverOptions | None = None, throw: bool = True, **model) -> Solution:
    """Run a scenario and return its Solution.

    Parameters
    ----------
    scenario : str, Path or Scenario
        A built-in scenario (``"paper"``, ``"launch_low_mu"``), a scenario TOML file, or a Scenario.
    options : SolverOptions, optional
        Tolerances and step limits; the mode (compiled or not) is the model choice's.
    throw : bool
        Raise SimulationError on failure (default), else return the partial Solution.
    **model
        The model choice (`ModelChoice`): ``approach`` (1, 1l, 2, 2s), ``tyre`` (mf, tanh,
        or one of the model set's) and ``dof`` (smooth, variable), the scenario's by default;
        ``variant`` by name; ``tir`` (tyre property files, front and rear, for the mf61
        tyre: README "Tyres from property files"); ``params`` (a dict, TOML path or
        Parameters on top of the defaults, the tyre files and the scenario's [parameters]);
        ``generated`` (a model set written by
        ``vehicle-eom derive --out DIR``); ``compiled`` (default True: the model's compiled
        C code, built once with the system C compiler; False: interpreted). Or
        ``choice=ModelChoice(...)``. A second call with the same choice and options reuses
        the first one's simulator (`choice.ModelCache`).
    """
    from vehicle_eom.runtime.run import run_resolved

    resolved = ModelChoice.with_options(options, **model).resolve(_scenario(scenario))
    return run_resolved(resolved, options=options, throw=throw)


@checked(scenario=(Scenario, "path"), outputs=("names", "name"))
def sensitivity(
    scenario,
    *,
    free: list[str] | None = None,
    outputs=("v", "y_c", "yaw_rate"),
    output_step: float | None = None,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    method: str = "auto",
    settings: bool = False,
    **model,
):
    """Local normalised sensitivities (p/y) dy/dp of ``outputs`` over time.

    ``free``: parameter names (default every parameter the variant uses but g and the road
    slopes, `SETTINGS`, which ``settings=True`` adds). ``method``:
    "forward" (IDAS forward sensitivities), "adjoint" (IDAS backwards, once for all outputs
    and times) or "auto" (adjoint when outputs x times are fewer than the parameters).
    ``model``: the model choice (see `simulate`). Returns a `SensitivityResult`: ``t`` (s),
    ``names``, per output ``y``, ``dy_dp`` and ``S``, with units, ``ranking(output)``,
    ``plot()`` and ``to_xarray()``; it reads as a dict of those keys too (``result["S"]["v"]``).
    """
    from vehicle_eom.runtime.studies.sensitivity import local_sensitivities

    r = _resolve(scenario, model)
    refuse_variable_dof(r.model, "sensitivity")
    names = list(free) if free else used_parameters(r.model, settings, r.values)
    sim = r.simulator(SolverOptions(rtol=rtol, atol=atol))
    return local_sensitivities(sim, r.scenario, r.parameters, list(outputs), names, output_step, method=method,
                               compiled=r.choice.compiled)  # fmt: skip


@checked(scenario=(Scenario, "path"), of=("name", "names"))
def gradient(
    scenario,
    of,
    *,
    free: list[str] | None = None,
    method: str = "adjoint",
    output_step: float | None = None,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    settings: bool = False,
    **model,
):
    """Exact gradients of scalar results of a run by IDAS adjoints (README: "Gradients by adjoints").

    ``of``: results such as ``"v@10,y_c@10"`` or ``["mean(ay_b)", "final(v)"]`` (NAME@T, final,
    mean, rms, integral, max, min, peak); ``free``: parameter names (default every parameter
    the variant uses but g and the road slopes, `SETTINGS`, which ``settings=True`` adds);
    ``model``: the model choice (see `simulate`; compiled unless
    ``compiled=False``). Returns a `GradientResult` (``.gradients[result][parameter]``,
    ``.normalised``, ``.save(folder)``). The gradient is exact up to the integration
    tolerances (tighten ``rtol``/``atol`` for more digits). A second call with the same
    choice reuses the first one's simulator and its built adjoint functions.
    """
    from vehicle_eom.runtime.studies.gradient import gradients, parse_results

    r = _resolve(scenario, model)
    refuse_variable_dof(r.model, "gradient")
    results = parse_results(of, r.model.output_names, r.scenario.duration)
    names = (r.model.check_free(list(free), "--free", used=False) if free
             else used_parameters(r.model, settings, r.values))  # fmt: skip
    sim = r.simulator(SolverOptions(rtol=rtol, atol=atol))
    return gradients(sim, r.scenario, r.parameters, results, names, dt=output_step, method=method,
                     compiled=r.choice.compiled)  # fmt: skip


@checked(scenario=(Scenario, "path"), progress=("callable", None))
def fit(
    data,
    scenario,
    free: list[str],
    *,
    bounds: dict | None = None,
    sigma: dict | None = None,
    signals: list[str] | None = None,
    max_iterations: int = 50,
    progress=print,
    out: Path | None = None,
    **model,
):
    """Fit ``free`` parameters to measured runs; returns a FitResult.

    ``data``: one measured run or a list of them, each a CSV file or a table in memory (a pandas
    DataFrame, a dict of arrays or a structured array) with a ``t`` column (s) and vocabulary columns.

    ``bounds``: name -> (low, high); ``sigma``: noise level per signal (estimated from the
    residuals where not given); ``signals``: which measured columns to fit (default all);
    ``out``: a folder to write the report into (fitted.toml, report.md, report.json);
    ``model``: the model choice (see `simulate`).
    """
    from vehicle_eom.runtime.studies.fit import check_max_iterations
    from vehicle_eom.runtime.studies.fit import fit as run_fit

    check_max_iterations(max_iterations)  # before the model is loaded and the data read
    if out is not None:
        out = output_path(out)  # checked before the fit, not after it
    r = _resolve(scenario, model)
    refuse_variable_dof(r.model, "fit")
    exps = experiments(data, r.scenario, r.model, sigma, signals)
    sims = [make_simulator(r.model, r.options()) for _ in exps]
    result = run_fit(sims, exps, r.parameters, list(free), bounds or {}, max_iterations, progress=progress)
    if out is not None:
        from vehicle_eom.runtime.reports.fit_report import write_dynamic_report

        write_dynamic_report(
            out,
            result,
            exps,
            r.values,
            r.model.manifest,
            r.model.output_names,
        )
    return result


def experiments(data, scenario: Scenario, model: Model, sigma: dict | None = None, signals=None) -> list:
    """One `Experiment` per measured run of a scenario (``data``: one run or a list of them, each a
    CSV path or a table in memory, see `fit`)."""
    from vehicle_eom.runtime.errors import DataError
    from vehicle_eom.runtime.inputs.data import in_memory_columns, read_measurement
    from vehicle_eom.runtime.studies.fit import Experiment
    from vehicle_eom.runtime.suggest import did_you_mean

    # a DataFrame or a dict iterates over its column names: it is one run, never a list of files
    runs = [data] if isinstance(data, (str, Path)) or in_memory_columns(data) is not None else list(data)
    exps = []
    for k, run in enumerate(runs, start=1):
        name = str(run) if isinstance(run, (str, Path)) else f"{k} ({type(run).__name__})"
        m = read_measurement(run, model.output_names, scenario.duration, sigma or {}, signals, name=name)
        exps.append(Experiment(m, scenario.inputs, scenario.initial_speed, name))
    fitted = list(dict.fromkeys(n for e in exps for n in e.measurement.signals))
    for name in sigma or {}:  # a noise level of a column no run has would be silently unused
        if name not in fitted:
            where = f"the data {exps[0].name}" if len(exps) == 1 else f"the {len(exps)} measured runs"
            raise DataError(
                f"--sigma {name}: no fitted column {name!r} in {where} (fitted: {', '.join(fitted)})"
                + did_you_mean(name, fitted)
                + "; give noise levels of fitted columns only"
            )
    return exps


@checked(ranges=("path", "mapping"))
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
    progress: bool = True,
    **model,
):
    """A global sweep over parameter ranges; returns a `SweepResult`, its Dataset also in ``out/sweep.nc``.

    ``ranges``: a ranges TOML file or a dict name -> (low, high). ``design``: grid, random,
    lhs, sobol or morris. Runs on ``workers`` local processes or a Dask ``scheduler``
    (address or Client). Every finished batch is on disk at once; calling again with the
    same settings resumes, other settings on the same ``out`` are refused. The result
    unpacks as ``design, ds``; ``ds`` (``result.dataset``) is None if the sweep stopped
    before every batch was done. ``result.indices(metric)``, ``.plot(metric)``,
    ``.to_xarray()``. ``model``: the model choice (see `simulate`; its ``params`` must be
    files, which the workers read themselves).
    """
    from vehicle_eom.runtime.studies.sweep import (
        Task,
        check_ranges,
        check_sweep_size,
        make_design,
        n_sample_times,
        read_ranges,
        run_sweep,
    )
    from vehicle_eom.runtime.studies.sweep_result import SweepResult

    out = output_path(out)
    if not isinstance(scenario, (str, Path)):
        raise ArgumentTypeError(f"sweep: scenario must be a built-in name or a TOML path (the workers load it "
                                f"themselves), got {type(scenario).__name__}")  # fmt: skip
    if not (isinstance(output_step, (int, float)) and output_step > 0):
        raise ParameterError(f"--output-step must be a positive number of seconds, got {output_step!r}")
    choice = ModelChoice.of(**model)
    if choice.overrides:
        raise ParameterError("sweep: params must be parameter files (the workers read them); got values")
    on = [name for name, used in choice.controllers.items() if used]
    if on:
        given = ", ".join(f"{n}=True" for n in on)
        raise ParameterError(f"sweep runs the open-loop scenario without chassis controllers; leave out "
                             f"{given} (a procedure takes them: ve.procedures.*)")  # fmt: skip
    r = choice.resolve(_scenario(scenario))
    if isinstance(ranges, (str, Path)):
        rng = read_ranges(ranges, r.model.manifest)
    else:
        rng = check_ranges(dict(ranges) if isinstance(ranges, Mapping) else ranges, r.model.manifest)
    # every size before anything is allocated: the samples and their signals over the run
    check_sweep_size(design, n, len(rng), n_sample_times(r.scenario.duration, output_step))
    dsg = make_design(design, rng, n, seed)
    generated = str(choice.generated) if choice.generated else None
    task = Task(str(scenario), choice.approach, choice.tyre, tuple(map(str, choice.files)), generated, tuple(rng),
                choice.compiled, output_step, r.variant, tuple(map(str, choice.tir)), choice.road,
                vehicle="" if choice.vehicle is None else str(choice.vehicle.path))  # fmt: skip
    ds = run_sweep(dsg, task, out, workers=workers, scheduler=scheduler, batch_size=batch_size,
                   progress=progress)  # fmt: skip
    return SweepResult(dsg, ds, out)


#: Parameters that set the test rather than describe the car: a constant of nature and the road's
#: geometry. Rankings leave them out unless asked (``settings=True``, ``--include-settings``):
#: g moves every load at once, and the slopes, at zero, are normalised by a reference value.
SETTINGS = {"g": "constant of nature", "alpha_x": "road geometry", "alpha_y": "road geometry"}


def used_parameters(model: Model, settings: bool = True, values: Mapping[str, float] | None = None) -> list[str]:
    """The parameters a variant's equations use (without `SETTINGS` unless ``settings``).

    With the run's ``values``, also without the tyre switches (front.side, front.pac2002, ...)
    and the tyre coefficients at zero (`tyre_params.left_out_of_rankings`): a ranking takes
    them only when they are named (``free``).
    """
    from vehicle_eom.runtime.inputs.tyre_params import left_out_of_rankings

    unused = set(model.info.get("unused_parameters", ()))
    if values is not None:
        unused |= set(left_out_of_rankings(values))
    return [n for n in model.parameter_names if n not in unused and (settings or n not in SETTINGS)]


def refuse_variable_dof(model: Model, what: str) -> None:
    """ParameterError for a study that differentiates the run (fit, sensitivity) on a variable-DOF variant."""
    if model.variable_dof:
        raise ParameterError(
            f"{what} differentiates the run, and the mode switches of the variable-DOF variant "
            f"{model.variant} are not differentiable; use --dof smooth (dof='smooth')"
        )


@checked(scenario=(Scenario, "path"), fmi=("name", "whole"))
def export_fmu(
    out: Path,
    *,
    scenario="paper",
    initial_speed: float | None = None,
    fmi: str = "2",
    kind: str = "me",
    **model,
):
    """Write the model as an FMI 2.0 Model Exchange FMU and return its `FMUInfo`.

    The variant is the scenario's (or that of the model choice ``model``, see `simulate`). Start
    values come from the scenario: its parameters (with ``params`` on top) as the tunable
    parameters' defaults, its inputs at t = 0, its initial speed (or ``initial_speed``, m/s)
    and the trimmed state there. The FMU trims itself again when its initialisation ends
    (FMU parameter ``trim``), so parameters changed through FMI start trimmed too.
    See the README's section "Using the model in Simulink, Modelica or FMPy".
    """
    import math

    from vehicle_eom.runtime.fmu.export import export_fmu as write_fmu

    out = output_path(out, kind="file", example="out/model.fmu")
    r = _resolve(scenario, model)
    sc = r.scenario
    speed = sc.initial_speed if initial_speed is None else initial_speed
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed >= 0):
        raise ParameterError(f"--initial-speed must be a speed >= 0 m/s, got {speed!r}")
    from vehicle_eom.runtime.integrate.plan import input_list

    names = [n for n in r.model.input_names if n in r.model.driver_inputs]
    inputs0 = {n: float(m(0.0)[0]) for n, m in zip(names, input_list(names, sc.inputs))}
    from importlib.metadata import PackageNotFoundError, version

    try:
        ver = version("vehicle-eom")
    except PackageNotFoundError:
        ver = ""
    return write_fmu(r.model, out, parameters=r.parameters, inputs0=inputs0, initial_speed=float(speed),
                     stop_time=sc.duration, version=ver, fmi=str(fmi), kind=kind)  # fmt: skip
