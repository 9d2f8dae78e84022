"""Type checks of the public functions' arguments: one helper, one message.

`check` tests one value against a few kinds (a class, or a name of `KINDS`: number,
whole number, flag, name, names, path, mapping, callable) and raises `ArgumentTypeError`
naming the function and the argument, what it takes and what it got. `checked` applies
a table of such kinds to a function's arguments when it is called, before any work.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import inspect
import numbers
import os
from collections.abc import Callable, Mapping

from vehicle_eom.runtime.errors import ArgumentTypeError

#: whether the code runs for the command line (`on_command_line`): messages then name its options
_COMMAND_LINE = contextvars.ContextVar("vehicle_eom_command_line", default=False)


@contextlib.contextmanager
def on_command_line():
    """Within: messages name the command line's options (``--output-step``), not the Python keywords."""
    token = _COMMAND_LINE.set(True)
    try:
        yield
    finally:
        _COMMAND_LINE.reset(token)


def spelled(cli: str, python: str) -> str:
    """``cli`` when the command line runs (`on_command_line`), else ``python``: how a message names a setting."""
    return cli if _COMMAND_LINE.get() else python


def option(keyword: str, flag: str | None = None) -> str:
    """A setting's name as the user gave it: ``--output-step`` on the command line, ``output_step`` in Python."""
    return spelled(f"--{flag or keyword.replace('_', '-')}", keyword)


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _is_whole(v) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def _is_names(v) -> bool:
    return isinstance(v, (list, tuple, set, frozenset)) and all(isinstance(e, str) for e in v)


#: kind name -> (test, what it takes, as the message says it)
KINDS: dict[str, tuple[Callable[[object], bool], str]] = {
    "number": (_is_number, "a number"),
    "whole": (_is_whole, "a whole number"),
    "flag": (lambda v: isinstance(v, bool) or type(v).__name__ == "bool_", "True or False"),
    "name": (lambda v: isinstance(v, str), "a name (a string)"),
    "names": (_is_names, "a list of names (strings)"),
    "path": (lambda v: isinstance(v, (str, os.PathLike)), "a path (a string or a Path)"),
    "mapping": (lambda v: isinstance(v, Mapping), "a dict"),
    "sequence": (lambda v: isinstance(v, (list, tuple)), "a tuple or a list"),
    "callable": (callable, "a function"),
}


def _describe(kind) -> str:
    if isinstance(kind, str):
        return KINDS[kind][1]
    name = kind.__name__
    return f"an {name}" if name[0] in "AEIOU" else f"a {name}"


def _fits(value, kind) -> bool:
    return KINDS[kind][0](value) if isinstance(kind, str) else isinstance(value, kind)


def check(where: str, name: str, value, *kinds, optional: bool = False, hint: str = ""):
    """``value`` if it is of one of ``kinds`` (or None where ``optional``), else an `ArgumentTypeError`.

    ``where`` names the function (``simulate``), ``name`` the argument; ``hint`` is the fix
    the message ends with (e.g. ``options=SolverOptions(rtol=1e-8)``).
    """
    if value is None and optional:
        return value
    if any(_fits(value, k) for k in kinds):
        return value
    takes = " or ".join(_describe(k) for k in kinds) + (" or None" if optional else "")
    shown = repr(value)
    shown = shown if len(shown) <= 60 else shown[:57] + "..."
    fix = f", e.g. {hint}" if hint else ""
    raise ArgumentTypeError(f"{where}: {name} must be {takes}{fix}; got {shown} ({type(value).__name__})")


#: an annotation's spelling (``from __future__ import annotations`` keeps them as text) -> kind
ANNOTATIONS = {
    "float": "number",
    "int": "whole",
    "bool": "flag",
    "str": "name",
    "Path": "path",
    "list[str]": "names",
    "dict": "mapping",
    "tuple": "sequence",
    "tuple[float, float]": "sequence",
}


def annotated_kinds(func) -> dict[str, tuple]:
    """name -> kinds of the arguments whose annotations `ANNOTATIONS` knows (``X | None``: optional)."""
    out = {}
    for name, text in getattr(func, "__annotations__", {}).items():
        if name == "return" or not isinstance(text, str):
            continue
        parts = [p.strip() for p in text.split("|")]
        kinds = tuple(None if p == "None" else ANNOTATIONS.get(p, "?") for p in parts)
        if "?" not in kinds:
            out[name] = kinds
    return out


def checked(**table) -> Callable:
    """A decorator that checks a function's arguments when it is called, before its body runs.

    The kinds come from the function's annotations (`ANNOTATIONS`: ``speed_kmh: float``
    takes a number, ``out: Path | None`` a path or None) and from ``table`` on top (name ->
    kind or tuple of kinds, ``None`` among them for an optional argument).
    """

    def decorate(func):
        specs = annotated_kinds(func)
        specs.update({n: spec if isinstance(spec, tuple) else (spec,) for n, spec in table.items()})
        sig = inspect.signature(func)
        missing = set(table) - set(sig.parameters)
        if missing:  # a table that names no argument of the function is a mistake of this package
            raise RuntimeError(f"checked: {func.__qualname__} has no argument {', '.join(sorted(missing))}")
        where = func.__qualname__.replace(".__init__", "")

        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            try:
                bound = sig.bind(*args, **kwargs)
            except TypeError as err:
                raise ArgumentTypeError(f"{where}: {err}") from None
            for n, value in bound.arguments.items():
                spec = specs.get(n)
                if spec is not None:
                    kinds = tuple(k for k in spec if k is not None)
                    check(where, n, value, *kinds, optional=None in spec)
            return func(*args, **kwargs)

        return wrapper

    return decorate


def check_fields(obj, table: dict) -> None:
    """`check` a dataclass's fields by ``table`` (as `checked`'s), in its ``__post_init__``."""
    where = type(obj).__name__
    for n, spec in table.items():
        spec = spec if isinstance(spec, tuple) else (spec,)
        kinds = tuple(k for k in spec if k is not None)
        check(where, n, getattr(obj, n), *kinds, optional=None in spec)
