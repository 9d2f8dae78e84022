"""Which model a run uses: one value object, resolved once, and the cache of what it loads.

`ModelChoice` holds the choices every command and API function shares (engine approach,
tyre law, DOF, variant by name, model set, tyre property files, parameter sources, compiled
or interpreted), validated when it is made. `ModelChoice.resolve` turns it, with a scenario or without
one, into a `ResolvedModel`: the variant's name, the loaded `Model`, the packed
parameters and their named values. The public functions (runtime/public.py), the command
line (runtime/app/cli.py) and the test procedures (runtime/procedures/common.py) all
resolve through it.

What a resolution loads is kept in a `ModelCache`: manifests, loaded models, closed-loop
models and their simulators, per thread and at most ``size`` of each (least recently
used first out), so that a second call of the same workflow in one process reuses the
simulator (with its integrators and compiled functions) of the first. The simulator does
not depend on the parameter values: they are packed anew by every resolution.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from vehicle_eom.runtime.arguments import check_fields
from vehicle_eom.runtime.errors import ArgumentTypeError, ModelFileError, ParameterError
from vehicle_eom.runtime.inputs.params import (
    parameter_file_tyres,
    read_parameter_file,
    resolve_parameters,
    validate_overrides,
)
from vehicle_eom.runtime.integrate.functions import BoundedCache
from vehicle_eom.runtime.model import Model, default_model_dir, load_model, model_choices, read_manifest

DOFS = ("smooth", "variable")
#: the tyre law of the variants whose tyres come from property files (--tir, [tyres])
TIR_TYRE = "mf61"
#: the car of a run without a scenario (the test procedures): Approach 1, Magic Formula, 12 DOF
DEFAULT_APPROACH, DEFAULT_TYRE, DEFAULT_DOF = "1", "mf", "smooth"
CACHE_SIZE = 8  # per thread and kind: models, closed-loop models, simulators


def tir_names(text: str, option: str = "--tir (tir=)") -> list[str]:
    """A ``tir`` text as file names: the file itself when it exists as given (a comma in its
    name stays), else ``FRONT,REAR`` split at the comma; each item a path or the name of a
    shipped tyre (runtime/inputs/shipped.py)."""
    from vehicle_eom.runtime.inputs.shipped import is_name, shipped_tyre, shipped_tyres

    if "," not in text or Path(text).exists():
        return [text]
    items = [t.strip() for t in text.split(",")]
    missing = [t for t in items if t and not Path(t).exists() and shipped_tyre(t) is None]
    if missing:
        from vehicle_eom.runtime.errors import TyreFileError
        from vehicle_eom.runtime.suggest import did_you_mean

        names = list(shipped_tyres())
        hints = "".join(did_you_mean(str(t).removesuffix(".tir"), names) for t in missing if is_name(t))
        raise TyreFileError(f"{option} {text!r}: no file of that name, nor {' nor '.join(map(repr, missing))} "
                            f"(FRONT,REAR), nor a shipped tyre{hints}; name each file as it is, e.g. --tir FRONT.tir "
                            f"--tir REAR.tir (shipped tyres: {', '.join(names)})")  # fmt: skip
    return items


def tyre_files(tir, option: str = "--tir (tir=)") -> tuple:
    """``tir`` as (front, rear) paths: one file (both axles), a pair, a ``"FRONT,REAR"`` text
    (`tir_names`: a file that exists as given is never split), or a mapping with ``front``
    (each a path, or the name of a shipped tyre such as ``externdata_sample_225_50R17``;
    a path that exists wins)
    (and ``rear``); () for None. Rear defaults to front; each file is read once here, so a
    bad one fails before any work."""
    if tir is None or (isinstance(tir, (tuple, list)) and not tir):
        return ()
    if isinstance(tir, Mapping):
        unknown = sorted(set(tir) - {"front", "rear"})
        if unknown or "front" not in tir:
            raise ParameterError(f"{option}: a mapping of tyre files takes front and rear (rear defaults to front), "
                                 f"got {', '.join(map(str, tir)) or 'nothing'}")  # fmt: skip
        items = [tir["front"], tir.get("rear", tir["front"])]
    elif isinstance(tir, str):
        items = tir_names(tir, option)
    elif isinstance(tir, Path):
        items = [tir]
    elif isinstance(tir, (tuple, list)):
        items = list(tir)
    else:
        raise ArgumentTypeError(f"{option} must be a .tir file or a pair (front, rear) of them, "
                                f"got {type(tir).__name__}")  # fmt: skip
    if not 1 <= len(items) <= 2 or not all(isinstance(t, (str, Path)) and str(t).strip() for t in items):
        raise ParameterError(f"{option}: give FRONT.tir, or FRONT.tir and REAR.tir (one file is both axles), got "
                             f"{tir!r}")  # fmt: skip
    from vehicle_eom.runtime.inputs.shipped import locate_tyre
    from vehicle_eom.runtime.inputs.tir import read_tir

    front, rear = locate_tyre(items[0], option), locate_tyre(items[-1], option)  # a file as given, else a shipped name

    for path in dict.fromkeys((front, rear)):
        read_tir(path)  # its TyreFileError names the file, the line and the key
    return (front, rear)


def _value_table(values: Mapping) -> tuple:
    """A dict's items, or of a `public.Parameters` only the values set on it (its ``overrides``:
    the defaults behind them never go on top of the scenario's and the tyre files' values)."""
    overrides = getattr(values, "overrides", None)  # a `public.Parameters` (not imported: public imports this)
    if isinstance(overrides, Mapping):
        values = overrides
    return tuple(dict(values).items())


def conflict_message(mode: bool) -> str:
    """The one-line error of a `SolverOptions` mode that the model choice's contradicts."""
    other = not mode
    return (f"options=SolverOptions(compiled={mode}) and the model choice's compiled={other} disagree; give the mode "
            f"once: compiled={mode} (or leave compiled out of SolverOptions)")


def parameter_sources(params) -> tuple:
    """The ``params`` argument as a tuple of sources applied in order: parameter files
    (Path) and value tables (tuples of (name, value) pairs)."""
    if params is None:
        return ()
    if isinstance(params, Mapping):
        return (_value_table(params),)
    if isinstance(params, (str, Path)):
        return (Path(params),)
    if isinstance(params, (list, tuple)):
        out = []
        for source in params:
            if isinstance(source, (str, Path)):
                out.append(Path(source))
            elif isinstance(source, Mapping):
                out.append(_value_table(source))
            elif isinstance(source, tuple) and all(isinstance(e, tuple) and len(e) == 2 for e in source):
                out.append(source)  # a value table already normalised
            else:
                raise ArgumentTypeError(f"params: each source must be a TOML path or a dict, got {source!r}")
        return tuple(out)
    raise ArgumentTypeError(
        f"params must be a dict, a TOML path (or a list of them) or a Parameters, got {type(params).__name__}"
    )


def as_scenario(scenario):
    """``scenario`` as a `Scenario`: a built-in name or a TOML path loaded (`load_scenario`); None stays None."""
    from vehicle_eom.runtime.inputs.scenario import Scenario, load_scenario

    if scenario is None or isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, Path)):
        return load_scenario(scenario)
    raise ArgumentTypeError(f"scenario must be a built-in name, a TOML path or a Scenario, got "
                            f"{type(scenario).__name__}")  # fmt: skip


def scenario_vehicle(scenario):
    """The car (`VehicleData`) a scenario names in its ``vehicle``, or None."""
    name = getattr(scenario, "vehicle", None)
    if not name:
        return None
    from vehicle_eom.runtime.inputs.vehicles import find_vehicle

    return find_vehicle(name, option=f"scenario {scenario.name!r} vehicle")


def _choose_vehicle(choice) -> None:
    """A choice's ``vehicle`` as its `VehicleData`, and the car's tyre law where no tyre, variant or file is given."""
    if choice.vehicle is None:
        return
    from vehicle_eom.runtime.inputs.vehicles import find_vehicle

    object.__setattr__(choice, "vehicle", find_vehicle(choice.vehicle))
    if choice.vehicle.tyre is not None and choice.tyre is None and choice.variant is None and not choice.tir:
        object.__setattr__(choice, "tyre", choice.vehicle.tyre)  # the law whose coefficients the car gives


def choice_road(road):
    """A choice's ``road``: a `road.Road` as it is, a path read by `road.kinds.read_road`, or None."""
    if road is None or callable(getattr(road, "surface", None)):
        return road
    if isinstance(road, (str, Path)):
        from vehicle_eom.runtime.road import read_road

        return read_road(road)
    raise ArgumentTypeError(f"road must be a Road (ve.Road.of(kind=..., ...)) or a TOML file with a [road] table, "
                            f"got {type(road).__name__}")  # fmt: skip


def choice_vehicle(choice, scenario=None):
    """The car (`VehicleData`) of ``choice``, else of the scenario's ``vehicle``, or None."""
    return choice.vehicle if choice.vehicle is not None else scenario_vehicle(scenario)


@dataclass(frozen=True, kw_only=True)
class ModelChoice:
    """Which model a run uses (immutable, validated at construction).

    Parameters
    ----------
    approach : str, optional
        Engine approach: 1 (quasi-steady, eq 15-16), 1l (quasi-steady on eq 13), 2
        (transient fuel delivery, eq 18) or 2s (its state form), or another of the model
        set's; the scenario's by default.
    tyre : str, optional
        Tyre law (mf, tanh, or one of the model set's); the scenario's by default.
    dof : str, optional
        ``smooth`` (12 DOF, every tyre force from the slip law) or ``variable`` (rolling
        constraints that engage and release); the scenario's by default.
    variant : str, optional
        A variant by name (e.g. ``a1-mf-ackermann``); wins over approach, tyre and dof.
    vehicle : str or Path, optional
        A car of the vehicle library by name (``ve.vehicles()``) or a vehicle file's path;
        the scenario's by default. Over the defaults, under the scenario's [parameters] and
        ``params``; its tyre law where none is chosen; its tyre files on mf61 variants.
    tir : path, (front, rear) paths, or {"front": ..., "rear": ...}, optional
        Tyre property files (.tir: MF 6.1, 6.2, PAC2002), one for both axles or one per
        axle; their coefficients become the parameters ``front.NAME``, ``rear.NAME``
        (runtime/inputs/tyre_params.py) before every named value. Without ``tyre`` they
        choose the mf61 tyre; another tyre law is an error.
    generated : Path, optional
        Model set folder (``vehicle-eom derive --out DIR``); the package's generated/ by default.
    params : dict, Path, Parameters or a list of paths and dicts, optional
        Parameter sources on top of the defaults and the scenario's [parameters], applied
        in order (later ones win); kept as a tuple of files and (name, value) tables.
    compiled : bool
        Run the model's compiled C code (default; built once with the system C compiler
        and cached), or the interpreted CasADi functions (False).
    abs, esc, tcs : bool
        Chassis controllers in the DAE (runtime/driver/chassis.py): ABS, ESC and traction
        control, each off by default. Their parameters (``abs_*``, ``esc_*``, ``tcs_*``) are
        then parameters of the model, their defaults from the car's (e.g. ``abs_slip``: its
        tyre's peak slip).
    road : Road or path, optional
        The road under the wheels (``ve.Road.of(kind=..., ...)``, or a TOML file with a
        ``[road]`` table, read by ``ve.read_road``); the scenario's ``[road]`` by default,
        and this one wins over it. Composed into the DAE by `road.compose.road_model`
        before the chassis controllers and the driver (README "Roads").
    """

    approach: str | None = None
    tyre: str | None = None
    dof: str | None = None
    variant: str | None = None
    vehicle: object = None  # a library name, a vehicle file's path, or its VehicleData (kept as VehicleData)
    generated: Path | None = None
    tir: tuple = ()
    params: tuple = ()
    compiled: bool = True
    abs: bool = False
    esc: bool = False
    tcs: bool = False
    road: object = None  # a `road.Road` (a path is read into one)

    def __post_init__(self):
        if isinstance(self.approach, int) and not isinstance(self.approach, bool):
            object.__setattr__(self, "approach", str(self.approach))  # approach=1 as the paper writes it
        check_fields(self, {n: ("name", None) for n in ("approach", "tyre", "dof", "variant")}
                     | {n: "flag" for n in ("compiled", "abs", "esc", "tcs")} | {"generated": ("path", None)})
        for name in ("approach", "tyre", "variant"):
            value = getattr(self, name)
            if value is not None and not value:
                raise ParameterError(f"{name} must be a name (a non-empty string), got {value!r}")
        if self.dof is not None and self.dof not in DOFS:
            raise ParameterError(f"dof {self.dof!r} is not a choice; choose one of {', '.join(DOFS)}")
        if self.generated is not None:
            object.__setattr__(self, "generated", Path(self.generated))
        object.__setattr__(self, "params", parameter_sources(self.params))
        object.__setattr__(self, "tir", tyre_files(self.tir))
        object.__setattr__(self, "road", choice_road(self.road))
        _choose_vehicle(self)
        manifest = MODELS.manifest(self.generated)
        named = [f"parameter file {s} [tyres]" for s in self.files if parameter_file_tyres(s)]
        if self.tir or named:  # tyre files, given here or in a parameter file, choose the mf61 tyre
            choose_tir_tyre(self, manifest, "--tir (tir=)" if self.tir else named[-1])
        have = model_choices(manifest)
        for name in ("approach", "tyre") if self.variant is None else ():  # a variant wins over both
            value = getattr(self, name)
            if value is not None and have[name] and value not in have[name]:
                raise ParameterError(
                    f"{name} {value!r} is not in the model set; choose one of {', '.join(have[name])} (or derive "
                    f"a variant with it: `vehicle-eom derive --variant ... --out DIR`, then generated=DIR)"
                )
        if self.variant is not None and self.variant not in manifest.get("variants", {}):
            raise ModelFileError(
                f"variant {self.variant!r} is not in {self.model_dir}; it has {', '.join(manifest.get('variants', {}))}"
                f". Derive it with `vehicle-eom derive --variant {self.variant} --out DIR` and pass --generated DIR"
            )

    @classmethod
    def with_options(cls, options=None, **keywords) -> ModelChoice:
        """`of` the ``keywords``, taking the mode of ``options`` (`SolverOptions`) where it gives one:
        ``options=SolverOptions(compiled=False)`` interprets, unless ``compiled`` (or a ``choice``
        that interprets) says otherwise, which is an error naming both."""
        mode = getattr(options, "compiled", None)
        if mode is None:
            return cls.of(**keywords)
        given = keywords.get("compiled")
        choice = keywords.get("choice")
        if given is None and choice is not None and not choice.compiled:
            given = False  # a choice that interprets was asked for; True is every choice's default
        if given is not None and given != mode:
            raise ParameterError(conflict_message(mode))
        return cls.of(**{**keywords, "compiled": mode})

    @classmethod
    def of(cls, choice: ModelChoice | None = None, **keywords) -> ModelChoice:
        """``choice`` (default: every choice left to the scenario) with ``keywords`` on top.

        The keywords are the fields (approach, tyre, dof, variant, vehicle, generated, tir,
        params, compiled, abs, esc, tcs, road); a keyword given as None leaves the choice's value.
        """
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(keywords) - set(known))
        if unknown:
            raise ArgumentTypeError(f"unknown model choice {', '.join(unknown)}; the choices are {', '.join(known)}")
        if choice is not None and not isinstance(choice, ModelChoice):
            raise ArgumentTypeError(f"choice must be a ModelChoice, got {type(choice).__name__}")
        given = {k: v for k, v in keywords.items() if v is not None}
        if choice is None:
            return cls(**given)
        return replace(choice, **given) if given else choice

    @property
    def model_dir(self) -> Path:
        return self.generated if self.generated is not None else default_model_dir()

    @property
    def files(self) -> tuple[Path, ...]:
        """The parameter files among the sources."""
        return tuple(s for s in self.params if isinstance(s, Path))

    @property
    def overrides(self) -> dict[str, float]:
        """The values given directly (not in files), later tables winning."""
        out: dict = {}
        for s in self.params:
            if not isinstance(s, Path):
                out.update(s)
        return out

    def variant_for(self, scenario=None) -> str:
        """The variant name: ``variant``, else the choices over the scenario's (or the defaults)."""
        if self.variant is not None:
            return self.variant
        from vehicle_eom.derive.variants import variant_name  # SymPy-free

        if scenario is None:
            return variant_name(self.approach or DEFAULT_APPROACH, self.tyre or DEFAULT_TYRE,
                                dof=self.dof or DEFAULT_DOF)  # fmt: skip
        return scenario.variant(self.approach, self.tyre, self.dof)

    def road_for(self, scenario=None):
        """The road of the run: ``road``, else the scenario's ``[road]``, else None (the model's plane)."""
        return self.road if self.road is not None else getattr(scenario, "road", None)

    @property
    def controllers(self) -> dict[str, bool]:
        """{abs, esc, tcs: on or off}."""
        return {"abs": self.abs, "esc": self.esc, "tcs": self.tcs}

    def loop(self, driver=None):
        """The driver ``driver`` (a `driver.ClosedLoop`) with this choice's chassis controllers switched on;
        without a driver the controllers alone, or None when they are off too."""
        on = {name: True for name, used in self.controllers.items() if used}
        if driver is not None:
            return replace(driver, **on) if on else driver
        if not on:
            return None
        from vehicle_eom.runtime.driver import ClosedLoop

        return ClosedLoop(path=None, speed_control=False, **on)

    def resolve(self, scenario=None, *, model: Model | None = None, cache: ModelCache | None = None, driver=None):
        """The `ResolvedModel` of this choice for ``scenario`` (a Scenario, a built-in name, a TOML path, or None).

        Parameters are the model's defaults, then the tyre files (the last of the
        vehicle's, the scenario's [tyres], the parameter files' [tyres] and ``tir``), then
        the vehicle's [parameters] (``vehicle``, else the scenario's), then the scenario's
        [parameters], then the sources of ``params`` in order: a named value such as
        ``front.LMUY`` wins over a file. ``model``: an already loaded variant that wins over
        the choices; ``cache``: where models and simulators are kept (default `MODELS`);
        ``driver``: a `driver.ClosedLoop` the run's model carries, with the chassis controllers
        of the choice (`loop`). The model is composed by `ModelCache.compose` (the variant on its
        road, then the driver with the controllers) when the result's ``model`` is first read:
        the parameters need only the composed model's parameter table (`closed_loop_manifest`).
        """
        cache = cache if cache is not None else MODELS
        scenario = as_scenario(scenario)
        if model is None:
            if scenario is not None and self.variant is None:  # the scenario's choices where none is given
                ModelChoice(approach=self.approach or scenario.approach, tyre=self.tyre or scenario.tyre,
                            generated=self.generated)  # fmt: skip
            model = cache.model(self.variant_for(scenario), self.generated)
        road = self.road_for(scenario)
        if "road" in model.spec:  # a model given on its road: that road's numbers, nothing composed again
            if road is not None and road.kind != model.spec["road"]:
                raise ParameterError(f"model {model.variant} runs on a {model.spec['road']} road, not the "
                                     f"{road.kind} road of the run; give the variant without a road")  # fmt: skip
            vehicle = model
        else:  # the vehicle a driver and the chassis controllers compose with
            vehicle = cache.compose(model, road)
        if vehicle.vehicle is not None and driver is not None:
            raise ParameterError(f"model {vehicle.variant} carries a driver already; give the vehicle variant "
                                 f"({vehicle.vehicle.variant}) to compose another")  # fmt: skip
        loop = self.loop(driver) if vehicle.vehicle is None else None  # a model given with its driver stays as it is
        if loop is not None and vehicle.variable_dof:
            what = "closed-loop driver runs" if driver is not None else "chassis controllers run"
            raise ParameterError(f"the {what} on smooth variants; {vehicle.variant} has variable DOF")
        from vehicle_eom.runtime.driver.closed_loop import closed_loop_manifest

        variant, manifest = closed_loop_manifest(vehicle, loop) if loop is not None else (vehicle.variant,
                                                                                         vehicle.manifest)  # fmt: skip
        values, tyres = layered_values(self, scenario, vehicle, manifest, road)
        if loop is not None:  # the path's geometry: the cached model may have been composed for another path
            values.update(loop.path_parameters())
        return ResolvedModel(self, scenario, variant, vehicle, loop, pack_values(manifest, values), values, cache,
                             tyres)  # fmt: skip

    def tyre_setup(self, scenario=None, model: Model | None = None):
        """The `TyreSetup` of the tyre files that apply (the last source), or None without any.

        On a variant without the mf61 tyre, tyre files are an error naming where they come from.
        """
        sources = tyre_sources(self, scenario, model)
        if not sources:
            return None
        where, (front, rear) = sources[-1]
        from vehicle_eom.runtime.inputs.tyre_params import tyre_setup, uses_tyre_files

        if model is not None and not uses_tyre_files(model):
            raise ParameterError(f"{where} names tyre files, which need a variant with the {TIR_TYRE} tyre; "
                                 f"{model.variant} has another. Give --tyre {TIR_TYRE} "
                                 f"(tyre={TIR_TYRE!r})")  # fmt: skip
        return tyre_setup(front, rear)


def pack_values(manifest: dict, values: Mapping[str, float]) -> np.ndarray:
    """The packed parameter vector of a model with ``manifest`` from ``values`` (every one of its
    parameters, checked against its range)."""
    checked = validate_overrides(manifest, dict(values))
    missing = [p["name"] for p in manifest["parameters"] if p["name"] not in checked]
    if missing:
        raise ParameterError(f"parameter {missing[0]!r} has no value")
    return np.array([checked[p["name"]] for p in manifest["parameters"]], dtype=float)


@dataclass(frozen=True, eq=False)
class ResolvedModel:
    """A `ModelChoice` resolved: the variant, its model, packed and named parameters.

    ``vehicle`` is the variant on its road; ``loop`` the driver and chassis controllers the
    run's model carries (None: none). ``model`` is their composition (`ModelCache.compose`),
    made when it is first read and kept in the cache.
    """

    choice: ModelChoice
    scenario: object  # the Scenario resolved for, or None
    variant: str
    vehicle: Model
    loop: object  # a `driver.ClosedLoop`, or None
    parameters: np.ndarray
    values: dict[str, float]
    cache: ModelCache
    tyres: object = None  # the TyreSetup of the tyre files that apply (runtime/inputs/tyre_params.py), or None

    @property
    def model(self) -> Model:
        """The run's model: ``vehicle`` with ``loop`` composed (`ModelCache.compose`)."""
        return self.cache.compose(self.vehicle, loop=self.loop)

    def options(self, options=None):
        """``options`` (default SolverOptions()) in the choice's mode; a mode of ``options`` that is not the
        choice's is an error (`ModelChoice.with_options` makes the choice take it)."""
        from vehicle_eom.runtime.integrate import SolverOptions

        options = options or SolverOptions()
        if options.compiled is not None and options.compiled != self.choice.compiled:
            raise ParameterError(conflict_message(options.compiled))
        return options if options.compiled == self.choice.compiled else replace(options, compiled=self.choice.compiled)

    def simulator(self, options=None, events=None):
        """This model's simulator in the choice's mode, kept in the cache (`ModelCache.simulator`)."""
        return self.cache.simulator(self.model, self.options(options), events, loop=self.loop)

    def as_tuple(self) -> tuple:
        """(scenario, model, packed parameters, parameter dict), as `public.resolve` returns them."""
        return self.scenario, self.model, self.parameters, self.values


def layered_values(choice: ModelChoice, scenario, vehicle: Model, manifest: dict, road=None) -> tuple[dict, object]:
    """(parameter values, `TyreSetup` or None) of `ModelChoice.resolve`: the layers of its docstring in
    order, checked against ``manifest`` (the composed model's table), ``vehicle`` the variant on its road."""
    values = resolve_parameters(manifest)
    if road is not None:  # the cached model may have been composed for another road of its kind
        from vehicle_eom.runtime.road.compose import road_parameters

        values.update({n: v for n, v in road_parameters(road).items() if n in values})
    tyres = choice.tyre_setup(scenario, vehicle)
    if tyres is not None:
        from vehicle_eom.runtime.inputs.tyre_params import for_model

        names = ", ".join(sorted({p.name for p in tyres.files.values()}))
        values.update(validate_overrides(manifest, for_model(tyres, vehicle), f"the tyre files {names}"))
    given: set[str] = set()
    car = choice_vehicle(choice, scenario)
    if car is not None:
        values.update(validate_overrides(manifest, car.parameters, f"vehicle {car.key!r} ({car.path})"))
        given |= set(car.parameters)
        if "z_u1" in vehicle.state_names and car.hop_parameters:  # unsprung masses: the car's [unsprung]
            values.update(validate_overrides(manifest, car.hop_parameters, f"vehicle {car.key!r} [unsprung]"))
            given |= set(car.hop_parameters)
    if scenario is not None:
        values.update(validate_overrides(manifest, scenario.parameters,
                                         f"scenario {scenario.name!r} [parameters]"))  # fmt: skip
        given |= set(scenario.parameters)
    for source in choice.params:
        if isinstance(source, Path):
            read = read_parameter_file(source, manifest)
        else:
            read = validate_overrides(manifest, dict(source), "overrides")
        values.update(read)
        given |= set(read)
    if any(choice.controllers.values()):  # the controllers' defaults for this car
        from vehicle_eom.runtime.driver.chassis import chassis_defaults

        defaults = chassis_defaults(values, vehicle.spec.get("tyre", "mf"))
        values.update({n: defaults[n] for n in values if n in defaults and n not in given})
    return values, tyres


def model_key(model: Model) -> tuple:
    """What identifies a loaded variant: its model set, name and manifest hash."""
    return str(model.model_dir), model.variant, model.manifest.get("manifest_hash")


class ModelCache:
    """Manifests, loaded models, closed-loop models and simulators, per thread, bounded.

    Every thread has its own entries (a simulator's caches serve one thread at a time
    best, and results do not depend on the threads), at most ``size`` of each kind, the
    least recently used dropped first. A model set rewritten on disk (another manifest
    hash, or another file time) is loaded anew.
    """

    def __init__(self, size: int = CACHE_SIZE):
        if isinstance(size, bool) or not (isinstance(size, int) and size >= 1):
            raise ParameterError(f"size must be a whole number >= 1, got {size!r}")
        self.size = size
        self._local = threading.local()

    @property
    def entries(self) -> SimpleNamespace:
        """This thread's caches (manifests, models, closed_loop, simulators)."""
        st = getattr(self._local, "entries", None)
        if st is None:
            st = self._local.entries = SimpleNamespace(**{
                k: BoundedCache(self.size) for k in ("manifests", "models", "closed_loop", "roads", "simulators")
            })  # fmt: skip
        return st

    def manifest(self, generated: Path | None = None) -> dict:
        """manifest.json of a model set, read again when the file changed."""
        folder = Path(generated) if generated is not None else default_model_dir()
        try:
            st = (folder / "manifest.json").stat()
        except OSError:
            return read_manifest(folder)  # its error names the missing set
        return self.entries.manifests.get((str(folder), st.st_mtime_ns, st.st_size), lambda: read_manifest(folder))

    def model(self, variant: str, generated: Path | None = None) -> Model:
        """The loaded variant (`load_model`, its staleness check once per manifest)."""
        folder = Path(generated) if generated is not None else default_model_dir()
        key = (str(folder), variant, self.manifest(folder).get("manifest_hash"))
        return self.entries.models.get(key, lambda: load_model(variant, folder))

    def closed_loop(self, model: Model, loop) -> Model:
        """The closed-loop model of ``model`` with the driver ``loop`` (`driver.closed_loop_model`)."""
        from vehicle_eom.runtime.driver import closed_loop_model

        # keyed by what the graph depends on: a new path of the same kind reuses the model and its
        # compiled library (the path's numbers are parameters, `ClosedLoop.path_parameters`)
        return self.entries.closed_loop.get((model_key(model), loop.key()), lambda: closed_loop_model(model, loop))

    def compose(self, model: Model, road=None, loop=None) -> Model:
        """``model`` on ``road`` (`road`), then with the driver and chassis controllers of ``loop``
        (`closed_loop`): the one place, and the one order, in which a run's model is composed. Each
        layer is kept, so a composition is built once per thread (per kind of road and of driver)."""
        if road is not None:
            model = self.road(model, road)
        if loop is not None:
            model = self.closed_loop(model, loop)
        return model

    def road(self, model: Model, road) -> Model:
        """``model`` on ``road`` (`road.compose.road_model`), kept per kind and grid size: a new road of
        the same kind and size reuses the model and its compiled library (the road's numbers are
        parameters, `road.compose.road_parameters`)."""
        from vehicle_eom.runtime.road.compose import road_model

        return self.entries.roads.get((model_key(model), road.key()), lambda: road_model(model, road))

    def simulator(self, model: Model, options=None, events=None, loop=None):
        """The simulator of ``model`` with ``options`` (and ``events``), made once per thread.

        ``loop``: the model is the closed-loop model of that driver (part of the key, as the
        closed-loop model's name does not say which driver it carries).
        """
        from vehicle_eom.runtime.integrate import SolverOptions, make_simulator

        options = options or SolverOptions()
        key = (model_key(model), None if loop is None else loop.key(), options, events)
        return self.entries.simulators.get(key, lambda: make_simulator(model, options, events))


#: the cache of the public functions, the command line and the procedures
MODELS = ModelCache()


def tyre_sources(choice: ModelChoice, scenario=None, model: Model | None = None) -> list[tuple[str, tuple]]:
    """(where, (front, rear)) of every source of tyre files of ``choice``, in the order they apply
    (the last wins); a vehicle's only on a variant that reads them (its mf coefficients stand
    elsewhere)."""
    out = []
    car = choice_vehicle(choice, scenario)
    if car is not None and car.tyres:
        from vehicle_eom.runtime.inputs.tyre_params import uses_tyre_files

        if model is None or uses_tyre_files(model):
            out.append((f"vehicle {car.key!r} [tyres]", car.tyres))
    if scenario is not None and getattr(scenario, "tyres", None):
        out.append((f"scenario {scenario.name!r} [tyres]", scenario.tyres))
    for source in choice.params:
        if isinstance(source, Path):
            files = parameter_file_tyres(source)
            if files:
                out.append((f"parameter file {source} [tyres]", files))
    if choice.tir:
        out.append(("--tir (tir=)", choice.tir))
    return out


def choose_tir_tyre(choice: ModelChoice, manifest: dict, where: str = "--tir (tir=)") -> None:
    """With tyre files (from ``where``): ``choice``'s tyre is the mf61 tyre where no tyre law
    is given; another law or variant is an error."""
    leave = "--tir" if where.startswith("--tir") else "the [tyres] table"
    if choice.variant is not None:
        law = manifest.get("variants", {}).get(choice.variant, {}).get("spec", {}).get("tyre")
        if law is not None and law != TIR_TYRE:
            raise ParameterError(f"{where} gives the tyres of a {TIR_TYRE} variant, but --variant "
                                 f"{choice.variant} has the {law} tyre; leave {leave} out or choose a "
                                 f"{TIR_TYRE} variant (e.g. a1-{TIR_TYRE})")  # fmt: skip
    elif choice.tyre is None:
        object.__setattr__(choice, "tyre", TIR_TYRE)
    elif choice.tyre != TIR_TYRE:
        raise ParameterError(f"{where} gives Magic Formula 6.1 tyres, which --tyre {choice.tyre} (tyre="
                             f"{choice.tyre!r}) does not have; leave --tyre out (tyre files choose {TIR_TYRE}) or "
                             f"give --tyre {TIR_TYRE}")  # fmt: skip
