"""The README as a user copies it: every ```python block runs, every `vehicle-eom ...` command it
shows is accepted by the real parser, and the output of `compare` it prints is the command's."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from vehicle_eom.runtime.app.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()

#: sample values for the README's placeholders in command synopses, by (option, placeholder), then placeholder
VALUES = {
    ("--scenario", "NAME"): "paper",
    ("--variant", "NAME"): "a1-mf",
    ("procedure", "NAME"): "braking",
    ("--approach", "..."): "1",
    ("--tyre", "..."): "mf",
    ("--data", "..."): "more.csv",
    ("bench", "..."): "simulate",
    "DIR": "out",
    "FILE": "file.toml",
    "FILE.csv": "data.csv",
    "FILE.gif": "run.gif",
    "FILE.mp4": "run.mp4",
    "FILE.fmu": "model.fmu",
    "N": "4",
    "KMH": "80",
    "M": "100",
    "M_S2": "6",
    "MU": "0.8",
    "RPM": "4500",
    "V": "5",
    "ADDRESS": "tcp://127.0.0.1:8786",
    "a1-NAME": "a1-atan",
}


def readme_commands() -> list[str]:
    """Every `vehicle-eom ...` of the README: in code spans and in the lines of code blocks."""
    spans = re.findall(r"`(vehicle-eom [^`]*)`", README)
    lines = [m.strip().removeprefix("$ ") for m in re.findall(r"^(?:\$ |    )?(vehicle-eom .*)$", README, flags=re.M)]
    lines += [
        c.strip() for line in README.splitlines() for c in line.split("&&") if c.strip().startswith("vehicle-eom")
    ]
    return sorted({c.replace("\\|", "|").strip() for c in spans + lines if "turns the" not in c})


def concrete(synopsis: str) -> list[list[str]]:
    """The argument lists a synopsis stands for: every optional part included, each alternative of
    a|b|c once, placeholders replaced by sample values."""
    tokens = shlex.split(synopsis.replace("[", " ").replace("]", " "))[1:]
    choices = []
    for k, tok in enumerate(tokens):
        before = tokens[k - 1] if k else ""
        alts = tok.split("|") if not tok.startswith("--") else [tok]
        alts = [VALUES.get((before, a), VALUES.get(a, a)) for a in alts]
        if tok == "NAME|FILE":  # a scenario's name or file: the name will do
            alts = alts[:1]
        choices.append(alts)
    n = max((len(c) for c in choices), default=1)
    return [[c[i % len(c)] for c in choices] for i in range(n)]


COMMANDS = readme_commands()


def test_the_readme_shows_commands_of_every_subcommand():
    shown = {c.split()[1] for c in COMMANDS if len(c.split()) > 1}
    sub = next(a for a in build_parser()._subparsers._group_actions)  # noqa: SLF001 - the subcommand names
    assert set(sub.choices) - shown == set(), "a subcommand the README never shows"


@pytest.mark.parametrize("synopsis", COMMANDS)
def test_every_readme_command_is_accepted_by_the_parser(synopsis, capsys):
    parser = build_parser()
    if not any(t.startswith("-") for t in synopsis.split()[1:]) and synopsis.split()[1] not in (
        "derive",
        "params",
        "compare",
        "bench",
    ):
        # the name of a command in the prose (`vehicle-eom simulate`), not an invocation: the command exists
        sub = next(a for a in parser._subparsers._group_actions)  # noqa: SLF001
        assert all(w in sub.choices or w == "NAME" for w in synopsis.split()[1:]), synopsis
        return
    for argv in concrete(synopsis):
        if "--help" in argv:
            with pytest.raises(SystemExit) as stop:
                parser.parse_args(argv)
            assert stop.value.code == 0
            continue
        try:
            args = parser.parse_args(argv)
        except SystemExit:
            pytest.fail(f"the parser refuses {shlex.join(argv)!r} (README: {synopsis!r}): {capsys.readouterr().err}")
        assert args.command == argv[0]


def test_the_readme_compare_output_is_the_commands(tmp_path, capsys):
    shown = README.split("$ vehicle-eom compare\n", 1)[1].split("```", 1)[0].rstrip("\n")
    assert main(["compare", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith(shown + "\n"), f"README:\n{shown}\n\nvehicle-eom compare:\n{printed}"


def python_blocks() -> list[str]:
    return [textwrap.dedent(b) for b in re.findall(r"```python\n(.*?)```", README, flags=re.S)]


def test_the_readme_has_python_blocks_and_no_indented_python():
    assert len(python_blocks()) >= 3
    # a snippet shown as an indented block would escape the test below
    assert not re.search(r"^    (import vehicle_eom|from vehicle_eom)", README, flags=re.M)


@pytest.mark.slow
def test_every_readme_python_block_runs_as_copied(tmp_path):
    """All blocks in order, in one fresh process in an empty folder, as a user pastes them: no error and
    no warning (FMPy's missing-input warning included)."""
    code = "\n".join(python_blocks())
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONWARNINGS="error::UserWarning")
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "warning" not in (res.stdout + res.stderr).lower(), res.stdout[-2000:] + res.stderr[-2000:]


@pytest.mark.slow
def test_the_readme_mass_example_ends_slower(tmp_path, monkeypatch, capsys):
    """The README's first Python block, run as copied: the heavier car (its Parameters set on the
    defaults) ends slower than the paper scenario's, whose calibrated q0, q1, alpha it keeps."""
    import matplotlib

    matplotlib.use("Agg")
    first = python_blocks()[0]
    assert 've.Parameters.defaults().updated({"m": 1700.0})' in first and "more mass: slower" in first
    monkeypatch.chdir(tmp_path)
    exec(compile(first, "README.md", "exec"), {})  # noqa: S102 - the README's own code
    line = capsys.readouterr().out.strip().splitlines()[-1]
    light, heavy = (float(x) for x in re.fullmatch(r"1400 kg (\S+) m/s, 1700 kg (\S+) m/s", line).groups())
    assert light == pytest.approx(15.0, abs=5e-3) and heavy < light - 0.5, line
    import vehicle_eom as ve

    dict_run = ve.simulate("paper", approach="2", params={"m": 1700.0})["v"][-1]
    assert heavy == pytest.approx(dict_run, abs=5e-3)  # a Parameters and a dict of what it sets agree


def _help(argv, capsys) -> str:
    with pytest.raises(SystemExit):
        main([*argv, "--help"])
    return " ".join(capsys.readouterr().out.split())


def test_help_names_the_choices_and_defaults_it_has(capsys):
    for argv in (["simulate"], ["procedure"], ["export-fmu"], ["compare"]):
        text = _help(argv, capsys)
        laws = "mf Magic Formula, mf61 Magic Formula 6.1 / PAC2002 from tyre property files (--tir), tanh the tanh law"
        assert laws in text, argv  # the model set's tyre laws
    assert "1 quasi-steady (eq 15-16), 1l" in _help(["simulate"], capsys)
    procedure = _help(["procedure"], capsys)
    assert "scenario's" not in procedure and "default: 1)" in procedure and "default: mf)" in procedure
    export = _help(["export-fmu"], capsys)
    assert "--fmi" not in export and "--kind" not in export  # only FMI 2.0 Model Exchange is written


def test_the_sensitivity_log_counts_its_parameters(tmp_path, capsys):
    main(["sensitivity", "--scenario", "paper", "--free", "mu", "--outputs", "v", "--output-step", "1",
          "--out", str(tmp_path)])  # fmt: skip
    out = capsys.readouterr().out
    assert "to 1 parameter ..." in out and "(s)" not in out
