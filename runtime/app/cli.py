"""The vehicle-eom command and its subcommands.

derive           regenerate generated/ (or --out DIR) from derive/; --check for staleness
params           list every parameter with value, unit, description and source
simulate         run a scenario, write timeseries.csv, summary.json and plots
compare          the paper's experiment with both approaches (the main job)
fit              fit named parameters to measured time series (IDAS sensitivities)
fit-map          fit the static engine maps (eq 14-16) to steady-state tables
sensitivity      local normalised sensitivities over time (IDAS forward sensitivities or adjoints)
gradient         exact gradients of scalar results of a run (IDAS adjoints)
sweep            global sweeps (grid, random, LHS, Sobol, Morris) on a pool or a Dask cluster
procedure        a standard test procedure (ISO 4138, ISO 7401, ...) on the closed-loop driver
animate          an animation of a run (from above and from behind), GIF or MP4
optimise         move parameters so that a procedure's KPIs meet targets (adjoint gradients)
export-fmu       the model as an FMI 2.0 Model Exchange FMU (checked with FMPy)
tyre             a tyre property file (.tir) alone: its standard charts and tyre.json
modes            the model linearised at a straight run or steady turn: modes (modes.json, modes.png)
calibrate-paper  recalibrate the paper scenario's transient parameters
bench            benchmarks (derive, simulate, fit, sweep, fmu, procedures, gradient, tir, road), a table of medians

Only derive imports SymPy (lazily), so the other commands start fast.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path

from vehicle_eom.runtime import signals
from vehicle_eom.runtime.errors import ParameterError, SimulationError, VehicleEOMError


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("vehicle-eom")
    except PackageNotFoundError:
        return "0+unknown"


class _VersionAction(argparse.Action):
    """``--version``, read from the installed package's metadata only when asked for."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help="show the version and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"{parser.prog} {_version()}")
        parser.exit()


def _procedure_epilog() -> str:
    from vehicle_eom.runtime.procedures.record import PROCEDURES

    lines = ["procedures (KPIs [unit]; * differentiated by --gradient):"]
    for p in PROCEDURES.values():
        kpis = ", ".join(f"{k}{'*' if k in p.differentiated else ''} [{u}]" for k, (u, *_) in p.kpis.items())
        lines.append(f"  {p.name}: {p.standard}\n      {kpis}")
    return "\n".join(lines)


def _shipped_choices() -> dict[str, list[str]]:
    """The engine approaches, tyre laws and DOF choices of the package's model set, read from its manifest.json
    as plain JSON (the help must stay fast: no CasADi, no NumPy); empty where it cannot be read."""
    import importlib.util
    import json

    try:
        spec = importlib.util.find_spec("vehicle_eom.generated")
        folder = Path(next(iter(spec.submodule_search_locations)))
        specs = [v.get("spec", {}) for v in json.loads((folder / "manifest.json").read_text())["variants"].values()]
    except (ImportError, AttributeError, StopIteration, OSError, ValueError, KeyError, TypeError):
        return {"approach": [], "tyre": [], "dof": []}
    return {key: sorted({str(s[key]) for s in specs if key in s}) for key in ("approach", "tyre", "dof")}


#: what the engine approaches and tyre laws of the package's model set are
APPROACH_HELP = {"1": "quasi-steady (eq 15-16)", "1l": "quasi-steady on eq 13", "2": "transient fuel delivery "
                 "(eq 18)", "2s": "eq 18's state form"}  # fmt: skip
TYRE_HELP = {"mf": "Magic Formula", "mf61": "Magic Formula 6.1 / PAC2002 from tyre property files (--tir)",
             "tanh": "the tanh law"}  # fmt: skip
DOF_HELP = {"smooth": "(12 DOF, every tyre force from the slip law)", "variable": "(rolling constraints that "
            "engage and release with wheel slip: the '-vdof' variants)"}  # fmt: skip


def _choice_help(what: str, key: str, names: dict, default: str) -> str:
    have = _shipped_choices()[key]
    listed = ", ".join(f"{c} {names[c]}" if c in names else c for c in have) or "those of the model set"
    return f"{what}: {listed} (a --generated DIR may hold others; default: {default})"


def _default(default: str | dict, key: str) -> str:
    return default[key] if isinstance(default, dict) else default


def _add_model_args(p, approach=True, default: str | dict = "the scenario's"):
    p.add_argument(
        "--generated",
        type=Path,
        default=None,
        metavar="DIR",
        help="model set to load (default: the package's generated/)",
    )
    _add_vehicle_arg(p)
    if approach:
        p.add_argument(
            "--variant",
            default=None,
            metavar="NAME",
            help="model variant by name, e.g. a1-mf-ackermann from `derive --variant ... --out DIR` "
            "(wins over --approach and --tyre)",
        )
        p.add_argument(
            "--approach",
            default=None,
            help=_choice_help("engine approach", "approach", APPROACH_HELP, _default(default, "approach")),
        )
        p.add_argument(
            "--tyre",
            metavar="LAW",
            default=None,
            help=_choice_help("tyre law", "tyre", TYRE_HELP, _default(default, "tyre")),
        )
        p.add_argument(
            "--dof",
            default=None,
            metavar="DOF",
            help=_choice_help("degrees of freedom", "dof", DOF_HELP, _default(default, "dof")),
        )
        _add_tir_arg(p)


VEHICLE_HELP = ("a car of the vehicle library by name (`vehicle-eom vehicles` lists them) or a vehicle file: its "
                "parameters over the defaults, under those of a scenario and of --params")  # fmt: skip


def _add_vehicle_arg(p):
    p.add_argument("--vehicle", default=None, metavar="NAME", help=VEHICLE_HELP)


ROAD_HELP = ("a TOML file with a [road] table (kind = \"split_mu\", \"grade\", ...: README \"Roads\") or an "
             "OpenCRG file (.crg), the road "
             "under the wheels, composed into the DAE; wins over the [road] table of a scenario file")  # fmt: skip


def _add_road_arg(p):
    p.add_argument("--road", type=Path, default=None, metavar="FILE", help=ROAD_HELP)


def _road(args):
    """The road of ``--road FILE`` (read here, so a bad file fails before any work), or None."""
    path = getattr(args, "road", None)
    if path is None:
        return None
    from vehicle_eom.runtime.road import read_road

    return read_road(path)


def _add_tir_arg(p):
    p.add_argument("--tir", action="append", default=None, metavar="FILE", help=TIR_HELP)


TIR_HELP = ("tyre property file (MF 6.1, 6.2, PAC2002), or a shipped one by name (e.g. "
            "externdata_sample_225_50R17): once for both axles, twice for front and rear "
            "(--tir FRONT.tir --tir REAR.tir, or FRONT.tir,REAR.tir); its coefficients are the parameters "
            "front.NAME, rear.NAME, under every named value (--params). Chooses the mf61 tyre")  # fmt: skip


def _tir(values) -> tuple | None:
    """The --tir options as tyre file names: each as given if such a file exists, else split at commas."""
    if not values:
        return None
    from vehicle_eom.runtime.choice import tir_names

    return tuple(name for value in values for name in tir_names(value, "--tir"))


def _add_mode_args(p):
    p.add_argument("--interpreted", action="store_true")
    # compiled is the default: the former switch is still accepted and does nothing
    p.add_argument("--compiled", action="store_true", help=argparse.SUPPRESS)


def _add_controller_args(p):
    """--abs, --esc/--no-esc, --tcs: the chassis controllers in the DAE (runtime/driver/chassis.py)."""
    p.add_argument("--abs", action="store_true", help="anti-lock brakes: per-wheel slip control at abs_slip")
    p.add_argument("--esc", action=argparse.BooleanOptionalAction, default=False,
                   help="electronic stability control: yaw-rate and sideslip control by braking single wheels "
                   "(default off; sine-with-dwell with --esc also runs the series without it)")  # fmt: skip
    p.add_argument("--tcs", action="store_true",
                   help="traction control: brakes a spinning driven wheel, cuts the pedal")  # fmt: skip


def _model(args) -> dict:
    """The model choice of the common options: the keywords of `ModelChoice` the public functions take."""
    controllers = {k: bool(getattr(args, k)) for k in ("abs", "esc", "tcs") if getattr(args, k, False)}
    road = _road(args)
    if road is not None:
        controllers["road"] = road
    return dict(approach=args.approach, tyre=args.tyre, dof=args.dof, variant=args.variant, generated=args.generated,
                vehicle=getattr(args, "vehicle", None), tir=_tir(args.tir), params=list(args.params) or None,
                compiled=not getattr(args, "interpreted", False), **controllers)  # fmt: skip


#: Help of the options that mean the same in every command that has them.
COMMON_HELP = {
    "--out": "output folder (created; files in it are replaced whole, never half-written)",
    "--rtol": "relative tolerance of the integrator (default 1e-6)",
    "--atol": "absolute tolerance of the integrator (default 1e-6)",
    "--no-plots": "write no figures",
    "--params": "parameter file (TOML) on top of the defaults; may be given several times, later ones win",
    "--scenario": "built-in scenario name (paper, launch_low_mu) or a scenario TOML file",
    "--interpreted": "run the interpreted model instead of its compiled C code (the default, built once with the "
    "system C compiler, then cached)",
    "--generated": "model set to load (default: the package's generated/)",
    "--format": "output format (default table)",
    "--max-iterations": "most iterations of the least-squares fit (default 50)",
    "--data": "data file (CSV with a header row); may be given several times",
    "--output-step": "output step of the runs (s, default 0.1)",
    "--design": "sampling design: grid, random, lhs (Latin hypercube), sobol (Saltelli), morris",
    "--batch-size": "samples per batch; each finished batch is written at once (default 16)",
    "--seed": "seed of the design's random numbers (default 0)",
}


class _Parser(argparse.ArgumentParser):
    """An argument parser whose options without a help text get the common one (COMMON_HELP).

    Every ``--out`` is read by `_output_type`: an empty name is refused here, in one place.
    """

    def add_argument(self, *args, **kwargs):
        if "help" not in kwargs:
            kwargs["help"] = next((COMMON_HELP[a] for a in args if a in COMMON_HELP), None)
        if "--out" in args:
            kwargs["type"] = _output_type(str(kwargs.get("metavar", "DIR")))
        return super().add_argument(*args, **kwargs)


def _output_type(metavar: str):
    """The argparse type of an ``--out`` option: a Path, never an empty name (the working folder)."""
    is_file = metavar.startswith("FILE")
    kind, example = ("file", "out/" + metavar.replace("FILE", "name")) if is_file else ("folder", "out/run1")

    def output(text: str) -> Path:
        from vehicle_eom.runtime.files import output_path

        try:
            return output_path(text, "--out", kind, example)
        except ParameterError as err:  # argparse's message starts "argument --out: "
            raise argparse.ArgumentTypeError(str(err).removeprefix("--out ")) from err

    output.__name__ = f"output {kind}"  # argparse names the type in some of its messages
    return output


def build_parser() -> argparse.ArgumentParser:
    """The command line: the common options, then one subcommand per workflow."""
    ap = _Parser(
        prog="vehicle-eom", description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--version", action=_VersionAction)
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_model_set_commands(sub)
    _add_run_commands(sub)
    _add_fit_commands(sub)
    _add_study_commands(sub)
    _add_procedure_commands(sub)
    _add_tool_commands(sub)
    _add_tyre_commands(sub)
    _add_vehicles_command(sub)
    _add_modes_command(sub)
    return ap


def _add_model_set_commands(sub) -> None:
    """The subcommands derive and params: the model set."""
    d = sub.add_parser("derive", help="derive the equations and write the model set")
    d.add_argument("--out", type=Path, default=None, metavar="DIR", help="write here instead of generated/")
    d.add_argument(
        "--variant",
        action="append",
        default=None,
        metavar="NAME",
        help="variant(s) to derive, e.g. a1-mf or a2-tanh-ackermann (default: all standard variants)",
    )
    d.add_argument("--model", type=Path, default=None, metavar="FILE",
                   help="a Python file of your own that defines MODEL or MODELS (elements on the package's base; "
                   "README, 'Changing the model'); needs --out")  # fmt: skip
    d.add_argument("--check", action="store_true", help="only check that the model set matches derive/")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")

    pa = sub.add_parser("params", help="list the parameters")
    pa.add_argument("--format", choices=["table", "json", "toml"], default="table")
    pa.add_argument(
        "--params",
        type=Path,
        action="append",
        default=[],
        metavar="FILE",
        help="parameter file(s) to apply before listing",
    )
    _add_model_args(pa, approach=False)
    _add_tir_arg(pa)


def _add_run_commands(sub) -> None:
    """The subcommands simulate and compare: runs of a scenario."""
    from vehicle_eom.runtime.integrate.backend import BACKENDS  # the table of names, no numerics

    s = sub.add_parser("simulate", help="run a scenario")
    s.add_argument("--scenario", required=True, help="built-in scenario name (e.g. paper) or a TOML file")
    s.add_argument("--params", type=Path, action="append", default=[], metavar="FILE", help="parameter file(s)")
    s.add_argument("--out", type=Path, required=True, metavar="DIR")
    _add_mode_args(s)
    s.add_argument("--rtol", type=float, default=1e-6)
    s.add_argument("--atol", type=float, default=1e-6)
    s.add_argument("--max-steps", type=int, default=20000, help="integrator step limit per segment")
    s.add_argument(
        "--backend",
        choices=list(BACKENDS),
        default=next(iter(BACKENDS)),
        help=f"integrator: {BACKENDS.help()}; see the README's Layout section",
    )
    s.add_argument("--no-plots", action="store_true")
    _add_controller_args(s)
    _add_model_args(s)
    _add_road_arg(s)

    c = sub.add_parser("compare", help="the paper's experiment: both approaches under identical conditions")
    c.add_argument(
        "--out", type=Path, default=Path("out/compare"), metavar="DIR", help="output folder (default: out/compare)"
    )
    c.add_argument("--params", type=Path, action="append", default=[], metavar="FILE")
    c.add_argument("--scenario", default="paper")
    _add_mode_args(c)
    c.add_argument("--tyre", default=None, metavar="LAW",
                   help=_choice_help("tyre law", "tyre", TYRE_HELP, "the scenario's"))  # fmt: skip
    c.add_argument("--dof", default="smooth", metavar="DOF",
                   help=_choice_help("degrees of freedom", "dof", DOF_HELP, "smooth"))  # fmt: skip
    c.add_argument("--generated", type=Path, default=None, metavar="DIR")
    _add_vehicle_arg(c)
    _add_tir_arg(c)


def _add_fit_commands(sub) -> None:
    """The subcommands fit and fit-map: parameter identification."""
    f = sub.add_parser("fit", help="fit named parameters to measured time series (IDAS sensitivities)")
    f.add_argument(
        "--data",
        type=Path,
        action="append",
        required=True,
        metavar="FILE.csv",
        help="measured time series: column t and vocabulary columns (repeat for several experiments)",
    )
    f.add_argument("--scenario", required=True, help="scenario reproducing the measurement's inputs")
    f.add_argument("--params", type=Path, action="append", default=[], metavar="BASE.toml")
    f.add_argument("--free", required=True, help="comma-separated parameter names, e.g. alpha,q1")
    f.add_argument("--bounds", default=None, help="e.g. alpha=0.1:10,q1=0:1e-4")
    f.add_argument("--signals", default=None, help="columns to fit (default: every data column but t)")
    f.add_argument("--sigma", default=None, help="noise level per signal, e.g. v=0.05,n_d=10 (default: estimated)")
    f.add_argument("--max-iterations", type=int, default=50)
    f.add_argument("--out", type=Path, required=True, metavar="DIR")
    _add_model_args(f)
    _add_road_arg(f)

    fm = sub.add_parser("fit-map", help="fit the static engine maps (eq 14, 15, 16) to tables")
    fm.add_argument("--data", type=Path, action="append", required=True, metavar="FILE.csv")
    fm.add_argument(
        "--map",
        action="append",
        default=None,
        choices=["eq14", "eq15", "eq16"],
        help="map of each --data file, in order (default: from the columns)",
    )
    fm.add_argument("--params", type=Path, action="append", default=[], metavar="BASE.toml")
    fm.add_argument("--out", type=Path, required=True, metavar="DIR")
    fm.add_argument("--generated", type=Path, default=None, metavar="DIR")


SETTINGS_HELP = ("also rank g (a constant of nature) and the road slopes alpha_x, alpha_y (road geometry), "
                 "which set the test rather than describe the car")  # fmt: skip


def _add_study_commands(sub) -> None:
    """The subcommands sensitivity, gradient and sweep: studies of a scenario."""
    se = sub.add_parser("sensitivity", help="local normalised sensitivities (p/y) dy/dp over time")
    se.add_argument("--scenario", required=True)
    se.add_argument("--params", type=Path, action="append", default=[], metavar="FILE")
    se.add_argument("--outputs", default="v,y_c,yaw_rate", help="vocabulary columns (default v,y_c,yaw_rate)")
    se.add_argument("--free", default=None, help="parameters (default: every parameter the variant uses but g, "
                    "the road slopes, the tyre switches front.side, front.pac2002, ... and the tyre coefficients at "
                    "zero)")  # fmt: skip
    se.add_argument("--include-settings", action="store_true", help=SETTINGS_HELP)
    se.add_argument("--times", default=None, help="rank at these times (s), e.g. 2,5,10 (default: time average)")
    se.add_argument("--output-step", type=float, default=None, help="output step of the run (s, default: the "
                    "scenario's, as ve.sensitivity)")
    se.add_argument(
        "--rtol",
        type=float,
        default=1e-6,
        help="IDAS relative tolerance (default 1e-6; accelerations such as ax_b amplify the "
        "sensitivities' error, use 1e-8 or tighter for them)",
    )
    se.add_argument("--atol", type=float, default=1e-6, help="IDAS absolute tolerance (default 1e-6)")
    se.add_argument("--method", choices=["auto", "forward", "adjoint"], default="auto",
                    help="forward: IDAS forward sensitivities, one direction per parameter; adjoint: IDAS "
                    "backwards, once for all outputs and times; auto (default): adjoint when outputs x times "
                    "are fewer than the parameters")  # fmt: skip
    se.add_argument("--out", type=Path, required=True, metavar="DIR")
    _add_model_args(se)
    _add_road_arg(se)

    gr = sub.add_parser("gradient", help="exact gradients of scalar results of a run (IDAS adjoints)")
    gr.add_argument("--scenario", required=True)
    gr.add_argument("--of", required=True, metavar="RESULTS",
                    help="results: NAME@T (output at T s) or F(NAME) with F in final, mean, rms, integral, max, "
                    "min, peak; comma-separated, e.g. v@10,y_c@10,mean(ay_b)")  # fmt: skip
    gr.add_argument("--free", default=None, help="parameters (default: every parameter the variant uses but g, "
                    "the road slopes, the tyre switches front.side, front.pac2002, ... and the tyre coefficients at "
                    "zero)")  # fmt: skip
    gr.add_argument("--include-settings", action="store_true", help=SETTINGS_HELP)
    gr.add_argument("--method", choices=["adjoint", "forward"], default="adjoint",
                    help="adjoint: IDAS backwards, once for all results (default); forward: one direction per "
                    "parameter")  # fmt: skip
    gr.add_argument("--output-step", type=float, default=None, help="grid of the functionals (s, default: the "
                    "scenario's output step)")  # fmt: skip
    gr.add_argument("--params", type=Path, action="append", default=[], metavar="FILE")
    gr.add_argument("--rtol", type=float, default=1e-6)
    gr.add_argument("--atol", type=float, default=1e-6)
    gr.add_argument("--out", type=Path, required=True, metavar="DIR")
    _add_mode_args(gr)
    _add_model_args(gr)
    _add_road_arg(gr)

    sw = sub.add_parser("sweep", help="global sweep over parameter ranges (grid, random, lhs, sobol, morris)")
    sw.add_argument("--design", choices=["grid", "random", "lhs", "sobol", "morris"], required=True)
    sw.add_argument(
        "--n", type=int, required=True, help="samples (sobol: base N, a power of two; morris: trajectories)"
    )
    sw.add_argument("--ranges", type=Path, required=True, help="TOML with [ranges] name = [low, high]")
    sw.add_argument("--scenario", required=True)
    sw.add_argument("--params", type=Path, action="append", default=[], metavar="FILE")
    sw.add_argument("--out", type=Path, required=True, metavar="DIR")
    sw.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="local worker processes")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on this dask.distributed scheduler")
    sw.add_argument("--batch-size", type=int, default=16)
    sw.add_argument("--seed", type=int, default=0)
    sw.add_argument("--metric", default="v_final", help="metric for the Sobol or Morris indices")
    sw.add_argument("--output-step", type=float, default=0.1)
    _add_mode_args(sw)
    _add_model_args(sw)
    _add_road_arg(sw)


#: the model choice of a procedure, which has no scenario (runtime/choice.py's DEFAULT_APPROACH, ...)
_PROCEDURE_DEFAULT = {"approach": "1", "tyre": "mf", "dof": "smooth"}


def _add_procedure_commands(sub) -> None:
    """The subcommands procedure, animate and optimise: the standard tests."""
    from vehicle_eom.runtime.procedures.record import PROCEDURES, gradient_help, option_help, options_by_flag

    pc = sub.add_parser("procedure", help="a standard vehicle-dynamics test procedure with the closed-loop driver",
                        epilog=_procedure_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    pc.add_argument("name", choices=list(PROCEDURES), help="the procedure")
    pc.add_argument("--out", type=Path, required=True, metavar="DIR")
    for flag, takers in options_by_flag().items():
        first = takers[0][1]
        pc.add_argument(f"--{flag}", type=first.type, default=None, metavar=first.metavar, help=option_help(flag))
    pc.add_argument("--params", type=Path, action="append", default=[], metavar="FILE")
    pc.add_argument("--interpreted", action="store_true", help="run the interpreted model instead of compiled C code")
    pc.add_argument("--gradient", action="store_true", help=gradient_help())
    pc.add_argument("--include-settings", action="store_true", help=f"with --gradient: {SETTINGS_HELP}")
    _add_controller_args(pc)
    _add_model_args(pc, default=_PROCEDURE_DEFAULT)
    _add_road_arg(pc)

    an = sub.add_parser("animate", help="an animation (GIF or MP4) of a run written by simulate")
    an.add_argument(
        "--run", type=Path, required=True, metavar="DIR", help="a folder written by `simulate` (timeseries.csv)"
    )
    an.add_argument(
        "--out", type=Path, default=None, metavar="FILE", help="GIF or MP4 to write (default DIR/animation.gif)"
    )
    an.add_argument(
        "--exaggerate", type=float, default=5.0, help="factor on roll and pitch in the rear view (default 5)"
    )
    an.add_argument("--speedup", type=float, default=1.0, help="simulated seconds per second of animation (default 1)")

    op = sub.add_parser("optimise", help="move parameters so that a procedure's KPIs meet targets (adjoint gradients)")
    op.add_argument("--procedure", required=True,
                    help="test procedure whose KPIs have gradients: "
                    + "; ".join(f"{p.name} ({', '.join(p.differentiated)})" for p in PROCEDURES.values()
                                if p.differentiated))  # fmt: skip
    op.add_argument("--target", required=True, metavar="KEY=VALUE", help="KPI targets, e.g. yaw_rate_gain=0.36")
    op.add_argument("--free", required=True, help="parameters to move, e.g. i_s,k_s")
    op.add_argument("--bounds", default=None, help="e.g. i_s=12:20 (within the allowed ranges of `params`)")
    op.add_argument("--max-evaluations", type=int, default=20, help="most procedure runs (default 20)")
    op.add_argument("--params", type=Path, action="append", default=[], metavar="FILE")
    op.add_argument("--out", type=Path, required=True, metavar="DIR")
    _add_controller_args(op)
    _add_model_args(op, default=_PROCEDURE_DEFAULT)


def _add_tool_commands(sub) -> None:
    """The subcommands export-fmu, calibrate-paper and bench."""
    fx = sub.add_parser("export-fmu", help="write the model as an FMI 2.0 Model Exchange FMU")
    fx.add_argument("--out", type=Path, required=True, metavar="FILE.fmu", help="the FMU file to write")
    fx.add_argument("--scenario", default="paper", help="scenario whose parameters, inputs at t = 0 and initial "
                    "speed give the start values (default: paper)")  # fmt: skip
    fx.add_argument("--params", type=Path, action="append", default=[], metavar="FILE")
    fx.add_argument("--initial-speed", type=float, default=None, metavar="V",
                    help="speed of the trimmed start in m/s (default: the scenario's)")  # fmt: skip
    # FMI 2.0 Model Exchange is the only kind written (see the README), so no option offers another
    _add_model_args(fx, default="the --scenario's")
    fx.set_defaults(dof=None)

    cp = sub.add_parser("calibrate-paper", help="calibrate the paper scenario's transient parameters")
    cp.add_argument("--dry-run", action="store_true", help="print the result, do not rewrite paper.toml")

    b = sub.add_parser("bench", help="benchmarks; prints a table of medians")
    b.add_argument(
        "what",
        choices=["derive", "simulate", "fit", "sweep", "fmu", "procedures", "gradient", "startup", "tir", "road"],
        help="which benchmark",
    )
    b.add_argument("--repeat", type=int, default=None, help="repetitions (default per benchmark)")
    b.add_argument("--json", action="store_true", help="print JSON instead of a table")


def _add_vehicles_command(sub) -> None:
    """The subcommand vehicles: the vehicle library, and each car checked."""
    ve_ = sub.add_parser("vehicles", help="the vehicle library: each car's mass, wheelbase, source and licence; "
                         "--check runs ISO 4138 on each")  # fmt: skip
    ve_.add_argument("--check", action="store_true", help="run the steady-state circular test (ISO 4138) on each car "
                     "(understeer, roll, sideslip gradients) and, with unsprung data, the -hop variant's "
                     "ride modes, against the ranges of passenger cars")  # fmt: skip
    ve_.add_argument("--full", action="store_true", help="with --check: also the sine with dwell (with and without "
                     "ESC), braking with ABS from 100 km/h and the fishhook on each car (some minutes)")  # fmt: skip
    ve_.add_argument("--vehicle", action="append", default=None, metavar="NAME",
                     help="with --check: only this car (may be given several times)")  # fmt: skip
    ve_.add_argument("--out", type=Path, default=None, metavar="DIR",
                     help="with --check: write DIR/vehicles.md (the README's table) and DIR/vehicles.json")  # fmt: skip
    ve_.add_argument("--tyres", action="store_true", help="list the shipped tyre property files instead")
    ve_.add_argument("--interpreted", action="store_true")


def _add_tyre_commands(sub) -> None:
    """The subcommand tyre: a tyre property file on its own."""
    ty = sub.add_parser("tyre", help="a tyre property file (.tir) alone: the standard charts and tyre.json")
    ty.add_argument("--tir", type=Path, required=True, metavar="FILE",
                    help="the .tir file (MF 6.1, 6.2 or PAC2002), or a shipped one by name")  # fmt: skip
    ty.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for tyre.png and tyre.json")


def _add_modes_command(sub) -> None:
    """The subcommand modes: modal analysis at a trimmed straight run or steady turn."""
    mo = sub.add_parser("modes", help="the model linearised at a straight run or a steady turn: its modes "
                        "(modes.json, modes.png)")  # fmt: skip
    mo.add_argument("--speed", type=float, default=None, metavar="KMH", help="speed, km/h (straight alone; a turn "
                    "takes two of --speed, --radius, --lateral-acceleration)")  # fmt: skip
    mo.add_argument("--radius", type=float, default=None, metavar="M", help="radius of a steady left turn, m")
    mo.add_argument("--lateral-acceleration", type=float, default=None, metavar="M_S2",
                    help="lateral acceleration V^2/R of a steady left turn, m/s^2")  # fmt: skip
    mo.add_argument("--gear", type=int, default=None, help="gear (default: engine speed nearest 2500 rpm)")
    mo.add_argument("--scenario", default=None, help="scenario whose model choice and [parameters] to use "
                    "(default: the car of the test procedures)")  # fmt: skip
    mo.add_argument("--params", type=Path, action="append", default=[], metavar="FILE")
    mo.add_argument("--out", type=Path, required=True, metavar="DIR")
    mo.add_argument("--no-plots", action="store_true")
    _add_model_args(mo, default=_PROCEDURE_DEFAULT)


def main(argv=None) -> int:
    """The ``vehicle-eom`` command: parse ``argv``, run the command, return its exit status.

    A Ctrl-C (SIGINT) or SIGTERM at any moment, imports included, ends it with status 130
    and one line on stderr (runtime/signals.py); a signal the process was started with
    ignored (a background job's SIGINT) stays ignored. Each command imports what it needs,
    so ``--help`` and ``--version`` import none of the numerics.
    """
    previous: dict = {}
    try:
        previous = signals.install()
        return _run(argv)
    except KeyboardInterrupt:
        _ignore_interrupts()  # a second Ctrl-C while the line is printed stays quiet
        signals.report(sys.stderr)
        return signals.STATUS
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def entry() -> None:
    """The console command: `main`, then exit with its status.

    The last resort is armed (a second signal, or a command still running a moment after
    the first, ends the process at once: runtime/signals.py). After an interruption the
    process ends at once (``os._exit``), without the interpreter's finalisation: a signal
    can land inside a C extension's import or call (CasADi's), whose state finalisation
    then trips over ("Fatal Python error" and status -6 instead of 130). Every file is
    written whole or not at all, so nothing is lost.
    """
    signals.arm()
    code = main()
    if code == signals.STATUS:
        signals.flush_and_exit()
    sys.exit(code)


def _ignore_interrupts() -> None:
    if threading.current_thread() is threading.main_thread():
        for signum in signals.SIGNALS:
            if signal.getsignal(signum) is not signal.SIG_IGN:
                signal.signal(signum, signal.SIG_IGN)


def _run(argv) -> int:
    started = time.perf_counter()
    args = build_parser().parse_args(argv)
    args.started = started  # the command's wall time counts from here
    try:
        from vehicle_eom.runtime.arguments import on_command_line
        from vehicle_eom.runtime.integrate.interrupts import interruptible

        # Ctrl-C and SIGTERM stop IDAS at once: exit 130, finished files kept; messages name the options
        with interruptible(), on_command_line():
            return COMMANDS[args.command](args)
    except SimulationError as err:
        print(f"error: {err}", file=sys.stderr)
        return 3
    except VehicleEOMError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the output was piped into a command that stopped reading (e.g. head)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as err:  # the environment: a folder that cannot be written, a full disk
        where = f" {err.filename}" if err.filename else ""
        print(
            f"error: cannot write or read{where}: {err.strerror or err}; files already on disk are unchanged or "
            "complete. Check the path (--out must be a writable folder) and the free disk space",
            file=sys.stderr,
        )
        return 1


def _variant_spec(name: str):
    """The `ModelSpec` of ``--variant NAME``; a name that is no variant is an error naming it, the
    standard variants and the closest of them."""
    from vehicle_eom.derive.errors import DerivationError
    from vehicle_eom.derive.variants import VARIANTS, ModelSpec
    from vehicle_eom.runtime.suggest import did_you_mean

    try:
        return ModelSpec.from_name(name)
    except (DerivationError, ValueError) as err:
        known = [v.name for v in VARIANTS]
        why = str(err).split(";")[0]
        raise ParameterError(f"--variant {name}: not a variant name ({why}); the standard variants are "
                             f"{', '.join(known)} (options: -ackermann, -frontwd, -vdof, -relax)"
                             f"{did_you_mean(name, known)}") from None  # fmt: skip


def _set_manifest(folder) -> dict:
    """The manifest of the model set at ``folder``, or {} where there is none to read."""
    try:
        manifest = json.loads((Path(folder) / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return manifest if isinstance(manifest, dict) else {}


#: entries of SymPy's expression cache in a derive (SymPy's default, 1000, is evicted between
#: variants; 10000 takes a fifth off the CPU time for some 10 MB: README, Benchmarks)
SYMPY_CACHE_SIZE = "10000"


def cmd_derive(args) -> int:
    if "sympy" not in sys.modules:  # read once, when SymPy is first imported; the user's setting wins
        os.environ.setdefault("SYMPY_CACHE_SIZE", SYMPY_CACHE_SIZE)
    from vehicle_eom.derive.check import check_model_set
    from vehicle_eom.derive.errors import DerivationError
    from vehicle_eom.derive.variants import VARIANTS
    from vehicle_eom.runtime.model import default_model_dir

    out = args.out or default_model_dir()
    if args.model is not None and (args.out is None or args.variant):
        raise DerivationError("--model FILE needs --out DIR (a folder of its own) and derives the file's own "
                              "variants: leave out --variant")  # fmt: skip
    if args.model is not None:
        from vehicle_eom.derive.user import load_model_file

        variants = load_model_file(args.model)
    else:
        variants = [_variant_spec(v) for v in args.variant] if args.variant else list(VARIANTS)
    if args.check:
        t0 = time.perf_counter()
        # without --model or --variant: the set's own variants (a model file's set records its file)
        problems = check_model_set(out, variants if args.model or args.variant else None)
        dt = time.perf_counter() - t0
        manifest = _set_manifest(out)
        recorded = manifest.get("model_file")
        model = args.model or (recorded.get("path") if isinstance(recorded, dict) else None)
        if problems:
            print(f"{out} is stale:", file=sys.stderr)
            for p in problems:
                print(f"  - {p}", file=sys.stderr)
            again = f"vehicle-eom derive --model {model} --out {out}" if model else (
                "vehicle-eom derive" + (f" --out {out}" if args.out else ""))  # fmt: skip
            print(f"run `{again}`" + ("" if model or args.out else " and commit the result"), file=sys.stderr)
            return 1
        n = len(manifest.get("variants", {})) if model and not args.model else len(variants)
        source = f"derive/ and {model}" if model else "derive/"
        print(f"{out} matches {source} ({n} variant{'s' if n != 1 else ''}, checked in {dt:.2f} s)")
        return 0
    from vehicle_eom.derive.export import write_model_set
    from vehicle_eom.derive.user import model_sources

    t0 = time.perf_counter()
    sources = model_sources(args.model) if args.model else None
    from vehicle_eom.runtime.progress import shown

    show = not args.no_progress and shown()  # a bar on a terminal only
    times = write_model_set(out, variants, show_progress=show, sources=sources)
    total = time.perf_counter() - t0
    plural = "s" if len(variants) != 1 else ""
    print(f"wrote {len(variants)} variant{plural} to {out} (CPU per stage, summed over the processes)")
    for stage, sec in times.items():
        print(f"  {stage:32s} {sec:7.2f} s")
    print(f"  {'total (wall)':32s} {total:7.2f} s")
    return 0


def cmd_params(args) -> int:
    from vehicle_eom.runtime.choice import tyre_files
    from vehicle_eom.runtime.inputs.params import (
        bound_value,
        format_toml,
        parameter_file_tyres,
        read_parameter_file,
        resolve_parameters,
        validate_overrides,
    )
    from vehicle_eom.runtime.inputs.tyre_params import tyre_setup
    from vehicle_eom.runtime.model import read_manifest

    manifest = read_manifest(args.generated)
    values = resolve_parameters(manifest)
    car = None
    if args.vehicle is not None:
        from vehicle_eom.runtime.inputs.vehicles import find_vehicle

        car = find_vehicle(args.vehicle, option="--vehicle")
    files = [parameter_file_tyres(f) for f in args.params] + [tyre_files(_tir(args.tir), "--tir")]
    files = [f for f in files if f]
    table = {p["name"]: dict(p) for p in manifest["parameters"]}
    if files:  # the last source of tyre files, before every named value (as a run's model choice)
        setup = tyre_setup(*files[-1])
        values.update(validate_overrides(manifest, {k: v for k, v in setup.values.items() if k in values},
                                         "the tyre files"))  # fmt: skip
        for name in setup.values.keys() & values.keys():
            table[name]["source"] = str(setup.files[name.split(".", 1)[0]])
    if car is not None:  # over the defaults and tyre files, under --params (as a run's model choice)
        values.update(validate_overrides(manifest, car.parameters, f"vehicle {car.key!r} ({car.path})"))
        for name in car.parameters:
            table[name]["source"] = car.sources.get(name, f"vehicle {car.key} ({car.source})")
    for f in args.params:
        named = read_parameter_file(f, manifest)
        values.update(named)
        for name in named:
            table[name]["source"] = str(f)
    if args.format == "json":
        print(json.dumps([table[n] | {"value": v} for n, v in values.items()], indent=1))
    elif args.format == "toml":
        print(format_toml(values, manifest, "vehicle-eom parameters"), end="")
    else:
        print(f"{'name':12s} {'value':>12s} {'unit':14s} {'allowed range':>22s}  description [source]")
        for n, v in values.items():
            e = table[n]
            lo, hi = (bound_value(e["low"]), bound_value(e["high"]))
            rng = f"{'(' if e.get('strict_low') else '['}{lo:g}, {hi:g}]"
            print(f"{n:12s} {v:12.6g} {e['unit']:14s} {rng:>22s}  {e['description']} [{e['source']}]")
    return 0


def cmd_simulate(args) -> int:
    import vehicle_eom as ve
    from vehicle_eom.runtime.integrate.simulator import SolverOptions

    opts = SolverOptions(rtol=args.rtol, atol=args.atol, max_num_steps=args.max_steps, backend=args.backend)
    t0 = time.perf_counter()
    try:
        sol = ve.simulate(args.scenario, options=opts, throw=False, **_model(args))
    except SimulationError as err:  # a start that cannot be trimmed: what it tried, to look at
        from vehicle_eom.runtime.integrate.trim import write_failure

        path = write_failure(err, args.out)
        if path is None:
            raise
        raise SimulationError(f"{err}; wrote {path} (the initial guess and the residual by equation)") from err
    wall = time.perf_counter() - t0
    out = args.out
    sol.meta["wall_time_s"] = wall
    written = sol.save(out, plots=not args.no_plots)
    note = sol.meta.get("compile_message", "")
    if note and not note.startswith("compiled model"):  # a fallback to the interpreted model says why
        print(note)
    s = sol.summary()
    print(
        f"{sol.meta['scenario']} [{sol.meta['variant']}]: t = {s['t_end']:.3f} s, "
        f"v {s.get('v_initial', float('nan')):.3f} -> {s.get('v_final', float('nan')):.3f} m/s, "
        f"wrote {', '.join(str(w) for w in written)} "
        f"({time.perf_counter() - args.started:.2f} s, of it the run {wall:.2f} s)"
    )
    for e in sol.meta.get("events", []):
        print(f"  t = {e['t']:.6f} s: wheel {e['wheel']} {e['kind']}")
    for w in s.get("warnings", []):
        print(f"warning: {w['message']}")
    if not sol.success:
        print(f"error: {sol.message}", file=sys.stderr)
        return 3
    return 0


def cmd_compare(args) -> int:
    from vehicle_eom.runtime.studies.experiment import format_table, run_comparison

    t0 = time.perf_counter()
    sols, summaries, checks = run_comparison(
        args.out,
        scenario=args.scenario,
        param_files=args.params,
        model_dir=args.generated,
        compiled=not args.interpreted,
        tyre=args.tyre,
        dof=args.dof,
        tir=_tir(args.tir),
        vehicle=args.vehicle,
    )
    wall = time.perf_counter() - t0
    dof = ", variable DOF" if args.dof == "variable" else ""
    print(f"The paper's experiment ({args.scenario}{dof}), both approaches under identical conditions:\n")
    print(format_table(summaries))
    print()
    for text, ok in checks:
        print(f"  [{'ok' if ok else 'FAIL'}] {text}")
    extra = ", modes.png" if args.dof == "variable" else ""
    print(f"\nwrote {args.out}/approach1.csv, approach2.csv, fig3.png, fig4.png{extra}, summary.json ({wall:.2f} s)")
    failed = [s for s in sols.values() if not s.success]
    for s in failed:
        print(f"error: {s.meta.get('variant')}: {s.message}", file=sys.stderr)
    if failed:
        return 3
    return 0 if all(ok for _, ok in checks) else 1


def cmd_fit(args) -> int:
    import vehicle_eom as ve
    from vehicle_eom.runtime.inputs.params import parse_assignments
    from vehicle_eom.runtime.studies.fit import parse_bounds

    free = [n.strip() for n in args.free.split(",") if n.strip()]
    signals = [s.strip() for s in args.signals.split(",")] if args.signals else None
    result = ve.fit(args.data, args.scenario, free, bounds=parse_bounds(args.bounds, free),
                    sigma=parse_assignments(args.sigma, "sigma", "v=0.05"), signals=signals,
                    max_iterations=args.max_iterations, out=args.out, **_model(args))  # fmt: skip
    print(f"\n{'parameter':12s} {'estimate':>14s} {'std. error':>12s}   95 % interval")
    for n in free:
        lo, hi = result.interval95[n]
        print(f"{n:12s} {result.estimate[n]:14.6g} {result.std_error[n]:12.3g}   [{lo:.6g}, {hi:.6g}]")
    for w in result.warnings:
        print(f"warning: {w}")
    print(
        f"{result.iterations} iterations, {result.simulations} simulations ({result.sensitivity_runs} with "
        f"sensitivities), {result.seconds:.2f} s; "
        f"wrote {args.out}/fitted.toml, report.md, report.json"
    )
    if not result.converged:
        print(f"error: the fit {result.message}", file=sys.stderr)
        return 4
    return 0


def cmd_fit_map(args) -> int:
    from vehicle_eom.runtime.inputs.data import read_table
    from vehicle_eom.runtime.inputs.params import resolve_parameters
    from vehicle_eom.runtime.model import read_manifest
    from vehicle_eom.runtime.reports.fit_report import write_map_report
    from vehicle_eom.runtime.studies.mapfit import fit_map_file

    manifest = read_manifest(args.generated)
    values = resolve_parameters(manifest, args.params)
    maps = args.map or [None] * len(args.data)
    if len(maps) != len(args.data):
        raise VehicleEOMError("give one --map per --data file, or none to detect them from the columns")
    fits = [fit_map_file(d, m) for d, m in zip(args.data, maps)]
    data = {str(d): read_table(d).columns for d in args.data}
    write_map_report(args.out, fits, manifest, values, data)
    for f in fits:
        print(f"{f.map}: n = {f.n}, R^2 = {f.r2:.6f}")
        for n, v in f.estimate.items():
            lo, hi = f.interval95[n]
            print(f"  {n:6s} {v:14.6g} +- {f.std_error[n]:.3g}   [{lo:.6g}, {hi:.6g}]")
    print(f"wrote {args.out}/fitted.toml, report.md, report.json, map_family.png")
    return 0


def _count(items, noun: str) -> str:
    """'1 parameter', '3 parameters'."""
    return f"{len(items)} {noun}{'' if len(items) == 1 else 's'}"


def cmd_sensitivity(args) -> int:
    from vehicle_eom.runtime.public import sensitivity
    from vehicle_eom.runtime.reports.sensitivity_report import write_sensitivity_report
    from vehicle_eom.runtime.studies.reference import SIGNED
    from vehicle_eom.runtime.studies.sensitivity import ranking, ranking_at_zero

    free = [n.strip() for n in args.free.split(",") if n.strip()] if args.free else None
    outputs = [o.strip() for o in args.outputs.split(",")]
    times = _times(args.times, "--times", "2,5,10")
    which = _count(free, "parameter") if free else "every parameter the variant uses"
    print(f"sensitivities of {', '.join(outputs)} to {which} ...", flush=True)
    t0 = time.perf_counter()
    result = sensitivity(args.scenario, free=free, outputs=outputs, output_step=args.output_step, rtol=args.rtol,
                         atol=args.atol, method=args.method, settings=args.include_settings,
                         **_model(args))  # fmt: skip
    write_sensitivity_report(args.out, result, times)
    print(f"IDAS sensitivities of {len(result['names'])} parameters ({result['method']})")
    basis = "largest at t = " + ", ".join(f"{t:g}" for t in times) + " s" if times else "time-averaged"
    print(f"  normalised sensitivity (p/y) dy/dp, {basis}, {SIGNED}:")
    for o in outputs:
        top = ", ".join(f"{n} {v:.3g}" for n, v in ranking(result, o, times)[:5])
        print(f"  {o}: {top}{_at_zero(ranking_at_zero(result, o, times))}")
    _print_references({n: f"{v:.3g} ({h})" for n, (v, h) in result.get("reference", {}).items()})
    print(f"wrote {args.out}/report.md, ranking.json, sensitivities.npz and plots ({time.perf_counter() - t0:.1f} s)")
    return 0


def _times(text: str | None, option: str, example: str) -> list[float] | None:
    """``2,5,10`` -> [2.0, 5.0, 10.0] (s), each a finite number >= 0; a ParameterError naming ``option``."""
    if text is None:
        return None
    out = []
    for item in text.split(","):
        try:
            t = float(item)
        except ValueError:
            t = math.nan
        if not (t >= 0 and math.isfinite(t)):
            raise ParameterError(f"{option}: {item.strip()!r} is not a time of the run (s, >= 0); write e.g. {example}")
        out.append(t)
    return out


def _at_zero(apart, n: int = 2) -> str:
    """The largest scores of the parameters at zero, to follow a ranking on its line."""
    return "; at zero: " + ", ".join(f"{k}* {v:.3g}" for k, v in apart[:n]) if apart else ""


def _print_references(refs: dict[str, str]) -> None:
    """The line that names each parameter at zero and its reference value."""
    if refs:
        shown = ", ".join(f"{n} {v}" for n, v in refs.items())
        print(f"  * at zero, normalised by a reference value and ranked apart: {shown}")


def cmd_gradient(args) -> int:
    import vehicle_eom as ve
    from vehicle_eom.runtime.studies.reference import SIGNED, ranked_apart

    if args.dof == "variable":
        raise ParameterError("--dof variable: the mode switches are not differentiable; leave --dof out")
    free = [n.strip() for n in args.free.split(",") if n.strip()] if args.free else None
    t0 = time.perf_counter()
    g = ve.gradient(args.scenario, args.of, free=free, method=args.method, output_step=args.output_step,
                    rtol=args.rtol, atol=args.atol, settings=args.include_settings, **_model(args))  # fmt: skip
    written = g.save(args.out)
    print(
        f"gradients of {_count(g.results, 'result')} to {_count(g.free, 'parameter')} ({g.method}, {g.seconds:.2f} s):"
    )
    print(f"  normalised gradient (p/y) dy/dp, {SIGNED}:")
    for r in g.results:
        top, apart = ranked_apart(g.normalised[r], g.reference)
        print(f"  {r} = {g.values[r]:.6g}; largest: " + ", ".join(f"{n} {v:.3g}" for n, v in top[:5])
              + _at_zero(apart))  # fmt: skip
    _print_references({n: f"{v:.3g}" for n, v in g.reference.items()})
    print(f"wrote {', '.join(str(w) for w in written)} ({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_sweep(args) -> int:
    from vehicle_eom.runtime.public import sweep
    from vehicle_eom.runtime.reports.sweep_report import write_sweep_report
    from vehicle_eom.runtime.studies.sweep import METRICS, analyze

    if args.metric not in METRICS:  # before any run, not after the whole sweep
        raise ParameterError(f"--metric {args.metric!r} is not a sweep metric; choose one of {', '.join(METRICS)}")
    print(f"{args.design} design over {args.ranges}: {args.scenario}", flush=True)
    design, ds = sweep(
        args.scenario, args.ranges, design=args.design, n=args.n, out=args.out, seed=args.seed, workers=args.workers,
        scheduler=args.scheduler, batch_size=args.batch_size, output_step=args.output_step, **_model(args),
    )  # fmt: skip
    indices = None
    if args.design in ("sobol", "morris"):
        indices = analyze(design, ds[args.metric].values, args.seed)
    write_sweep_report(args.out, design, ds, args.metric, indices)
    n_failed = int(ds["failed"].sum())
    print(f"{len(design.samples)} runs of {', '.join(design.names)}, {n_failed} failed; "
          f"wrote {args.out}/sweep.nc, sweep.json, report.md")  # fmt: skip
    return 0


def cmd_procedure(args) -> int:
    import vehicle_eom as ve
    from vehicle_eom.runtime.procedures.record import PROCEDURES, options_by_flag

    record = PROCEDURES[args.name]
    if args.dof == "variable":
        raise ParameterError("--dof variable: the test procedures run the smooth model; leave --dof out")
    kwargs = _model(args)
    taken = {o.flag: o for o in record.options}
    for flag, takers in options_by_flag().items():
        value = getattr(args, flag.replace("-", "_"))
        if value is None:
            continue
        if flag not in taken:
            names = ", ".join(p.name for p, _ in takers)
            raise ParameterError(f"--{flag} is for {names}, not {args.name}; leave it out")
        kwargs[taken[flag].keyword] = value
    if args.gradient and not record.differentiated:
        have = ", ".join(p.name for p in PROCEDURES.values() if p.differentiated)
        raise ParameterError(f"--gradient: {args.name} differentiates no KPI ({record.why_not_differentiated()}; "
                             f"differentiated: {have}); leave --gradient out")  # fmt: skip
    if args.include_settings and not args.gradient:
        raise ParameterError("--include-settings ranks the KPI gradients' parameters: give it with --gradient")
    from vehicle_eom.runtime.progress import Stages

    t0 = time.perf_counter()
    names = ["the runs", "writing"] + (["the KPIs' gradients (adjoint runs)"] if args.gradient else [])
    with Stages(f"procedure {args.name}", names) as stages:
        stages.next()
        result = record(**kwargs)
        stages.next()
        written = result.save(args.out)
        stages.next()
        grads = record.gradients(result, settings=args.include_settings) if args.gradient else {}
        if grads:
            written += ve.procedures.save_kpi_gradient(grads, args.out)
    print(f"{result.name} ({result.standard}):")
    for k, shown in result.formatted().items():
        print(f"  {k:40s} {shown}")
    reference = {}
    if grads:
        from vehicle_eom.runtime.studies.reference import SIGNED, ranked_apart

        print(f"  normalised KPI gradient (p/g) dg/dp, {SIGNED.replace('result', 'KPI')}:")
    for k, g in grads.items():
        ref = g.get("reference_values", {})
        reference |= ref
        top, apart = ranked_apart(g["normalised"], ref)
        print(f"  {k}: largest: " + ", ".join(f"{n} {v:.3g}" for n, v in top[:5]) + _at_zero(apart))
    _print_references({n: f"{v:.3g}" for n, v in reference.items()})
    for w in result.warnings:
        print(f"warning: {w['message']}")
    print(f"wrote {', '.join(str(w) for w in written)} ({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_animate(args) -> int:
    import numpy as np

    from vehicle_eom.runtime.errors import DataError
    from vehicle_eom.runtime.files import read_text
    from vehicle_eom.runtime.reports.animate import animate

    csv = args.run / "timeseries.csv"
    if not csv.is_file():
        raise DataError(f"--run {args.run}: no timeseries.csv there; give a folder written by `vehicle-eom simulate`")
    import io

    data = np.genfromtxt(io.StringIO(read_text(csv, "run file", DataError)), delimiter=",", names=True)
    if not data.dtype.names:
        raise DataError(f"{csv}: no header row of column names")
    for name, v in (("--exaggerate", args.exaggerate), ("--speedup", args.speedup)):
        if not (v > 0 and np.isfinite(v)):
            raise ParameterError(f"{name} must be a positive number, got {v}")
    out = args.out or args.run / "animation.gif"
    t0 = time.perf_counter()
    animate({n: data[n] for n in data.dtype.names}, out, exaggerate=args.exaggerate, speedup=args.speedup,
            title=str(args.run.name))  # fmt: skip
    print(f"wrote {out} ({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_optimise(args) -> int:
    from vehicle_eom.runtime.studies.fit import parse_bounds
    from vehicle_eom.runtime.studies.optimise import optimise

    if args.max_evaluations < 1:
        raise ParameterError(f"--max-evaluations must be at least 1, got {args.max_evaluations}")
    free = [n.strip() for n in args.free.split(",") if n.strip()]
    t0 = time.perf_counter()
    print(f"optimise {args.procedure}: {args.target} by {', '.join(free)} ...", flush=True)
    res = optimise(args.procedure, args.target, free, parse_bounds(args.bounds, free),
                   max_evaluations=args.max_evaluations, **_model(args))  # fmt: skip
    from vehicle_eom.runtime.choice import MODELS

    written = res.save(args.out, MODELS.manifest(args.generated))
    print(res)
    print(f"wrote {', '.join(str(w) for w in written)} ({time.perf_counter() - t0:.1f} s)")
    return 0 if res.success else 3


def cmd_export_fmu(args) -> int:
    import vehicle_eom as ve

    if args.dof == "variable":
        raise ParameterError("--dof variable: an FMU carries the smooth model only (rolling constraints and "
                             "mode switches are not an ODE); leave --dof out")  # fmt: skip
    t0 = time.perf_counter()
    info = ve.export_fmu(args.out, scenario=args.scenario, initial_speed=args.initial_speed, **_model(args))
    print(f"wrote {info} ({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_calibrate(args) -> int:
    from vehicle_eom.runtime.studies.calibration import calibrate, write_paper_scenario

    print("calibrating the paper scenario's transient parameters (least squares):")
    values = calibrate(verbose=True)
    print(json.dumps(values, indent=2))
    if not args.dry_run:
        print(f"wrote {write_paper_scenario(values)}")
    return 0


def cmd_vehicles(args) -> int:
    if args.tyres:
        from vehicle_eom.runtime.inputs.shipped import shipped_tyres

        for name, path in shipped_tyres().items():
            print(f"{name:32s} {path}")
        return 0
    if not args.check:
        if args.out is not None or args.vehicle or args.full:
            raise ParameterError("--out, --vehicle and --full go with --check (vehicle-eom vehicles --check --out DIR)")
        from vehicle_eom.runtime.inputs.vehicles import vehicles

        print(vehicles())
        return 0
    from vehicle_eom.runtime.studies.vehicle_check import check_vehicles

    t0 = time.perf_counter()
    result = check_vehicles(args.vehicle, out=args.out, full=args.full, compiled=not args.interpreted)
    print(result.markdown(), end="")
    print(result)
    took = f"{time.perf_counter() - t0:.1f} s"
    print(f"wrote {args.out}/vehicles.md, {args.out}/vehicles.json ({took})" if args.out is not None else took)
    return 0


def cmd_tyre(args) -> int:
    from vehicle_eom.runtime.tyre import Tyre, tyre_report

    t0 = time.perf_counter()
    written = tyre_report(args.tir, args.out)
    print(Tyre.from_tir(args.tir))
    print(f"wrote {', '.join(str(w) for w in written)} ({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_modes(args) -> int:
    from vehicle_eom.runtime.studies.modes import linearise
    from vehicle_eom.runtime.studies.steady_turn import turn_of

    turn = {"speed_kmh": args.speed, "radius": args.radius, "lateral_acceleration": args.lateral_acceleration}
    turn_of(*turn.values())  # before the model is loaded
    t0 = time.perf_counter()
    model = {k: v for k, v in _model(args).items() if k != "compiled"}  # evaluated as CasADi functions
    modes = linearise(args.scenario, **turn, gear=args.gear, **model).modes()
    written = modes.save(args.out, plots=not args.no_plots)
    print(modes)
    print(f"wrote {', '.join(str(w) for w in written)} ({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_bench(args) -> int:
    from vehicle_eom.runtime.app.bench import run_bench

    return run_bench(args.what, repeat=args.repeat, as_json=args.json)


COMMANDS = {
    "derive": cmd_derive,
    "params": cmd_params,
    "simulate": cmd_simulate,
    "compare": cmd_compare,
    "fit": cmd_fit,
    "sensitivity": cmd_sensitivity,
    "sweep": cmd_sweep,
    "gradient": cmd_gradient,
    "fit-map": cmd_fit_map,
    "procedure": cmd_procedure,
    "optimise": cmd_optimise,
    "animate": cmd_animate,
    "export-fmu": cmd_export_fmu,
    "calibrate-paper": cmd_calibrate,
    "bench": cmd_bench,
    "tyre": cmd_tyre,
    "vehicles": cmd_vehicles,
    "modes": cmd_modes,
}


if __name__ == "__main__":  # pragma: no cover
    entry()
