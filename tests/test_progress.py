"""Long commands show progress on a terminal and stay quiet in a pipe (runtime/progress.py), and
`simulate` reports the command's whole wall time."""

from __future__ import annotations

import io
import re
import sys

import pytest

from vehicle_eom.runtime import progress
from vehicle_eom.runtime.app.cli import main


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def _run(where, argv):
    """``main(argv)`` with standard error a terminal or a pipe (set in the test's own phase: pytest's
    capture puts its own stream back between a fixture and the test); its status and what it wrote there."""
    stream = _Terminal() if where == "terminal" else io.StringIO()
    saved, sys.stderr = sys.stderr, stream
    try:
        code = main([str(a) for a in argv])
    finally:
        sys.stderr = saved
    return code, stream.getvalue()


WHERE = pytest.mark.parametrize("where", ["terminal", "pipe"])


def test_the_switch_is_whether_stderr_is_a_terminal():
    assert progress.shown(_Terminal()) and not progress.shown(io.StringIO())
    assert not progress.shown(object())  # no isatty at all


def _check(text, where, desc):
    if where == "terminal":
        assert desc in text and "|" in text, text
    else:
        assert desc not in text and "|" not in text, text


@WHERE
def test_sweep_shows_its_bar_on_a_terminal_only(where, tmp_path):
    (tmp_path / "short.toml").write_text('[scenario]\nname = "s"\nduration = 0.5\noutput_step = 0.1\n'
                                         '[inputs]\nphi_p = 0.1\n')  # fmt: skip
    (tmp_path / "ranges.toml").write_text("[ranges]\nm = [1300.0, 1500.0]\n")
    code, text = _run(where, ["sweep", "--design", "random", "--n", "2", "--ranges", tmp_path / "ranges.toml",
                              "--scenario", tmp_path / "short.toml", "--out", tmp_path / "o", "--workers", "1"])
    assert code == 0
    _check(text, where, "sweep:")


@pytest.mark.slow
@WHERE
def test_export_fmu_shows_its_stages_on_a_terminal_only(where, tmp_path):
    code, text = _run(where, ["export-fmu", "--out", tmp_path / "a.fmu"])
    assert code == 0
    _check(text, where, "export-fmu:")
    if where == "terminal":
        assert "compiling the binary" in text and "5/5" in text


@pytest.mark.slow
@WHERE
def test_procedure_gradient_shows_its_stages_on_a_terminal_only(where, tmp_path):
    code, text = _run(where, ["procedure", "step-steer", "--gradient", "--out", tmp_path / "o"])
    assert code == 0
    _check(text, where, "procedure step-steer:")
    if where == "terminal":
        assert "gradients" in text and "3/3" in text


def test_simulate_reports_the_whole_wall_time(tmp_path, capsys):
    assert main(["simulate", "--scenario", "paper", "--out", str(tmp_path / "o")]) == 0
    line = capsys.readouterr().out.strip().splitlines()[0]
    total, run = map(float, re.search(r"\(([\d.]+) s, of it the run ([\d.]+) s\)$", line).groups())
    assert total >= run > 0  # the plot and the files too, not the run alone


def test_the_derive_bar_moves_with_each_variant_the_workers_report():
    """derive's bar counts variants as the worker processes write them (not the batches)."""
    import queue as queues
    from concurrent.futures import Future

    from vehicle_eom.derive.export import _follow

    class Bar:
        def __init__(self):
            self.n, self.postfix = 0, []

        def update(self, k):
            self.n += k

        def set_postfix_str(self, text):
            self.postfix.append(text)

    q = queues.Queue()
    futures = [Future(), Future()]
    messages = [("stage", "a1-mf: kinematics"), ("done", "a1-mf"), ("stage", "a1-mf-hop: outputs"),
                ("done", "a1-mf-hop"), ("done", "a2-mf")]  # fmt: skip
    for msg in messages:
        q.put(msg)
    for f in futures:
        f.set_result([])
    bar = Bar()
    _follow(futures, q, bar)
    assert bar.n == 3 and bar.postfix == ["a1-mf: kinematics", "a1-mf-hop: outputs"]
