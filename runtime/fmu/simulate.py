"""Runs of an exported FMU with FMPy (a development dependency), driven by a scenario.

FMPy's Model Exchange loop sets continuous inputs at its communication points (every
``output_interval`` and at input steps) and holds them in between, as most importers
do; a ramp of the steering wheel reaches the FMU as a staircase of ``output_interval``
steps. `held_inputs` builds that staircase as maneuvers and `input_signals` hands it to
FMPy as steps, so the FMU and a vehicle-eom run of the held inputs integrate the same
problem.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.inputs.maneuvers import Constant, Held, Maneuver


def _left(m: Maneuver, t: float) -> float:
    """The value just before t (the previous piece's value at t)."""
    starts = [p.start for p in m.pieces()]
    k = int(np.searchsorted(starts, t, side="left")) - 1
    return float(m.pieces()[max(k, 0)].value(t))


def _steps(inputs: dict[str, Maneuver], duration: float) -> list[float]:
    return sorted({b for m in inputs.values() for b in m.breakpoints() if 0 < b < duration})


def held_inputs(inputs: dict[str, Maneuver], duration: float, interval: float) -> dict[str, Maneuver]:
    """The inputs held from one communication point (every ``interval`` and each input step) to the next."""
    steps = _steps(inputs, duration)
    regular = [t for t in np.round(np.arange(0.0, duration, interval), 12) if min((abs(t - s) for s in steps),
               default=1.0) >= 1e-9]  # fmt: skip
    grid = sorted(set(regular) | set(steps))
    return {n: Held(tuple(grid), tuple(float(m(t)[0]) for t in grid)) for n, m in inputs.items()}


def input_signals(inputs: dict[str, Maneuver], duration: float, interval: float) -> np.ndarray:
    """FMPy's input table of `held_inputs`: each change written as two rows at its time.

    FMPy treats repeated times as input events and restarts CVODE there, so the FMU sees
    exactly the held inputs (without the rows, CVODE's steps would run past a
    communication point on the old value and interpolate back).
    """
    held = held_inputs(inputs, duration, interval)
    names = list(held)
    changes = sorted(
        {b for m in held.values() for b, (a, c) in zip(m.times[1:], zip(m.values, m.values[1:])) if a != c}
    )
    rows = [(0.0, *[float(held[n](0.0)[0]) for n in names])]
    for t in changes:
        rows.append((t, *[_left(held[n], t) for n in names]))
        rows.append((t, *[float(held[n](t)[0]) for n in names]))
    rows.append((duration, *[float(held[n](duration)[0]) for n in names]))
    dtype = [("time", float)] + [(n, np.int32 if n == "gear" else float) for n in names]
    return np.array(rows, dtype=dtype)


@checked(fmu="path", inputs="mapping", start_values=("mapping", None))
def simulate_fmu(
    fmu: Path,
    inputs: dict[str, Maneuver],
    duration: float,
    *,
    interval: float = 0.02,
    rtol: float = 1e-6,
    start_values: dict | None = None,
    outputs: list[str] | None = None,
):
    """FMPy's run (CVODE) of a Model Exchange FMU with the scenario's input maneuvers.

    Returns FMPy's structured array (``time`` and the ``outputs``); the communication points
    where an input steps appear twice.
    """
    try:
        import fmpy
    except ImportError as err:  # pragma: no cover - a dev dependency
        raise ParameterError("running an FMU needs FMPy: pip install fmpy") from err
    inputs = dict(inputs)
    # an input the scenario leaves at its default (the clutch, closed) is held at the FMU's start
    # value, as vehicle-eom holds it, instead of FMPy's warning and its own default
    for v in fmpy.read_model_description(str(fmu)).modelVariables:
        if v.causality == "input" and v.name not in inputs:
            inputs[v.name] = Constant(float(v.start))
    return fmpy.simulate_fmu(
        str(fmu),
        start_time=0.0,
        stop_time=duration,
        solver="CVode",
        relative_tolerance=rtol,
        output_interval=interval,
        input=input_signals(inputs, duration, interval),
        start_values=dict(start_values or {}),
        output=outputs,
    )
