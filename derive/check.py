"""Staleness check of a model set, without SymPy (``vehicle-eom derive --check``)."""

from __future__ import annotations

import json
from importlib.metadata import version
from pathlib import Path

from .hashing import FORMAT, changed_files, source_hash
from .user import model_file_problems
from .variants import VARIANTS


def check_model_set(path: Path, variants=None) -> list[str]:
    """Return the reasons ``path`` is stale (empty when it is current).

    Compares the manifest's source hash and versions with derive/ and this
    environment, the model file's sha256 for a set derived from one (``--model``), the
    list of variants, and every file's sha256. ``variants``: those the set must hold
    (default: the package's, or a model file's own).
    """
    path = Path(path)
    manifest_path = path / "manifest.json"
    if not manifest_path.exists():
        return [f"{manifest_path} is missing; run `vehicle-eom derive`"]
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        return [f"{manifest_path} is not valid JSON ({err}); run `vehicle-eom derive`"]
    except (OSError, UnicodeDecodeError) as err:
        return [f"{manifest_path} cannot be read ({err}); run `vehicle-eom derive`"]
    if not isinstance(manifest, dict) or not isinstance(manifest.get("variants", {}), dict):
        what = type(manifest).__name__ if not isinstance(manifest, dict) else "its variants not an object"
        return [f"{manifest_path} is not a model set's manifest (a JSON {what}); run `vehicle-eom derive`"]
    problems = []
    if manifest.get("format") != FORMAT:
        problems.append(f"format {manifest.get('format')} != {FORMAT}")
    for key, have in (("sympy", version("sympy")), ("casadi", version("casadi"))):
        if manifest.get(key) != have:
            problems.append(f"written with {key} {manifest.get(key)}, this environment has {have}")
    if manifest.get("source_hash") != source_hash():
        problems.append("derive/ sources changed since the set was written (source hash differs)")
    problems += model_file_problems(manifest)
    if variants is None and manifest.get("model_file"):
        variants = []  # a model file's set holds its own variants
    wanted = [v.name for v in (variants if variants is not None else VARIANTS)]
    have_v = list(manifest.get("variants", {}))
    missing = [v for v in wanted if v not in have_v]
    if missing:
        problems.append(f"variants missing: {', '.join(missing)}")
    problems += changed_files(path, manifest, list(manifest.get("variants", {})))
    return problems
