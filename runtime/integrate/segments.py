"""A run integrated segment by segment, by whichever backend the simulator has.

A run is integrated segment by segment between the plan's breakpoints, each segment one
backend call from a fresh start (`integrate_segments`), with the pieces' coefficients as
the DAE's input ``u``. A failing call raises and returns nothing of that call, so a
failing run is integrated again one grid interval at a time (`integrate_stepwise`):
everything up to the last grid time reached is returned with the time and cause of the
failure.

Forward sensitivities (`forward_sensitivities`) and the differentiable graph of a run
(`state_graph`, for fits) run the same segments, each seeded with the state (and its
sensitivities) at the end of the previous one.

The ``sim`` these functions take is a `Stepper`: anything with a ``model``, ``options``
and the calls ``integrate``, ``integrator`` and ``sensitivity_integrator`` (the
`Simulator`, which builds the integrators through its backend).
"""

from __future__ import annotations

import io
import os
import sys
from contextlib import contextmanager, redirect_stderr
from typing import Protocol

import casadi as ca
import numpy as np

from vehicle_eom.runtime.integrate.interrupts import reraise_interrupt
from vehicle_eom.runtime.integrate.plan import Plan


class Stepper(Protocol):
    """What the segment functions call: a model, its options and three integrator calls."""

    model: object
    options: object

    def integrate(self, grid, x0, z0, p, U, differentiable: bool = False, rounded: bool = False): ...

    def integrator(self, grid, differentiable: bool = False, rounded: bool = False) -> ca.Function: ...

    def sensitivity_integrator(self, grid, n_dir: int, rounded: bool = False): ...


def grid_key(grid) -> tuple[float, ...]:
    """A grid rounded to 1e-12 s, the key of the integrator caches."""
    return tuple(np.round(np.asarray(grid, dtype=float), 12).tolist())


@contextmanager
def quiet_stderr():
    """Silence standard error for the block: file descriptor 2 (IDAS prints there) and sys.stderr
    (CasADi's messages go through Python's)."""
    from vehicle_eom.runtime.integrate.compiled import NOTICES

    sys.stderr.flush()
    saved = os.dup(2)
    notices = NOTICES.get() or os.fdopen(os.dup(saved), "w")  # compile notices still reach the user
    token = NOTICES.set(notices)
    try:
        with open(os.devnull, "w") as null, redirect_stderr(null):
            os.dup2(null.fileno(), 2)
            yield
    finally:
        NOTICES.reset(token)
        if notices is not NOTICES.get():
            notices.close()
        os.dup2(saved, 2)
        os.close(saved)


class _Held(io.TextIOBase):
    """A text stream that holds back every line but the compile notices, which pass on."""

    PASS = ("compiling ",)

    def __init__(self, target):
        self.target, self.held, self._line = target, [], ""

    def write(self, text: str) -> int:
        self._line += text
        while "\n" in self._line:
            line, self._line = self._line.split("\n", 1)
            if line.startswith(self.PASS):
                self.target.write(line + "\n")
                self.target.flush()
            else:
                self.held.append(line + "\n")
        return len(text)

    def text(self) -> str:
        return "".join(self.held) + self._line


@contextmanager
def held_stderr():
    """Hold back IDAS's and CasADi's messages on standard error in the block (both go through
    Python's sys.stderr); compile notices still pass. Yields a function returning the text held."""
    sys.stderr.flush()
    stream = _Held(sys.stderr)
    with redirect_stderr(stream):
        yield stream.text


def tiled(u: np.ndarray, n: int) -> np.ndarray:
    """A constant DAE input as the (n_u, n) matrix of an integrator on n grid times."""
    return np.repeat(np.asarray(u, dtype=float).reshape(-1, 1), n, axis=1)


def integrate_plan(sim: Stepper, plan: Plan, x0: np.ndarray, p: np.ndarray):
    """Integrate a plan: (X, Z, failure) at grid[1:].

    ``failure`` is None, or (t, error) of a failed run, whose X and Z then end at the last
    grid time reached (`integrate_stepwise`).
    """
    z0 = np.zeros(sim.model.nz)
    # IDAS prints why a call fails (e.g. IDACalcIC's line search at a restart whose algebraic
    # variables are consistent already); the interval-by-interval retry usually succeeds, and
    # then that text is noise: it is shown only when the retry fails too
    with held_stderr() as first:
        try:
            return (*integrate_segments(sim, plan, x0, z0, p), None)
        except RuntimeError as err:
            reraise_interrupt(err)
            said = first()
    with quiet_stderr():
        X, Z, failure = integrate_stepwise(sim, plan, x0, z0, p)
    if failure is not None and said:
        sys.stderr.write(said)
    return X, Z, failure


def integrate_segments(sim, plan: Plan, x, z, p):
    """One backend call per segment between breakpoints, on the plan's grid: (X, Z) at grid[1:].

    Every segment is a fresh IDAS start (order 1, consistent algebraic variables) with the
    inputs' new pieces. One call over the whole grid with the coefficients as ``u`` would
    not be: CasADi's IDAS interface re-initialises IDAS only at the first call, and at a
    change of ``u`` merely stops there and steps on with the multistep history of the old
    inputs (casadi/interfaces/sundials/idas_interface.cpp, ``reset``), so a step of the
    inputs would not be a restart.
    """
    xs, zs = [], []
    for seg in plan.segments(sim.options.max_chunk):
        X, Z = sim.integrate(seg.key, x, z, p, seg.U, rounded=True)
        xs.append(X)
        zs.append(Z)
        x, z = X[:, -1], Z[:, -1]
    return np.hstack(xs), np.hstack(zs)


def integrate_stepwise(sim, plan: Plan, x, z, p):
    """Integrate a plan one grid interval at a time, up to the first failure: (X, Z, failure)."""
    cols_x, cols_z = [], []
    g = plan.grid
    for k in range(len(g) - 1):
        a = float(g[k])
        u = plan.U[:, k : k + 1].copy()
        u[0] = a  # the interval on a relative grid, its inputs at a + t
        try:
            X, Z = sim.integrate((0.0, float(g[k + 1] - a)), x, z, p, u)
        except RuntimeError as err:
            reraise_interrupt(err)
            X = np.column_stack(cols_x) if cols_x else np.zeros((len(x), 0))
            Z = np.column_stack(cols_z) if cols_z else np.zeros((len(z), 0))
            return X, Z, (a, err)
        x, z = X[:, -1], Z[:, -1]
        cols_x.append(x)
        cols_z.append(z)
    return np.column_stack(cols_x), np.column_stack(cols_z), None


def forward_sensitivities(sim, plan: Plan, p: np.ndarray, x0, S0, S_p: np.ndarray):
    """States at the plan's output times and their directional derivatives, segment by segment.

    ``x0`` and ``S0`` (nx, n_dir) are the initial state and its derivatives, ``S_p``
    (n_p, n_dir) the parameter directions. Returns (X (nx, n_t), dX (nx, n_dir, n_t)) at
    every output time of the plan, t0 included. Each segment runs one IDAS forward-sensitivity
    integration, seeded with the sensitivities at the end of the previous one.
    """
    nx, nd = sim.model.nx, S_p.shape[1]
    x, S = np.asarray(x0, dtype=float), np.asarray(S0, dtype=float)
    z_guess = np.zeros(sim.model.nz)
    blocks, dblocks = [x[:, None]], [S[:, :, None]]
    for seg in plan.segments(sim.options.max_chunk):
        n = len(seg.grid)
        X, Z = sim.integrate(seg.key, x, z_guess, p, seg.U, differentiable=True, rounded=True)
        call = sim.sensitivity_integrator(seg.key, nd, rounded=True)
        args = {"x0": x, "z0": z_guess, "p": p, "u": seg.U, "out_xf": X, "out_zf": Z, "fwd_x0": S, "fwd_p": S_p}
        dX = call(**{k: args[k] for k in call.inputs})["fwd_xf"].reshape(nx, nd, n)
        blocks.append(X[:, : seg.n_out])
        dblocks.append(dX[:, :, : seg.n_out])
        x, S, z_guess = X[:, -1], dX[:, :, -1], Z[:, -1]
    return np.concatenate(blocks, axis=1), np.concatenate(dblocks, axis=2)


def state_graph(sim, plan: Plan, p, x0) -> ca.MX:
    """The states at the plan's output times as a CasADi MX graph of ``p`` (and ``x0``).

    One IDAS call per segment; its derivatives are IDAS forward sensitivities.
    """
    x = x0
    z_guess = ca.DM.zeros(sim.model.nz)
    blocks = [x]
    for seg in plan.segments(sim.options.max_chunk):
        F = sim.integrator(seg.key, differentiable=True, rounded=True)
        res = F(x0=x, z0=z_guess, p=p, u=ca.DM(seg.U))
        X = res["xf"]
        blocks.append(X if seg.n_out == len(seg.grid) else X[:, : seg.n_out])
        x = X[:, -1]
        z_guess = res["zf"][:, -1]  # a consistent start for the next segment's initialisation
    return ca.horzcat(*blocks)
