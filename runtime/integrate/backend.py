"""The integrator seam: one protocol for integrator backends, and the table of them.

A backend turns a model's functions (runtime/integrate/functions.py) into a CasADi
integrator Function of one segment, (x0, z0, p, u) -> (xf, zf) at the grid's output
times, with ``u`` the inputs' piece coefficients per grid interval (runtime/integrate/
plan.py). Everything else, the segments between breakpoints, the stepwise retry of a
failure, forward sensitivities through CasADi's derivative of that Function, the trim and
the outputs, is the same for every backend (runtime/integrate/segments.py, simulator.py).

Adding a backend is one new module with a class that has ``name``, ``check(model)`` and
``integrator(...)``, and one line in `BACKENDS`; `SolverOptions.backend` names it. A
backend of one's own needs no line in the table: `SolverOptions.backend` takes the object
(or its class, made with no arguments) as well as a name (`resolve_backend`).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, NamedTuple, Protocol

from vehicle_eom.runtime.errors import ParameterError

if TYPE_CHECKING:
    import casadi as ca

    from vehicle_eom.runtime.integrate.functions import ModelFunctions
    from vehicle_eom.runtime.integrate.options import SolverOptions


class Backend(Protocol):
    """An integrator backend."""

    #: The name `SolverOptions.backend` takes.
    name: str

    def check(self, model) -> None:
        """Raise ParameterError, naming the model and what to use instead, if it cannot integrate ``model``."""

    def integrator(
        self, functions: ModelFunctions, options: SolverOptions, grid, *, differentiable: bool = False,
        calc_ic: bool = True,
    ) -> ca.Function:  # fmt: skip
        """(x0, z0, p, u) -> (xf, zf) at grid[1:], integrated from grid[0].

        ``differentiable``: the Function's forward derivatives will be asked for
        (sensitivities); ``calc_ic``: make the algebraic variables consistent at the start.
        """


class Entry(NamedTuple):
    """A backend of the table: the module of runtime/integrate/ and the class, and what it integrates."""

    module: str
    cls: str
    help: str


class BackendTable(Mapping):
    """Backend name -> backend object, each made at its first lookup: reading the names and their
    help (the command line's ``--backend``) imports no numerics."""

    def __init__(self, entries: dict[str, Entry]):
        self.entries = dict(entries)
        self._made: dict[str, Backend] = {}

    def __getitem__(self, name: str) -> Backend:
        if name not in self._made:
            entry = self.entries[name]
            module = importlib.import_module(f"vehicle_eom.runtime.integrate.{entry.module}")
            self._made[name] = getattr(module, entry.cls)()
        return self._made[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.entries)

    def __len__(self) -> int:
        return len(self.entries)

    def help(self) -> str:
        """One line per backend, for the command line: ``name (what it integrates)``."""
        return "; ".join(f"{name} ({e.help})" for name, e in self.entries.items())


#: Backend name -> backend; the first is the default.
BACKENDS = BackendTable({
    "idas": Entry("idas", "IdasBackend", "the DAE M(q) z = f; every variant, the default"),
    "cvodes": Entry("cvodes", "CvodesBackend", "the ODE form x' = [dq/dt, M^-1 f]; smooth variants"),
})  # fmt: skip


def resolve_backend(backend) -> Backend:
    """The backend ``backend`` stands for: a name of `BACKENDS`, a backend object, or a backend class.

    A class is made with no arguments. An object (or class) must have what `Backend`
    declares: a ``name`` string and the methods ``check`` and ``integrator``; what it lacks
    is a ParameterError naming it.
    """
    if isinstance(backend, str):
        if backend not in BACKENDS:
            raise ParameterError(
                f"solver option backend must be one of {', '.join(BACKENDS)}, got {backend!r}; "
                "or pass a backend object (runtime/integrate/backend.py: Backend)"
            )
        return BACKENDS[backend]
    if isinstance(backend, type):
        try:
            backend = backend()
        except TypeError as err:
            raise ParameterError(
                f"solver option backend: the class {backend.__qualname__} cannot be made with no arguments ({err}); "
                "pass an instance instead"
            ) from err
    missing = [m for m in ("check", "integrator") if not callable(getattr(backend, m, None))]
    if not isinstance(getattr(backend, "name", None), str) or not backend.name:
        missing.insert(0, "name (a string)")
    if missing:
        raise ParameterError(
            f"solver option backend {backend!r} is neither a name ({', '.join(BACKENDS)}) nor a backend: it lacks "
            f"{', '.join(missing)}; give it name, check(model) and integrator(functions, options, grid, ...) "
            "(runtime/integrate/backend.py: Backend)"
        )
    return backend
