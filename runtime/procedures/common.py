"""What every test procedure shares: the closed-loop model, the result and its files, and
the linear single-track model built from a run's own cornering stiffnesses.

The single-track reference (the README's "Driver and test procedures"): at a steady
state of the run, the axle lateral forces follow from the moment balance about each
axle, F_yf = m a_y b / L and F_yr = m a_y a / L, and the axle slip angles from the run's
kinematics with the steering-wheel angle over the overall ratio as the steer,
alpha_f = delta_sw / i_s - (v_y + a r) / v, alpha_r = -(v_y - b r) / v; C = F_y / alpha.
These effective stiffnesses hold the steering compliance, the load transfer and the
tyre's own characteristic at that point, and nothing of the code's tyre formulas.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.arguments import option
from vehicle_eom.runtime.choice import MODELS, ModelCache, ModelChoice
from vehicle_eom.runtime.driver import ClosedLoop
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.files import atomic_path, atomic_write_text, output_path
from vehicle_eom.runtime.integrate.interrupts import interruptible
from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
from vehicle_eom.runtime.model import Model
from vehicle_eom.runtime.procedures.record import PROCEDURES, Kpi, format_kpi
from vehicle_eom.runtime.tyre_ranges import range_warnings, run_tyres

G = 9.81  # m/s^2 per g in the KPIs' "per g" (the standards' conversion)
DEG = 180.0 / math.pi


def option_name(keyword: str) -> str:
    """A procedure's keyword as the user gave it: its option (``--mu-left``) on the command line."""
    flags = {o.keyword: o.flag for p in PROCEDURES.values() for o in p.options}
    return option(keyword, flags.get(keyword))


def check_range(name: str, value: float, low: float, high: float, unit: str) -> float:
    """``value`` as a float if it is a number in [low, high], else a ParameterError naming it
    (``name``: the keyword, shown as its option on the command line, `option_name`)."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and low <= value <= high):
        raise ParameterError(f"{option_name(name)} must be between {low} and {high} {unit}, got {value!r}".strip())
    return float(value)


@dataclass
class Vehicle:
    """The variant, its parameter values and the model choice of a procedure's car.

    Its closed-loop models and their simulators are kept in the choice's cache
    (`choice.ModelCache`): the procedures of one car, and the same car again, share them.
    """

    model: Model
    values: dict[str, float]
    choice: ModelChoice = field(default_factory=ModelChoice)
    driver: dict[str, float] = field(default_factory=dict)  # drv_* parameters on top of their defaults
    cache: ModelCache = MODELS
    tyres: object = None  # the TyreSetup of its tyre files (runtime/inputs/tyre_params.py), or None

    @property
    def compiled(self) -> bool:
        return self.choice.compiled

    @property
    def wheelbase(self) -> float:
        return self.values["a"] + self.values["b"]

    def controlled(self, loop: ClosedLoop) -> ClosedLoop:
        """``loop`` with the chassis controllers of the car's model choice switched on (`ModelChoice.loop`)."""
        return self.choice.loop(loop)

    def without(self, *names: str) -> Vehicle:
        """The same car with the chassis controllers ``names`` (abs, esc, tcs) off."""
        return replace(self, choice=replace(self.choice, **{n: False for n in names}))

    def simulator(self, loop: ClosedLoop, max_step: float | None = None, tolerances: tuple | None = None
                  ) -> tuple[Simulator, np.ndarray]:  # fmt: skip
        """(Simulator of the closed-loop model with the car's controllers, its packed parameters);
        ``max_step``: the integrator's longest step (s, `SolverOptions.max_step`); ``tolerances``:
        (rtol, atol) of the integration (None: `SolverOptions`' own)."""
        loop = self.controlled(loop)
        cm = self.cache.compose(self.model, loop=loop)  # the car's road is in self.model: composed by `vehicle`
        tol = {} if tolerances is None else {"rtol": tolerances[0], "atol": tolerances[1]}
        sim = self.cache.simulator(cm, SolverOptions(compiled=self.compiled, max_step=max_step, **tol), loop=loop)
        # the path's geometry last: the cached model may have been composed for another path of its kind
        given = {n: v for n, v in {**self.values, **self.driver, **loop.path_parameters()}.items()
                 if n in cm.parameter_names}  # fmt: skip
        return sim, cm.pack_parameters(given)


def published_vehicle(name: str = "commonroad_bmw320i") -> Path:
    """The file of a car of the vehicle library (runtime/inputs/vehicles.py), which is also a parameter file."""
    from vehicle_eom.runtime.inputs.vehicles import find_vehicle

    return find_vehicle(name, option="published_vehicle").path


#: What every procedure's driver sets and reads: the inputs and output columns its model must have
#: (a model of one's own that leaves out the element declaring one cannot run the procedures).
DRIVER_INPUTS = ("delta_sw", "phi_p", "M_b", "gear", "clutch")
DRIVER_OUTPUTS = ("t", "x_c", "y_c", "psi", "phi", "v", "vx_b", "vy_b", "ax_b", "ay_b", "yaw_rate", "beta", "delta_sw",
                  "n_d", "gear", "clutch")  # fmt: skip


def require(model, inputs=DRIVER_INPUTS, outputs=DRIVER_OUTPUTS, what: str = "the test procedures") -> None:
    """A ParameterError naming the first input or output ``model`` lacks of those ``what`` needs."""
    for kind, names, have in (("input", inputs, model.input_names), ("output", outputs, model.output_names)):
        missing = [n for n in names if n not in have]
        if missing:
            raise ParameterError(
                f"{what} need the {kind} {missing[0]!r}, which the variant {model.variant} ({model.model_dir}) "
                f"does not have; keep the element that declares it in the model"
            )


def vehicle(**model) -> Vehicle:
    """The procedure's car: the model's defaults with ``params`` on top (no scenario's overrides).

    ``model``: the model choice, the keywords of `ModelChoice` (approach, tyre, variant,
    generated, tir, params, compiled; Approach 1 and the Magic Formula by default) or
    ``choice=ModelChoice(...)`` with keywords on top.
    """
    r = ModelChoice.of(**model).resolve()
    if r.vehicle.variable_dof:
        raise ParameterError("the test procedures run the smooth model; leave --dof out (dof='smooth')")
    require(r.vehicle)
    # the chassis controllers' parameters are resolved with the car; they are composed with the driver of
    # each run (`Vehicle.simulator`), once with it, never alone
    values = {n: v for n, v in r.values.items() if not n.startswith("drv_")}
    return Vehicle(r.vehicle, values, r.choice, cache=r.cache, tyres=r.tyres)


@dataclass
class ProcedureResult:
    """A procedure's KPIs (units in ``units``, from the procedure's record), settings, runs and charts."""

    name: str
    standard: str
    settings: dict
    kpis: dict
    runs: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    charts: dict = field(default_factory=dict)  # file name -> function(path) writing it
    data: dict = field(default_factory=dict)  # what the KPIs came from (e.g. the single-track reference)
    #: KPIs that kpis.json holds but the summary and report.md leave out, with why (they repeat others)
    unshown: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={v}" for k, v in self.formatted().items())
        return f"ProcedureResult({self.name}: {shown})"

    def format(self, key: str) -> str:
        """The KPI ``key`` as printed: its value with its unit, or what NaN and None mean for it
        (`record.format_kpi`)."""
        unit, _, missing = self.kpi(key)
        return format_kpi(self.kpis[key], unit, missing)

    def formatted(self) -> dict[str, str]:
        """{kpi: printed value} of the KPIs the summary and report.md show (all but `unshown`)."""
        return {k: self.format(k) for k in self.kpis if k not in self.unshown}

    @property
    def warnings(self) -> list[dict]:
        """Where its runs leave the ranges of their tyre files (`tyre_ranges.range_warnings`), each
        with ``run`` (the name of the run in ``runs``) and the message prefixed by it."""
        out = []
        for name, sol in self.runs.items():
            tyres = getattr(sol, "meta", {}).get("tyres")
            for w in range_warnings(sol.t, sol.columns, tyres) if tyres else ():
                out.append({**w, "run": name, "message": f"{name}: {w['message']}"})
        return out

    def kpi(self, key: str) -> Kpi:
        """(unit, description) of the KPI ``key``, from the procedure's record ('' where it has none)."""
        record = PROCEDURES.get(self.name)
        return record.kpi(key) if record is not None else Kpi("", "", "not available")

    @property
    def units(self) -> dict[str, str]:
        """{kpi: unit} (``-`` a ratio, ``yes/no`` a pass/fail)."""
        return {k: self.kpi(k).unit for k in self.kpis}

    def save(self, folder: Path) -> list[Path]:
        """Write kpis.json, report.md and the charts into ``folder``; return the files written.

        kpis.json holds {kpi: value} and, after the KPIs, ``"units": {kpi: unit}`` (the record's).
        """
        folder = output_path(folder, "folder")
        folder.mkdir(parents=True, exist_ok=True)
        written = []
        path = folder / "kpis.json"
        atomic_write_text(path, json.dumps(_jsonable({**self.kpis, "units": self.units}), indent=2) + "\n")
        written.append(path)
        for name, draw in self.charts.items():
            target = folder / name
            with atomic_path(target) as tmp:
                draw(tmp)
            written.append(target)
        path = folder / "report.md"
        atomic_write_text(path, self.report([p.name for p in written if p.suffix == ".png"]))
        written.append(path)
        return written

    def report(self, charts: list[str]) -> str:
        lines = [f"# {self.name}", "", f"Standard: {self.standard}.", "", "## Settings", ""]
        lines += [f"- {k}: {format_kpi(v)}" for k, v in self.settings.items()]
        lines += ["", "## Results", "", "| key | value | unit | what it is |", "|---|---|---|---|"]
        for k, shown in self.formatted().items():
            unit, what, _ = (x.replace("|", "\\|") for x in self.kpi(k))
            value = shown.removesuffix(f" {unit}") if unit else shown  # the unit has its own column
            lines.append(f"| {k} | {value} | {unit} | {what} |")
        why: dict[str, list[str]] = {}
        for k, reason in self.unshown.items():
            why.setdefault(reason, []).append(k)
        notes = self.notes + [f"{', '.join(ks)}: in kpis.json, left out here ({reason})" for reason, ks in why.items()]
        if notes:
            lines += ["", "## Notes", ""] + [f"- {n}" for n in notes]
        warnings = self.warnings
        if warnings:
            lines += ["", "## Warnings", ""] + [f"- {w['message']}" for w in warnings]
        if charts:
            lines += ["", "## Charts", ""] + [f"![{c}]({c})" for c in charts]
        return "\n".join(lines) + "\n"


def _jsonable(d):
    if isinstance(d, dict):
        return {k: _jsonable(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_jsonable(v) for v in d]
    if isinstance(d, (np.floating, np.integer)):
        return d.item()
    if isinstance(d, float) and not math.isfinite(d):
        return None
    return d


def run(car: Vehicle, loop: ClosedLoop, inputs: dict, duration: float, speed: float, dt: float = 0.01,
        throw: bool = True, max_step: float | None = None, tolerances: tuple | None = None):  # fmt: skip
    """One closed-loop run from a trimmed start at ``speed`` (m/s); raises on an IDAS failure
    unless ``throw`` is False (then the partial run is returned). ``max_step``: the integrator's
    longest step (s; a road's short obstacle needs one); ``tolerances``: (rtol, atol) (None: the
    solver's defaults)."""
    sim, p = car.simulator(loop, max_step, tolerances)
    with interruptible():
        sol = sim.run(inputs=inputs, parameters=p, duration=duration, output_step=dt, initial_speed=speed,
                      throw=throw)  # fmt: skip
    tyres = run_tyres(car)
    if tyres is not None:  # the tyre files' ranges, for `ProcedureResult.warnings`
        sol.meta["tyres"] = tyres
    return sol


def kpi_gradient(kpi: str, value: float, d, names: list[str], car: Vehicle, reference: dict, method: str,
                 **extra) -> dict:  # fmt: skip
    """The record of one KPI's gradient: its value, dKPI/dp (``d`` in ``names`` order) and the
    normalised (p / KPI) dKPI/dp, a parameter at 0 taking its ``reference`` value (the
    gradient run's), the method, and any ``extra`` entries (e.g. what is not differentiated)."""
    P = car.values
    grad = {n: float(d[j]) for j, n in enumerate(names)}
    scale = {n: (P[n] if P.get(n, 0) != 0 else reference.get(n, 1.0)) for n in names}
    return {
        "kpi": kpi,
        "value": float(value),
        "gradient": grad,
        "normalised": {n: grad[n] * scale[n] / value for n in names},
        "reference_values": {n: float(scale[n]) for n in names if P.get(n, 0) == 0},
        "method": method,
        **extra,
    }


def steady_state_values(sol, t_from: float) -> dict[str, float]:
    """Means from ``t_from`` to the end of: speed, yaw rate, lateral velocity, a_y, delta_sw."""
    k = sol.t >= t_from
    vx, vy = sol["vx_b"][k], sol["vy_b"][k]
    return {
        "v": float(np.mean(sol["v"][k])),
        "vx": float(np.mean(vx)),
        "vy": float(np.mean(vy)),
        "r": float(np.mean(sol["yaw_rate"][k])),
        "ay": float(np.mean(sol["ay_b"][k])),
        "delta_sw": float(np.mean(sol["delta_sw"][k])),
    }


@dataclass(frozen=True)
class SingleTrack:
    """The linear single-track model: mass, yaw inertia, axle distances, effective stiffnesses."""

    m: float
    I_z: float
    a: float
    b: float
    C_f: float
    C_r: float
    i_s: float

    @property
    def L(self) -> float:
        return self.a + self.b

    @property
    def understeer(self) -> float:
        """K in rad per m/s^2: delta = L / R + K a_y."""
        return self.m / self.L * (self.b / self.C_f - self.a / self.C_r)

    def yaw_gain(self, v: float) -> float:
        """Steady yaw rate over steering-wheel angle (1/s)."""
        return v / self.L / (1 + self.understeer * v**2 / self.L) / self.i_s

    def matrices(self, v: float):
        m, Iz, a, b, Cf, Cr = self.m, self.I_z, self.a, self.b, self.C_f, self.C_r
        A = np.array(
            [
                [-(Cf + Cr) / (m * v), -v - (a * Cf - b * Cr) / (m * v)],
                [-(a * Cf - b * Cr) / (Iz * v), -(a * a * Cf + b * b * Cr) / (Iz * v)],
            ]
        )
        B = np.array([Cf / m, a * Cf / Iz]) / self.i_s  # per steering-wheel angle
        return A, B

    def response(self, v: float, f: np.ndarray):
        """Complex yaw-rate and lateral-acceleration responses per steering-wheel angle at ``f`` Hz."""
        A, B = self.matrices(v)
        r, ay = [], []
        for fk in np.atleast_1d(f):
            s = 2j * np.pi * fk
            x = np.linalg.solve(s * np.eye(2) - A, B)
            r.append(x[1])
            ay.append(s * x[0] + v * x[1])  # a_y = dv_y/dt + v r
        return np.array(r), np.array(ay)

    def step(self, v: float, t: np.ndarray, delta_sw: np.ndarray):
        """Yaw rate and a_y of the single-track model to a steering-wheel history (scipy's lsim)."""
        from scipy.signal import lsim

        A, B = self.matrices(v)
        C = np.array([[0.0, 1.0], A[0] + np.array([0.0, v])])
        D = np.array([[0.0], [B[0]]])
        _, y, _ = lsim((A, B.reshape(2, 1), C, D), delta_sw, t)
        return y[:, 0], y[:, 1]


def single_track(car: Vehicle, steady: dict[str, float]) -> SingleTrack:
    """The single-track model with the effective axle stiffnesses of a steady state (module docstring)."""
    P = car.values
    a, b, m = P["a"], P["b"], P["m"]
    L = a + b
    v, vy, r, ay = steady["vx"], steady["vy"], steady["r"], steady["v"] * steady["r"]
    alpha_f = steady["delta_sw"] / P["i_s"] - (vy + a * r) / v
    alpha_r = -(vy - b * r) / v
    if abs(alpha_f) < 1e-6 or abs(alpha_r) < 1e-6:
        raise ParameterError("the steady state has no lateral acceleration to read cornering stiffnesses from")
    C_f = m * ay * b / L / alpha_f
    C_r = m * ay * a / L / alpha_r
    return SingleTrack(m=m, I_z=P["I_zz"], a=a, b=b, C_f=C_f, C_r=C_r, i_s=P["i_s"])


def response_times(t, u, y, t_input):
    """(time from 50 % input to 90 % steady response, to the peak, overshoot) of a step response.

    ``u`` the input, ``y`` the response, both steady at the end; ``t_input`` a time before the step.
    """
    u_ss, y_ss = np.mean(u[-20:]), np.mean(y[-20:])
    k50 = int(np.argmax(np.abs(u - u[0]) >= 0.5 * abs(u_ss - u[0])))
    t50 = float(np.interp(0.5 * (u_ss - u[0]) + u[0], u[k50 - 1 : k50 + 1], t[k50 - 1 : k50 + 1]))
    rel = (y - y[0]) / (y_ss - y[0])
    k90 = int(np.argmax(rel >= 0.9))
    t90 = float(np.interp(0.9, rel[k90 - 1 : k90 + 1], t[k90 - 1 : k90 + 1]))
    after = t >= t_input
    kp = int(np.argmax(np.where(after, rel, -np.inf)))
    return t90 - t50, float(t[kp]) - t50, float(rel[kp] - 1.0)
