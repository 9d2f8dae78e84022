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

from vehicle_eom.runtime.errors import ModelFileError, ParameterError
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


def tyre_files(tir, option: str = "--tir (tir=)") -> tuple:
    """``tir`` as (front, rear) paths: one file (both axles), a pair, a ``"FRONT,REAR"`` text
    (the command line's), or a mapping with ``front`` (and ``rear``); () for None. Rear
    defaults to front; each file is read once here, so a bad one fails before any work."""
    if tir is None or (isinstance(tir, (tuple, list)) and not tir):
        return ()
    if isinstance(tir, Mapping):
        unknown = sorted(set(tir) - {"front", "rear"})
        if unknown or "front" not in tir:
            raise ParameterError(f"{option}: a mapping of tyre files takes front and rear (rear defaults to front), "
                                 f"got {', '.join(map(str, tir)) or 'nothing'}")  # fmt: skip
        items = [tir["front"], tir.get("rear", tir["front"])]
    elif isinstance(tir, str) and "," in tir:
        items = [t.strip() for t in tir.split(",")]
    elif isinstance(tir, (str, Path)):
        items = [tir]
    elif isinstance(tir, (tuple, list)):
        items = list(tir)
    else:
        raise ParameterError(f"{option} must be a .tir file or a pair (front, rear) of them, got {type(tir).__name__}")
    if not 1 <= len(items) <= 2 or not all(isinstance(t, (str, Path)) and str(t).strip() for t in items):
        raise ParameterError(f"{option}: give FRONT.tir or FRONT.tir,REAR.tir (one file is both axles), got {tir!r}")
    front, rear = Path(items[0]), Path(items[-1])
    from vehicle_eom.runtime.inputs.tir import read_tir

    for path in dict.fromkeys((front, rear)):
        read_tir(path)  # its TyreFileError names the file, the line and the key
    return (front, rear)


def parameter_sources(params) -> tuple:
    """The ``params`` argument as a tuple of sources applied in order: parameter files
    (Path) and value tables (tuples of (name, value) pairs)."""
    if params is None:
        return ()
    if isinstance(params, Mapping):  # a dict or a public.Parameters
        return (tuple(dict(params).items()),)
    if isinstance(params, (str, Path)):
        return (Path(params),)
    if isinstance(params, (list, tuple)):
        out = []
        for source in params:
            if isinstance(source, (str, Path)):
                out.append(Path(source))
            elif isinstance(source, Mapping):
                out.append(tuple(dict(source).items()))
            elif isinstance(source, tuple) and all(isinstance(e, tuple) and len(e) == 2 for e in source):
                out.append(source)  # a value table already normalised
            else:
                raise ParameterError(f"params: each source must be a TOML path or a dict, got {source!r}")
        return tuple(out)
    raise ParameterError(
        f"params must be a dict, a TOML path (or a list of them) or a Parameters, got {type(params).__name__}"
    )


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
    """

    approach: str | None = None
    tyre: str | None = None
    dof: str | None = None
    variant: str | None = None
    generated: Path | None = None
    tir: tuple = ()
    params: tuple = ()
    compiled: bool = True
    abs: bool = False
    esc: bool = False
    tcs: bool = False

    def __post_init__(self):
        if isinstance(self.approach, int) and not isinstance(self.approach, bool):
            object.__setattr__(self, "approach", str(self.approach))  # approach=1 as the paper writes it
        for name in ("approach", "tyre", "variant"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, str) and value):
                raise ParameterError(f"{name} must be a name (a non-empty string), got {value!r}")
        if self.dof is not None and self.dof not in DOFS:
            raise ParameterError(f"dof {self.dof!r} is not a choice; choose one of {', '.join(DOFS)}")
        for name in ("compiled", "abs", "esc", "tcs"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.generated is not None:
            if not isinstance(self.generated, (str, Path)):
                raise ParameterError(f"generated must be a model set folder, got {type(self.generated).__name__}")
            object.__setattr__(self, "generated", Path(self.generated))
        object.__setattr__(self, "params", parameter_sources(self.params))
        object.__setattr__(self, "tir", tyre_files(self.tir))
        manifest = MODELS.manifest(self.generated)
        if self.tir:
            self._choose_tir_tyre(manifest)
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

    def _choose_tir_tyre(self, manifest: dict) -> None:
        """With tyre files: the mf61 tyre where no tyre law is given; another law or variant is an error."""
        if self.variant is not None:
            law = manifest.get("variants", {}).get(self.variant, {}).get("spec", {}).get("tyre")
            if law is not None and law != TIR_TYRE:
                raise ParameterError(f"--tir (tir=) gives the tyres of a {TIR_TYRE} variant, but --variant "
                                     f"{self.variant} has the {law} tyre; leave --tir out or choose a {TIR_TYRE} "
                                     f"variant (e.g. a1-{TIR_TYRE})")  # fmt: skip
        elif self.tyre is None:
            object.__setattr__(self, "tyre", TIR_TYRE)
        elif self.tyre != TIR_TYRE:
            raise ParameterError(f"--tir (tir=) gives Magic Formula 6.1 tyres, which --tyre {self.tyre} (tyre="
                                 f"{self.tyre!r}) does not have; leave --tyre out (--tir chooses {TIR_TYRE}) or give "
                                 f"--tyre {TIR_TYRE}")  # fmt: skip

    @classmethod
    def of(cls, choice: ModelChoice | None = None, **keywords) -> ModelChoice:
        """``choice`` (default: every choice left to the scenario) with ``keywords`` on top.

        The keywords are the fields (approach, tyre, dof, variant, generated, tir, params,
        compiled); a keyword given as None leaves the choice's value.
        """
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(keywords) - set(known))
        if unknown:
            raise TypeError(f"unknown model choice {', '.join(unknown)}; the choices are {', '.join(known)}")
        if choice is not None and not isinstance(choice, ModelChoice):
            raise ParameterError(f"choice must be a ModelChoice, got {type(choice).__name__}")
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

    @property
    def controllers(self) -> dict[str, bool]:
        """{abs, esc, tcs: on or off}."""
        return {"abs": self.abs, "esc": self.esc, "tcs": self.tcs}

    def resolve(self, scenario=None, *, model: Model | None = None, cache: ModelCache | None = None):
        """The `ResolvedModel` of this choice for ``scenario`` (a Scenario or None).

        Parameters are the model's defaults, then the tyre files (the last of the
        scenario's [tyres], the parameter files' [tyres] and ``tir``), then the scenario's
        [parameters], then the sources of ``params`` in order: a named value such as
        ``front.LMUY`` wins over a file. ``model``: an already loaded variant that wins over
        the choices; ``cache``: where models and simulators are kept (default `MODELS`).
        """
        cache = cache if cache is not None else MODELS
        if model is None:
            if scenario is not None and self.variant is None:  # the scenario's choices where none is given
                ModelChoice(approach=self.approach or scenario.approach, tyre=self.tyre or scenario.tyre,
                            generated=self.generated)  # fmt: skip
            model = cache.model(self.variant_for(scenario), self.generated)
        if any(self.controllers.values()) and model.vehicle is None:
            if model.variable_dof:
                raise ParameterError(
                    f"the chassis controllers run on smooth variants; {model.variant} has variable DOF"
                )
            from vehicle_eom.runtime.driver import ClosedLoop

            model = cache.closed_loop(model, ClosedLoop(path=None, speed_control=False, **self.controllers))
        values = resolve_parameters(model.manifest)
        tyres = self.tyre_setup(scenario, model)
        if tyres is not None:
            from vehicle_eom.runtime.inputs.tyre_params import for_model

            names = ", ".join(sorted({p.name for p in tyres.files.values()}))
            values.update(validate_overrides(model.manifest, for_model(tyres, model),
                                             f"the tyre files {names}"))  # fmt: skip
        given: set[str] = set()
        if scenario is not None:
            values.update(validate_overrides(model.manifest, scenario.parameters,
                                             f"scenario {scenario.name!r} [parameters]"))  # fmt: skip
            given |= set(scenario.parameters)
        for source in self.params:
            if isinstance(source, Path):
                read = read_parameter_file(source, model.manifest)
            else:
                read = validate_overrides(model.manifest, dict(source), "overrides")
            values.update(read)
            given |= set(read)
        if any(self.controllers.values()):  # the controllers' defaults for this car
            from vehicle_eom.runtime.driver.chassis import chassis_defaults

            car = chassis_defaults(values, model.spec.get("tyre", "mf"))
            values.update({n: car[n] for n in values if n in car and n not in given})
        return ResolvedModel(self, scenario, model.variant, model, model.pack_parameters(values), values, cache,
                             tyres)  # fmt: skip

    def tyre_sources(self, scenario=None) -> list[tuple[str, tuple]]:
        """(where, (front, rear)) of every source of tyre files, in the order they apply (the last wins)."""
        out = []
        if scenario is not None and getattr(scenario, "tyres", None):
            out.append((f"scenario {scenario.name!r} [tyres]", scenario.tyres))
        for source in self.params:
            if isinstance(source, Path):
                files = parameter_file_tyres(source)
                if files:
                    out.append((f"parameter file {source} [tyres]", files))
        if self.tir:
            out.append(("--tir (tir=)", self.tir))
        return out

    def tyre_setup(self, scenario=None, model: Model | None = None):
        """The `TyreSetup` of the tyre files that apply (the last source), or None without any.

        On a variant without the mf61 tyre, tyre files are an error naming where they come from.
        """
        sources = self.tyre_sources(scenario)
        if not sources:
            return None
        where, (front, rear) = sources[-1]
        from vehicle_eom.runtime.inputs.tyre_params import tyre_setup, uses_tyre_files

        if model is not None and not uses_tyre_files(model):
            raise ParameterError(f"{where} names tyre files, which need a variant with the {TIR_TYRE} tyre; "
                                 f"{model.variant} has another. Give --tyre {TIR_TYRE} "
                                 f"(tyre={TIR_TYRE!r})")  # fmt: skip
        return tyre_setup(front, rear)


@dataclass(frozen=True, eq=False)
class ResolvedModel:
    """A `ModelChoice` resolved: the variant, the loaded model, packed and named parameters."""

    choice: ModelChoice
    scenario: object  # the Scenario resolved for, or None
    variant: str
    model: Model
    parameters: np.ndarray
    values: dict[str, float]
    cache: ModelCache
    tyres: object = None  # the TyreSetup of the tyre files that apply (runtime/inputs/tyre_params.py), or None

    def options(self, options=None):
        """``options`` (default SolverOptions()) in the choice's mode: its ``compiled`` wins."""
        from vehicle_eom.runtime.integrate import SolverOptions

        options = options or SolverOptions()
        return options if options.compiled == self.choice.compiled else replace(options, compiled=self.choice.compiled)

    def simulator(self, options=None, events=None):
        """This model's simulator in the choice's mode, kept in the cache (`ModelCache.simulator`)."""
        return self.cache.simulator(self.model, self.options(options), events)

    def as_tuple(self) -> tuple:
        """(scenario, model, packed parameters, parameter dict), as `public.resolve` returns them."""
        return self.scenario, self.model, self.parameters, self.values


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
                k: BoundedCache(self.size) for k in ("manifests", "models", "closed_loop", "simulators")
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

        return self.entries.closed_loop.get((model_key(model), repr(loop)), lambda: closed_loop_model(model, loop))

    def simulator(self, model: Model, options=None, events=None, loop=None):
        """The simulator of ``model`` with ``options`` (and ``events``), made once per thread.

        ``loop``: the model is the closed-loop model of that driver (part of the key, as the
        closed-loop model's name does not say which driver it carries).
        """
        from vehicle_eom.runtime.integrate import SolverOptions, make_simulator

        options = options or SolverOptions()
        key = (model_key(model), repr(loop), options, events)
        return self.entries.simulators.get(key, lambda: make_simulator(model, options, events))


#: the cache of the public functions, the command line and the procedures
MODELS = ModelCache()
