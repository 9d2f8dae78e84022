"""Compiled mode: C code generated from a CasADi Function, built with the system compiler.

The shared library (the function with its Jacobian and first-order forward and reverse
derivatives, which IDAS and the sensitivity code call) is cached outside the repository
(``$VEHICLE_EOM_CACHE`` or ``~/.cache/vehicle-eom``) under a sha256 of the function's
serialised expression graph, the CasADi version, the compiler and its flags, and loaded
with casadi.external. A cached library is found from the graph alone, without generating
its C code (about 80 ms); the key is written into the first line of the C file. Without a
C compiler the interpreted Function is returned with a message saying so.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca

# no contraction into fused multiply-adds: each operation rounds as in CasADi's own
# evaluation, so compiled and interpreted runs agree to round-off on every platform
CFLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")
SOURCE_LAYOUT = "fn, jacobian, forward(1), reverse(1)"  # part of the cache key: change with _source


def cache_dir() -> Path:
    root = os.environ.get("VEHICLE_EOM_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "vehicle-eom"


def find_compiler() -> str | None:
    for cc in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cc and shutil.which(cc):
            return cc
    return None


def compile_function(
    fn: ca.Function, name: str, derivatives: bool = True, second_order: bool = False
) -> tuple[ca.Function, str]:
    """Return (compiled Function, message); falls back to ``fn`` without a compiler.

    With ``derivatives`` the Jacobian and first-order forward and reverse derivatives
    are compiled too (IDAS and the sensitivities need them); with ``second_order`` also
    the forward derivative of the Jacobian, which IDAS's forward sensitivities need for
    the second-order terms of their Newton matrix (a larger library, about 20 s to build).
    """
    cc = find_compiler()
    if cc is None:
        return fn, (
            "no C compiler found (tried $CC, gcc, cc, clang): running the interpreted model. "
            "Install gcc for the compiled mode"
        )
    try:
        graph = fn.serialize()
    except RuntimeError:  # not serialisable: key on the generated source instead
        graph = None
    source = None if graph is not None else _source(fn, name, derivatives, second_order)
    layout = SOURCE_LAYOUT + (", forward(1) of the jacobian" if second_order else "")
    key = "|".join([graph or source, name, str(derivatives), layout, ca.__version__, cc, " ".join(CFLAGS)])
    digest = hashlib.sha256(key.encode()).hexdigest()
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    lib = folder / f"{name}-{digest[:16]}.so"
    if lib.exists() and not verified(lib):
        print(f"the cached library {lib} cannot be verified (no build record, or its size or sha256 differ "
              "from the record); rebuilding it", file=sys.stderr, flush=True)  # fmt: skip
        lib.unlink()
    if not lib.exists():
        # one line per library: what it builds, then (when done) how long it took
        what = "the function" + (", its Jacobian, forward and reverse derivatives" if derivatives else "")
        what += ", the forward derivative of its Jacobian" if second_order else ""
        print(f"compiling {name} ({what}) with {cc} (once; cached in {folder}) ...", end="", file=sys.stderr,
              flush=True)  # fmt: skip
        t0 = time.perf_counter()
        src = folder / f"{name}-{digest[:16]}.c"
        source = source or _source(fn, name, derivatives, second_order)
        tmp_src = folder / f".{src.name}.{os.getpid()}.tmp"
        tmp_src.write_text(f"/* sha256 {digest} */\n" + source)
        os.replace(tmp_src, src)
        tmp_lib = folder / f".{lib.name}.{os.getpid()}.tmp"
        proc = subprocess.run([cc, *CFLAGS, str(src), "-o", str(tmp_lib), "-lm"], capture_output=True, text=True)
        print(f" {'failed' if proc.returncode else 'done'} in {time.perf_counter() - t0:.1f} s", file=sys.stderr,
              flush=True)  # fmt: skip
        if proc.returncode != 0:
            tmp_lib.unlink(missing_ok=True)
            return fn, f"compiling {src} with {cc} failed ({proc.stderr.strip()[:500]}): running interpreted"
        # the record first: a library without a matching record is rebuilt, never loaded
        _write_record(lib, tmp_lib)
        os.replace(tmp_lib, lib)
    # jac_penalty 0: derivative requests use the compiled full Jacobian (one call) instead of
    # one forward sweep per direction, which made the Jacobian IDAS needs 15 times slower
    return ca.external(fn.name(), str(lib), {"jac_penalty": 0}), f"compiled model {lib}"


def _record_path(lib: Path) -> Path:
    return lib.with_name(lib.name + ".sha256")


def _write_record(lib: Path, built: Path) -> None:
    """Write ``<lib>.sha256`` ("sha256 size") of the freshly built file ``built``, atomically."""
    data = built.read_bytes()
    tmp = lib.with_name(f".{lib.name}.sha256.{os.getpid()}.tmp")
    tmp.write_text(f"{hashlib.sha256(data).hexdigest()} {len(data)}\n")
    os.replace(tmp, _record_path(lib))


def verified(lib: Path) -> bool:
    """Whether a cached library has the size and sha256 recorded when it was built.

    A truncated or overwritten library would crash the process when loaded (bus error),
    so nothing is loaded unverified. Checked once per process and file version.
    """
    try:
        st = lib.stat()
    except OSError:
        return False
    return _verified(str(lib), st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=256)
def _verified(path: str, size: int, mtime_ns: int) -> bool:
    try:
        digest, recorded = _record_path(Path(path)).read_text().split()
        return int(recorded) == size and hashlib.sha256(Path(path).read_bytes()).hexdigest() == digest
    except (OSError, ValueError):
        return False


def _source(fn: ca.Function, name: str, derivatives: bool, second_order: bool = False) -> str:
    """C source of ``fn`` (and its Jacobian, forward and reverse derivatives)."""
    with tempfile.TemporaryDirectory() as tmp:
        cname = f"{name}.c"
        cg = ca.CodeGenerator(cname, {"with_header": False})
        cg.add(fn)
        if derivatives:
            cg.add(fn.jacobian())
            cg.add(fn.forward(1))
            cg.add(fn.reverse(1))
            if second_order:
                cg.add(fn.jacobian().forward(1))  # "fwd1_jac_<name>", found by casadi.external
        cg.generate(tmp + os.sep)
        return (Path(tmp) / cname).read_text()
