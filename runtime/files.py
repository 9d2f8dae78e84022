"""Files written whole or not at all: a temporary file beside the target, then a rename."""

from __future__ import annotations

import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path


def output_path(value, what: str = "out", kind: str = "folder", example: str = "out/run1") -> Path:
    """The output folder (or file, ``kind``) ``value`` a user named, as a Path.

    An empty or missing name is an input error naming ``what`` (an option such as
    ``--out``, or a keyword): ``Path("")`` is the working folder, so it would write there
    and replace files of the same names.
    """
    from vehicle_eom.runtime.errors import ParameterError

    if value is None or (isinstance(value, (str, bytes)) and not value.strip()):
        example = f"{what} {example}" if what.startswith("-") else f"{what}={example!r}"
        raise ParameterError(
            f"{what} is {'missing' if value is None else 'empty'}, which would write into the working folder and "
            f"replace its files of the same names; name the output {kind}, e.g. {example}"
        )
    if not isinstance(value, (str, os.PathLike)):
        raise ParameterError(f"{what} must be the name of a {kind} (str or Path), got {type(value).__name__} {value!r}")
    return Path(value)


def _file_mode() -> int:
    """The mode a new file gets under the process's umask (mkstemp's files are 0600)."""
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o666 & ~umask


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    A file already at ``path`` is never half-written: it is replaced whole or left alone.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    os.chmod(tmp, _file_mode())
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)


#: Largest text file read whole (a parameter, scenario, ranges or data file), bytes.
MAX_TEXT_BYTES = 512 * 2**20


def read_bytes(path: Path, what: str, error: type[Exception]) -> bytes:
    """The bytes of ``path``; any reason it cannot be read raises ``error`` naming the file and the fix.

    Every input file of a command comes through here (`read_text` decodes them): only a
    regular file of at most `MAX_TEXT_BYTES` is read. A FIFO, a device (``/dev/zero``) or a
    socket is refused before it is read, so nothing waits for a writer or reads without end.
    """
    path = Path(path)
    try:
        # O_NONBLOCK: opening a FIFO with no writer returns at once instead of waiting
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError as err:
        raise error(f"{what} {path} does not exist") from err
    except IsADirectoryError as err:
        raise error(f"{what} {path} is a folder, not a file; give the path of the file") from err
    except PermissionError as err:
        raise error(f"{what} {path} cannot be read (permission denied)") from err
    except OSError as err:
        raise error(f"{what} {path} cannot be read: {err.strerror or err}") from err
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise error(f"{what} {path} is a folder, not a file; give the path of the file")
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{what} {path} is {_kind(info.st_mode)}, not a regular file; give the path of a file on disk")
        if info.st_size > MAX_TEXT_BYTES:
            raise error(
                f"{what} {path} has {info.st_size / 2**20:.0f} MiB, more than the {MAX_TEXT_BYTES // 2**20} MiB "
                "read at most; give a smaller file (fewer rows, or a coarser time step)"
            )
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb") as fh:
            fd = -1
            data = fh.read(MAX_TEXT_BYTES + 1)
    except OSError as err:
        raise error(f"{what} {path} cannot be read: {err.strerror or err}") from err
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > MAX_TEXT_BYTES:  # it grew while read
        raise error(f"{what} {path} has more than the {MAX_TEXT_BYTES // 2**20} MiB read at most; give a smaller file")
    return data


def read_text(path: Path, what: str, error: type[Exception]) -> str:
    """The UTF-8 text of ``path`` (read by `read_bytes`), with universal newlines; a file that
    is not UTF-8 raises ``error`` naming it and the fix."""
    path = Path(path)
    data = read_bytes(path, what, error)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise error(
            f"{what} {path} is not UTF-8 text (byte {err.object[err.start]:#04x} at position {err.start}); "
            "save it as UTF-8, e.g. `iconv -f latin1 -t utf-8 FILE > NEW`"
        ) from err
    return text.replace("\r\n", "\n").replace("\r", "\n")  # universal newlines, as text mode reads them


def _kind(mode: int) -> str:
    """What a file that is not a regular one is, in words."""
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a special file"


def referenced_files(data, base_dir: Path) -> list[tuple[str, Path]]:
    """Every string in a parsed TOML document (``data``) that names an existing file: (as written, path).

    Relative names are taken from ``base_dir`` (the document's folder), as the scenario's
    ``table`` inputs are. Any string counts, whatever its key, so a file a future field
    refers to is found too; a string that happens to name a file only adds that file.
    """
    found, stack = [], [data]
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            stack.extend(item.values())
        elif isinstance(item, list):
            stack.extend(item)
        elif isinstance(item, str) and item.strip():
            path = Path(item) if Path(item).is_absolute() else Path(base_dir) / item
            try:
                if path.is_file():
                    found.append((item, path))
            except (OSError, ValueError):  # a name too long, or with a NUL: not a file
                pass
    return sorted(set(found))


def file_sha256(path: Path) -> str:
    """sha256 of a file's content, read in blocks."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
