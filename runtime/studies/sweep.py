"""Global parameter sweeps: designs, execution on a process pool or a Dask cluster, analysis.

A sweep evaluates the scenario at every sample of a design over named parameter ranges
(``ranges.toml``: a table ``[ranges]`` of ``name = [low, high]``). Samples run in batches;
each finished batch is written to ``DIR/runs/batch_NNNNN.npz`` (atomically), so an
interrupted sweep resumes where it stopped and nothing finished is lost. A sample that
fails (IDAS error, invalid parameter) is recorded with its error and does not stop the
sweep. The assembled results are an xarray Dataset (sample x time for chosen signals,
per-sample metrics, the sampled parameters, status and error text), saved to NetCDF.

`vehicle_eom.sweep` returns them as a `SweepResult` (studies/sweep_result.py).

Designs: grid, random, Latin hypercube (scipy.stats.qmc), Sobol (SALib's
sobol.sample, N a power of two) and Morris (SALib). Analysis: Sobol first-order and total
indices and Morris mu*/sigma, with confidence intervals, by SALib.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.errors import ArgumentTypeError, ParameterError, ScenarioError
from vehicle_eom.runtime.files import atomic_path, output_path
from vehicle_eom.runtime.model import read_manifest
from vehicle_eom.runtime.solution import SUMMARY, summary_columns

DESIGNS = ("grid", "random", "lhs", "sobol", "morris")
SIGNALS = ("v", "y_c", "yaw_rate")
METRICS = ("v_final", "lateral_displacement", "peak_abs_sideslip", "min_normal_load")
#: The output columns a sample needs: its signals and the columns of its metrics.
OUTPUTS = tuple(dict.fromkeys([*SIGNALS, *summary_columns(METRICS)]))


@dataclass(frozen=True)
class Design:
    kind: str
    names: tuple[str, ...]
    bounds: np.ndarray  # (k, 2)
    samples: np.ndarray  # (n, k)
    seed: int

    @property
    def problem(self) -> dict:
        return {"num_vars": len(self.names), "names": list(self.names), "bounds": self.bounds.tolist()}


def read_ranges(path: Path, manifest: dict | None = None) -> dict[str, tuple[float, float]]:
    """Read ``[ranges]`` from TOML, checked by `check_ranges`; a table gives dotted names
    (``front.LMUY = [0.8, 1.0]`` or ``[ranges.front]`` with ``LMUY = [0.8, 1.0]``)."""
    from vehicle_eom.runtime.inputs.params import dotted, read_toml

    path = Path(path)
    table = read_toml(path, "ranges file", ScenarioError).get("ranges")
    if not isinstance(table, dict) or not table:
        raise ScenarioError(f"ranges file {path}: needs a [ranges] table of name = [low, high]")
    return check_ranges(dotted(table), manifest, f"ranges file {path}")


def check_ranges(table, manifest: dict | None = None, where: str = "ranges") -> dict[str, tuple[float, float]]:
    """``{name: (low, high)}`` checked by name: a known parameter (with ``manifest``), two finite
    numbers with low < high, both inside the parameter's allowed range; else a ParameterError
    or ScenarioError that names the parameter and ``where`` the ranges come from."""
    from vehicle_eom.runtime.inputs.params import parameter_table, unknown_parameter, validate_overrides

    if not isinstance(table, dict) or not table:
        raise ScenarioError(f"{where}: give a dict of parameter name -> (low, high), e.g. {{'mu': (0.6, 1.0)}}")
    known = parameter_table(manifest) if manifest else None
    out = {}
    for name, rng in table.items():
        if known is not None and name not in known:
            raise unknown_parameter(name, manifest, where)
        if not (
            isinstance(rng, (list, tuple, np.ndarray))
            and len(rng) == 2
            and all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in rng)
            and all(math.isfinite(v) for v in rng)
            and rng[0] < rng[1]
        ):
            shown = list(rng) if isinstance(rng, (tuple, np.ndarray)) else rng
            raise ScenarioError(f"{where}: {name} must be [low, high], two finite numbers with low < high, "
                                f"got {shown!r}")  # fmt: skip
        out[name] = (float(rng[0]), float(rng[1]))
    if manifest:
        for end in (0, 1):  # both ends of every range inside the parameter's allowed range
            validate_overrides(manifest, {k: v[end] for k, v in out.items()}, where)
    return out


def make_design(kind: str, ranges: dict[str, tuple[float, float]], n: int, seed: int = 0) -> Design:
    """Samples of a design; ``n`` is the sample count (grid: total points; sobol/morris: base N)."""
    if kind not in DESIGNS:
        raise ScenarioError(f"unknown design {kind!r}; choose one of {', '.join(DESIGNS)}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ScenarioError(f"--n must be a whole number >= 1 (samples of the {kind} design), got {n!r}")
    if not ranges:
        raise ScenarioError("a sweep needs at least one parameter range, name = [low, high]")
    check_sweep_size(kind, n, len(ranges), 0)  # the samples themselves
    names = tuple(ranges)
    bounds = np.array([ranges[k] for k in names], dtype=float)
    k = len(names)
    lo, hi = bounds[:, 0], bounds[:, 1]
    if kind == "grid":
        levels = max(2, int(round(n ** (1 / k))))
        axes = [np.linspace(a, b, levels) for a, b in bounds]
        samples = np.array(list(itertools.product(*axes)))
    elif kind == "random":
        samples = lo + (hi - lo) * np.random.default_rng(seed).random((n, k))
    elif kind == "lhs":
        from scipy.stats import qmc

        samples = qmc.scale(qmc.LatinHypercube(d=k, seed=np.random.default_rng(seed)).random(n), lo, hi)
    elif kind == "sobol":
        from SALib.sample import sobol

        if n < 2 or n & (n - 1):
            raise ScenarioError(
                f"sobol design: n must be a power of two (got {n}); try {2 ** round(math.log2(max(n, 2)))}"
            )
        samples = sobol.sample(
            {"num_vars": k, "names": list(names), "bounds": bounds.tolist()}, n, calc_second_order=False, seed=seed
        )
    else:
        from SALib.sample import morris

        samples = morris.sample(
            {"num_vars": k, "names": list(names), "bounds": bounds.tolist()}, n, num_levels=4, seed=seed
        )
    return Design(kind, names, bounds, np.asarray(samples, dtype=float), seed)


def analyze(design: Design, y: np.ndarray, seed: int = 0) -> dict:
    """Sobol S1/ST or Morris mu*/sigma of one metric, with confidence intervals."""
    ok = np.isfinite(y)
    if not ok.all():
        raise ScenarioError(
            f"{(~ok).sum()} samples failed; Sobol and Morris indices need every sample. "
            "Narrow the ranges or look at the failed samples' errors"
        )
    if design.kind == "sobol":
        from SALib.analyze import sobol

        r = sobol.analyze(design.problem, y, calc_second_order=False, seed=seed)
        return {"S1": r["S1"], "S1_conf": r["S1_conf"], "ST": r["ST"], "ST_conf": r["ST_conf"]}
    if design.kind == "morris":
        from SALib.analyze import morris

        r = morris.analyze(design.problem, design.samples, y, num_levels=4, seed=seed)
        return {
            "mu_star": np.asarray(r["mu_star"]),
            "mu_star_conf": np.asarray(r["mu_star_conf"]),
            "sigma": np.asarray(r["sigma"]),
        }
    raise ScenarioError(f"indices need a sobol or morris design, not {design.kind!r}")


# --------------------------------------------------------------------------- evaluation
@dataclass(frozen=True)
class Task:
    """What a worker needs to run samples: all plain data, so it pickles to any worker."""

    scenario: str
    approach: str | None
    tyre: str | None
    param_files: tuple[str, ...]
    model_dir: str | None
    names: tuple[str, ...]
    compiled: bool
    output_step: float
    variant: str | None = None
    tir: tuple[str, ...] = ()  # (front, rear) tyre property files, or ()
    road: object = field(default=None, compare=False)  # a `road.Road` over the scenario's own (road=, --road)
    road_key: str = ""  # what identifies ``road``: its repr, which holds every key of it
    vehicle: str = ""  # the vehicle file of the model choice's car (``vehicle=``, --vehicle), or ""

    def __post_init__(self):
        if self.road is not None and not self.road_key:
            object.__setattr__(self, "road_key", repr(self.road))


_WORKER_SIMS: dict = {}  # per worker process: one loaded model and simulator per task
_WORKER_LOCK = threading.Lock()  # a Dask worker runs batches in several threads


def _simulator(task: Task):
    with _WORKER_LOCK:
        return _load_simulator(task)


def _load_simulator(task: Task):
    key = task
    if key not in _WORKER_SIMS:
        from vehicle_eom.runtime.integrate.simulator import SolverOptions
        from vehicle_eom.runtime.run import prepare

        sc, model, p, _ = prepare(
            task.scenario,
            approach=task.approach,
            tyre=task.tyre,
            param_files=task.param_files,
            model_dir=Path(task.model_dir) if task.model_dir else None,
            variant=task.variant,
            tir=task.tir or None,
            road=task.road,
            vehicle=task.vehicle or None,
        )
        from vehicle_eom.runtime.integrate import make_simulator

        _WORKER_SIMS.clear()
        _WORKER_SIMS[key] = (sc, model, p, make_simulator(model, SolverOptions(compiled=task.compiled)))
    return _WORKER_SIMS[key]


def n_sample_times(duration: float, output_step: float) -> int:
    """How many times the time axis of a sample has (`sample_times`), without making it."""
    ratio = duration / output_step
    return int(math.floor(ratio + 1e-9)) + 1 if ratio < 1e18 else 10**18


def sample_times(duration: float, output_step: float) -> np.ndarray:
    """The time axis of every sample: 0, output_step, ... up to ``duration`` (s)."""
    n_t = n_sample_times(duration, output_step)
    return np.linspace(0.0, (n_t - 1) * output_step, n_t)


def design_size(kind: str, n: int, k: int) -> int:
    """How many samples `make_design` makes of ``n`` over ``k`` parameters (without making them)."""
    if kind == "grid":
        return max(2, int(round(n ** (1 / k)))) ** k
    if kind == "sobol":
        return n * (k + 2)  # Saltelli without second order
    if kind == "morris":
        return n * (k + 1)
    return n


def check_sweep_size(kind: str, n: int, k: int, n_times: int) -> None:
    """Refuse, before any sample is made, a sweep whose results would not fit in memory (`check_size`)."""
    from vehicle_eom.runtime.integrate.plan import check_size

    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1 or k < 1:
        return  # not a size: `make_design` says why
    samples = design_size(kind, int(n), k)
    columns = len(SIGNALS) * n_times + len(METRICS) + k
    what = f"--n {n} ({samples} samples of the {kind} design, each {len(SIGNALS)} signals at {n_times} times)"
    check_size(samples, columns, what, "use a smaller --n or a larger --output-step")


def run_batch(task: Task, batch: int, samples: np.ndarray) -> dict:
    """Run a batch of samples; a failing sample is recorded, not raised."""
    from vehicle_eom.runtime.inputs.params import validate_overrides

    sc, model, p0, sim = _simulator(task)
    idx = [model.parameter_names.index(n) for n in task.names]
    t = sample_times(sc.duration, task.output_step)
    n_t = len(t)
    signals = np.full((len(samples), len(SIGNALS), n_t), np.nan)
    metrics = np.full((len(samples), len(METRICS)), np.nan)
    errors = []
    for k, row in enumerate(samples):
        try:
            validate_overrides(model.manifest, dict(zip(task.names, map(float, row))), f"sample {k}")
            p = p0.copy()
            p[idx] = row
            sol = sim.run(
                inputs=sc.inputs,
                parameters=p,
                duration=(n_t - 1) * task.output_step,
                output_step=task.output_step,
                initial_speed=sc.initial_speed,
                outputs=OUTPUTS,
            )
            s = sol.summary()
            metrics[k] = [s[m] for m in METRICS]
            for j, name in enumerate(SIGNALS):
                signals[k, j] = sol[name]
            errors.append("")
        except Exception as err:  # noqa: BLE001 - a sweep records every failure and goes on
            errors.append(f"{type(err).__name__}: {str(err).splitlines()[0][:300]}")
    return {"batch": batch, "t": t, "signals": signals, "metrics": metrics, "errors": np.array(errors)}


def definition(design: Design, task: Task, batch_size: int) -> dict:
    """Everything that defines a sweep's results: the design, the task and the batching.

    Scenario, parameter files, every file they refer to (a ``table`` input's CSV, a
    [tyres] table's .tir files, ...), the tyre files of ``--tir`` and the model set are
    included by content (sha256), so an edited file is a different sweep even under the
    same name.
    """
    from vehicle_eom.runtime.files import file_sha256, referenced_files
    from vehicle_eom.runtime.inputs.params import read_toml
    from vehicle_eom.runtime.inputs.scenario import scenario_path
    from vehicle_eom.runtime.model import read_manifest

    def content(path):
        p = Path(path)
        return file_sha256(p) if p.is_file() else str(path)

    sources = [(scenario_path(task.scenario), "scenario file", ScenarioError)]
    sources += [(Path(f), "parameter file", ParameterError) for f in task.param_files]
    files = {}
    for path, what, error in sources:
        for written, ref in referenced_files(read_toml(path, what, error), path.parent):
            files[f"{path.name}: {written}"] = file_sha256(ref)
    return {
        "design": design.kind,
        "names": list(design.names),
        "bounds": design.bounds.tolist(),
        "seed": design.seed,
        "samples": hashlib.sha256(np.ascontiguousarray(design.samples).tobytes()).hexdigest(),
        "scenario": content(scenario_path(task.scenario)),
        "approach": task.approach,
        "tyre": task.tyre,
        "variant": task.variant,
        "params": [content(f) for f in task.param_files],
        "files": files,
        "tir": [content(f) for f in task.tir],
        "road": task.road_key,
        "vehicle": content(task.vehicle) if task.vehicle else "",
        "model_set": read_manifest(Path(task.model_dir) if task.model_dir else None).get("manifest_hash"),
        "compiled": task.compiled,
        "output_step": task.output_step,
        "batch_size": batch_size,
    }


#: the value of a key a sweep.json written before the key existed stands for
RECORD_DEFAULTS = {"tir": [], "road": "", "vehicle": ""}


def claim_folder(out: Path, wanted: dict) -> None:
    """Record the sweep's definition in ``out/sweep.json``, or check it against the one there.

    A folder holding another sweep (other ranges, design, n, seed, scenario, parameters,
    variant or model set) is refused, naming what differs: resuming would label its
    results with the new parameters.
    """
    record = out / "sweep.json"
    if record.exists() or record.is_symlink():
        have = _read_record(record, out)
        differ = [k for k in wanted if have.get(k, RECORD_DEFAULTS.get(k)) != wanted[k]]
        if differ:
            raise ScenarioError(
                f"{out} holds another sweep (it differs in {', '.join(differ)}); its finished batches cannot be "
                f"resumed with these settings. Choose another --out, or remove {out} to start over"
            )
        return
    if (out / "runs").exists() and any((out / "runs").glob("batch_*.npz")):
        raise ScenarioError(
            f"{out}/runs holds batches of a sweep with no record of its settings; choose another --out, or remove "
            f"{out / 'runs'} to start over"
        )
    from vehicle_eom.runtime.files import atomic_write_text

    atomic_write_text(record, json.dumps(wanted, indent=1) + "\n")


def _read_record(record: Path, out: Path) -> dict:
    """The settings in a sweep's ``sweep.json``; a ScenarioError naming it when it is not a sweep's record."""
    from vehicle_eom.runtime.files import read_text

    fix = f"remove {out} to start over, or choose another --out"
    try:
        have = json.loads(read_text(record, "sweep record", ScenarioError))
    except ScenarioError as err:
        raise ScenarioError(f"{err}; {fix}") from err
    except ValueError as err:  # not JSON
        raise ScenarioError(f"sweep record {record} is not JSON ({err}); {fix}") from err
    if not isinstance(have, dict):
        raise ScenarioError(
            f"sweep record {record} holds {json.dumps(have)[:40]}, not the settings of a sweep (a JSON object); {fix}"
        )
    return have


def _batch_done(path: Path, n: int, t: np.ndarray) -> bool:
    """Whether a batch file is complete and whole, on the time axis ``t`` (a damaged one is run again)."""
    if not path.exists():
        return False
    try:
        with np.load(path) as f:
            return (
                f["signals"].shape == (n, len(SIGNALS), len(t))
                and f["metrics"].shape == (n, len(METRICS))
                and f["errors"].shape == (n,)
                and f["t"].shape == t.shape
                and np.allclose(f["t"], t, rtol=0, atol=1e-9)
            )
    except Exception:  # noqa: BLE001 - any unreadable file is run again
        return False


def _save_batch(folder: Path, result: dict) -> None:
    with atomic_path(folder / f"batch_{result['batch']:05d}.npz") as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **{k: v for k, v in result.items() if k != "batch"})


def run_sweep(
    design: Design,
    task: Task,
    out: Path,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    batch_size: int = 16,
    progress: bool = True,
    stop_after: int | None = None,
):
    """Run every sample not already on disk; return the assembled xarray Dataset.

    ``stop_after`` (tests) stops after that many new batches, as an interruption would.
    """
    if isinstance(batch_size, bool) or not isinstance(batch_size, (int, np.integer)) or batch_size < 1:
        raise ScenarioError(f"--batch-size must be a whole number >= 1, got {batch_size!r}")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ScenarioError(f"--workers must be a whole number >= 1, got {workers!r}")
    from vehicle_eom.runtime.inputs.scenario import load_scenario

    out = output_path(out)
    runs = out / "runs"
    t = sample_times(load_scenario(task.scenario).duration, task.output_step)
    # every setting is checked before anything is written into ``out``: the scheduler is reached first
    if not (scheduler is None or isinstance(scheduler, str) or hasattr(scheduler, "submit")):
        raise ArgumentTypeError(f"sweep: scheduler must be an address (tcp://HOST:8786) or a dask Client, got "
                                f"{type(scheduler).__name__}")  # fmt: skip
    client = _client(scheduler) if isinstance(scheduler, str) else scheduler
    try:
        claim_folder(out, definition(design, task, batch_size))
        return _run_batches(design, task, out, runs, t, workers, client, batch_size, progress, stop_after)
    finally:
        if isinstance(scheduler, str):  # a client made here ends here
            client.close()


def _run_batches(design, task, out, runs, t, workers, client, batch_size, progress, stop_after):
    """`run_sweep`'s work once the folder is claimed: every batch not on disk, then the Dataset."""
    batches = [(b, design.samples[i : i + batch_size]) for b, i in enumerate(range(0, len(design.samples), batch_size))]
    # a batch of another time axis (a file copied in, a damaged one) is run again
    todo = [(b, s) for b, s in batches if not _batch_done(runs / f"batch_{b:05d}.npz", len(s), t)]
    bar = None
    if progress:
        from vehicle_eom.runtime.progress import bar as progress_bar

        bar = progress_bar(len(design.samples), "sweep", "run", len(design.samples) - sum(len(s) for _, s in todo))
    failed = 0
    done_batches = 0

    def finished(result):
        nonlocal failed, done_batches
        _save_batch(runs, result)
        done_batches += 1
        failed += int(np.sum(result["errors"] != ""))
        if bar is not None:
            bar.update(len(result["errors"]))
            bar.set_postfix(failed=failed)

    try:
        if client is not None or workers > 1:
            _run_parallel(task, todo, finished, workers, client, stop_after)
        else:
            for b, s in todo:
                if stop_after is not None and done_batches >= stop_after:
                    break
                finished(run_batch(task, b, s))
    finally:
        if bar is not None:
            bar.close()
    if not all(_batch_done(runs / f"batch_{b:05d}.npz", len(s), t) for b, s in batches):
        return None  # stopped: the finished batches are on disk
    return assemble(design, task, out, len(batches))


def _run_parallel(task, todo, finished, workers, client, stop_after):
    if client is not None:
        from distributed import as_completed

        futures = [client.submit(run_batch, task, b, s, pure=False) for b, s in todo]
        try:
            for count, fut in enumerate(as_completed(futures)):
                finished(fut.result())
                if stop_after is not None and count + 1 >= stop_after:
                    break
        finally:  # done, stopped or interrupted: nothing is left running on the cluster
            client.cancel(futures)
        return
    import multiprocessing

    # one BLAS thread per worker process: the workers already use every core
    saved = os.environ.get("OPENBLAS_NUM_THREADS")
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    # the workers start with Ctrl-C ignored (a new process inherits an ignored signal), so one
    # while they import cannot raise in them: Ctrl-C is the parent's, which ends the pool
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        pool = multiprocessing.get_context("spawn").Pool(workers, initializer=_worker_init, initargs=(os.getpid(),))
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
        if saved is None:
            os.environ.pop("OPENBLAS_NUM_THREADS")
        else:
            os.environ["OPENBLAS_NUM_THREADS"] = saved
    try:
        for count, result in enumerate(pool.imap_unordered(_run_batch_args, [(task, b, s) for b, s in todo])):
            finished(result)
            if stop_after is not None and count + 1 >= stop_after:
                break
    finally:  # done, stopped or interrupted (Ctrl-C, SIGTERM): the workers end with the sweep
        pool.terminate()
        pool.join()


def _client(address: str):
    """A Dask client of the scheduler at ``address``; a ParameterError naming it when it cannot be reached."""
    from distributed import Client

    try:
        return Client(address)
    except (OSError, ValueError, TypeError) as err:  # refused, timed out, no such host, not an address
        why = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ParameterError(
            f"--scheduler {address}: the Dask scheduler cannot be reached ({why}); start it (`dask scheduler`) "
            "and give its address (tcp://HOST:8786), or leave --scheduler out to run on local processes"
        ) from err


def _run_batch_args(args) -> dict:
    return run_batch(*args)


def _worker_init(parent: int) -> None:
    """A pool worker: Ctrl-C is the parent's to handle, and the worker ends when the parent does.

    SIGINT stays ignored (the runs see that and install no handler of their own,
    `interruptible`), and SIGTERM, by which the parent ends the pool, kills the worker
    quietly. Linux ends it with the parent (PR_SET_PDEATHSIG); elsewhere, and as a
    fallback, a daemon thread checks every half second that the parent is still there.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass

    # an orphaned worker ends at once, without cleanup, as PR_SET_PDEATHSIG ends it
    # (TerminateProcess on Windows, which has no SIGKILL)
    kill = getattr(signal, "SIGKILL", signal.SIGTERM)

    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os.kill(os.getpid(), kill)

    threading.Thread(target=watch, name="vehicle-eom parent watch", daemon=True).start()


def sweep_units(task: Task) -> tuple[dict[str, str], dict[str, str]]:
    """(units of the signals and metrics, units of the parameters) of a sweep, from its model set.

    A metric has the unit of the first column it is computed from (`SUMMARY`).
    """
    manifest = read_manifest(Path(task.model_dir) if task.model_dir else None)
    columns = {o["name"]: o.get("unit", "") for v in manifest["variants"].values() for o in v.get("outputs", ())}
    units = {s: columns.get(s, "") for s in SIGNALS}
    units |= {key: columns.get(needs[0], "") for key, needs, _ in SUMMARY if key in METRICS}
    return units, {e["name"]: e.get("unit", "") for e in manifest["parameters"]}


def assemble(design: Design, task: Task, out: Path, n_batches: int):
    """Join the batch files into an xarray Dataset and write DIR/sweep.nc."""
    import xarray as xr

    parts = [np.load(Path(out) / "runs" / f"batch_{b:05d}.npz") for b in range(n_batches)]
    t = parts[0]["t"]
    signals = np.concatenate([p["signals"] for p in parts])
    metrics = np.concatenate([p["metrics"] for p in parts])
    errors = np.concatenate([p["errors"] for p in parts]).astype(str)
    units, p_units = sweep_units(task)
    ds = xr.Dataset(
        {
            **{s: (("sample", "time"), signals[:, j], {"units": units[s]}) for j, s in enumerate(SIGNALS)},
            **{m: ("sample", metrics[:, j], {"units": units[m]}) for j, m in enumerate(METRICS)},
            "parameters": (("sample", "parameter"), design.samples, {"long_name": "sampled value, in parameter_unit"}),
            "failed": ("sample", errors != ""),
            "error": ("sample", errors),
        },
        coords={
            "sample": np.arange(len(design.samples)),
            "time": ("time", t, {"units": "s"}),
            "parameter": list(design.names),
            "parameter_unit": ("parameter", [p_units.get(n, "") for n in design.names]),
        },
        attrs={
            "design": design.kind,
            "seed": design.seed,
            "scenario": task.scenario,
            "bounds": str(design.bounds.tolist()),
        },
    )
    with atomic_path(Path(out) / "sweep.nc") as tmp:
        ds.to_netcdf(tmp, engine="scipy")  # NetCDF3: no HDF5 library needed
    return ds
