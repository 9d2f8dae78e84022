"""One record per standard test procedure, and the table of them (`PROCEDURES`).

A `Procedure` holds what every other place needs to know about a procedure: its function,
its KPI gradient function, its KPIs with units, its command-line options, and why each
KPI it does not differentiate is not differentiated. The ``procedure`` and ``optimise``
commands (options, choices, help, ``--gradient``), ``ve.procedures``, the README's table
of procedures (`markdown_table`) and the tests read this table; adding a procedure is one
new record here and its function.

The functions are named by module and attribute and imported at their first call, so the
command line reads the records (for ``--help``) without importing the model's numerics.
"""

from __future__ import annotations

import importlib
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import NamedTuple

from vehicle_eom.derive.corners import WHEEL_SUFFIX
from vehicle_eom.runtime.errors import ParameterError

_PACKAGE = "vehicle_eom.runtime.procedures"


def gradient_parameters(car, free: list[str] | None, settings: bool = False) -> list[str]:
    """The vehicle parameters a KPI gradient is taken to: ``free``, or every one the variant uses
    but g and the road slopes (`public.SETTINGS`, which ``settings=True`` adds), the tyre
    switches, the tyre coefficients at zero (`public.used_parameters`) and the road's data
    (``road_*``: a road's profile and friction)."""
    from vehicle_eom.runtime.public import used_parameters

    if free:
        return [n for n in free if not n.startswith("drv_")]
    # the road's own data (its profile's samples, its friction) are the road's, not the car's
    names = used_parameters(car.model, settings, car.values)
    return [n for n in names if not n.startswith(("drv_", "road_"))]


@dataclass(frozen=True)
class Lazy:
    """A function named by its module and attribute, imported when first called.

    ``package``: the package ``module`` is in (runtime/procedures/ by default; empty for a
    module named in full, as a record of one's own names it: `function_of`).
    """

    module: str
    name: str
    package: str = _PACKAGE

    def resolve(self) -> Callable:
        where = f"{self.package}.{self.module}" if self.package else self.module
        try:
            module = importlib.import_module(where)
        except ImportError as err:
            raise ParameterError(
                f"procedure function {self!r}: cannot import the module {where} ({err}); install it or put its "
                "folder on sys.path"
            ) from err
        fn = getattr(module, self.name, None)
        if not callable(fn):
            raise ParameterError(
                f"procedure function {self!r}: the module {where} has no function {self.name!r}; name one it defines"
            )
        return fn

    def __call__(self, *args, **kwargs):
        return self.resolve()(*args, **kwargs)

    def __repr__(self) -> str:
        return f"{self.package}.{self.module}.{self.name}" if self.package else f"{self.module}:{self.name}"


@dataclass(frozen=True)
class Given:
    """A function given as a callable (a record of one's own)."""

    function: Callable

    def resolve(self) -> Callable:
        return self.function

    def __call__(self, *args, **kwargs):
        return self.function(*args, **kwargs)

    def __repr__(self) -> str:
        fn = self.function
        return f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"


_DOTTED = re.compile(r"[A-Za-z_][\w]*(?:\.[A-Za-z_][\w]*)*:[A-Za-z_][\w]*")


def function_of(target, what: str) -> Lazy | Given:
    """A record's function from ``target``: a `Lazy` (or another object whose ``resolve()`` gives the
    function), a callable, or a dotted path ``"package.module:function"``.

    The path is imported at the first call (so reading the records imports nothing); a
    malformed one is a ParameterError naming ``what`` and the form.
    """
    if isinstance(target, (Lazy, Given)) or callable(getattr(target, "resolve", None)):
        return target  # a reference that resolves to its function
    if isinstance(target, str):
        if not _DOTTED.fullmatch(target):
            raise ParameterError(
                f"{what} {target!r} is not a dotted path: write it as 'package.module:function', e.g. "
                "'my_tests.cornering:constant_radius'"
            )
        module, name = target.split(":")
        return Lazy(module, name, package="")
    if callable(target):
        return Given(target)
    raise ParameterError(f"{what} is {target!r}; give a callable or a dotted path 'package.module:function'")


class Kpi(NamedTuple):
    """A KPI's unit (``-`` for a ratio, ``yes/no`` for a pass/fail), what it measures, and what
    a value of NaN or None means (the summary and report.md print that instead of the number)."""

    unit: str
    description: str
    missing: str = "not available"


#: units that `format_kpi` never appends (a ratio, a pass/fail)
UNITLESS = ("", "-", "yes/no")


def format_kpi(value, unit: str = "", missing: str = "not available") -> str:
    """A KPI value as the console summary and report.md print it, for every type a KPI takes.

    A bool is yes or no, None and NaN are ``missing`` (what they mean for this KPI), an
    integer is printed whole, a float to 4 significant digits, a list or tuple is its
    elements joined by commas (a wheel name in capitals: FL, RR) or ``none`` when empty, a
    string as it is; a number or a list of numbers gets ``unit`` unless it is one of `UNITLESS`.
    """
    shown, numeric = _format_value(value, missing)
    return f"{shown} {unit}" if numeric and unit not in UNITLESS else shown


WHEELS = tuple(WHEEL_SUFFIX.values())


def _format_value(value, missing: str) -> tuple[str, bool]:
    """(text, whether it is a number a unit belongs to)."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):  # numpy scalars and arrays
        value = value.tolist()
    if value is None:
        return missing, False
    if isinstance(value, bool):
        return ("yes" if value else "no"), False
    if isinstance(value, int):
        return str(value), True
    if isinstance(value, float):
        return (missing, False) if math.isnan(value) else (f"{value:.4g}", True)
    if isinstance(value, (list, tuple)):
        if not value:
            return "none", False
        parts = [_format_value(v, missing) for v in value]
        numeric = all(n for _, n in parts)
        return ", ".join(t.upper() if isinstance(v, str) and v in WHEELS else t
                         for (t, _), v in zip(parts, value)), numeric  # fmt: skip
    return str(value), False


@dataclass(frozen=True)
class Option:
    """A command-line option of ``vehicle-eom procedure`` that this procedure takes.

    ``flag`` is the option without its dashes, ``keyword`` the function's keyword argument,
    ``default`` the function's default (in ``unit``), ``help`` what it sets.
    """

    flag: str
    keyword: str
    unit: str
    default: float | str
    help: str
    metavar: str
    type: type = float

    @property
    def shown_default(self) -> str:
        """The default as the help and the README print it."""
        return f"{self.default:g}" if isinstance(self.default, (int, float)) else str(self.default)


@dataclass(frozen=True, eq=False)
class Procedure:
    """One standard test procedure (module docstring).

    Attributes
    ----------
    name : str
        The command-line name (``vehicle-eom procedure NAME``).
    standard : str
        The standard it follows, as its result and report name it.
    summary : str
        What runs, in a sentence (the README's table).
    function : Lazy, callable or str
        ``function(**options) -> ProcedureResult``; the record is callable the same way. A
        function outside the package is a callable or its dotted path
        ``"package.module:function"``, imported at the first call (`function_of`).
    gradient : Lazy, callable, str or None
        ``gradient(result, free=None[, kpis=None])`` -> one gradient record or {kpi: record};
        None when no KPI is differentiated.
    kpis : Mapping[str, Kpi]
        Every KPI of the result, in the result's order: name -> (unit, description).
    options : tuple of Option
        The command-line options it takes besides the model's.
    not_differentiable : Mapping[str, str]
        KPI -> why its gradient is not taken; every other KPI is differentiated.
    """

    name: str
    standard: str
    summary: str
    function: Lazy | Given
    gradient: Lazy | Given | None
    kpis: Mapping[str, Kpi]
    options: tuple[Option, ...] = ()
    not_differentiable: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self):
        what = f"procedure record {self.name!r}:"
        object.__setattr__(self, "function", function_of(self.function, f"{what} function"))
        if self.gradient is not None:
            object.__setattr__(self, "gradient", function_of(self.gradient, f"{what} gradient"))
        object.__setattr__(self, "kpis", MappingProxyType({k: Kpi(*v) for k, v in self.kpis.items()}))
        object.__setattr__(self, "not_differentiable", MappingProxyType(dict(self.not_differentiable)))
        object.__setattr__(self, "options", tuple(self.options))
        problems = [f"not_differentiable names {k!r}, which is not a KPI" for k in self.not_differentiable
                    if k not in self.kpis]  # fmt: skip
        if self.gradient is None and set(self.kpis) - set(self.not_differentiable):
            problems.append("no gradient function, so every KPI needs a reason in not_differentiable")
        if self.gradient is not None and not self.differentiated:
            problems.append("a gradient function, but every KPI is listed as not differentiable")
        flags = [o.flag for o in self.options]
        if len(set(flags)) != len(flags):
            problems.append(f"an option given twice: {flags}")
        if problems:
            raise ValueError(f"procedure record {self.name!r}: " + "; ".join(problems))

    def __call__(self, **kwargs):
        """Run the procedure: ``function(**kwargs)``, a `ProcedureResult`."""
        return self.function(**kwargs)

    def __repr__(self) -> str:
        return f"Procedure({self.name}: {self.standard}; KPIs {', '.join(self.kpis)})"

    @property
    def differentiated(self) -> tuple[str, ...]:
        """The KPIs whose gradients `gradients` gives (in the KPIs' order)."""
        if self.gradient is None:
            return ()
        return tuple(k for k in self.kpis if k not in self.not_differentiable)

    def kpi(self, key: str) -> Kpi:
        """The unit and description of a result's KPI ``key``; ('', '') for one the record does not know.

        A KPI named after a setting (acceleration's ``time_0_60_s`` at ``--speed 60``) is
        found by its name with the numbers ignored.
        """
        if key in self.kpis:
            return self.kpis[key]
        shape = re.sub(r"\d+(?:\.\d+)?", "#", key)
        return next((v for k, v in self.kpis.items() if re.sub(r"\d+(?:\.\d+)?", "#", k) == shape), Kpi("", ""))

    def format(self, key: str, value) -> str:
        """The KPI ``key``'s ``value`` as printed (`format_kpi` with its unit and missing text)."""
        unit, _, missing = self.kpi(key)
        return format_kpi(value, unit, missing)

    def why_not_differentiated(self) -> str:
        """One line: why the KPIs without a gradient have none."""
        return "; ".join(f"{k}: {why}" for k, why in self.not_differentiable.items())

    def gradients(self, result, free: list[str] | None = None, kpis: list[str] | None = None,
                  settings: bool = False) -> dict:  # fmt: skip
        """{kpi: gradient record} of the differentiated KPIs of ``result`` (or those of ``kpis``),
        each with the KPI's ``unit``.

        ``free`` are the parameters (default: every one the variant uses but g and the road
        slopes, `public.SETTINGS`, which ``settings=True`` adds). A gradient function that
        takes ``kpis`` is told which are wanted and skips the others' work.
        """
        want = list(kpis) if kpis else list(self.differentiated)
        unknown = [k for k in want if k not in self.differentiated]
        if unknown:
            why = "; ".join(f"{k}: {self.not_differentiable.get(k, 'not a KPI of ' + self.name)}" for k in unknown)
            have = ", ".join(self.differentiated) or "none"
            raise ParameterError(f"{self.name} has no gradient of {', '.join(unknown)} ({why}); differentiated: {have}")
        import inspect

        if not free and settings:
            free = gradient_parameters(result.data["car"], None, settings=True)
        fn = self.gradient.resolve()
        got = fn(result, free, kpis=want) if "kpis" in inspect.signature(fn).parameters else fn(result, free)
        if "kpi" in got:  # one KPI's record
            got = {got["kpi"]: got}
        return {k: {**got[k], "unit": self.kpi(k).unit} for k in want}


_SPEED = "test speed"
_NOT_YET = "not differentiated yet"

STEADY_STATE_CIRCULAR = Procedure(
    name="steady-state-circular",
    standard="ISO 4138 (steady-state circular driving, constant radius, continuous speed increase)",
    summary="circle of 100 m, target speed rising at 0.1 m/s² from a_y = 0.3 m/s² until the car leaves the "
    "circle, in the gear for 0.6 μ g",
    function=Lazy("handling", "steady_state_circular"),
    gradient=Lazy("handling", "steady_state_circular_gradient"),
    kpis={
        "understeer_gradient_deg_per_g": (
            "deg/g",
            "d(δ_sw/i_s − L r/v)/da_y over 0.5–2 m/s², the range where the "
            "curves are straight within 3 % (L r/v: the Ackermann angle of the path "
            "driven)",
        ),
        "sideslip_gradient_deg_per_g": ("deg/g", "dβ/da_y over the same range"),
        "roll_gradient_deg_per_g": ("deg/g", "dφ/da_y over the same range, outward roll positive"),
        "max_lateral_acceleration": (
            "m/s^2",
            "largest 1 s mean of a_y (where the tyres saturate, the car drifts off the circle)",
        ),
    },
    options=(Option("radius", "radius", "m", 100.0, "circle radius", "M"),),
    not_differentiable={
        "sideslip_gradient_deg_per_g": f"{_NOT_YET} (the understeer gradient's slope chain rule would give it)",
        "roll_gradient_deg_per_g": f"{_NOT_YET} (the understeer gradient's slope chain rule would give it)",
        "max_lateral_acceleration": "a maximum over windows of a run that leaves the circle",
    },
)

STEP_STEER = Procedure(
    name="step-steer",
    standard="ISO 7401 (lateral transient response, step steer input)",
    summary="80 km/h held, steering wheel at 400°/s to the angle for a steady 4 m/s² (secant on the run's own gain)",
    function=Lazy("handling", "step_steer"),
    gradient=Lazy("handling", "step_steer_gradients"),
    kpis={
        "yaw_rate_response_time_s": ("s", "50 % of the steering input to 90 % of the steady yaw rate"),
        "yaw_rate_peak_time_s": ("s", "50 % of the steering input to the yaw rate's peak"),
        "yaw_rate_overshoot": ("-", "peak over steady yaw rate, less 1"),
        "lateral_acceleration_response_time_s": ("s", "50 % of the steering input to 90 % of the steady a_y"),
        "yaw_rate_gain": ("1/s", "steady yaw rate over steering-wheel angle"),
        "steering_wheel_angle_deg": ("deg", "the step's amplitude (found for the steady a_y, or given)"),
    },
    options=(Option("speed", "speed_kmh", "km/h", 80.0, _SPEED, "KMH"),),
    not_differentiable={
        "yaw_rate_peak_time_s": "a sampled maximum's time, piecewise constant in the parameters",
        "steering_wheel_angle_deg": "the input the search sets (its dependence is inside yaw_rate_gain's gradient)",
    },
)

FREQUENCY_RESPONSE = Procedure(
    name="frequency-response",
    standard="ISO 7401 (lateral transient response, frequency response by stepped sine steering)",
    summary="stepped sines 0.1–3 Hz at the amplitude of a steady 2 m/s² (each frequency: ≥ 1 s to settle, two "
    "cycles fitted), on one chart with the linear single-track model",
    function=Lazy("handling", "frequency_response"),
    gradient=Lazy("handling", "frequency_response_gradients"),
    kpis={
        "yaw_rate_gain_1hz_ratio": ("-", "yaw-rate gain at 1 Hz over the steady gain"),
        "yaw_rate_phase_1hz_deg": ("deg", "yaw-rate phase at 1 Hz (negative: the yaw rate lags)"),
        "lateral_acceleration_gain_1hz_ratio": ("-", "a_y gain at 1 Hz over the steady gain"),
        "lateral_acceleration_phase_1hz_deg": ("deg", "a_y phase at 1 Hz"),
        "yaw_rate_steady_gain": ("1/s", "steady yaw rate over steering-wheel angle at the sines' amplitude"),
    },
    options=(Option("speed", "speed_kmh", "km/h", 80.0, _SPEED, "KMH"),),
    not_differentiable={
        "lateral_acceleration_gain_1hz_ratio": f"{_NOT_YET} (the yaw rate's Fourier chain rule would give it)",
        "lateral_acceleration_phase_1hz_deg": f"{_NOT_YET} (the yaw rate's Fourier chain rule would give it)",
        "yaw_rate_steady_gain": f"{_NOT_YET} here (the step steer's yaw_rate_gain is)",
    },
)

DOUBLE_LANE_CHANGE = Procedure(
    name="double-lane-change",
    standard="ISO 3888-1 (severe lane-change manoeuvre, double lane change)",
    summary="the driver follows the lane centres at the entry speed (80 km/h), pedal released at the entry",
    function=Lazy("avoidance", "double_lane_change"),
    gradient=None,
    kpis={
        "passed": (
            "yes/no",
            "no cone touched by the body rectangle (width = larger track + 0.25 m, 0.85 m ahead "
            "of the front axle, 0.95 m behind the rear one)",
        ),
        "max_passed_speed_kmh": (
            "km/h",
            "highest entry speed that passes (bisection, 40–140 km/h to 1 km/h)",
            "none passes",
        ),
        "peak_lateral_acceleration": ("m/s^2", "largest absolute a_y at the test speed"),
        "min_cone_clearance": ("m", "least distance of the body outline to a cone (negative: a cone touched)"),
    },
    options=(Option("speed", "speed_kmh", "km/h", 80.0, "entry speed", "KMH"),),
    not_differentiable={
        "passed": "a pass/fail",
        "max_passed_speed_kmh": "a bisection on the pass/fail",
        "peak_lateral_acceleration": "a sampled maximum; " + _NOT_YET,
        "min_cone_clearance": "a minimum over cones and samples; " + _NOT_YET,
    },
)

SINE_WITH_DWELL = Procedure(
    name="sine-with-dwell",
    standard="FMVSS 126 / UN R140 (electronic stability control, sine with dwell)",
    summary="A for 0.3 g from a 13.5°/s steer at 80 km/h (linear fit over 0.1–0.375 g), then 0.7 Hz sines with "
    "500 ms dwell at 1.5 A, 2 A, … (≤ 6.5 A, ≤ 270°), coasting, left first",
    function=Lazy("avoidance", "sine_with_dwell"),
    gradient=Lazy("avoidance", "sine_with_dwell_gradient"),
    kpis={
        "yaw_rate_ratio_1s": (
            "-",
            "yaw rate 1 s after the completion of steer over the first peak after the reversal (worst of the series)",
        ),
        "yaw_rate_ratio_1_75s": ("-", "the same 1.75 s after the completion of steer"),
        "lateral_displacement_1_07s": (
            "m",
            "lateral displacement 1.07 s after the beginning of steer (least over ≥ 5 A)",
            "no run of 5 A or more",
        ),
        "passed": ("yes/no", "at most 35 % and 20 %, at least 1.83 m"),
        "steering_angle_0_3g_deg": ("deg", "A, the steering-wheel angle for 0.3 g"),
        "yaw_rate_ratio_1s_without_esc": (
            "-",
            "yaw_rate_ratio_1s of the series without ESC (with --esc the series runs again without it)",
            "not run",
        ),
        "yaw_rate_ratio_1_75s_without_esc": ("-", "the same for yaw_rate_ratio_1_75s", "not run"),
        "lateral_displacement_1_07s_without_esc": (
            "m",
            "the same for lateral_displacement_1_07s",
            "not run, or no run of 5 A or more",
        ),
        "passed_without_esc": ("yes/no", "whether the car passes without ESC", "not run"),
    },
    options=(Option("speed", "speed_kmh", "km/h", 80.0, _SPEED, "KMH"),),
    not_differentiable={
        "yaw_rate_ratio_1_75s": f"{_NOT_YET} (yaw_rate_ratio_1s's rule would give it)",
        "lateral_displacement_1_07s": f"a minimum over the runs; {_NOT_YET}",
        "passed": "a pass/fail",
        "steering_angle_0_3g_deg": "the input the slowly increasing steer sets (a linear fit over runs)",
        "yaw_rate_ratio_1s_without_esc": "the comparison run's; its own run's yaw_rate_ratio_1s is",
        "yaw_rate_ratio_1_75s_without_esc": _NOT_YET,
        "lateral_displacement_1_07s_without_esc": _NOT_YET,
        "passed_without_esc": "a pass/fail",
    },
)

BRAKING = Procedure(
    name="braking",
    standard="straight-line braking to standstill (MFDD as in UN R13-H)",
    summary="from 100 km/h in the gear for that speed, pedal released, brake torque m r_w a for a = 6 m/s² (the "
    "default car's rear wheels lock at 8 m/s², slip ratio −0.99) over 0.2 s from t = 0.5 s, clutch by the driver",
    function=Lazy("longitudinal", "braking"),
    gradient=Lazy("longitudinal", "braking_gradient"),
    kpis={
        "stopping_distance": ("m", "brake onset to rest"),
        "mean_fully_developed_deceleration": (
            "m/s^2",
            "(v_b² − v_e²)/2(s_e − s_b), 80 % to 10 % of the initial speed",
        ),
        "stopped": (
            "yes/no",
            "at rest at the end: < 1 mm of movement in the last second, no wheel turned back by "
            "more than 5 mm at its tread, crank never backwards",
        ),
        "stopping_time_s": ("s", "brake onset to rest"),
        "engine_speed_at_rest_rpm": ("rpm", "crank speed at the end"),
        "peak_deceleration": ("m/s^2", "largest −a_x"),
        "max_wheel_rollback": ("m", "largest backward turn of a wheel, at its tread"),
        "min_engine_speed_rpm": ("rpm", "lowest crank speed"),
        "movement_last_second": ("m", "travel in the last second"),
        "heading_change_deg": ("deg", "largest change of the heading from the brake's onset"),
        "max_steer_deg": ("deg", "largest steering-wheel angle of the driver holding the line"),
        "locked_wheels": ("-", "the wheels (fl, fr, rl, rr) whose slip ratio fell below −0.9 above 2 m/s; empty: none"),
    },
    options=(
        Option("speed", "speed_kmh", "km/h", 100.0, "initial speed", "KMH"),
        Option("deceleration", "deceleration", "m/s^2", 6.0, "the deceleration the brake torque is set for", "M_S2"),
    ),
    not_differentiable={
        "mean_fully_developed_deceleration": f"{_NOT_YET} (two speed crossings, as the stop's)",
        "stopped": "a yes/no",
        "stopping_time_s": f"{_NOT_YET} (its crossing's derivative is inside the stopping distance's)",
        "engine_speed_at_rest_rpm": _NOT_YET,
        "peak_deceleration": f"a sampled maximum; {_NOT_YET}",
        "max_wheel_rollback": "a maximum of running maxima over samples",
        "min_engine_speed_rpm": f"a sampled minimum; {_NOT_YET}",
        "movement_last_second": "a peak-to-peak over samples, about 0 at rest",
        "heading_change_deg": f"a sampled maximum; {_NOT_YET}",
        "max_steer_deg": f"a sampled maximum; {_NOT_YET}",
        "locked_wheels": "a list of names",
    },
)


def _split_mu_kpis() -> dict:
    out = {}
    for key, label in (("abs", "with ABS"), ("no_abs", "without ABS")):
        out.update({
            f"stopping_distance_{key}": ("m", f"{label}: brake onset to rest (as the crow flies; NaN: not at rest)",
                                         "not at rest"),
            f"yaw_angle_deg_{key}": ("deg", f"{label}: largest yaw angle after the brake's onset"),
            f"max_steer_deg_{key}": ("deg", f"{label}: largest steering-wheel angle of the driver holding the line"),
            f"stopped_{key}": ("yes/no", f"{label}: at rest before the end of the run"),
            f"locked_wheels_{key}": ("-", f"{label}: wheels whose slip ratio fell below −0.9 above 2 m/s"),
        })  # fmt: skip
    return out


SPLIT_MU_BRAKING = Procedure(
    name="split-mu-braking",
    standard="ISO 14512 (straight-ahead braking on a surface with split coefficient of friction)",
    summary="from 100 km/h, full brake torque (drv_M_b_max) over 0.2 s from t = 0.5 s, left wheels on μ 0.8 and "
    "right ones on μ 0.2 (a split_mu road), the driver holding the line; run with and without ABS",
    function=Lazy("split_mu", "split_mu_braking"),
    gradient=None,
    kpis=_split_mu_kpis(),
    options=(
        Option("speed", "speed_kmh", "km/h", 100.0, "initial speed", "KMH"),
        Option("mu-left", "mu_left", "-", 0.8, "friction of the left wheels' road", "MU"),
        Option("mu-right", "mu_right", "-", 0.2, "friction of the right wheels' road", "MU"),
    ),
    not_differentiable={k: "a run that may not stop, or a pass/fail or list" for k in _split_mu_kpis()},
)


def _fishhook_kpis() -> dict:
    out = {}
    for key, label in (("esc", "with ESC"), ("no_esc", "without ESC")):
        out.update({
            f"passed_{key}": ("yes/no", f"{label}: no entry speed lifts both wheels of one side"),
            f"wheel_lift_speed_kmh_{key}": ("km/h", f"{label}: lowest entry speed that lifts a side (NaN: none)",
                                            "no lift at any speed"),
            f"min_normal_load_{key}": ("N", f"{label}: least normal load of a wheel over the series"),
            f"max_sideslip_deg_{key}": ("deg", f"{label}: largest sideslip over the series"),
            f"max_roll_deg_{key}": ("deg", f"{label}: largest roll angle over the series"),
        })  # fmt: skip
    out["steering_amplitude_deg"] = ("deg", "6.5 A, A the steering-wheel angle for 0.3 g (slowly increasing steer)")
    return out


FISHHOOK = Procedure(
    name="fishhook",
    standard="NHTSA fishhook (dynamic rollover resistance, 49 CFR 575.105 test)",
    summary="entry at 56, 64, 72 and 80 km/h coasting; steering wheel at 720°/s to 6.5 A, 250 ms dwell, to −6.5 A, "
    "3 s hold; wheel lift: both wheels of a side unloaded; with and without ESC",
    function=Lazy("rollover", "fishhook"),
    gradient=None,
    kpis=_fishhook_kpis(),
    not_differentiable={k: "a pass/fail, a search over speeds or a sampled extreme" for k in _fishhook_kpis()},
)


def _obstacle_kpis() -> dict:
    out = {}
    for key, label in (("esc", "with ESC"), ("no_esc", "without ESC")):
        out.update({
            f"passed_{key}": ("yes/no", f"{label}: no cone touched by the body outline at the test speed"),
            f"max_passed_speed_kmh_{key}": ("km/h", f"{label}: highest entry speed that passes (bisection, 40–140 km/h "
                                            "to 1 km/h; NaN: none)", "none passes"),
            f"min_cone_clearance_{key}": ("m", f"{label}: least distance of the body outline to a cone"),
            f"peak_lateral_acceleration_{key}": ("m/s^2", f"{label}: largest absolute a_y at the test speed"),
            f"wheel_lift_{key}": ("yes/no", f"{label}: both wheels of a side unloaded at once at the test speed"),
        })  # fmt: skip
    return out


OBSTACLE_AVOIDANCE = Procedure(
    name="obstacle-avoidance",
    standard="ISO 3888-2 (severe lane-change manoeuvre, obstacle avoidance)",
    summary="the driver follows the smoothest path inside the cones of the ISO 3888-2 layout (the gates path) at "
    "the entry speed (80 km/h), pedal released at the entry; with and without ESC",
    function=Lazy("obstacle", "obstacle_avoidance"),
    gradient=None,
    kpis=_obstacle_kpis(),
    options=(Option("speed", "speed_kmh", "km/h", 80.0, "entry speed", "KMH"),),
    not_differentiable={k: "a pass/fail, a bisection or a minimum over cones and samples" for k in _obstacle_kpis()},
)

ACCELERATION = Procedure(
    name="acceleration",
    standard="full-pedal acceleration from standstill (0-100 km/h) with upshifts",
    summary="from rest, engine idling, clutch open; full pedal (`drv_phi_max`) and the clutch command closing over "
    "0.3 s in first gear, traction control on, upshifts at 4500 rpm",
    function=Lazy("longitudinal", "acceleration"),
    gradient=None,
    kpis={
        "time_0_100_s": ("s", "rest to the target speed (time_0_SPEED_s at another --speed)"),
        "shifts": ("-", "number of upshifts"),
        "shift_times_s": ("s", "time of each upshift"),
        "engine_speed_at_shifts_rpm": ("rpm", "engine speed at each upshift"),
        "peak_acceleration": ("m/s^2", "largest a_x up to 1 s after the target speed"),
        "peak_driven_wheel_slip": ("-", "largest slip ratio of the driven wheels"),
        "min_engine_speed_rpm": ("rpm", "lowest engine speed"),
    },
    options=(
        Option("speed", "speed_kmh", "km/h", 100.0, "target speed", "KMH"),
        Option("shift-rpm", "shift_rpm", "rpm", 4500.0, "engine speed of the upshifts", "RPM"),
    ),
    not_differentiable={
        "time_0_100_s": "rests on shift times that are threshold crossings of their own",
        "shifts": "a whole number",
        "shift_times_s": "threshold crossings found run by run, each run starting at the last shift",
        "engine_speed_at_shifts_rpm": "the shift speed by construction, up to the sampling",
        "peak_acceleration": f"a sampled maximum; {_NOT_YET}",
        "peak_driven_wheel_slip": f"a sampled maximum; {_NOT_YET}",
        "min_engine_speed_rpm": f"a sampled minimum; {_NOT_YET}",
    },
)

def _ride_kpis() -> dict:
    out = {"aw_x": ("m/s^2", "ISO 2631-1 W_d-weighted r.m.s. of the seat's longitudinal acceleration"),
           "aw_y": ("m/s^2", "ISO 2631-1 W_d-weighted r.m.s. of the seat's lateral acceleration"),
           "aw_z": ("m/s^2", "ISO 2631-1 W_k-weighted r.m.s. of the seat's vertical acceleration"),
           "vdv_x": ("m/s^1.75", "ISO 2631-1 vibration dose value, longitudinal (W_d)"),
           "vdv_y": ("m/s^1.75", "ISO 2631-1 vibration dose value, lateral (W_d)"),
           "vdv_z": ("m/s^1.75", "ISO 2631-1 vibration dose value, vertical (W_k)")}  # fmt: skip
    for key, (unit, what) in {"dlc": ("-", "dynamic load coefficient std(N) / mean(N)"),
                              "N_min": ("N", "least contact force"),
                              "travel_rms": ("m", "suspension travel r.m.s. about its mean"),
                              "travel_peak": ("m", "largest suspension travel from its mean")}.items():  # fmt: skip
        out.update({f"{key}{i}": (unit, f"{what}, wheel {i} ({w})") for i, w in enumerate(WHEELS, 1)})
    return out


RIDE = Procedure(
    name="ride",
    standard="ride comfort on an ISO 8608 road (ISO 2631-1 weighted r.m.s. and VDV)",
    summary="straight at 72 km/h over 200 m of an ISO 8608 class C road (both tracks, seed 1), the driver "
    "holding line and speed; KPIs from 2 s on at the seat point (default the centre of mass); chart: "
    "the seat acceleration's PSD",
    function=Lazy("comfort", "ride"),
    gradient=Lazy("comfort", "ride_gradient"),
    kpis=_ride_kpis(),
    options=(
        Option("class", "road_class", "", "C", "ISO 8608 road class A-H", "CLASS", str),
        Option("speed", "speed_kmh", "km/h", 72.0, _SPEED, "KMH"),
        Option("length", "length", "m", 200.0, "length of road driven", "M"),
    ),
)

BUMP = Procedure(
    name="bump",
    standard="ride over an obstacle (ISO 2631-1 weighted r.m.s. and VDV, road holding)",
    summary="straight at 30 km/h over a cosine bump 0.05 m high, 0.5 m long across both tracks 10 m ahead, the "
    "driver holding line and speed; KPIs from 2 s on; chart: road, heave, seat acceleration, normal loads",
    function=Lazy("comfort", "bump"),
    gradient=Lazy("comfort", "ride_gradient"),
    kpis=_ride_kpis(),
    options=(
        Option("height", "height", "m", 0.05, "bump height (negative: a dip)", "M"),
        Option("length", "length", "m", 0.5, "bump length along the road", "M"),
        Option("speed", "speed_kmh", "km/h", 30.0, _SPEED, "KMH"),
    ),
)

#: command-line name -> record, in the README's order
PROCEDURES: dict[str, Procedure] = {
    p.name: p
    for p in (
        STEADY_STATE_CIRCULAR,
        STEP_STEER,
        FREQUENCY_RESPONSE,
        DOUBLE_LANE_CHANGE,
        OBSTACLE_AVOIDANCE,
        SINE_WITH_DWELL,
        BRAKING,
        SPLIT_MU_BRAKING,
        ACCELERATION,
        FISHHOOK,
        RIDE,
        BUMP,
    )
}


def options_by_flag() -> dict[str, list[tuple[Procedure, Option]]]:
    """flag -> [(procedure, its option)] over every record: the ``procedure`` command's options."""
    out: dict[str, list[tuple[Procedure, Option]]] = {}
    for proc in PROCEDURES.values():
        for opt in proc.options:
            out.setdefault(opt.flag, []).append((proc, opt))
    return out


def option_help(flag: str) -> str:
    """The help of ``--FLAG``: what it sets, in which unit, with each procedure's default."""
    groups: dict[tuple[str, str], list[str]] = {}
    for p, o in options_by_flag()[flag]:
        groups.setdefault((o.help, o.shown_default), []).append(p.name)
    unit = options_by_flag()[flag][0][1].unit
    return (f"in {unit}; " if unit else "") + "; ".join(f"{', '.join(names)}: {what}, default {default}"
                                                       for (what, default), names in groups.items())  # fmt: skip


def gradient_help() -> str:
    """The help of ``--gradient``: which KPIs each procedure differentiates."""
    parts = [f"{p.name}: " + ("every KPI" if len(p.differentiated) == len(p.kpis) else ", ".join(p.differentiated))
             for p in PROCEDURES.values() if p.differentiated]  # fmt: skip
    none = [p.name for p in PROCEDURES.values() if not p.differentiated]
    return ("also the KPIs' gradients with respect to every parameter the variant uses but g, the road "
            "slopes and the road's data road_* (IDAS adjoints; "
            + "; ".join(parts) + f"; none of {', '.join(none)}): kpi_gradients.json and kpi_gradients.png")  # fmt: skip


def markdown_table() -> str:
    """The README's table of procedures (the tests check that the README holds this text)."""
    lines = ["| procedure | standard | what runs | options | KPIs [unit] | `--gradient` |", "|---|---|---|---|---|---|"]
    for p in PROCEDURES.values():
        opts = ", ".join(f"`--{o.flag}` {o.shown_default} {o.unit}".rstrip() for o in p.options)
        kpis = "; ".join(f"`{k}` [{u}]: {d}" for k, (u, d, _) in p.kpis.items())
        grad = ", ".join(f"`{k}`" for k in p.differentiated) or "none"
        lines.append(f"| `{p.name}` | {p.standard} | {p.summary} | {opts} | {kpis} | {grad} |")
    return "\n".join(lines) + "\n"
