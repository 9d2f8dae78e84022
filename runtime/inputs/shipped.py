"""The tyre property files shipped with the package, chosen by name.

``--tir externdata_sample_225_50R17`` (``tir="externdata_sample_225_50R17"``) is the file
runtime/inputs/tyres/externdata_sample_225_50R17.tir; the name may carry its ``.tir``. A
path that exists always wins over a name, so a file of one's own is never shadowed. A
name that is neither raises a `TyreFileError` with the closest shipped names.
"""

from __future__ import annotations

from pathlib import Path

from vehicle_eom.runtime.errors import TyreFileError

TYRES_DIR = Path(__file__).resolve().parent / "tyres"


def shipped_tyres() -> dict[str, Path]:
    """Name (the file's stem) -> path of every shipped .tir file, sorted by name."""
    return {p.stem: p for p in sorted(TYRES_DIR.glob("*.tir"))}


def is_name(text) -> bool:
    """Whether ``text`` reads as a bare name (no folder part), which may name a shipped file."""
    return isinstance(text, (str, Path)) and str(text).strip() != "" and Path(str(text)).name == str(text)


def shipped_tyre(name) -> Path | None:
    """The shipped file of ``name`` (with or without ``.tir``), or None."""
    if not is_name(name):
        return None
    stem = str(name).removesuffix(".tir")
    return shipped_tyres().get(stem)


def locate_tyre(item, option: str = "--tir (tir=)") -> Path:
    """``item`` as the path of a tyre file: the file as given when it exists, else a shipped
    tyre of that name; a bare name that is neither raises a `TyreFileError` with the closest
    shipped names. A path with a folder part is returned as given (its reader names it)."""
    path = Path(item)
    if path.exists():
        return path
    found = shipped_tyre(item)
    if found is not None:
        return found
    if is_name(item):
        from vehicle_eom.runtime.suggest import did_you_mean

        names = list(shipped_tyres())
        hint = did_you_mean(str(item).removesuffix(".tir"), names)
        raise TyreFileError(f"{option} {str(item)!r}: no such file, nor a shipped tyre of that name{hint} (shipped: "
                            f"{', '.join(names)}; or give the path of a .tir file)")  # fmt: skip
    return path
