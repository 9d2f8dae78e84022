"""Export a variant as an FMI 2.0 Model Exchange FMU (the README's section on FMUs).

The FMU holds:

- ``modelDescription.xml`` (`description.model_description`);
- ``sources/``: the C code CasADi generates from the variant's functions
  (`functions.fmu_functions`), the FMI wrapper ``fmi2_model.c`` and ``model_data.h``
  with the sizes, names, defaults and start values, enough to build the FMU anywhere:
  ``gcc -shared -fPIC -O2 -ffp-contract=off sources/*.c -lm -o IDENTIFIER.so`` (-O0 for
  the large sources of the mf61 variants, `optimisation_flag`);
- ``binaries/<platform>/IDENTIFIER.so``, built here with the system C compiler.

Start values are those of a scenario (default: the paper's experiment): its parameters,
its inputs at t = 0, its initial speed and the trimmed state there.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import casadi as ca
import numpy as np

from vehicle_eom.runtime.errors import ModelFileError, ParameterError
from vehicle_eom.runtime.files import atomic_path
from vehicle_eom.runtime.fmu.description import Variable, derivative_unit, model_description
from vehicle_eom.runtime.fmu.functions import dependencies, fmu_functions
from vehicle_eom.runtime.integrate import trim
from vehicle_eom.runtime.integrate.compiled import find_compiler
from vehicle_eom.runtime.integrate.plan import default_input
from vehicle_eom.runtime.model import Model

WRAPPER = Path(__file__).with_name("fmi2_model.c")
CFLAGS = ("-shared", "-fPIC", "-ffp-contract=off", "-fvisibility=hidden")
#: generated C up to this size is built at -O2, larger at -O0: gcc -O2 needs about 100 s for the
#: 5.6 MB of an mf61 variant (most of it the trim's Newton step, which runs once) and -O0 15 s
LARGE_SOURCE_BYTES = 2_000_000
SOURCES = ("fmi2_model.c", "functions.c")
#: outputs whose column name is also a parameter's take the name they have in the equations
OUTPUT_NAMES = {"h": "h_rack"}
#: the trim's Newton tolerances are vehicle-eom's own (integrate.trim)
TOLERANCE = 1e-6


class FMUError(ModelFileError):
    """An FMU cannot be written for this variant or on this machine."""


@dataclass(frozen=True)
class FMUInfo:
    """What `export_fmu` wrote: the file, its identifier, GUID and variable counts."""

    path: Path
    identifier: str
    guid: str
    n_states: int
    n_outputs: int
    n_parameters: int
    platform: str

    def __str__(self) -> str:
        return (
            f"{self.path}: FMI 2.0 Model Exchange, {self.n_states} states, {self.n_outputs} outputs, "
            f"{self.n_parameters} parameters, binary for {self.platform}"
        )


def platform_folder() -> str:
    """The FMI 2.0 platform name of this machine (binaries/<name>/)."""
    bits = "64" if sys.maxsize > 2**32 else "32"
    system = platform.system()
    if system == "Linux":
        return "linux" + bits
    if system == "Darwin":
        return "darwin" + bits
    if system == "Windows":
        return "win" + bits
    raise FMUError(f"no FMI 2.0 platform name for {system}; FMUs can be built on Linux, macOS and Windows")


def identifier_of(variant: str) -> str:
    return "vehicle_" + "".join(c if c.isalnum() else "_" for c in variant)


def _c_array(ctype: str, name: str, values) -> str:
    values = list(values)
    if ctype == "double":
        items = [_c_double(v) for v in values]
    elif ctype == "const char *":
        items = ['"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"' for v in values]
    else:
        items = [str(int(v)) for v in values]
    body = ", ".join(items) if items else "0"
    n = max(len(values), 1)
    return f"static const {ctype} {name}[{n}] = {{{body}}};\n"


def _c_double(v: float) -> str:
    v = float(v)
    if np.isposinf(v):
        return "HUGE_VAL"
    if np.isneginf(v):
        return "-HUGE_VAL"
    return repr(v)


def _shared_names(model: Model, ode: ca.Function, x0, u0, p) -> list[str]:
    """Outputs that equal a state of the same name (they are the state, with causality output)."""
    t = 0.37
    rng = np.random.default_rng(1)
    x = np.asarray(x0) + 1e-3 * rng.standard_normal(model.nx)
    y = np.array(ode(t, x, u0, p)[1]).ravel()
    shared = []
    for k, n in enumerate(model.output_names):
        if n in model.state_names:
            if y[k] != x[model.state_names.index(n)]:
                raise FMUError(f"output {n!r} differs from the state of the same name; it needs another FMU name")
            shared.append(n)
    return shared


def export_fmu(
    model: Model,
    out: Path,
    *,
    parameters: np.ndarray,
    inputs0: dict[str, float],
    initial_speed: float,
    stop_time: float = 10.0,
    version: str = "",
    fmi: str = "2",
    kind: str = "me",
) -> FMUInfo:
    """Write ``out`` (.fmu) for ``model`` with the given start values; see the module docstring.

    ``parameters``: packed parameter vector (the tunable parameters' start values);
    ``inputs0``: each driver input's value at t = 0 (gear a whole number of the gearbox; an input
    not given takes its run default, `plan.default_input`).
    """
    out = _checked_target(model, out, fmi, kind)
    cc = find_compiler()
    if cc is None:
        raise FMUError("no C compiler found (tried $CC, gcc, cc, clang): an FMU needs one to build its binary")
    folder = platform_folder()
    ident = identifier_of(model.variant)
    _start_inputs(model, parameters, inputs0)  # checked before the bar starts

    from vehicle_eom.runtime.progress import Stages

    stages = Stages("export-fmu", ["CasADi functions", "trimmed start", "C code", "compiling the binary", "zip"])
    with stages:
        return _export(model, out, parameters, inputs0, initial_speed, stop_time, version, cc, folder, ident, stages)


def _export(model, out, parameters, inputs0, initial_speed, stop_time, version, cc, folder, ident, stages):
    """`export_fmu` after its checks, stage by stage (``stages``: the progress bar)."""
    stages.next()
    u0, gear_u, n_gears = _start_inputs(model, parameters, inputs0)
    functions = fmu_functions(model, ident)
    stages.next()
    ode = functions[0]
    x0, _ = trim.trim_state(model, np.asarray(parameters, float), u0, float(initial_speed), int(u0[gear_u]))
    shared = _shared_names(model, ode, x0, u0, parameters)
    layout = _Layout.of(model, shared, gear_u, n_gears)
    variables = _variables(model, layout, shared, x0, u0, parameters, initial_speed)
    _add_dependencies(model, layout, variables, ode)
    data_h = _model_data_header(model, layout, functions[2].size1_out(0), x0, u0, parameters, initial_speed)
    outputs = [i + 1 for i, v in enumerate(variables) if v.causality == "output"]
    description = _Description(model, ident, variables, outputs, stop_time, version)

    stages.next()
    with tempfile.TemporaryDirectory(prefix="vehicle-eom-fmu-") as tmp:
        tmp = Path(tmp)
        src = tmp / "sources"
        src.mkdir()
        cg = ca.CodeGenerator("functions.c", {"with_header": True})
        for f in functions:
            cg.add(f)
        cg.generate(f"{src}{os.sep}")
        shutil.copyfile(WRAPPER, src / "fmi2_model.c")
        # the GUID: a digest of the C code and the variables, so each different FMU has its own
        text = data_h + (src / "functions.c").read_text() + WRAPPER.read_text()
        digest = hashlib.sha256(text.encode() + description.xml(guid="", probe=True)).digest()
        guid = "{" + str(uuid.UUID(bytes=digest[:16])) + "}"
        (src / "model_data.h").write_text(data_h.replace("@GUID@", guid))
        (tmp / "modelDescription.xml").write_bytes(description.xml(guid=guid))
        suffix = ".dll" if folder.startswith("win") else ".dylib" if folder.startswith("darwin") else ".so"
        binary = tmp / "binaries" / folder / (ident + suffix)
        binary.parent.mkdir(parents=True)
        stages.next()
        build_binary(src, binary, cc)
        stages.next()
        with atomic_path(out) as part:
            _zip(tmp, part)
    n_parameters = sum(1 for v in variables if v.causality == "parameter" and v.vr < layout.vr_v0)
    return FMUInfo(out, ident, guid, model.nx, len(outputs), n_parameters, folder)


def _checked_target(model: Model, out: Path, fmi: str, kind: str) -> Path:
    """``out`` as a Path, if this variant can be written there as the FMU kind asked for."""
    if fmi != "2" or kind != "me":
        raise ParameterError(
            f"--fmi {fmi} --kind {kind}: vehicle-eom writes FMI 2.0 Model Exchange FMUs (--fmi 2 --kind me); "
            "an importer's own solver integrates them"
        )
    if model.variable_dof:
        raise ParameterError(
            f"variant {model.variant} has rolling constraints and mode switches, which an ODE FMU cannot carry; "
            f"export its smooth counterpart {model.variant.removesuffix('-vdof')}"
        )
    out = Path(out)
    if out.suffix != ".fmu":
        raise ParameterError(f"--out {out}: an FMU file name ends in .fmu (e.g. {out.with_suffix('.fmu').name})")
    if out.is_dir():
        raise ParameterError(f"--out {out} is a folder; give a file name such as {out / (model.variant + '.fmu')}")
    return out


def _start_inputs(model: Model, parameters, inputs0: dict[str, float]) -> tuple[np.ndarray, int, int]:
    """(the inputs at t = 0, the gear input's index, the number of gears), checked."""
    names_u = model.input_names
    if "gear" not in names_u:
        raise FMUError(f"variant {model.variant} has no gear input")
    gear_u = names_u.index("gear")
    unknown = sorted(set(inputs0) - set(names_u))
    if unknown:
        raise ParameterError(f"initial inputs {unknown} are not inputs of {model.variant}: {', '.join(names_u)}")
    u0 = np.array([float(inputs0.get(n, default_input(n))) for n in names_u])
    n_gears = sum(1 for n in model.parameter_names if n.startswith("i_g") and n[3:].isdigit())
    gear0 = u0[gear_u]
    if gear0 != int(gear0) or not 1 <= gear0 <= n_gears:
        raise ParameterError(f"gear at t = 0 is {gear0}; use a whole number from 1 to {n_gears}")
    return u0, gear_u, n_gears


@dataclass(frozen=True)
class _Layout:
    """The FMU's variables in value-reference order (see fmi2_model.c): x, der(x), real u, y, p, the rest."""

    nx: int
    gear_u: int
    n_gears: int
    real_u: list  # indices of the real inputs
    out_y: list  # indices of the outputs the FMU reports (not states, inputs or t)
    vr_u: int
    vr_y: int
    vr_p: int
    vr_v0: int

    @classmethod
    def of(cls, model: Model, shared: list[str], gear_u: int, n_gears: int) -> _Layout:
        names_u = model.input_names
        real_u = [k for k, n in enumerate(names_u) if n != "gear"]
        out_y = [k for k, n in enumerate(model.output_names) if n not in shared and n not in names_u and n != "t"]
        vr_u = 2 * model.nx
        vr_y = vr_u + len(real_u)
        vr_p = vr_y + len(out_y)
        return cls(model.nx, gear_u, n_gears, real_u, out_y, vr_u, vr_y, vr_p, vr_p + len(model.parameter_names))


def _unit(u):
    return None if u in (None, "", "-") else u


def _variables(model: Model, lay: _Layout, shared, x0, u0, parameters, initial_speed) -> list[Variable]:
    """The FMU's variables with their start values, in value-reference order."""
    names_u, pn, nx = model.input_names, model.parameter_names, lay.nx
    P = dict(zip(pn, parameters))
    pinfo = {p["name"]: p for p in model.manifest["parameters"]}
    sinfo = {s["name"]: s for s in model.info["states"]}
    uinfo = {s["name"]: s for s in model.info.get("inputs", model.manifest["inputs"])}
    oinfo = {o["name"]: o for o in model.info["outputs"]}
    unit = _unit
    V: list[Variable] = []
    for i, n in enumerate(model.state_names):
        V.append(Variable(n, i, "Real", "output" if n in shared else "local", "continuous", "approx",
                             float(x0[i]), unit(sinfo[n]["unit"]), sinfo[n]["description"]))  # fmt: skip
    for i, n in enumerate(model.state_names):
        d_unit = derivative_unit(unit(sinfo[n]["unit"]))
        V.append(Variable(f"der({n})", nx + i, "Real", "local", "continuous", None, None, d_unit,
                             f"time derivative of {n}", derivative=i + 1))  # fmt: skip
    for j, k in enumerate(lay.real_u):
        n = names_u[k]
        V.append(Variable(n, lay.vr_u + j, "Real", "input", "continuous", None, float(u0[k]),
                             unit(uinfo[n]["unit"]), uinfo[n]["description"]))  # fmt: skip
    for j, k in enumerate(lay.out_y):
        n = model.output_names[k]
        V.append(Variable(OUTPUT_NAMES.get(n, n), lay.vr_y + j, "Real", "output", "continuous", None, None,
                             unit(oinfo[n]["unit"]), oinfo[n]["description"]))  # fmt: skip
    unused = set(model.info.get("unused_parameters", ()))
    for j, n in enumerate(pn):
        if n in unused:  # kept at its default inside; its value reference VR_P + j stays free
            continue
        info = pinfo[n]
        V.append(Variable(n, lay.vr_p + j, "Real", "parameter", "tunable", "exact", float(P[n]),
                             unit(info["unit"]), info["description"], minimum=float(info["low"]),
                             maximum=float(info["high"])))  # fmt: skip
    vr_v0 = lay.vr_v0
    V.append(Variable("initial_speed", vr_v0, "Real", "parameter", "fixed", "exact", float(initial_speed), "m/s",
                         "speed of the trimmed start (used with trim = true)", minimum=0.0))  # fmt: skip
    V.append(Variable("gear", vr_v0 + 1, "Integer", "input", "discrete", None, int(u0[lay.gear_u]), None,
                         uinfo["gear"]["description"], minimum=1, maximum=lay.n_gears))  # fmt: skip
    V.append(Variable("trim", vr_v0 + 2, "Boolean", "parameter", "fixed", "exact", True, None,
                         "start from the trimmed state at initial_speed, the inputs and the parameters when "
                         "initialisation ends (false: from the states' values)"))  # fmt: skip
    return V


def _add_dependencies(model: Model, lay: _Layout, V: list[Variable], ode: ca.Function) -> None:
    """Set the derivatives' and outputs' dependencies; refuse two variables of one name."""
    nx, names_u = lay.nx, model.input_names
    jx, jy = dependencies(model, ode)
    # dependencies: 1-based indices of the knowns (states, then the inputs: real ones, gear)
    known_index = list(range(1, nx + 1))
    u_index = {k: 2 * nx + 1 + j for j, k in enumerate(lay.real_u)}
    u_index[lay.gear_u] = len(V) - 1  # gear, 1-based
    known_index += [u_index[k] for k in range(len(names_u))]
    for i in range(nx):
        V[nx + i].dependencies = [known_index[c] for c in np.flatnonzero(jx[i])]
        if V[i].causality == "output":
            V[i].dependencies = [i + 1]
    first_y = 2 * nx + len(lay.real_u)
    for j, k in enumerate(lay.out_y):
        V[first_y + j].dependencies = [known_index[c] for c in np.flatnonzero(jy[k])]
    seen: dict[str, int] = {}
    for v in V:
        if v.name in seen:
            raise FMUError(f"two FMU variables would be named {v.name!r}; add the output to export.OUTPUT_NAMES")
        seen[v.name] = v.vr


def _model_data_header(model: Model, lay: _Layout, n_w: int, x0, u0, parameters, initial_speed) -> str:
    """model_data.h: sizes, names, defaults and start values (the GUID left as @GUID@)."""
    pn, nx, names_u = model.parameter_names, lay.nx, model.input_names
    pinfo = {p["name"]: p for p in model.manifest["parameters"]}
    ident = identifier_of(model.variant)
    ratio_p = [pn.index(f"i_g{g}") for g in range(1, lay.n_gears + 1)]
    vr_v0 = lay.vr_v0
    header = [
        f"/* {model.variant}: sizes, names, defaults and start values of the FMU (written by vehicle-eom) */\n",
        "#include <math.h>\n",
        f'#define MODEL_IDENTIFIER "{ident}"\n',
        '#define MODEL_GUID "@GUID@"\n',
        f"#define PREFIX {ident}\n#define CAT_(a, b) a##b\n#define CAT(a, b) CAT_(a, b)\n",
        f"#define NX {nx}\n#define NU {len(names_u)}\n#define NUR {len(lay.real_u)}\n#define GEAR_U {lay.gear_u}\n",
        f"#define NP {len(pn)}\n#define NY {len(model.output_names)}\n",
        f"#define NOUT {len(lay.out_y)}\n#define NW {n_w}\n",
        f"#define N_GEARS {lay.n_gears}\n#define I0_P {pn.index('i_0')}\n",
        f"#define VR_X 0\n#define VR_DX {nx}\n#define VR_U {lay.vr_u}\n",
        f"#define VR_Y {lay.vr_y}\n#define VR_P {lay.vr_p}\n",
        f"#define VR_V0 {vr_v0}\n#define VR_GEAR {vr_v0 + 1}\n#define VR_TRIM {vr_v0 + 2}\n",
        f"#define TRIM_ABSTOL {trim.NEWTON_ABSTOL!r}\n#define TRIM_STEPTOL {trim.NEWTON_STEPTOL!r}\n",
        f"#define TRIM_MAX_ITER {trim.NEWTON_MAX_ITER}\n#define V0_START {float(initial_speed)!r}\n",
        _c_array("int", "U_REAL", lay.real_u),
        _c_array("int", "OUT_Y", lay.out_y),
        _c_array("int", "GEAR_RATIO_P", ratio_p),
        _c_array("double", "P_DEFAULT", parameters),
        _c_array("double", "P_LOW", [float(pinfo[n]["low"]) for n in pn]),
        _c_array("double", "P_HIGH", [float(pinfo[n]["high"]) for n in pn]),
        _c_array("int", "P_STRICT_LOW", [bool(pinfo[n].get("strict_low")) for n in pn]),
        _c_array("const char *", "P_NAME", pn),
        _c_array("const char *", "P_UNIT", [pinfo[n]["unit"] for n in pn]),
        _c_array("const char *", "X_NAME", model.state_names),
        _c_array("double", "X_START", x0),
        _c_array("double", "U_START", u0),
    ]
    return "".join(header)


@dataclass(frozen=True)
class _Description:
    """What modelDescription.xml says, given its GUID."""

    model: Model
    identifier: str
    variables: list
    outputs: list
    stop_time: float
    version: str

    def xml(self, guid: str, probe: bool = False) -> bytes:
        """The XML; ``probe``: without description and tool (the form the GUID digests)."""
        m, nx = self.model, self.model.nx
        return model_description(
            model_name=m.variant,
            identifier=self.identifier,
            guid=guid,
            description=""
            if probe
            else f"vehicle-eom {m.variant}: 12-DOF vehicle model with transient engine "
            f"torque (approach {m.spec.get('approach')}, tyre {m.spec.get('tyre')})",
            tool="" if probe else f"vehicle-eom {self.version}".strip(),
            generated=None if probe else generation_time(),
            variables=self.variables,
            outputs=self.outputs,
            derivatives=list(range(nx + 1, 2 * nx + 1)),
            initial_unknowns=sorted(set(range(1, 2 * nx + 1)) | set(self.outputs)),
            sources=list(SOURCES),
            stop_time=self.stop_time,
            tolerance=TOLERANCE,
        )


def generation_time() -> str:
    """The FMU's generationDateAndTime: ISO 8601 UTC to the second, ``$SOURCE_DATE_EPOCH`` where
    set (the reproducible-builds convention: the same sources then give the same FMU), else now."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    try:
        when = datetime.fromtimestamp(int(epoch), UTC) if epoch else datetime.now(UTC)
    except (ValueError, OverflowError, OSError):
        raise FMUError(f"SOURCE_DATE_EPOCH={epoch!r} is not a time in seconds since 1970; unset it or give "
                       "e.g. SOURCE_DATE_EPOCH=1767225600") from None  # fmt: skip
    return when.strftime("%Y-%m-%dT%H:%M:%SZ")


def optimisation_flag(sources: Path) -> str:
    """-O2, or -O0 for generated C larger than `LARGE_SOURCE_BYTES` (the README's FMU section)."""
    size = sum((sources / s).stat().st_size for s in SOURCES)
    return "-O0" if size > LARGE_SOURCE_BYTES else "-O2"


def build_binary(sources: Path, binary: Path, cc: str | None = None) -> None:
    """Compile an FMU's sources/ into ``binary`` (the command the README shows)."""
    cc = cc or find_compiler()
    cmd = [cc, *CFLAGS, optimisation_flag(sources), *[str(sources / s) for s in SOURCES], "-o", str(binary), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FMUError(f"building the FMU's binary failed ({' '.join(cmd)}):\n{proc.stderr[-2000:]}")


def _zip(folder: Path, target: Path) -> None:
    """A zip of ``folder`` with fixed timestamps and order (the same FMU gives the same bytes)."""
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                info = zipfile.ZipInfo(path.relative_to(folder).as_posix(), date_time=(2020, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                zf.writestr(info, path.read_bytes())
