"""From tyre property files to the model's parameters: what a .tir file sets in the mf61 variants.

The mf61 variants carry every Magic Formula coefficient as a parameter per axle,
``front.NAME`` and ``rear.NAME`` (derive/tyre_parameters.py): NAME each of
``mf61.COEFFICIENTS``, the relaxation coefficients (`RELAXATION`), ``INFLPRES``, ``side``
(+1 a left tyre's coefficients, -1 a right one's: [MODEL] TYRESIDE, swapped by a negative
USE_MODE), ``pac2002`` (0 the MF 6.1/6.2 camber terms, 1 PAC2002's), and the vehicle's own
``camber`` and ``camber_gain``, which no tyre file sets. `tyre_setup` maps a file
(read by runtime/inputs/tir.py, SI units) to those names, so that one derived variant
evaluates either format on either side:

- MF 6.1/6.2: the file's coefficients; PAC2002's camber scalings LGAX, LGAY, LGAZ are 1 and
  its lateral camber shift PHY3 is 0, which makes PAC2002's camber terms of derive/mf61.py
  those of MF 6.1 whatever the weight. INFLPRES is the file's (or NOMPRES).
- PAC2002: the file's coefficients and the values its equations amount to for what it does
  not have (``mf61.PAC2002_ABSENT``: no pressure terms, no camber stiffness PKY6-7, ...),
  except NOMPRES: the equations divide by it, so NOMPRES = INFLPRES > 0 (the file's
  INFLPRES if it has one, else `PAC2002_PRESSURE`), which makes dpi = 0 exactly.
- Relaxation: PTX1-3, PTY1-2 and their scalings LSGKP, LSGAL (``mf61.RELAXATION``, the
  relaxation lengths of PAC2002's form) as the file has them; where it has none, the
  ExternData sample's (runtime/inputs/tyres/), each named in the notes. An MF 6.x file's
  [STRUCTURAL] stiffnesses are not used (README: "Tyres from property files").

``rear`` defaults to ``front``. Everything else of a file stays in `TyreSetup`: its
ranges (for the range warnings of a run, runtime/tyre_ranges.py) and its notes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from vehicle_eom.derive import mf61
from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.inputs.tir import TirFile, read_tir

AXLES = ("front", "rear")
#: relaxation coefficients (PTX*, PTY* with their scaling factors LSGKP, LSGAL)
RELAXATION = mf61.RELAXATION
#: the per-axle parameters a tyre file never sets: the vehicle's static camber and camber gain
VEHICLE = ("camber", "camber_gain")
#: the per-axle switches: the side the coefficients describe and the camber terms' format
SWITCHES = ("side", "pac2002")
#: NOMPRES = INFLPRES of a PAC2002 file that states neither (Pa): any value > 0 gives dpi = 0
PAC2002_PRESSURE = 2.0e5
#: the file whose relaxation coefficients a file without them takes (the mf61 variants' defaults)
DEFAULT_FILE = Path(__file__).resolve().parent / "tyres" / "externdata_sample_225_50R17.tir"


@dataclass(frozen=True)
class TyreSetup:
    """The tyres of a car from their files: parameter values by name, and what else the files say.

    Attributes
    ----------
    values : dict
        ``front.NAME`` / ``rear.NAME`` -> value in SI units (the model's parameter names).
    files : dict
        Axle -> the file's path.
    tyres : dict
        Axle -> the `TirFile` read.
    notes : tuple of str
        Per axle, the defaults used and what the file has that the model does not use.
    """

    values: dict
    files: dict
    tyres: dict = field(repr=False)
    notes: tuple = ()

    def ranges(self, axle: str) -> dict:
        """The file's ranges of ``axle`` (``TirFile.ranges``: load, pressure, slip_ratio, slip_angle, camber)."""
        return dict(self.tyres[axle].ranges)


@lru_cache(maxsize=1)
def _default_relaxation() -> dict[str, float]:
    values = read_tir(DEFAULT_FILE).values
    return {n: values.get(n, 1.0) for n in RELAXATION}


def _as_tir(source) -> TirFile:
    if isinstance(source, TirFile):
        return source
    if isinstance(source, (str, Path)):
        return read_tir(source)
    raise ParameterError(f"a tyre must be a .tir file (a path), got {type(source).__name__}")


def axle_parameters(tir: TirFile) -> tuple[dict[str, float], list[str]]:
    """One file's values of the per-axle names (without the axle's prefix), and its notes."""
    c = dict(tir.coefficients)
    notes = []
    if tir.fmt == mf61.PAC2002:
        pressure = tir.values.get("INFLPRES", tir.values.get("NOMPRES", PAC2002_PRESSURE))
        c.update(mf61.PAC2002_ABSENT)
        c["NOMPRES"] = pressure
        notes.append(f"PAC2002 has no pressure terms: NOMPRES = INFLPRES = {pressure:g} Pa, so dpi = 0")
        out = {**c, "INFLPRES": pressure, "pac2002": 1.0}
    else:
        c.update(mf61.MF61_NEUTRAL)  # LGAX = LGAY = LGAZ = 1, PHY3 = 0: PAC2002's camber terms as MF 6.1's
        out = {**c, "INFLPRES": float(tir.inflation_pressure), "pac2002": 0.0}
    out["side"] = 1.0 if tir.side == "left" else -1.0
    missing = [n for n in RELAXATION if n not in tir.values]
    defaults = _default_relaxation()
    for n in RELAXATION:
        out[n] = tir.values.get(n, defaults[n])
    if missing:
        shown = ", ".join(f"{n} = {defaults[n]:g}" for n in missing)
        notes.append(f"no relaxation coefficients {', '.join(missing)} in the file; taken from {DEFAULT_FILE.name}: "
                     f"{shown}")  # fmt: skip
    return {k: float(v) for k, v in out.items()}, notes


def tyre_setup(front, rear=None) -> TyreSetup:
    """The parameters and notes of the tyres ``front`` and ``rear`` (paths or `TirFile`; rear defaults to front)."""
    tyres = {"front": _as_tir(front)}
    tyres["rear"] = tyres["front"] if rear is None else _as_tir(rear)
    values, notes = {}, []
    for axle in AXLES:
        tir = tyres[axle]
        own, own_notes = axle_parameters(tir)
        values.update({f"{axle}.{k}": v for k, v in own.items()})
        # the relaxation coefficients are parameters here: the -relax variants use them
        kept = [n for n in tir.notes if not n.startswith("not used, relaxation")]
        notes += [f"{axle} ({tir.path.name}): {n}" for n in [*kept, *own_notes]]
    return TyreSetup(values, {a: tyres[a].path for a in AXLES}, tyres, tuple(notes))


@checked(front=("path", TirFile), rear=("path", TirFile, None))
def tyre_parameters(front, rear=None) -> dict[str, float]:
    """``front.NAME`` / ``rear.NAME`` -> value of the tyre files ``front`` and ``rear`` (rear defaults to front).

    Parameters
    ----------
    front, rear : str, Path or TirFile
        Tyre property files (MF 6.1, 6.2 or PAC2002; runtime/inputs/tir.py).

    Returns
    -------
    dict
        Every per-axle parameter a file sets (see the module docstring), SI units.
    """
    return dict(tyre_setup(front, rear).values)


def left_out_of_rankings(values: dict[str, float]) -> dict[str, str]:
    """The tyre parameters a ranking leaves out unless named (``--free``), with the reason: the
    switches ``side`` and ``pac2002`` (a choice of equations, not a quantity), and every
    coefficient at zero, a term the file's fit does not use (the normalised derivative of a
    term at zero says how the model would move if the tyre had it, not what moves the car)."""
    coefficients = set(mf61.COEFFICIENTS) | set(RELAXATION)
    out = {}
    for name, value in values.items():
        axle, _, key = name.partition(".")
        if axle not in AXLES:
            continue
        if key in SWITCHES:
            out[name] = "tyre switch"
        elif key in coefficients and value == 0:
            out[name] = "tyre coefficient at zero"
    return out


def uses_tyre_files(model) -> bool:
    """Whether a loaded variant's equations use the tyre parameters (the mf61 variants): the
    parameter vector is the model set's, so a variant without the tyre declares them unused."""
    return "front.FNOMIN" in model.parameter_names and "front.FNOMIN" not in model.info.get("unused_parameters", ())


def for_model(setup: TyreSetup, model) -> dict[str, float]:
    """The values of ``setup`` for the model (a loaded variant); a ParameterError if it does not
    use tyre files, or declares a per-axle tyre parameter the files do not set (other than the
    car's camber and camber_gain)."""
    names = set(model.parameter_names)
    if not uses_tyre_files(model):
        raise ParameterError("tyre files (--tir, [tyres]) need a variant with the mf61 tyre (--tyre mf61)")
    declared = {n for n in names if n.split(".", 1)[0] in AXLES and n.split(".", 1)[1] not in VEHICLE}
    unset = sorted(declared - set(setup.values))
    if unset:
        raise ParameterError(f"the tyre files set no value of {', '.join(unset[:6])}: this model set's mf61 variant "
                             "declares parameters runtime/inputs/tyre_params.py does not map")  # fmt: skip
    return {n: v for n, v in setup.values.items() if n in names}
