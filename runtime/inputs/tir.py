"""Tyre property files (.tir): Magic Formula 6.1/6.2 (FITTYP 61, 62) and PAC2002.

A .tir file is a sequence of ``[SECTION]`` headers and ``KEY = value`` lines; ``$`` starts
a comment (also after a value), a line starting with ``!`` is a comment, strings are
quoted. ``read_tir`` reads [UNITS], [MODEL] (FITTYP, PROPERTY_FILE_FORMAT, USE_MODE,
VXLOW, LONGVL, TYRESIDE), [DIMENSION], [OPERATING_CONDITIONS], [INERTIA], [VERTICAL],
[STRUCTURAL], the *_RANGE sections, [SCALING_COEFFICIENTS] and every *_COEFFICIENTS
section (the key tables are in ``tir_keys``), converts every value from the file's
[UNITS] to SI (the Magic Formula coefficients are dimensionless and stay as they are),
and supplies each coefficient the equations (derive/mf61.py) read: from the file, or a
documented default (scaling factors 1, other coefficients 0; PAC2002's fixed PKY4 = 2 and
QSY7 = 1), every default named in ``TirFile.notes``. What a file holds that the equations
do not use (turn slip, belt dynamics, relaxation lengths, ...) is listed once there too.

The text is decoded as its byte-order mark or a ``$ coding: NAME`` comment in its first two
lines says, else as UTF-8, else as Windows-1252, and split into lines at \\n and \\r\\n only.

A file that cannot be read raises one ``TyreFileError`` naming the file, the line and the
key: a missing coefficient the equations need, a value that is not a finite number, an
unknown FITTYP, a section or key out of place (with the closest known name), a value the
equations divide by out of its range, or forces over the file's own ranges that are not
finite or not plausible (tir_check.py).
"""

from __future__ import annotations

import codecs
import difflib
import math
import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from vehicle_eom.derive import mf61
from vehicle_eom.runtime.errors import TyreFileError
from vehicle_eom.runtime.files import read_bytes
from vehicle_eom.runtime.inputs import tir_check
from vehicle_eom.runtime.inputs import tir_keys as K

#: keys whose value is text, not a number
STRING_KEYS = frozenset(
    ("FILE_TYPE", "FILE_FORMAT", "PROPERTY_FILE_FORMAT", "TYRESIDE", "MESSAGES", "CONTACT_MODEL", "FUNCTION_NAME",
     "TYPE", "MF_VERSION")
)  # fmt: skip
PRESSURE_KEYS = frozenset(("INFLPRES", "NOMPRES", "PRESMIN", "PRESMAX", "IP", "IP_NOM"))
_KEY_SECTIONS: dict[str, tuple[str, ...]] = {}
for _section, _keys in K.SECTIONS.items():
    for _key in _keys:
        _KEY_SECTIONS.setdefault(_key, ())
        _KEY_SECTIONS[_key] += (_section,)


@dataclass(frozen=True)
class Entry:
    """One ``KEY = value`` line as written: its section, line number and raw value."""

    section: str
    line: int
    raw: str
    quoted: bool


@dataclass(frozen=True)
class TirFile:
    """A tyre property file read into SI units.

    Attributes
    ----------
    path : Path
    fmt : str
        ``"MF61"`` (FITTYP 61 or 62) or ``"PAC2002"``: which equations of derive/mf61.py apply.
    side : str
        ``"left"`` or ``"right"``: the side the coefficients describe ([MODEL] TYRESIDE,
        swapped by a negative USE_MODE).
    coefficients : dict
        Every name of ``mf61.coefficient_names(fmt)`` -> value in SI units.
    values : dict
        Every numeric key of the file -> value in SI units.
    strings : dict
        Every text key of the file -> its text.
    ranges : dict
        ``"load"`` (N), ``"pressure"`` (Pa), ``"slip_ratio"`` (-), ``"slip_angle"``, ``"camber"``
        (rad) -> (min, max), as far as the file states them.
    notes : tuple of str
        Defaults used and what the file has that the equations do not use.
    """

    path: Path
    fmt: str
    side: str
    coefficients: dict
    values: dict
    strings: dict
    ranges: dict
    notes: tuple
    fittyp: int | None = None
    use_mode: int | None = None
    lines: dict = field(default_factory=dict, repr=False)
    raw: dict = field(default_factory=dict, repr=False)

    @property
    def inflation_pressure(self) -> float | None:
        """INFLPRES (or IP) in Pa: the pressure a run uses unless told otherwise; None for PAC2002."""
        if self.fmt == mf61.PAC2002:
            return None
        return self.values.get("INFLPRES", self.values.get("IP", self.coefficients["NOMPRES"]))


def _fail(path, line, key, message) -> TyreFileError:
    where = f"{path}:{line}" if line else str(path)
    return TyreFileError(f"{where}: {key}: {message}")


def _closest(name: str, known) -> str:
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f"; did you mean {match[0]}?" if match else ""


#: byte-order marks and their encodings (UTF-32's first: its LE mark starts with UTF-16's)
_BOMS = ((codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"), (codecs.BOM_UTF8, "utf-8-sig"),
         (codecs.BOM_UTF16_LE, "utf-16"), (codecs.BOM_UTF16_BE, "utf-16"))  # fmt: skip
#: an encoding declared in a comment of the first two lines, as Python's: ``$ coding: cp1252``
_CODING = re.compile(rb"^[ \t\f]*[$!].*?coding[:=][ \t]*([-\w.]+)")


def _declared_encoding(path: Path, data: bytes) -> str | None:
    for number, line in enumerate(data.split(b"\n", 2)[:2], start=1):
        match = _CODING.match(line)
        if match:
            name = match.group(1).decode("ascii")
            try:
                return codecs.lookup(name).name
            except LookupError:
                raise _fail(path, number, "coding", f"unknown encoding {name!r}; write e.g. "
                            "'$ coding: utf-8' or '$ coding: cp1252'") from None  # fmt: skip
    return None


def _decode(path: Path) -> str:
    """The file's text: in the encoding of its byte-order mark, else of a ``coding:`` comment
    in its first two lines, else UTF-8, else Windows-1252 (vendors' files), else Latin-1
    (every byte a character: the keys are ASCII either way)."""
    data = read_bytes(path, "tyre property file", TyreFileError)
    declared = next((enc for bom, enc in _BOMS if data.startswith(bom)), None) or _declared_encoding(path, data)
    for encoding in (declared,) if declared else ("utf-8", "cp1252", "latin-1"):
        try:
            return data.decode(encoding)
        except UnicodeDecodeError as err:
            if declared:
                line = data.count(b"\n", 0, err.start) + 1
                raise _fail(path, line, "coding", f"byte {data[err.start]:#04x} is not {declared} text, as the "
                            "file declares; save it in that encoding or change the declaration") from None  # fmt: skip
    raise AssertionError("latin-1 decodes every byte")  # pragma: no cover


def split_lines(text: str) -> list[str]:
    """The lines of ``text``, split at \\n or \\r\\n only (a file of old Mac line ends at \\r).

    Not ``str.splitlines``: that also splits at \\x85 (Windows-1252's ellipsis read as
    Latin-1), \\x0b, \\x0c, \\u2028 and others a comment may hold, and every later line
    number would be off.
    """
    if "\n" not in text and "\r" in text:
        lines = text.split("\r")
    else:
        lines = [line.removesuffix("\r") for line in text.split("\n")]
    if lines and not lines[-1]:
        lines.pop()  # the end of the last line
    return lines


def _split_value(text: str) -> tuple[str, bool]:
    """The value of ``= ...`` without its comment, and whether it was quoted."""
    text = text.strip()
    if text[:1] in "'\"":
        end = text.find(text[0], 1)
        return (text[1:end] if end > 0 else text[1:]).strip(), True
    for mark in ("$", "!"):
        text = text.split(mark, 1)[0]
    return text.strip(), False


def _section_header(path, number, stripped, notes) -> str:
    name = stripped[1 : stripped.find("]")].strip().upper() if "]" in stripped else ""
    if not name:
        raise _fail(path, number, stripped, "a section header must read [NAME]")
    if name not in K.SECTIONS and name not in K.TABLE_SECTIONS:
        known = list(K.SECTIONS) + list(K.TABLE_SECTIONS)
        raise _fail(path, number, f"[{name}]", f"unknown section{_closest(name, known)}")
    if name in K.TABLE_SECTIONS:
        notes.append(f"[{name}] (line {number}) is a table the Magic Formula does not use; not read")
    return name


def _check_key(path, number, section, key, vendor) -> bool:
    """True to keep the key; raises for a key out of place or unknown in a strict section; keeps
    any other unknown key in ``vendor`` (section -> [(key, line)]): a vendor's extra key, or a
    misspelled one (`_misspelled`)."""
    if key in K.SECTIONS[section]:
        return True
    if key in _KEY_SECTIONS:
        home = " or ".join(f"[{s}]" for s in _KEY_SECTIONS[key])
        raise _fail(path, number, key, f"belongs in {home}, not in [{section}]; move the line there")
    if section in K.STRICT_SECTIONS:
        raise _fail(path, number, key, f"unknown key in [{section}]{_closest(key, K.SECTIONS[section])}")
    vendor.setdefault(section, []).append((key, number))
    return False


def parse_entries(lines: list[str], path) -> tuple[dict[str, Entry], dict[str, Entry], dict[str, int], list[str]]:
    """The file's ``KEY = value`` lines (`split_lines`) by key, those of [UNITS], the line of each
    section header, and notes."""
    entries: dict[str, Entry] = {}
    units: dict[str, Entry] = {}
    headers: dict[str, int] = {}
    notes: list[str] = []
    vendor: dict[str, list[tuple[str, int]]] = {}
    section = None
    for number, line in enumerate(lines, start=1):
        stripped = line.strip()
        if not stripped or stripped[0] in "$!":
            continue
        if stripped.startswith("["):
            section = _section_header(path, number, stripped, notes)
            headers.setdefault(section, number)
            continue
        if section in K.TABLE_SECTIONS:
            continue
        if "=" not in stripped:
            raise _fail(path, number, stripped.split()[0], "expected KEY = value")
        key, _, rest = stripped.partition("=")
        key = key.strip().upper()
        if section is None:
            raise _fail(path, number, key, "comes before any [SECTION] header")
        if not _check_key(path, number, section, key, vendor):
            continue
        raw, quoted = _split_value(rest)
        target = units if section == "UNITS" else entries  # [UNITS] MASS is not [INERTIA] MASS
        if key in target:
            raise _fail(path, number, key, f"given twice (lines {target[key].line} and {number}); keep one")
        target[key] = Entry(section, number, raw, quoted)
    for section, keys in vendor.items():
        i = _misspelled([k for k, _ in keys], K.SECTIONS[section])
        if i is not None:
            key, number = keys[i]
            raise _fail(path, number, key, f"unknown key in [{section}]{_closest(key, K.SECTIONS[section])}")
    return entries, units, headers, notes + [_vendor_note(section, keys) for section, keys in vendor.items()]


#: how close (difflib's ratio) an unknown key must be to a known one to be taken as misspelled
MISSPELLED = 0.85


def _misspelled(names: list[str], known, cutoff: float = MISSPELLED) -> int | None:
    """The index of the first of ``names`` within ``cutoff`` of a ``known`` name (as
    ``difflib.get_close_matches``), or None.

    In one pass over all names (a vendor's file may hold 100,000 keys): difflib's upper bound
    ``quick_ratio`` (2 * the characters in common / the sum of the lengths) is computed with
    NumPy from character counts, and ``ratio`` only for the pairs that pass it.
    """
    ascii_ = [i for i, n in enumerate(names) if n.isascii() and len(n) < 256]
    others = [i for i in range(len(names)) if not names[i].isascii() or len(names[i]) >= 256]
    hits = [i for i in others if difflib.get_close_matches(names[i], known, n=1, cutoff=cutoff)]
    if ascii_:
        lengths = np.array([len(names[i]) for i in ascii_])
        codes = np.frombuffer("".join(names[i] for i in ascii_).encode("ascii"), dtype=np.uint8)
        rows = np.repeat(np.arange(len(ascii_)), lengths)
        counts = np.bincount(rows * 128 + codes, minlength=len(ascii_) * 128).reshape(len(ascii_), 128)
        counts = counts.astype(np.uint8)
        for k in known:
            ck = np.bincount(np.frombuffer(k.encode("ascii"), dtype=np.uint8), minlength=128).astype(np.uint8)
            total = lengths + len(k)
            common = np.minimum(counts, ck).sum(axis=1)
            near = (2.0 * np.minimum(lengths, len(k)) / total >= cutoff) & (2.0 * common / total >= cutoff)
            for j in np.flatnonzero(near):
                if difflib.SequenceMatcher(None, k, names[ascii_[j]]).ratio() >= cutoff:
                    hits.append(ascii_[j])
    return min(hits, default=None)


#: how many of a section's unknown keys a note names
SHOWN_KEYS = 8


def _vendor_note(section: str, keys: list[tuple[str, int]]) -> str:
    """One note for a section's keys this reader does not know (a vendor's extras)."""
    shown = ", ".join(f"{k} (line {n})" for k, n in keys[:SHOWN_KEYS])
    more = f" and {len(keys) - SHOWN_KEYS} more" if len(keys) > SHOWN_KEYS else ""
    what = "is not a key" if len(keys) == 1 else "are not keys"
    return f"[{section}] {shown}{more} {what} this reader knows; not read"


def _unit_factors(path, units: dict[str, Entry]) -> tuple[dict[str, float], list[str]]:
    entries = units
    factors, notes = {}, []
    for quantity, names in K.UNIT_NAMES.items():
        e = entries.get(quantity)
        if e is None:
            if quantity != "PRESSURE":
                factors[quantity] = 1.0
                notes.append(f"[UNITS] has no {quantity}; SI assumed")
            continue
        unit = e.raw.strip().lower()
        if unit not in names:
            raise _fail(path, e.line, quantity, f"unknown unit {e.raw!r}{_closest(unit, names)}")
        factors[quantity] = names[unit]
    if "PRESSURE" not in entries:  # a pressure is a force per area of the file's units
        factors["PRESSURE"] = factors["FORCE"] / factors["LENGTH"] ** 2
    return factors, notes


def _si_factor(key: str, f: dict[str, float]) -> float:
    if key in PRESSURE_KEYS:
        return f["PRESSURE"]
    L, F, M, T, A = K.DIMENSIONS.get(key, (0, 0, 0, 0, 0))
    return f["LENGTH"] ** L * f["FORCE"] ** F * f["MASS"] ** M * f["TIME"] ** T * f["ANGLE"] ** A


def convert(path, entries: dict[str, Entry], factors: dict[str, float]) -> tuple[dict, dict]:
    """Numbers in SI units and the text values, by key."""
    values, strings = {}, {}
    for key, e in entries.items():
        if key in STRING_KEYS:
            strings[key] = e.raw
            continue
        try:
            number = float(e.raw.replace("D", "E").replace("d", "e"))
        except ValueError:
            raise _fail(path, e.line, key, f"{e.raw!r} is not a number") from None
        value = number * _si_factor(key, factors)
        if not math.isfinite(value):
            said = "is not a finite number" if not math.isfinite(number) else "overflows in SI units"
            raise _fail(path, e.line, key, f"{e.raw!r} {said}; write the value as a finite number "
                        "(0 for a term the fit does not use)")  # fmt: skip
        values[key] = value
    return values, strings


def _format(path, entries, values, headers) -> tuple[str, int | None, list[str]]:
    pff = entries.get("PROPERTY_FILE_FORMAT")
    if pff is not None and pff.raw.strip().upper() == "PAC2002":
        return mf61.PAC2002, None, []
    fit = entries.get("FITTYP")
    if fit is None:
        said = f" (PROPERTY_FILE_FORMAT is {pff.raw!r})" if pff is not None else ""
        line = pff.line if pff is not None else headers.get("MODEL")
        raise _fail(path, line, "FITTYP", f"missing in [MODEL]{said}; this reader knows FITTYP = 61 or 62 "
                    "(MF 6.1, 6.2) and PROPERTY_FILE_FORMAT = 'PAC2002'")  # fmt: skip
    n = values["FITTYP"]
    if n not in (61, 62):
        raise _fail(path, fit.line, "FITTYP", f"unknown FITTYP {fit.raw}; this reader knows 61 and 62 (MF 6.1, 6.2) "
                    "and PAC2002 files (PROPERTY_FILE_FORMAT = 'PAC2002')")  # fmt: skip
    notes = ["FITTYP 62: read with the MF 6.1 equations (6.2's extras are not modelled)"] if n == 62 else []
    return mf61.MF61, int(n), notes


def _side(path, entries, values) -> tuple[str, int | None, list[str]]:
    notes = []
    e = entries.get("TYRESIDE")
    if e is None:
        side = "left"
        notes.append("[MODEL] has no TYRESIDE; the coefficients are taken as a left tyre's (MF-Tyre's default)")
    else:
        side = e.raw.strip().lower()
        if side not in ("left", "right"):
            raise _fail(path, e.line, "TYRESIDE", f"{e.raw!r} is not a side{_closest(side, ('left', 'right'))} "
                        "(LEFT or RIGHT)")  # fmt: skip
    use_mode = values.get("USE_MODE")
    if use_mode is not None and use_mode < 0:
        side = "right" if side == "left" else "left"
        notes.append(f"USE_MODE = {use_mode:g} < 0 mirrors the tyre: its coefficients describe a {side} tyre")
    if use_mode is not None:
        notes.append(f"USE_MODE = {use_mode:g} is not used: forces are always the combined-slip steady state "
                     "(relaxation comes with the model's relaxation variant)")  # fmt: skip
    return side, (None if use_mode is None else int(use_mode)), notes


def _home(key: str) -> str:
    return _KEY_SECTIONS.get(key, ("OPERATING_CONDITIONS",))[0]


def coefficients(path, fmt, values, headers, n_lines) -> tuple[dict, list[str]]:
    """Each coefficient ``mf61.coefficient_names(fmt)`` reads: the file's, or a default (noted)."""
    required = K.REQUIRED + (K.REQUIRED_MF61 if fmt == mf61.MF61 else ())
    for key in required:
        if key not in values:
            section = _home(key)
            line = headers.get(section, n_lines)
            where = f"[{section}]" if section in headers else f"a [{section}] section (the file has none)"
            raise _fail(path, line, key, f"missing: the Magic Formula needs it; add it to {where}")
    coeffs, as_one, as_zero, fixed = {}, [], [], []
    for name in mf61.coefficient_names(fmt):
        if name in values:
            coeffs[name] = values[name]
        elif fmt == mf61.PAC2002 and name in K.PAC2002_FIXED:
            coeffs[name] = K.PAC2002_FIXED[name]
            fixed.append(f"{name} = {K.PAC2002_FIXED[name]:g}")
        elif name in K.DEFAULT_ONE:
            coeffs[name] = 1.0
            as_one.append(name)
        else:
            coeffs[name] = 0.0
            as_zero.append(name)
    notes = []
    if fixed:
        notes.append(f"PAC2002 fixes {', '.join(fixed)} (coefficients in MF 6.1)")
    if as_one:
        notes.append(f"not in the file, taken as 1: {', '.join(as_one)}")
    if as_zero:
        notes.append(f"not in the file, taken as 0: {', '.join(as_zero)}")
    return coeffs, notes


def _unused_notes(fmt, values) -> list[str]:
    notes = []
    for what, keys in K.UNUSED.items():
        present = [k for k in dict.fromkeys(keys) if k in values]
        if present:
            notes.append(f"not used, {what}: {', '.join(present)}")
    other = mf61.MF61_ABSENT if fmt == mf61.MF61 else tuple(mf61.PAC2002_ABSENT)
    present = [k for k in other if k in values and (fmt == mf61.MF61 or values[k] != mf61.PAC2002_ABSENT[k])]
    if present:
        label = "PAC2002/MF 5.2 terms, not in MF 6.1's equations" if fmt == mf61.MF61 else "not in PAC2002's equations"
        notes.append(f"not used, {label}: {', '.join(present)}")
    return notes


def _ranges(values) -> dict:
    pairs = {"load": ("FZMIN", "FZMAX"), "pressure": ("PRESMIN", "PRESMAX"), "slip_ratio": ("KPUMIN", "KPUMAX"),
             "slip_angle": ("ALPMIN", "ALPMAX"), "camber": ("CAMMIN", "CAMMAX")}  # fmt: skip
    return {name: (values[lo], values[hi]) for name, (lo, hi) in pairs.items() if lo in values and hi in values}


def read_tir(path, *, check: bool = True) -> TirFile:
    """Read a .tir file (MF 6.1, 6.2 or PAC2002) into SI units; see the module docstring.

    Parameters
    ----------
    path : str or Path
        The file.
    check : bool
        Also evaluate the tyre over the file's own ranges (`tir_check.check_forces`): its
        forces must be finite and plausible. The values are always checked.

    Raises
    ------
    TyreFileError
        One line naming the file, the line and the key, and what to change.
    """
    path = Path(path)
    lines = split_lines(_decode(path))
    entries, units, headers, notes = parse_entries(lines, path)
    factors, unit_notes = _unit_factors(path, units)
    values, strings = convert(path, entries, factors)
    fmt, fittyp, format_notes = _format(path, entries, values, headers)
    side, use_mode, side_notes = _side(path, entries, values)
    coeffs, default_notes = coefficients(path, fmt, values, headers, len(lines))
    all_notes = unit_notes + format_notes + side_notes + default_notes + _unused_notes(fmt, values) + notes
    tir = TirFile(
        path=path,
        fmt=fmt,
        side=side,
        coefficients=coeffs,
        values=values,
        strings=strings,
        ranges=_ranges(values),
        notes=tuple(all_notes),
        fittyp=fittyp,
        use_mode=use_mode,
        lines={k: e.line for k, e in entries.items()},
        raw={k: e.raw for k, e in entries.items()},
    )
    tir_check.check_values(tir)
    if check:
        tir_check.check_forces(tir, sample_coefficients)
    return tir


@lru_cache(maxsize=2)
def sample_coefficients(fmt: str) -> dict:
    """The coefficients of the shipped sample file of format ``fmt`` (`tir_check.REFERENCE`)."""
    return dict(read_tir(tir_check.SAMPLE_DIR / tir_check.REFERENCE[fmt], check=False).coefficients)
