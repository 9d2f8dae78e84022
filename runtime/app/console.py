"""The console command ``vehicle-eom``: its first lines put the signal handlers in place.

The console script imports this module first (pyproject.toml, ``[project.scripts]``), so a
Ctrl-C or SIGTERM from here on ends the command with status 130 and one line: at once while
the console script and the command line's own modules load, then as the command stops
(runtime/signals.py). Before this point only the
interpreter's start-up and the package's light ``__init__`` modules run, and a signal
there ends the process as the interpreter does. Only the console command imports this
module: ``import vehicle_eom`` changes no signal handler.
"""

from __future__ import annotations

from vehicle_eom.runtime import signals

signals.install(first=True)  # until the command runs, a signal ends the process at once
signals.arm()


def entry() -> None:
    """``vehicle-eom``: the command line (runtime/app/cli.py), loaded under the handlers above."""
    from vehicle_eom.runtime.app.cli import entry as command

    command()
