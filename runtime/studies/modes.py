"""Modal analysis: the model linearised at a trimmed operating point (the README's "Modal analysis").

The operating point is the car rolling straight at a constant speed, or in a steady turn.
Straight: the trimmed state of runtime/integrate/trim.py (ride height, pitch, roll, steer,
wheel speeds, driveline pre-wind; steering wheel centred, brakes released) with the pedal
that holds the speed, x_c'' = 0, found by bisection on the trim's longitudinal acceleration.
A steady turn: that state continued to the turn's yaw rate by Newton's method on the
model in the heading frame, steering wheel and pedal included (runtime/studies/steady_turn.py).

The DAE of the model set is semi-explicit: x' = f(x, z, u), 0 = g(x, z, u) with
g = M(q) z - f and g_z = M(q), the mass matrix (eq 3-5), never singular. It is linearised
in the heading frame (the velocity of the centre of mass in axes turned by psi), where a
steady turn is an equilibrium. Its exact CasADi Jacobians at the operating point give, with
the algebraic accelerations eliminated (the Schur complement of M),

    x' = A x + B u,   A = f_x - f_z M^-1 g_x,   B = f_u - f_z M^-1 g_u,
    y  = C x + D u,   C = h_x - h_z M^-1 g_x,   D = h_u - h_z M^-1 g_u,

for the deviations from the operating point (E = I: the state derivatives are explicit
once z is eliminated). y are the output vocabulary's signals h(t, x, z, u) but time.
`Linearisation.modes` turns A into the modes (runtime/studies/modes_result.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from vehicle_eom.runtime.arguments import checked
from vehicle_eom.runtime.display import html_table
from vehicle_eom.runtime.errors import ParameterError, SimulationError

#: the inputs A and B leave out: the gear is a whole number (it sets the operating point), and
#: the variable-DOF modes are switches
NOT_LINEARISED = ("gear", "mode1", "mode2", "mode3", "mode4")
#: pedal angles (rad) the cruise trim searches: released up to this one
PEDAL_MAX = 2.0


@dataclass(frozen=True)
class OperatingPoint:
    """Where a model was linearised: the variant, speed, gear and the trimmed state and inputs."""

    variant: str
    speed: float  # m/s
    gear: int
    state: dict  # name -> value (SI); x_c_dot, y_c_dot in the heading frame
    inputs: dict  # name -> value (SI)
    acceleration: float  # m/s^2: the speed's rate left at the trimmed pedal (0 up to the trim's tolerance)
    radius: float = math.inf  # m: of the centre of mass's path, a left turn (inf: straight)

    @property
    def speed_kmh(self) -> float:
        return self.speed * 3.6

    @property
    def lateral_acceleration(self) -> float:
        """V^2 / R, m/s^2 (0 straight)."""
        return self.speed**2 / self.radius

    @property
    def yaw_rate(self) -> float:
        """V / R, rad/s (0 straight)."""
        return self.speed / self.radius

    @property
    def straight(self) -> bool:
        return math.isinf(self.radius)

    def describe(self) -> str:
        """``72 km/h straight`` or ``72 km/h in a 100 m left turn (4 m/s^2)``."""
        if self.straight:
            return f"{self.speed_kmh:.4g} km/h straight"
        return f"{self.speed_kmh:.4g} km/h in a {self.radius:.4g} m left turn ({self.lateral_acceleration:.3g} m/s^2)"

    def to_dict(self) -> dict:
        return {"variant": self.variant, "speed_m_s": self.speed, "speed_kmh": self.speed_kmh, "gear": self.gear,
                "radius_m": None if self.straight else self.radius,
                "lateral_acceleration_m_s2": self.lateral_acceleration, "yaw_rate_rad_s": self.yaw_rate,
                "state": self.state, "inputs": self.inputs, "acceleration_m_s2": self.acceleration}  # fmt: skip


@dataclass(frozen=True, eq=False)
class Linearisation:
    """The state-space model x' = A x + B u, y = C x + D u of a variant at an `OperatingPoint`.

    x, u and y are deviations from the operating point, in the units of ``state_units``,
    ``input_units`` and ``output_units`` (SI); x_c_dot and y_c_dot are the velocity in the
    heading frame (runtime/studies/steady_turn.py). ``modes()`` gives the modes of A.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    state_units: tuple[str, ...]
    input_units: tuple[str, ...]
    output_units: tuple[str, ...]
    coordinates: tuple[str, ...]  # the generalised coordinates q (the head of the state vector)
    point: OperatingPoint
    references: dict = field(default_factory=dict)  # the single-track model's data (m, I_zz, a, b, C_f, C_r)

    def modes(self):
        """The `Modes` of A: eigenvalues, frequencies, damping ratios and participation by coordinate."""
        from vehicle_eom.runtime.studies.modes_result import modes_of

        return modes_of(self)

    def matrix(self, name: str, rows=None, columns=None) -> np.ndarray:
        """A block of ``name`` (A, B, C or D) by row and column names (default all)."""
        if name not in ("A", "B", "C", "D"):
            raise ParameterError(f"matrix {name!r}: choose A, B, C or D")
        row_names = self.states if name in ("A", "B") else self.outputs
        col_names = self.states if name in ("A", "C") else self.inputs
        r = _indices(rows, row_names, f"{name} row")
        c = _indices(columns, col_names, f"{name} column")
        return getattr(self, name)[np.ix_(r, c)]

    def to_dict(self) -> dict:
        """Every matrix as nested lists, with the names and units of its rows and columns."""
        return {
            "operating_point": self.point.to_dict(),
            "states": [{"name": n, "unit": u} for n, u in zip(self.states, self.state_units)],
            "inputs": [{"name": n, "unit": u} for n, u in zip(self.inputs, self.input_units)],
            "outputs": [{"name": n, "unit": u} for n, u in zip(self.outputs, self.output_units)],
            **{k: getattr(self, k).tolist() for k in ("A", "B", "C", "D")},
        }

    def __repr__(self) -> str:
        p = self.point
        return (f"Linearisation of {p.variant} at {p.describe()}, gear {p.gear}, pedal "
                f"{p.inputs.get('phi_p', 0.0):.4g} rad\n  A {self.A.shape[0]}x{self.A.shape[1]}, "
                f"B {self.B.shape[0]}x{self.B.shape[1]} (inputs {', '.join(self.inputs)}), C {self.C.shape[0]}x"
                f"{self.C.shape[1]}, D; .modes() for the modes")  # fmt: skip

    def _repr_html_(self) -> str:
        p = self.point
        rows = [("operating point", f"{p.describe()}, gear {p.gear}"),
                ("states", len(self.states)), ("inputs", ", ".join(self.inputs)), ("outputs", len(self.outputs))]
        return html_table(("", f"Linearisation of {p.variant}"), rows)  # fmt: skip


def _indices(names, known, what) -> list[int]:
    if names is None:
        return list(range(len(known)))
    names = [names] if isinstance(names, str) else list(names)
    from vehicle_eom.runtime.suggest import did_you_mean

    for n in names:
        if n not in known:
            raise ParameterError(f"{what} {n!r} does not exist" + did_you_mean(n, list(known)))
    return [list(known).index(n) for n in names]


@checked()
def linearise(
    scenario=None,
    *,
    speed_kmh: float | None = None,
    radius: float | None = None,
    lateral_acceleration: float | None = None,
    gear: int | None = None,
    **model,
) -> Linearisation:
    """The model linearised at a trimmed straight run or steady turn (module docstring).

    Parameters
    ----------
    scenario : str, Path or Scenario, optional
        Whose model choice and [parameters] to use (as `simulate`); without one, the car of
        the test procedures (Approach 1, Magic Formula, 12 DOF, the defaults).
    speed_kmh : float, optional
        Speed of the centre of mass, km/h.
    radius, lateral_acceleration : float, optional
        A steady left turn: the radius of the centre of mass's path (m) and its lateral
        acceleration V^2 / R (m/s^2). Any two of speed_kmh, radius and lateral_acceleration
        set the operating point; speed_kmh alone (or lateral_acceleration 0) is the straight run.
    gear : int, optional
        Gear of the run; default the one whose engine speed is nearest 2500 rpm.
    **model
        The model choice (`ModelChoice`: approach, tyre, variant, generated, tir, params);
        smooth variants without chassis controllers.

    Returns
    -------
    Linearisation
        A, B, C, D with named states, inputs and outputs, the operating point, ``.modes()``.
    """
    from vehicle_eom.runtime.studies.steady_turn import turn_of, turn_trim

    speed, radius, _ = turn_of(speed_kmh, radius, lateral_acceleration)
    from vehicle_eom.runtime.choice import ModelChoice

    choice = ModelChoice.of(**model)
    if any(choice.controllers.values()):
        raise ParameterError("linearise takes the open-loop car; leave abs, esc and tcs out (--abs, --esc, --tcs)")
    r = choice.resolve(_scenario(scenario))
    m = r.model
    if m.variable_dof:
        raise ParameterError(f"linearise: the rolling constraints of {m.variant} switch (they are not "
                             "differentiable there); use a smooth variant (dof='smooth', --dof smooth)")  # fmt: skip
    gear = _gear(r.values, speed, gear)
    x0, z0, u0 = cruise_trim(m, r.parameters, speed, gear)
    if not math.isinf(radius):
        x0, z0, u0 = turn_trim(m, r.parameters, (x0, z0, u0), speed, radius)
        if not 0 <= u0[m.input_names.index("phi_p")] <= PEDAL_MAX:
            raise SimulationError(f"the engine cannot hold {speed * 3.6:.4g} km/h in the {radius:.4g} m turn in "
                                  f"gear {gear} (pedal beyond 0..{PEDAL_MAX} rad); choose a lower speed or another "
                                  "gear (--gear)")  # fmt: skip
    A, B, C, D, inputs, outputs, rates = state_space(m, r.parameters, x0, z0, u0)
    info = m.info
    unit_of = {s["name"]: s.get("unit", "") for s in info["states"]}
    in_unit = {s["name"]: s.get("unit", "") for s in info.get("inputs", m.manifest["inputs"])}
    out_unit = {o["name"]: o.get("unit", "") for o in info["outputs"]}
    acc = float(rates[m.state_names.index("x_c_dot")])  # the heading frame's u_h' (= x_c'' straight)
    point = OperatingPoint(m.variant, speed, gear, dict(zip(m.state_names, map(float, x0))),
                           dict(zip(m.input_names, map(float, u0))), acc, radius)  # fmt: skip
    P = r.values
    refs = {"m": P["m"], "I_zz": P["I_zz"], "a": P["a"], "b": P["b"], "i_s": P["i_s"]}
    return Linearisation(A, B, C, D, tuple(m.state_names), tuple(inputs), tuple(outputs),
                         tuple(unit_of[n] for n in m.state_names), tuple(in_unit.get(n, "") for n in inputs),
                         tuple(out_unit.get(n, "") for n in outputs), tuple(m.coordinates), point, refs)  # fmt: skip


def _scenario(scenario):
    """None, or the Scenario of a built-in name, a TOML path or a Scenario."""
    from vehicle_eom.runtime.inputs.scenario import Scenario, load_scenario

    if scenario is None or isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, Path)):
        return load_scenario(scenario)
    raise ParameterError(f"scenario must be a built-in name, a TOML path or a Scenario, got {type(scenario).__name__}")


def _gear(values: dict, speed: float, gear) -> int:
    have = sorted(int(n[3:]) for n in values if n.startswith("i_g") and n[3:].isdigit())
    if gear is None:
        from vehicle_eom.runtime.driver.closed_loop import gear_for_speed

        return gear_for_speed(values, speed)
    if isinstance(gear, bool) or not (isinstance(gear, (int, float)) and gear in have):
        raise ParameterError(f"--gear (gear) must be one of the gears {', '.join(map(str, have))}, got {gear!r}")
    return int(gear)


def cruise_trim(model, p: np.ndarray, speed: float, gear: int):
    """(x0, z0, u0) of the straight run at ``speed`` (m/s) in ``gear`` with the pedal that holds it.

    The trim of runtime/integrate/trim.py at every pedal angle, bisected on x_c'' = 0 between
    the released pedal and `PEDAL_MAX`. SimulationError if the car does not slow down with
    the pedal released (a downhill road) or cannot hold the speed at `PEDAL_MAX`.
    """
    from scipy.optimize import brentq

    from vehicle_eom.runtime.integrate.buffered import BufferedCall
    from vehicle_eom.runtime.integrate.plan import default_input
    from vehicle_eom.runtime.integrate.trim import trim_newton_function, trim_state

    u0 = np.array([default_input(n) for n in model.input_names])
    u0[model.input_names.index("gear")] = gear
    ip, ia = model.input_names.index("phi_p"), model.algebraic_names.index("x_c_ddot")
    newton = BufferedCall(trim_newton_function(model), ["w", "prm"], ["res", "jac"])
    kmh = f"{speed * 3.6:.4g} km/h"

    def trimmed(pedal: float):
        u = u0.copy()
        u[ip] = pedal
        x0, z0 = trim_state(model, p, u, speed, gear, newton=newton)
        return x0, z0, u

    def acceleration(pedal: float) -> float:
        return float(trimmed(pedal)[1][ia])

    if acceleration(0.0) >= 0:
        raise SimulationError(f"at {kmh} in gear {gear} the car does not slow down with the pedal released (a "
                              "downhill road, alpha_x?); the straight run at constant speed needs the brakes, "
                              "which linearise does not trim: choose a level road")  # fmt: skip
    hi = 0.05
    while acceleration(hi) < 0:
        if hi >= PEDAL_MAX:
            raise SimulationError(f"the engine cannot hold {kmh} in gear {gear} (the car slows down at the pedal "
                                  f"angle {PEDAL_MAX} rad); choose a lower speed or another gear (--gear)")  # fmt: skip
        hi = min(2 * hi, PEDAL_MAX)
    pedal = brentq(acceleration, hi / 2 if hi > 0.05 else 0.0, hi, xtol=1e-12, rtol=1e-12)
    return trimmed(pedal)


def state_space(model, p: np.ndarray, x0, z0, u0):
    """(A, B, C, D, input names, output names, x') at the heading-frame state ``x0`` (z0, u0): exact
    CasADi Jacobians of the model in the heading frame (runtime/studies/steady_turn.py), z eliminated."""
    from vehicle_eom.runtime.studies.steady_turn import heading_frame, to_heading_frame

    x, z, u, ode, alg, y = heading_frame(model, p)
    jac = ca.Function("linearise", [x, z, u], [ode] + [ca.densify(ca.jacobian(e, v)) for e in (ode, alg, y)
                                                        for v in (x, z, u)])  # fmt: skip
    rates, fx, fz, fu, gx, gz, gu, hx, hz, hu = (np.array(J) for J in jac(to_heading_frame(model, x0), z0, u0))
    try:
        dz_dx, dz_du = -np.linalg.solve(gz, gx), -np.linalg.solve(gz, gu)  # z(x, u) from 0 = g
    except np.linalg.LinAlgError as err:
        raise SimulationError("the mass matrix is singular at the operating point; check the parameters") from err
    ins = [k for k, n in enumerate(model.input_names) if n not in NOT_LINEARISED]
    outs = [k for k, n in enumerate(model.output_names) if n != "t"]
    A, B = fx + fz @ dz_dx, (fu + fz @ dz_du)[:, ins]
    C, D = (hx + hz @ dz_dx)[outs], (hu + hz @ dz_du)[np.ix_(outs, ins)]
    if not all(np.all(np.isfinite(M)) for M in (A, B, C, D)):
        raise SimulationError("the linearisation is not finite at the operating point; check the parameters")
    inputs, outputs = [model.input_names[k] for k in ins], [model.output_names[k] for k in outs]
    return A, B, C, D, inputs, outputs, rates.ravel()
