"""Progress bars of long commands (tqdm), on a terminal only: in a pipe, a file or a notebook
capture (standard error not a TTY) they stay quiet.

`shown` is the one switch; `bar` is a tqdm bar over counted steps, `Stages` one over named stages.
"""

from __future__ import annotations

import sys


def shown(stream=None) -> bool:
    """Whether a bar is drawn: ``stream`` (standard error) is a terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def bar(total=None, desc: str = "", unit: str = "it", initial: int = 0, stream=None):
    """A tqdm bar on standard error, disabled off a terminal (`shown`)."""
    from tqdm import tqdm

    stream = sys.stderr if stream is None else stream
    return tqdm(total=total, desc=desc, unit=unit, initial=initial, file=stream, disable=not shown(stream))


class Stages:
    """A bar over the named stages of one command: ``with Stages("export-fmu", names) as st: st.next(); ...``."""

    def __init__(self, desc: str, names, stream=None):
        self.names = list(names)
        self.bar = bar(total=len(self.names), desc=desc, unit="stage", stream=stream)
        self.k = -1

    def next(self) -> None:
        """The next stage begins (the one before is done)."""
        if self.k >= 0:
            self.bar.update(1)
        self.k += 1
        if self.k < len(self.names):
            self.bar.set_postfix_str(self.names[self.k])

    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        if kind is None and 0 <= self.k < len(self.names):
            self.bar.update(len(self.names) - self.bar.n)
        self.bar.close()
        return False
