"""Compiled mode: C code generated from a CasADi Function, built with the system compiler.

The shared library (the function with its Jacobian and first-order forward and reverse
derivatives, which IDAS and the sensitivity code call) is cached outside the repository
(`cache_dir`: ``$VEHICLE_EOM_CACHE``, else ``$XDG_CACHE_HOME/vehicle-eom``, else
``~/.cache/vehicle-eom``) under a sha256 of the function's serialised expression graph, the
CasADi version, the compiler and its flags, and loaded with casadi.external. A cached
library is found from the graph alone, without generating its C code (about 80 ms); the
key is written into the first line of the C file. Without a C compiler the interpreted
Function is returned with a message saying so.

A library is code that runs in the process, so the cache is private: its folder is
created 0700 (in one step, or tightened to it when another process made it first) and its
files 0600 (libraries 0700) whatever the umask, nothing is loaded
from a folder or file that is not the user's or that group or others may write, and a
library is loaded only with the size and sha256 recorded when it was built. A build
happens in a fresh temporary folder of a random name inside the cache (no name another
user could plant a link at), is renamed into place when complete, and is removed on every
way out; the compiler runs in its own process group, ended on every way out too.
"""

from __future__ import annotations

import contextvars
import functools
import hashlib
import os
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import casadi as ca

from vehicle_eom.runtime.errors import CompileCacheError

# no contraction into fused multiply-adds: each operation rounds as in CasADi's own
# evaluation, so compiled and interpreted runs agree to round-off on every platform
CFLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")
#: Optimisation of each part of a library (`_sources`); the others get CFLAGS' -O2. The full
#: Jacobian is one very large function that IDAS calls once per Newton-matrix update (77
#: times in a 10 s paper run, against 1006 residuals): gcc needs 9 s for it at -O1 or -O2
#: and 1.5 s at -O0, for runs about 10 % slower (the paper run, Approach 1: 20.9 ms against
#: 18.9 ms, medians of 25 alternating runs); the same holds for the forward derivative of
#: the Jacobian (second-order sensitivities).
PART_OPTIMISATION = {"jac": "-O0", "jac_fwd": "-O0"}
SOURCE_LAYOUT = "fn, jacobian, forward(1), reverse(1); one translation unit each"  # in the key: change with _sources
ELSEWHERE = "or set VEHICLE_EOM_CACHE to another folder"


def cache_dir() -> Path:
    """``$VEHICLE_EOM_CACHE``, else ``$XDG_CACHE_HOME/vehicle-eom``, else ``~/.cache/vehicle-eom``.

    A relative ``XDG_CACHE_HOME`` is ignored, as the XDG Base Directory specification says.
    """
    root = os.environ.get("VEHICLE_EOM_CACHE")
    if root:
        return Path(root).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg and Path(xdg).is_absolute():
        return Path(xdg) / "vehicle-eom"
    return Path.home() / ".cache" / "vehicle-eom"


def private_cache(folder: Path | None = None) -> Path:
    """The cache folder, 0700 whoever creates it: made with its mode in one step, or, if it exists
    (another process won the race, or someone made it), checked and tightened to 0700.

    Raises CompileCacheError naming the folder and the fix if it cannot be created, or is
    not a folder, not the user's, or writable by group or others (then it is refused, not
    tightened: anyone could have put code in it already). A folder of the user's that group
    or others may only read or enter (``mkdir -p`` under the usual umask) is made 0700.
    """
    folder = Path(folder) if folder is not None else cache_dir()
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        os.mkdir(folder, 0o700)  # the mode in the same call; the umask can only take bits away
    except FileExistsError:
        pass
    except OSError as err:
        raise CompileCacheError(
            f"the compile cache {folder} cannot be created ({err.strerror or err}); {ELSEWHERE} you can write"
        ) from err
    check_private(folder, "folder")
    mode = stat.S_IMODE(os.stat(folder).st_mode)
    if mode != 0o700:  # a umask that took the owner's bits, or read bits for group or others
        try:
            os.chmod(folder, 0o700)
            mode = stat.S_IMODE(os.stat(folder).st_mode)
        except OSError as err:
            mode = f"{mode:04o}, and chmod failed: {err.strerror or err}"
        if mode != 0o700:
            raise CompileCacheError(f"the compile cache {folder} cannot be made private (mode {mode}); "
                                    f"chmod 700 {folder}, {ELSEWHERE}")  # fmt: skip
    return folder


def check_private(path: Path, what: str) -> None:
    """Refuse a cache ``what`` ("folder", "library", "record") that another user could change.

    Its type (a folder, or a regular file that is not a link), its owner (the user) and its
    mode (no write bit for group or others) are checked; the error names the path and the fix.
    """
    path = Path(path)
    try:
        st, lst = path.stat(), path.lstat()
    except OSError as err:
        raise CompileCacheError(f"the compile cache {what} {path} cannot be read ({err.strerror or err}); "
                                f"{ELSEWHERE}") from err  # fmt: skip
    if what == "folder":
        if not stat.S_ISDIR(st.st_mode):
            raise CompileCacheError(f"the compile cache {path} is not a folder; remove it, {ELSEWHERE}")
    elif stat.S_ISLNK(lst.st_mode) or not stat.S_ISREG(st.st_mode):
        kind = "link" if stat.S_ISLNK(lst.st_mode) else "folder" if stat.S_ISDIR(st.st_mode) else "special file"
        raise CompileCacheError(
            f"the compile cache {path.parent}: the {what} {path.name} is a {kind}, not a file; remove it "
            f"(rm -r {path}), {ELSEWHERE}"
        )
    uid = os.geteuid()
    for s in (st, lst):
        if s.st_uid != uid:
            raise CompileCacheError(
                f"the compile cache {what} {path} is owned by uid {s.st_uid}, not by you (uid {uid}), and its code "
                f"would run in your process: refused; {ELSEWHERE} of your own"
            )
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        fix = f"chmod 700 {path}" if what in ("folder", "library") else f"chmod 600 {path}"
        raise CompileCacheError(
            f"the compile cache {what} {path} is writable by group or others (mode {stat.S_IMODE(st.st_mode):04o}), "
            f"so anyone could replace the code it runs: refused; {fix}, {ELSEWHERE}"
        )


#: where compile notices go while standard error is silenced (`segments.quiet_stderr`); None: sys.stderr
NOTICES: contextvars.ContextVar = contextvars.ContextVar("vehicle_eom_compile_notices", default=None)
#: why a library is compiled, where the run's own mode does not say it (`compile_reason`)
_REASON: contextvars.ContextVar = contextvars.ContextVar("vehicle_eom_compile_reason", default="")


@contextmanager
def compile_reason(text: str):
    """Within: every compile notice says ``text`` (why it compiles, e.g. in interpreted mode)."""
    token = _REASON.set(text)
    try:
        yield
    finally:
        _REASON.reset(token)


def notice(text: str, end: str = "\n") -> None:
    """A compile notice on standard error, also where the block around it silences it (`NOTICES`)."""
    print(text, end=end, file=NOTICES.get() or sys.stderr, flush=True)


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
    the second-order terms of their Newton matrix (a larger library, about 6 s to build).
    Raises CompileCacheError if the cache is not private or cannot be written.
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
    source = None if graph is not None else "\n".join(text for _, text in _sources(fn, name, derivatives, second_order))
    layout = SOURCE_LAYOUT + (", forward(1) of the jacobian" if second_order else "")
    flags = " ".join(CFLAGS) + " " + repr(sorted(PART_OPTIMISATION.items()))
    key = "|".join([graph or source, name, str(derivatives), layout, ca.__version__, cc, flags])
    digest = hashlib.sha256(key.encode()).hexdigest()
    folder = private_cache()
    lib = folder / f"{name}-{digest[:16]}.so"
    if os.path.lexists(lib):
        check_private(lib, "library")
        if os.path.lexists(_record_path(lib)):
            check_private(_record_path(lib), "record")
        if not verified(lib):
            print(f"the cached library {lib} cannot be verified (no build record, or its size or sha256 differ "
                  "from the record); rebuilding it", file=sys.stderr, flush=True)  # fmt: skip
            _cache_io(folder, lib.unlink)
    if not lib.exists():
        with _sigterm_ends_the_build():
            failure = _build(cc, folder, lib, digest, lambda: _sources(fn, name, derivatives, second_order),
                             name, derivatives, second_order)  # fmt: skip
        if failure:
            return fn, failure
    # jac_penalty 0: derivative requests use the compiled full Jacobian (one call) instead of
    # one forward sweep per direction, which made the Jacobian IDAS needs 15 times slower
    return ca.external(fn.name(), str(lib), {"jac_penalty": 0}), f"compiled model {lib}"


def _build(cc, folder: Path, lib: Path, digest: str, source, name, derivatives, second_order) -> str | None:
    """Build ``lib`` (None when done, else the failure's message); its C source is kept beside it.

    Every file is written in a fresh private folder (mkdtemp: a random name, created
    exclusively, 0700) and renamed into the cache only when complete; the folder is
    removed on every way out (a failure, a full disk, Ctrl-C, SIGTERM).
    """
    # one line per library: what it builds, then (when done) how long it took
    what = "the function" + (", its Jacobian, forward and reverse derivatives" if derivatives else "")
    what += ", the forward derivative of its Jacobian" if second_order else ""
    why = f"; {_REASON.get()}" if _REASON.get() else ""
    notice(f"compiling {name} ({what}) with {cc} (once; cached in {folder}{why}) ...", end="")
    t0 = time.perf_counter()
    work = _cache_io(folder, tempfile.mkdtemp, prefix=f".{lib.stem}.", suffix=".tmp", dir=folder)
    try:
        objects, commands = [], []
        for part, text in source():
            # each part is a translation unit of its own, kept beside the library
            src = lib.with_name(f"{lib.stem}.{part}.c")
            _cache_io(folder, _write_new, Path(work) / src.name, f"/* sha256 {digest} */\n{text}".encode())
            _cache_io(folder, os.replace, Path(work) / src.name, src)
            obj = Path(work) / f"{part}.o"
            opt = PART_OPTIMISATION.get(part, CFLAGS[0])
            commands.append([cc, opt, *CFLAGS[1:-1], "-c", str(src), "-o", str(obj)])
            objects.append(str(obj))
        built = Path(work) / lib.name
        proc = run_compilers(commands) or run_compiler([cc, *CFLAGS[1:], *objects, "-o", str(built), "-lm"])
        ended = "failed" if proc.returncode else "done"
        if proc.returncode != 0:
            return f"compiling {name} with {cc} failed ({proc.stderr.strip()[:500]}): running interpreted"
        _cache_io(folder, os.chmod, built, 0o700)  # the linker's mode follows the umask
        # the record first: a library without a matching record is rebuilt, never loaded
        _cache_io(folder, _write_record, lib, built, Path(work))
        _cache_io(folder, os.replace, built, lib)
        return None
    except BaseException as err:
        ended = "stopped" if isinstance(err, (KeyboardInterrupt, _Terminated)) else "failed"
        raise
    finally:
        shutil.rmtree(work, ignore_errors=True)
        notice(f" {ended} in {time.perf_counter() - t0:.1f} s")


def _cache_io(folder: Path, op, *args, **kwargs):
    """``op(*args)``; an OSError (a full disk, a removed folder) becomes a CompileCacheError naming the cache."""
    try:
        return op(*args, **kwargs)
    except OSError as err:
        where = f" {err.filename}" if err.filename else ""
        raise CompileCacheError(
            f"the compile cache {folder}: cannot write{where} ({err.strerror or err}); free disk space, {ELSEWHERE}"
        ) from err


def _write_new(path: Path, data: bytes) -> None:
    """Write a new file 0600: created exclusively, never through a link."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o600)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)


def run_compiler(command: list[str]) -> subprocess.CompletedProcess:
    """Run the compiler in its own process group, and end the group on every way out.

    Ctrl-C, the CLI's SIGTERM (raised as KeyboardInterrupt) or any exception while it
    runs end the compiler and what it started (``cc1``, ``as``, ``ld``), so nothing keeps
    compiling after vehicle-eom has stopped (see also `_sigterm_ends_the_build`).
    """
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    try:
        out, err = proc.communicate()
    except BaseException:
        _end_group(proc)
        raise
    return subprocess.CompletedProcess(command, proc.returncode, out, err)


def run_compilers(commands: list[list[str]]) -> subprocess.CompletedProcess | None:
    """Run compiler commands side by side, at most one per core; None when all succeed, else the first failure.

    Each runs in its own process group, and every group still running is ended on every
    way out (as `run_compiler`).
    """
    pending, running, failed = list(commands), [], None
    try:
        while pending or running:
            while pending and len(running) < max(1, os.cpu_count() or 1):
                command = pending.pop(0)
                proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                        start_new_session=True)  # fmt: skip
                running.append((command, proc))
            command, proc = running[0]
            out, err = proc.communicate()
            running.pop(0)
            if proc.returncode != 0 and failed is None:
                failed = subprocess.CompletedProcess(command, proc.returncode, out, err)
    except BaseException:
        for _, proc in running:
            _end_group(proc)
        raise
    return failed


def _end_group(proc: subprocess.Popen) -> None:
    """SIGTERM to the compiler's process group (it removes its temporary files), SIGKILL after 2 s."""
    for sig, wait in ((signal.SIGTERM, 2.0), (signal.SIGKILL, None)):
        try:
            os.killpg(proc.pid, sig)  # the pid is not reused before the wait below reaps it
        except (ProcessLookupError, PermissionError):
            pass
        try:
            proc.wait(wait)
            return
        except subprocess.TimeoutExpired:
            continue


class _Terminated(BaseException):
    """SIGTERM during a build, where its default action would have killed the process."""


@contextmanager
def _sigterm_ends_the_build():
    """Within the block, a SIGTERM whose action is the default (killing the process at once) raises,
    so the build's clean-up runs (its compiler's group ended, its temporary folder removed);
    then the signal is delivered again and the process ends of it, as it would have."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGTERM) not in (
        signal.SIG_DFL,
        None,
    ):  # the CLI's handler (it raises KeyboardInterrupt) or the caller's own: left as it is
        yield
        return

    def handler(signum, frame):
        raise _Terminated

    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    except _Terminated:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        raise
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _record_path(lib: Path) -> Path:
    return lib.with_name(lib.name + ".sha256")


def _write_record(lib: Path, built: Path, work: Path) -> None:
    """Write ``<lib>.sha256`` ("sha256 size") of the freshly built file ``built``, through ``work``."""
    data = built.read_bytes()
    tmp = work / _record_path(lib).name
    _write_new(tmp, f"{hashlib.sha256(data).hexdigest()} {len(data)}\n".encode())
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


def _sources(fn: ca.Function, name: str, derivatives: bool, second_order: bool = False) -> list[tuple[str, str]]:
    """(part, C source) of ``fn`` and, with ``derivatives``, its Jacobian, forward and reverse derivatives.

    Each part is generated on its own (its helpers are static), so the parts compile side
    by side and link into one library whose symbols casadi.external finds by name
    (``NAME``, ``jac_NAME``, ``fwd1_NAME``, ``adj1_NAME``, ``fwd1_jac_NAME``).
    """
    parts = [("fn", fn)]
    if derivatives:
        parts += [("jac", fn.jacobian()), ("fwd", fn.forward(1)), ("adj", fn.reverse(1))]
        if second_order:
            parts.append(("jac_fwd", fn.jacobian().forward(1)))
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for part, f in parts:
            cname = f"{name.rstrip('_')}_{part}.c"  # CasADi refuses names with a double underscore
            cg = ca.CodeGenerator(cname, {"with_header": False})
            cg.add(f)
            cg.generate(tmp + os.sep)
            out.append((part, (Path(tmp) / cname).read_text()))
    return out
