"""The source hash that ties a model set to the derive/ sources that wrote it.

Kept free of SymPy and CasADi imports so the runtime can check staleness cheaply.
"""

from __future__ import annotations

import hashlib
from importlib.metadata import version
from pathlib import Path

FORMAT = 1
DERIVE_DIR = Path(__file__).resolve().parent


def source_hash() -> str:
    """sha256 of the derive/ sources, the export format and the SymPy and CasADi versions."""
    h = hashlib.sha256()
    for path in sorted(DERIVE_DIR.rglob("*.py")):
        h.update(path.relative_to(DERIVE_DIR).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    h.update(f"format={FORMAT};sympy={version('sympy')};casadi={version('casadi')}".encode())
    return h.hexdigest()


def file_hash(path: Path) -> str:
    """sha256 of one file."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def manifest_hash(manifest: dict) -> str:
    """sha256 of a manifest's content, its own ``manifest_hash`` entry left out."""
    import json

    body = {k: v for k, v in manifest.items() if k != "manifest_hash"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def changed_files(model_dir: Path, manifest: dict, variants) -> list[str]:
    """The manifest itself if edited by hand, and files of ``variants`` that are missing or differ from its sha256."""
    problems = []
    if manifest.get("manifest_hash") != manifest_hash(manifest):
        problems.append(f"{Path(model_dir) / 'manifest.json'} was changed after it was generated")
    for v in variants:
        for fname, digest in manifest["variants"][v].get("files", {}).items():
            path = Path(model_dir) / v / fname
            if not path.exists():
                problems.append(f"{path} is missing")
            elif file_hash(path) != digest:
                problems.append(f"{path} was changed after it was generated")
    return problems
