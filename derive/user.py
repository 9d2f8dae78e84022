"""A model of the user's own: a Python file outside the package that defines elements and the model they form.

The file defines elements on the public base (`vehicle_eom.derive.elements.Element`) and
names its model(s) in ``MODELS`` (a list of `vehicle_eom.derive.model.Model`) or ``MODEL``
(one): the package's elements of a variant (``elements("a1-mf")``), plus or instead of some
of them, under a variant name of the user's::

    from vehicle_eom.derive.elements import Element, param
    from vehicle_eom.derive.model import Model, elements

    class Lift(Element):
        ...

    MODEL = Model("a1-mf-lift", [*elements("a1-mf"), Lift()], base="a1-mf")

`derive.export.derive_model` (and ``vehicle-eom derive --model FILE --out DIR``) derives it into a model
set that records the sha256 of the file and of the package's derive/; the set is stale
only when one of them changes (`model_file_problems`).
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
from pathlib import Path

from .errors import DerivationError
from .hashing import file_hash


def load_model_file(path) -> list:
    """The `Model`s a model file defines (``MODELS`` or ``MODEL``), with one-line errors naming the file."""
    from .model import Model

    path = Path(path).expanduser()
    if not path.is_file():
        raise DerivationError(f"--model {path}: no such file; name the Python file that defines your model")
    if path.suffix != ".py":
        raise DerivationError(f"--model {path}: a model file is a Python file (.py)")
    path = path.resolve()
    # a module name of its own per file content, registered so worker processes find its classes
    name = "vehicle_eom_user_model_" + hashlib.sha256(str(path).encode()).hexdigest()[:12]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except DerivationError as err:
        del sys.modules[name]
        raise DerivationError(f"--model {path}: {err}") from err
    except Exception as err:  # the user's code: any error, reported with its line
        del sys.modules[name]
        tb = err.__traceback__
        line = None
        while tb is not None:
            if tb.tb_frame.f_code.co_filename == str(path):
                line = tb.tb_lineno
            tb = tb.tb_next
        where = f"{path}:{line}" if line else str(path)
        raise DerivationError(f"--model {where}: {type(err).__name__}: {err}") from err
    models = getattr(module, "MODELS", None)
    if models is None and hasattr(module, "MODEL"):
        models = [module.MODEL]
    if models is None:
        raise DerivationError(
            f"--model {path} defines no model; end it with MODEL = Model('my-variant', [...elements...], base='a1-mf')"
        )
    models = list(models)
    bad = [m for m in models if not isinstance(m, Model)]
    if bad or not models:
        raise DerivationError(
            f"--model {path}: MODELS must be a non-empty list of vehicle_eom.derive.model.Model, got {bad or models!r}"
        )
    return models


def model_sources(path) -> dict:
    """The manifest's record of a model file: its absolute path and sha256."""
    path = Path(path).resolve()
    return {"path": str(path), "sha256": file_hash(path)}


def model_file_problems(manifest: dict) -> list[str]:
    """Reasons a set derived from a model file is stale on its file's account (empty: current, or no file)."""
    source = manifest.get("model_file")
    if not source:
        return []
    path = Path(source.get("path", ""))
    if not path.is_file():
        return [f"its model file {path} is missing (derive it again with --model FILE)"]
    if file_hash(path) != source.get("sha256"):
        return [f"its model file {path} changed since it was written"]
    return []
