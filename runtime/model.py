"""Load a model variant from a model set (generated/ or a folder given by --generated).

The loader checks the manifest before anything is used: a missing set, files changed
after they were written, a set written for other derive/ sources, or one written by
another CasADi version are errors that say to run ``vehicle-eom derive``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.display import html_table, shortened
from vehicle_eom.runtime.errors import ModelFileError, ParameterError

DEFAULT_VARIANT = "a1-mf"


def default_model_dir() -> Path:
    """The model set shipped with the package (vehicle_eom.generated)."""
    import vehicle_eom.generated as generated

    return Path(next(iter(generated.__path__))).resolve()


def read_manifest(model_dir: Path | None = None) -> dict:
    """Read and return manifest.json of a model set, with a clear error if unusable."""
    model_dir = Path(model_dir) if model_dir is not None else default_model_dir()
    path = model_dir / "manifest.json"
    if not path.exists():
        raise ModelFileError(
            f"no model set at {model_dir} ({path.name} is missing); run `vehicle-eom derive`"
            + (f" --out {model_dir}" if model_dir != default_model_dir() else "")
        )
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise ModelFileError(f"{path} is not valid JSON ({err}); run `vehicle-eom derive` to rewrite it") from err


def staleness(model_dir: Path, manifest: dict, variant: str | None = None) -> list[str]:
    """Reasons a model set cannot be trusted (empty list when it is current)."""
    from vehicle_eom.derive.hashing import changed_files, source_hash  # no SymPy import
    from vehicle_eom.derive.user import model_file_problems

    problems = []
    if manifest.get("casadi") != ca.__version__:
        problems.append(f"it was written by CasADi {manifest.get('casadi')}, this is CasADi {ca.__version__}")
    if manifest.get("source_hash") != source_hash():
        problems.append("derive/ changed since it was written")
    problems += model_file_problems(manifest)  # a set derived from a model file: that file too
    problems += changed_files(model_dir, manifest, [variant] if variant else list(manifest.get("variants", {})))
    return problems


def symbolic(fn: ca.Function):
    """The symbol type a wrapper of ``fn`` builds in: ``ca.MX`` for an MX Function (a model on a road,
    runtime/road/compose.py: expanding it to SX would copy the road's data into every look-up),
    else ``ca.SX``."""
    return ca.MX if fn.is_a("MXFunction") else ca.SX


def symbolic_inputs(fn: ca.Function) -> list:
    """Symbols for ``fn``'s inputs, of its own kind (`symbolic`)."""
    return fn.mx_in() if fn.is_a("MXFunction") else fn.sx_in()


class Names(list):
    """A read-only list of names whose ``in`` and ``index`` are dictionary lookups."""

    def __init__(self, names=()):
        super().__init__(names)
        self._at = {}
        for k, n in enumerate(self):
            self._at.setdefault(n, k)

    def __contains__(self, name) -> bool:
        try:
            return name in self._at
        except TypeError:  # an unhashable value is no name
            return False

    def index(self, name, *bounds) -> int:
        k = self._at.get(name) if not bounds else None
        return k if k is not None else super().index(name, *bounds)

    def __reduce__(self):
        return Names, (list(self),)

    def _read_only(self, *args, **kwargs):
        raise TypeError("a model's names are read-only; copy them with list(...)")

    append = extend = insert = remove = pop = clear = sort = reverse = _read_only
    __setitem__ = __delitem__ = __iadd__ = __imul__ = _read_only


@dataclass(repr=False)
class Model:
    """One loaded variant: its CasADi Functions and the names of its packed vectors.

    Packed vectors are read and written by name with `pack_*`/`unpack_*`; the order is
    the manifest's. Its repr is a summary (variant, choices, sizes), never the manifest.
    """

    variant: str
    model_dir: Path
    manifest: dict
    dae: ca.Function
    outputs: ca.Function
    energy: ca.Function
    #: the DAE's Jacobians (`jac_dae`) of a composed model, built with it; None: loaded from the model set
    jacobians: ca.Function | None = field(default=None, repr=False)
    #: (t, x, z, u, p) -> the trim's rows for the states after [q, dq/dt] (default: their ode = 0)
    steady: ca.Function | None = field(default=None, repr=False)
    #: the vehicle variant a composed model (e.g. with a closed-loop driver) is built on
    vehicle: Model | None = field(default=None, repr=False)
    # loaded or built on first use
    _jac: ca.Function | None = field(default=None, init=False, repr=False)
    _mf: ca.Function | None = field(default=None, init=False, repr=False)
    _contact: ca.Function | None = field(default=None, init=False, repr=False)

    @property
    def info(self) -> dict:
        return self.manifest["variants"][self.variant]

    def sizes(self) -> dict[str, int]:
        """Lengths of the packed vectors: states, algebraic variables, inputs, parameters (and
        how many of them the variant's equations use), outputs."""
        unused = set(self.info.get("unused_parameters", ()))
        return {
            "states": self.nx,
            "algebraic": self.nz,
            "inputs": len(self.input_names),
            "parameters": len(self.parameter_names),
            "used parameters": sum(1 for n in self.parameter_names if n not in unused),
            "outputs": len(self.output_names),
        }

    def _choices(self) -> str:
        names = (("approach", "Approach "), ("tyre", "tyre "), ("dof", "DOF "), ("steering", "steering "))
        return ", ".join(f"{label}{self.spec[k]}" for k, label in names if k in self.spec)

    def __repr__(self) -> str:
        n = self.sizes()
        lines = [
            f"Model {self.variant}" + (f" ({self._choices()})" if self.spec else ""),
            f"  {n['states']} states, {n['algebraic']} algebraic variables, {n['inputs']} inputs, "
            f"{n['parameters']} parameters ({n['used parameters']} used), {n['outputs']} outputs",
            f"  states: {shortened(self.state_names)}",
            f"  model set: {self.model_dir}",
        ]
        if self.vehicle is not None:
            lines.append(f"  built on the vehicle variant {self.vehicle.variant}")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        rows = [(k, v) for k, v in self.sizes().items()]
        rows += [("states (names)", shortened(self.state_names)), ("model set", str(self.model_dir))]
        return html_table(("", "Model " + self.variant), rows, caption=self._choices())

    @property
    def spec(self) -> dict:
        return self.info["spec"]

    @property
    def state_names(self) -> list[str]:
        return [s["name"] for s in self.info["states"]]

    @property
    def algebraic_names(self) -> list[str]:
        return [s["name"] for s in self.info["algebraic"]]

    @property
    def input_names(self) -> list[str]:
        """Inputs of the variant's functions: the driver's, plus mode1..mode4 for variable DOF."""
        return [s["name"] for s in self.info.get("inputs", self.manifest["inputs"])]

    @property
    def driver_inputs(self) -> list[str]:
        """The inputs a scenario sets (steering wheel, pedal, brake, gear)."""
        return [s["name"] for s in self.manifest["inputs"]]

    @property
    def variable_dof(self) -> bool:
        """True for a variant with rolling constraints (modes and multipliers)."""
        return self.spec.get("dof", "smooth") == "variable"

    @property
    def contact(self) -> ca.Function:
        """(t, x, z, u, p) -> (vs, F, F_max, J) of a variable-DOF variant (loaded on first use)."""
        if not self.variable_dof:
            raise ModelFileError(f"variant {self.variant} has no rolling constraints; use a '-vdof' variant")
        if self._contact is None:
            self._contact = ca.Function.load(str(self.model_dir / self.variant / "contact.casadi"))
        return self._contact

    @property
    def parameter_names(self) -> list[str]:
        """The parameters' names in the parameter vector's order: one read-only `Names` list, kept
        while the manifest's parameter list stays the same (a road's data are thousands of
        parameters, runtime/road/compose.py: membership and ``index`` are lookups, not scans)."""
        params = self.manifest["parameters"]
        memo = self.__dict__.get("_parameter_names")
        if memo is None or memo[0] is not params or memo[1] != len(params):
            memo = self.__dict__["_parameter_names"] = (params, len(params), Names(p["name"] for p in params))
        return memo[2]

    @property
    def output_names(self) -> list[str]:
        return [o["name"] for o in self.info["outputs"]]

    @property
    def coordinates(self) -> list[str]:
        """The variant's generalised coordinates (its elements declare them)."""
        if "coordinates" in self.info:
            return [c["name"] for c in self.info["coordinates"]]
        return list(self.manifest["coordinates"])

    @property
    def nx(self) -> int:
        return len(self.state_names)

    @property
    def nz(self) -> int:
        return len(self.algebraic_names)

    @property
    def jac_dae(self) -> ca.Function:
        """Jacobians of ode and alg with respect to x, z and p (loaded on first use)."""
        if self.jacobians is not None:
            return self.jacobians
        if self._jac is None:
            self._jac = ca.Function.load(str(self.model_dir / self.variant / "jac_dae.casadi"))
        return self._jac

    def check_outputs(self, names, option: str = "--outputs") -> list[str]:
        """``names`` if every one is an output column, else a ParameterError with suggestions."""
        descriptions = {o["name"]: o.get("description", "") for o in self.info["outputs"]}
        return _check_names(list(names), self.output_names, f"{option}: output", "the output vocabulary", descriptions)

    def check_free(self, names, option: str = "--free", used: bool = True) -> list[str]:
        """``names`` if each is a parameter (with ``used``: one this variant's equations use), else a ParameterError.

        A parameter the variant does not use has no effect on it: fitting it would report a
        meaningless estimate, so the error names the variants that use it.
        """
        descriptions = {p["name"]: p["description"] for p in self.manifest["parameters"]}
        names = _check_names(list(names), self.parameter_names, f"{option}: parameter", "`vehicle-eom params`",
                             descriptions)  # fmt: skip
        unused = set(self.info.get("unused_parameters", ())) if used else set()
        for n in names:
            if n in unused:
                users = [
                    v for v, info in self.manifest["variants"].items() if n not in info.get("unused_parameters", ())
                ]
                raise ParameterError(
                    f"{option}: parameter {n!r} is not used by the variant {self.variant}, so it has no effect on it"
                    + (f"; variants that use it: {', '.join(users)}" if users else "")
                )
        return names

    def defaults(self) -> dict[str, float]:
        return {p["name"]: float(p["default"]) for p in self.manifest["parameters"]}

    def _pack(self, names: list[str], values: dict, what: str, fill: dict | None = None) -> np.ndarray:
        out = np.empty(len(names))
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise ParameterError(f"unknown {what} name(s) {unknown}; known names: {', '.join(names)}")
        for k, n in enumerate(names):
            if n in values:
                out[k] = values[n]
            elif fill is not None and n in fill:
                out[k] = fill[n]
            else:
                raise ParameterError(f"{what} {n!r} has no value")
        return out

    def pack_parameters(self, values: dict) -> np.ndarray:
        """Parameter vector from a dict (names and values checked); missing names take the defaults."""
        from vehicle_eom.runtime.inputs.params import validate_overrides

        return self._pack(self.parameter_names, validate_overrides(self.manifest, dict(values)), "parameter",
                          self.defaults())  # fmt: skip

    def pack_state(self, values: dict) -> np.ndarray:
        return self._pack(self.state_names, values, "state", {n: 0.0 for n in self.state_names})

    def unpack_state(self, x) -> dict[str, float]:
        x = np.asarray(x, dtype=float).ravel()
        return dict(zip(self.state_names, x))

    @property
    def mass_forcing_function(self) -> ca.Function:
        """(t, x, u, p) -> (M, f), recovered from the DAE residual alg = M z - f (built once)."""
        if self._mf is None:
            S = symbolic(self.dae)
            z = S.sym("z", self.nz)
            t, x = S.sym("t"), S.sym("x", self.nx)
            u, p = S.sym("u", len(self.input_names)), S.sym("p", len(self.parameter_names))
            alg = self.dae(t, x, z, u, p)[1]
            M, f = ca.jacobian(alg, z), -alg  # alg = M z - f is linear in z: both at z = 0
            if S is ca.MX:
                M, f = ca.Function("mf", [t, x, z, u, p], [M, f])(t, x, S.zeros(self.nz), u, p)
            else:
                M, f = ca.substitute([M, f], [z], [S.zeros(self.nz)])
            self._mf = ca.Function("mass_forcing", [t, x, u, p], [M, f])
        return self._mf

    def mass_forcing(self, t, x, u, p):
        """M(q) and f(t, x, u, p) as NumPy arrays."""
        M, f = self.mass_forcing_function(t, x, u, p)
        return np.array(M), np.array(f).ravel()


@checked()
def load_model(variant: str = DEFAULT_VARIANT, model_dir: Path | None = None, check: bool = True) -> Model:
    """Load ``variant`` from a model set, after checking that the set is current.

    Parameters
    ----------
    variant : str
        Variant name, e.g. ``a1-mf`` (Approach 1, Magic Formula) or ``a2-tanh``.
    model_dir : path, optional
        Model set folder; the package's generated/ by default.
    check : bool
        Check the manifest's hashes and CasADi version (default True).
    """
    model_dir = Path(model_dir) if model_dir is not None else default_model_dir()
    manifest = read_manifest(model_dir)
    if variant not in manifest.get("variants", {}):
        raise ModelFileError(
            f"variant {variant!r} is not in {model_dir}; it has {', '.join(manifest.get('variants', {}))}. "
            f"Derive it with `vehicle-eom derive --variant {variant} --out DIR` and pass --generated DIR"
        )
    if check:
        problems = staleness(model_dir, manifest, variant)
        if problems:
            source = manifest.get("model_file", {}).get("path")
            raise ModelFileError(
                f"the model set at {model_dir} is stale: "
                + "; ".join(problems)
                + ". Run `vehicle-eom derive`"
                + (f" --model {source}" if source else "")
                + ("" if model_dir == default_model_dir() else f" --out {model_dir}")
            )
    vdir = model_dir / variant
    try:
        fns = {n: ca.Function.load(str(vdir / f"{n}.casadi")) for n in ("dae", "outputs", "energy")}
    except RuntimeError as err:
        raise ModelFileError(f"cannot read the CasADi functions in {vdir} ({err}); run `vehicle-eom derive`") from err
    return Model(variant, model_dir, manifest, fns["dae"], fns["outputs"], fns["energy"])


def _check_names(names: list[str], known: list[str], what: str, listing: str,
                 descriptions: dict[str, str] | None = None) -> list[str]:  # fmt: skip
    from vehicle_eom.runtime.suggest import did_you_mean

    for n in names:
        if n not in known:
            raise ParameterError(f"{what} {n!r} does not exist" + did_you_mean(n, known, descriptions, listing))
    return names


def model_choices(manifest: dict) -> dict[str, list[str]]:
    """The engine approaches and tyre laws a model set holds (the command line's choices)."""
    specs = [v.get("spec", {}) for v in manifest.get("variants", {}).values()]
    return {
        "approach": sorted({str(s.get("approach")) for s in specs if "approach" in s}),
        "tyre": sorted({str(s.get("tyre")) for s in specs if "tyre" in s}),
    }
