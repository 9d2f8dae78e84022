"""Write a model set (generated/ or a user's folder) and check it for staleness.

A model set is a folder with ``manifest.json``, ``__init__.py`` and one sub-folder per
variant holding the serialised CasADi Functions (``*.casadi``) and ``equations.md``.
The manifest records a sha256 of derive/'s sources and the SymPy and CasADi versions
(so a change of the model is seen without deriving again), and the sha256 of every
file written (so a hand edit is seen too).

Writing is atomic at folder level: the set is written to a temporary sibling folder and
swapped in by renames only when complete, so an interrupted or failing derive leaves
the previous set intact.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import sympy as sp

from .casadi_export import casadi_functions, render_markdown
from .check import check_model_set  # noqa: F401  (re-exported)
from .elements import assemble
from .errors import DerivationError
from .hashing import FORMAT, file_hash, manifest_hash, source_hash
from .model import VARIANTS, Model, build_model, input_order
from .shared_trees import count_ops
from .symbols import accel_name, speed_name

INIT_TEXT = '''"""Generated model set: CasADi Functions of the vehicle model.

Written by `vehicle-eom derive`; do not edit (manifest.json holds the hashes that
`vehicle-eom derive --check` compares). Loaded by vehicle_eom.runtime.
"""
'''


@dataclass
class StageTimer:
    """Collects the CPU time of each named stage (summed over processes); optionally shows a progress bar."""

    show: bool = True
    times: dict[str, float] = field(default_factory=dict)

    def bar(self, total: int, label: str):
        """A progress bar (tqdm) over ``total`` variants when ``show``, else None."""
        if not self.show:
            return None
        from tqdm import tqdm

        return tqdm(total=total, desc=label, unit="variant", leave=True)

    def add(self, name: str, seconds: float) -> None:
        self.times[name] = self.times.get(name, 0.0) + seconds


def _variant_manifest(model, files: dict[str, str], parameters: list[str]) -> dict:
    coords = model.coordinates
    states = [{"name": c.name, "unit": c.unit, "description": f"coordinate {c.name}"} for c in coords]
    states += [{"name": speed_name(c.name), "unit": c.unit + "/s", "description": f"rate of {c.name}"} for c in coords]
    states += [{"name": s.symbol.name, "unit": s.unit, "description": s.description} for s in model.states]
    used = model.used_parameters()
    return {
        "spec": {
            "approach": model.spec.approach,
            "tyre": model.spec.tyre,
            "steering": model.spec.steering,
            "driven_axle": model.spec.driven_axle,
            "dof": model.spec.dof,
            **({"relaxation": True} if model.spec.relaxation else {}),
        },
        "elements": [e.name for e in model.elements],
        "coordinates": [{"name": c.name, "unit": c.unit, "description": c.description} for c in coords],
        "inputs": [{"name": i.name, "unit": i.unit, "description": i.description} for i in model.inputs],
        "states": states,
        "algebraic": [{"name": accel_name(c.name), "unit": c.unit + "/s^2"} for c in coords]
        + [{"name": c.multiplier.name, "unit": "N"} for c in model.constraints],
        "outputs": [
            {"name": k, "unit": model.output_units[k], "description": model.output_descriptions.get(k, k)}
            for k in model.outputs
        ],
        "unused_parameters": [n for n in parameters if n not in used],
        "quantities": [{"name": q.name, "unit": q.unit, "description": q.description} for q in model.quantities],
        "files": files,
        "n_ops": model.mechanics.memo("n_ops", lambda: _n_ops(model)),
    }


def _n_ops(model) -> dict:
    """SymPy's operation counts of M and f (`sympy.count_ops`, each shared subtree walked once)."""
    memo: dict = {}
    return {
        "mass_matrix": sum(count_ops(e, memo) for e in model.mass_matrix),
        "forcing": sum(count_ops(e, memo) for e in model.forcing),
    }


def as_model(variant) -> Model:
    """A `Model` of a package variant (a `ModelSpec` or its name) or a `Model` itself."""
    from .variants import ModelSpec

    if isinstance(variant, Model):
        return variant
    return Model.of(ModelSpec.from_name(variant) if isinstance(variant, str) else variant)


def set_tables(models) -> tuple[list, list]:
    """The parameter table and scenario inputs of ``models``: the union of their declarations, in order.

    A name two variants declare differently (another default, unit or range) is an error
    naming both: one packed vector serves the whole set.
    """
    params: dict = {}
    inputs: dict = {}
    where: dict = {}
    for m in models:
        assembly = assemble(m.elements)
        for par in assembly.parameters:
            if par.name in params and params[par.name] != par:
                raise DerivationError(
                    f"parameter {par.name!r} is declared differently by the variants {where[par.name]} and {m.name}; "
                    "a model set has one parameter table: give the parameter one declaration or another name"
                )
            params.setdefault(par.name, par)
            where.setdefault(par.name, m.name)
        for i in assembly.inputs:
            if i.scenario:
                inputs.setdefault(i.name, i)
    return list(params.values()), list(inputs.values())


def write_model_set(out: Path, variants=VARIANTS, show_progress: bool = True, _fail_after=None,
                    sources: dict | None = None) -> dict:  # fmt: skip
    """Derive ``variants`` (`ModelSpec`s, their names or `Model`s) and write them to ``out`` atomically.

    ``sources``: the model file the variants come from (`derive.user.model_sources`), recorded
    in the manifest beside the hash of derive/.

    Returns the CPU time of each stage in seconds, summed over the processes, and the
    whole CPU time of the derivation, ``"CPU, all processes"`` (every stage, the set's
    tables and the processes' start included). ``_fail_after`` (tests only) raises after that
    many variants, to show that the previous set survives a failure.
    """
    if out is None or (isinstance(out, str) and not out.strip()):  # Path("") would be the working folder
        raise DerivationError(f"out is {'missing' if out is None else 'empty'}: name the folder of the model set")
    out = Path(out).resolve()
    check_target(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # a fresh folder of a random name (never one that exists, so nothing of the user's is removed)
    models = [as_model(v) for v in variants]
    names = [m.name for m in models]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise DerivationError(f"the variant name(s) {dup} are given twice; each variant of a model set needs its own")
    # the package's whole table first (its scenario and vehicle files name any of it), then a model's own
    parameters, inputs = set_tables([as_model(v) for v in VARIANTS] + models)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    os.chmod(tmp, _folder_mode())
    timer = StageTimer(show_progress)
    cpu0 = _cpu_seconds()
    try:
        manifest = {
            "format": FORMAT,
            "source_hash": source_hash(),
            **({"model_file": sources} if sources else {}),
            "sympy": sp.__version__,
            "casadi": ca.__version__,
            "coordinates": [c.name for c in assemble(models[0].elements).coordinates],
            "inputs": [{"name": i.name, "unit": i.unit, "description": i.description} for i in input_order(inputs)],
            "parameters": [
                {
                    "name": p.name,
                    "unit": p.unit,
                    "description": p.description,
                    "default": p.default,
                    "source": p.source,
                    "low": _num(p.low),
                    "high": _num(p.high),
                    "strict_low": p.strict_low,
                }
                for p in parameters
            ],
            "variants": {},
        }
        for name, entry, times in _derive_all(models, tmp, timer, [p.name for p in parameters], _fail_after):
            manifest["variants"][name] = entry
            for stage, sec in times.items():
                timer.add(stage, sec)
        unused_everywhere = set.intersection(*(set(v["unused_parameters"]) for v in manifest["variants"].values()))
        if unused_everywhere and [m.name for m in models] == [v.name for v in VARIANTS]:
            raise DerivationError(
                f"parameters declared by the elements but used by no variant: "
                f"{sorted(unused_everywhere)}; use them or remove them from the elements' parameters"
            )
        (tmp / "__init__.py").write_text(INIT_TEXT, encoding="utf-8")
        manifest["manifest_hash"] = manifest_hash(manifest)
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=False) + "\n", encoding="utf-8")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _swap(tmp, out)
    timer.add("CPU, all processes", _cpu_seconds() - cpu0)
    return timer.times


def _cpu_seconds() -> float:
    """User and system CPU of this process and of its children that have ended (s)."""
    import resource

    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def mechanics_group(model) -> tuple:
    """What decides a variant's bodies and loads, hence its mechanics (M, Q, c): variants alike in it share them.

    The engine approach and the tyre law act through named quantities, and a variable-DOF
    variant's longitudinal tyre force is one too, so none of them changes the loads; the
    Magic Formula 6.1 element changes the loads (Q) but not the bodies, whose M and c the
    group shares; the unsprung masses (-hop) and the steering geometry change both.
    """
    spec = model.spec
    own = model.name if model.name != spec.name else ""  # a model of one's own: its own group
    return (spec.steering, spec.hop, own)


def derive_variants(specs, folder: Path, parameters: list[str], stage=None, fail_after=None, finished=None):
    """Derive ``specs`` (`Model`s) into ``folder`` (one sub-folder each), sharing their mechanics.

    ``parameters``: the names of the set's parameter vector. Returns (name, manifest entry,
    stage CPU times) per variant. ``stage``: a callable shown each stage's name; ``finished``:
    one called with each variant's name once it is written; ``fail_after`` (tests only): raise
    after that many variants.
    """
    cache: dict = {}
    texts: dict = {}
    stage = stage or (lambda text: None)
    finished = finished or (lambda name: None)
    done = []
    clock = time.process_time  # CPU of this process: the stages' cost whatever else runs on the machine
    for count, spec in enumerate(specs):
        if fail_after is not None and count >= fail_after:
            raise DerivationError(f"forced failure after {count} variants (test)")
        times = {}
        t0 = clock()
        model = build_model(spec, cache=cache, progress=lambda name, v=spec.name: stage(f"{v}: {name}"))
        stage(f"{spec.name}: CasADi translation")
        t1 = clock()
        times["sympy: equations of motion"] = t1 - t0
        fns = casadi_functions(model, parameters)
        t2 = clock()
        times["casadi: translation"] = t2 - t1
        stage(f"{spec.name}: writing files")
        vdir = folder / spec.name
        vdir.mkdir()
        files = {}
        for name in fns:
            path = vdir / f"{name}.casadi"
            fns[name].save(str(path))
            files[path.name] = file_hash(path)
        md = vdir / "equations.md"
        md.write_text(render_markdown(model, texts), encoding="utf-8")
        files[md.name] = file_hash(md)
        entry = _variant_manifest(model, files, parameters)
        times["write files"] = clock() - t2
        done.append((spec.name, entry, times))
        finished(spec.name)
    return done


def _derive_reporting(specs, folder: Path, parameters: list[str], queue):
    """`derive_variants` in a worker process, each stage and each finished variant put on ``queue``."""
    return derive_variants(specs, folder, parameters, stage=lambda text: queue.put(("stage", text)),
                           finished=lambda name: queue.put(("done", name)))  # fmt: skip


def _follow(futures, queue, bar) -> None:
    """Show the workers' messages on ``bar`` until every future is done."""
    from queue import Empty

    pending = set(futures)
    while pending:
        try:
            kind, text = queue.get(timeout=0.2)
        except Empty:
            pending = {f for f in pending if not f.done()}
            continue
        if kind == "stage":
            bar.set_postfix_str(text)
        else:
            bar.update(1)


#: processes a full derive runs on (the machine's two cores)
PROCESSES = 2
#: the cost of a group's first variant (its kinematics and mechanics) in units of one more variant
#: of the group; measured in one process: 2.2-2.5 s against 0.3-0.6 s (README, Benchmarks)
FIRST_OF_GROUP = 6


def balance(groups: list[list], processes: int) -> list[list]:
    """Share ``groups`` (lists of variants deriving together) out to ``processes`` batches of about equal cost.

    A group stays whole (its variants share one mechanics); the costliest goes first to the
    batch of least cost so far (longest processing time first). Empty batches are dropped.
    """
    batches: list[list] = [[] for _ in range(processes)]
    cost = [0] * processes
    for group in sorted(groups, key=lambda g: FIRST_OF_GROUP + len(g), reverse=True):
        k = cost.index(min(cost))
        batches[k] += group
        cost[k] += FIRST_OF_GROUP + len(group)
    return [b for b in batches if b]


def _derive_all(specs, folder: Path, timer: StageTimer, parameters, fail_after=None) -> list[tuple[str, dict, dict]]:
    """Every variant of ``specs``, in their order: the groups that share mechanics
    (`mechanics_group`) balanced over up to `PROCESSES` processes (`balance`); on one process
    when there is one group (or a test's ``fail_after``)."""
    groups: dict = {}
    for spec in specs:
        groups.setdefault(mechanics_group(spec), []).append(spec)
    bar = timer.bar(len(specs), "derive")
    try:
        if len(groups) == 1 or fail_after is not None or PROCESSES < 2:
            return derive_variants(specs, folder, parameters, getattr(bar, "set_postfix_str", None), fail_after,
                                   finished=(lambda name: bar.update(1)) if bar is not None else None)  # fmt: skip
        batches = balance(list(groups.values()), PROCESSES)
        from concurrent.futures import ProcessPoolExecutor
        from multiprocessing import get_context

        context = get_context("fork")
        rows = {}
        with ProcessPoolExecutor(len(batches), mp_context=context) as pool:
            if bar is None:
                futures = [pool.submit(derive_variants, batch, folder, parameters) for batch in batches]
            else:  # the workers report each stage and variant, so the bar moves as variants are written
                with context.Manager() as manager:
                    queue = manager.Queue()
                    futures = [pool.submit(_derive_reporting, batch, folder, parameters, queue) for batch in batches]
                    _follow(futures, queue, bar)
            for future in futures:
                rows.update({row[0]: row for row in future.result()})
        return [rows[spec.name] for spec in specs]
    finally:
        if bar is not None:
            bar.close()


#: What a model set folder holds besides its variant folders.
MODEL_SET_FILES = {"manifest.json", "__init__.py", "__pycache__"}


def check_target(out: Path) -> None:
    """Refuse to write a model set over anything but a model set (or a new or empty folder).

    A model set is replaced whole, so a folder with files of its own (``derive --out .``
    in a project) would lose them: that is an error naming them, and the fix.
    """
    out = Path(out)
    if not out.exists():
        return
    if not out.is_dir():
        raise DerivationError(f"--out {out} is a file, not a folder; name a new folder for the model set")
    entries = sorted(p.name for p in out.iterdir())
    if not entries:
        return
    if "manifest.json" not in entries:
        shown = ", ".join(entries[:5]) + (", ..." if len(entries) > 5 else "")
        raise DerivationError(
            f"--out {out} is not a model set (no manifest.json) and holds {shown}; it would be replaced whole. "
            f"Name a new or empty folder, e.g. --out {out / 'models'}"
        )
    variants = manifest_variants(out / "manifest.json")
    foreign = [e for e in entries if e not in MODEL_SET_FILES and e not in variants]
    for name in sorted(variants & set(entries)):  # a variant folder holds model files only
        folder = out / name
        kept = [f for f in folder.iterdir() if not _model_file(f)] if folder.is_dir() else [folder]
        foreign += [str(f.relative_to(out)) for f in sorted(kept)]
    if foreign:
        raise DerivationError(
            f"--out {out} is a model set but also holds {', '.join(foreign[:5])}, which rewriting it would delete; "
            "move them out of the folder first"
        )


def _model_file(path: Path) -> bool:
    """Whether ``path`` is a file a variant folder holds (what `write_model_set` writes there)."""
    return path.is_file() and not path.is_symlink() and (path.suffix == ".casadi" or path.name == "equations.md")


def manifest_variants(path: Path) -> set[str]:
    """The variant folders a model set's manifest names: the only folders a rewrite may replace.

    A manifest that cannot be read, or is not a JSON object with a ``variants`` object,
    names nothing for sure, so it is an error naming the file rather than a guess (every
    sub-folder taken for a variant would delete a user's folders).
    """
    fix = f"nothing in {path.parent} is replaced; name a new or empty folder for --out"
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err).splitlines()[0]
        raise DerivationError(f"the model set's manifest {path} cannot be read ({reason}); {fix}") from err
    json_type = {dict: "an object", list: "an array", str: "a string", type(None): "null", bool: "a boolean"}
    variants = manifest.get("variants") if isinstance(manifest, dict) else None
    if not isinstance(manifest, dict):
        got = json_type.get(type(manifest), "a number")
    elif not isinstance(variants, dict):
        got = f"'variants' {json_type.get(type(variants), 'a number')}"
    else:
        bad = [v for v in variants if not v or "/" in v or "\\" in v or v in (".", "..")]
        got = f"the variant names {bad}" if bad else None
    if got:
        raise DerivationError(
            f"the model set's manifest {path} is not a manifest (a JSON object whose 'variants' object is keyed by "
            f"folder names; it holds {got}); {fix}"
        )
    return set(variants)


def _num(x: float):
    return x if abs(x) != float("inf") else ("inf" if x > 0 else "-inf")


def _folder_mode() -> int:
    """The mode a new folder gets under the process's umask (mkdtemp's are 0700)."""
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o777 & ~umask


def _swap(new: Path, out: Path) -> None:
    # renamed onto an empty folder of a random name: no folder of the user's is in the way
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    moved = out.exists()
    if moved:
        os.rename(out, old)
    try:
        os.rename(new, out)
    except BaseException:
        if moved:
            os.rename(old, out)
        else:
            old.rmdir()
        raise
    shutil.rmtree(old, ignore_errors=True)


def derive_model(model_file, out, show_progress: bool = False) -> dict:
    """Derive the model(s) of a model file into the model set ``out``.

    Parameters
    ----------
    model_file : path
        A Python file outside the package that defines ``MODEL`` or ``MODELS`` (module docstring).
    out : path
        The folder of the model set (new, empty, or a model set to replace); run from it
        with ``--generated DIR`` or ``generated=DIR``.
    show_progress : bool
        Show a progress bar.

    Returns
    -------
    dict
        The CPU time of each stage and of the whole derivation, in s (`write_model_set`).
    """
    from .user import load_model_file, model_sources

    if out is None:
        raise DerivationError("--model needs --out DIR: a model of your own is written to a folder of its own")
    models = load_model_file(model_file)
    return write_model_set(out, models, show_progress=show_progress, sources=model_sources(model_file))
