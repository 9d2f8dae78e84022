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
from .errors import DerivationError
from .hashing import FORMAT, file_hash, manifest_hash, source_hash
from .model import VARIANTS, build_model
from .parameters import PARAMETERS
from .symbols import COORDINATE_UNITS, COORDINATES, INPUTS, MODE_INPUTS, speed_name
from .variants import MF61_TYRE
from .vocabulary import describe

INIT_TEXT = '''"""Generated model set: CasADi Functions of the vehicle model.

Written by `vehicle-eom derive`; do not edit (manifest.json holds the hashes that
`vehicle-eom derive --check` compares). Loaded by vehicle_eom.runtime.
"""
'''


@dataclass
class StageTimer:
    """Collects the wall time of each named stage; optionally shows a progress bar."""

    show: bool = True
    times: dict[str, float] = field(default_factory=dict)

    def run(self, stages, label):
        """Iterate over ``stages`` with a progress bar (tqdm) when ``show``."""
        if not self.show:
            return stages
        from tqdm import tqdm

        return tqdm(stages, desc=label, unit="variant", leave=True)

    def add(self, name: str, seconds: float) -> None:
        self.times[name] = self.times.get(name, 0.0) + seconds


def _variant_manifest(model, files: dict[str, str]) -> dict:
    states = [{"name": c, "unit": COORDINATE_UNITS[c], "description": f"coordinate {c}"} for c in COORDINATES]
    states += [
        {"name": speed_name(c), "unit": COORDINATE_UNITS[c] + "/s", "description": f"rate of {c}"} for c in COORDINATES
    ]
    states += [{"name": s.symbol.name, "unit": s.unit, "description": s.description} for s in model.states]
    used = model.used_parameters()
    inputs, accels = model.input_names, model.algebraic_names
    return {
        "spec": {
            "approach": model.spec.approach,
            "tyre": model.spec.tyre,
            "steering": model.spec.steering,
            "driven_axle": model.spec.driven_axle,
            "dof": model.spec.dof,
            **({"relaxation": True} if model.spec.relaxation else {}),
        },
        "inputs": [{"name": n, "unit": u, "description": d} for n, u, d in INPUTS + MODE_INPUTS if n in inputs],
        "states": states,
        "algebraic": [{"name": n, "unit": COORDINATE_UNITS[c] + "/s^2"} for n, c in zip(accels, COORDINATES)]
        + [{"name": c.multiplier.name, "unit": "N"} for c in model.constraints],
        "outputs": [{"name": k, "unit": model.output_units[k], "description": describe(k)} for k in model.outputs],
        "unused_parameters": [p.name for p in PARAMETERS if p.name not in used],
        "quantities": [{"name": q.name, "unit": q.unit, "description": q.description} for q in model.quantities],
        "files": files,
        "n_ops": {
            "mass_matrix": int(sp.count_ops(model.mass_matrix)),
            "forcing": int(sum(sp.count_ops(e) for e in model.forcing)),
        },
    }


def write_model_set(out: Path, variants=VARIANTS, show_progress: bool = True, _fail_after=None) -> dict:
    """Derive ``variants`` and write them to ``out`` atomically.

    Returns the stage times in seconds. ``_fail_after`` (tests only) raises after that
    many variants, to show that the previous set survives a failure.
    """
    if out is None or (isinstance(out, str) and not out.strip()):  # Path("") would be the working folder
        raise DerivationError(f"out is {'missing' if out is None else 'empty'}: name the folder of the model set")
    out = Path(out).resolve()
    check_target(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # a fresh folder of a random name (never one that exists, so nothing of the user's is removed)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    os.chmod(tmp, _folder_mode())
    timer = StageTimer(show_progress)
    try:
        manifest = {
            "format": FORMAT,
            "source_hash": source_hash(),
            "sympy": sp.__version__,
            "casadi": ca.__version__,
            "coordinates": list(COORDINATES),
            "inputs": [{"name": n, "unit": u, "description": d} for n, u, d in INPUTS],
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
                for p in PARAMETERS
            ],
            "variants": {},
        }
        for name, entry, times in _derive_all(list(variants), tmp, timer, _fail_after):
            manifest["variants"][name] = entry
            for stage, sec in times.items():
                timer.add(stage, sec)
        unused_everywhere = set.intersection(*(set(v["unused_parameters"]) for v in manifest["variants"].values()))
        if len(variants) == len(VARIANTS) and unused_everywhere:
            raise DerivationError(
                f"parameters declared in derive/parameters.py but used by no variant: "
                f"{sorted(unused_everywhere)}; use them or remove them"
            )
        (tmp / "__init__.py").write_text(INIT_TEXT, encoding="utf-8")
        manifest["manifest_hash"] = manifest_hash(manifest)
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=False) + "\n", encoding="utf-8")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _swap(tmp, out)
    return timer.times


def mechanics_group(spec) -> tuple:
    """What decides a variant's loads, hence its mechanics (M, Q, c): variants alike in it share them."""
    return (spec.steering, spec.dof, spec.tyre == MF61_TYRE)


def derive_variants(specs, folder: Path, stage=None, fail_after=None) -> list[tuple[str, dict, dict]]:
    """Derive ``specs`` into ``folder`` (one sub-folder each), sharing their mechanics.

    Returns (name, manifest entry, stage times) per variant. ``stage``: a callable shown each
    stage's name; ``fail_after`` (tests only): raise after that many variants.
    """
    cache: dict = {}
    stage = stage or (lambda text: None)
    done = []
    for count, spec in enumerate(specs):
        if fail_after is not None and count >= fail_after:
            raise DerivationError(f"forced failure after {count} variants (test)")
        times = {}
        t0 = time.perf_counter()
        model = build_model(spec, cache=cache, progress=lambda name, v=spec.name: stage(f"{v}: {name}"))
        stage(f"{spec.name}: CasADi translation")
        t1 = time.perf_counter()
        times["sympy: equations of motion"] = t1 - t0
        fns = casadi_functions(model)
        t2 = time.perf_counter()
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
        md.write_text(render_markdown(model), encoding="utf-8")
        files[md.name] = file_hash(md)
        times["write files"] = time.perf_counter() - t2
        done.append((spec.name, _variant_manifest(model, files), times))
    return done


#: processes a full derive runs on (the machine's two cores)
PROCESSES = 2


def _derive_all(specs, folder: Path, timer: StageTimer, fail_after=None) -> list[tuple[str, dict, dict]]:
    """Every variant of ``specs``, in their order: the groups that share mechanics
    (`mechanics_group`) on up to `PROCESSES` processes, the largest group alone, the
    others together; on one process when there is one group (or a test's ``fail_after``)."""
    groups: dict = {}
    for spec in specs:
        groups.setdefault(mechanics_group(spec), []).append(spec)
    parts = sorted(groups.values(), key=len, reverse=True)
    if len(parts) == 1 or fail_after is not None or PROCESSES < 2:
        bar = timer.run([specs], "derive")
        stage = getattr(bar, "set_postfix_str", lambda text: None)
        return [row for chunk in bar for row in derive_variants(chunk, folder, stage, fail_after)]
    batches = [parts[0], [s for part in parts[1:] for s in part]]
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    rows = {}
    with ProcessPoolExecutor(len(batches), mp_context=get_context("fork")) as pool:
        futures = [pool.submit(derive_variants, batch, folder) for batch in batches]
        for future in timer.run(futures, "derive"):
            rows.update({row[0]: row for row in future.result()})
    return [rows[spec.name] for spec in specs]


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
