"""The integrator seam (runtime/integrate/backend.py): IDAS and CVODES behind one protocol."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.inputs.scenario import load_scenario
from vehicle_eom.runtime.integrate.backend import BACKENDS
from vehicle_eom.runtime.integrate.options import SolverOptions
from vehicle_eom.runtime.integrate.simulator import Simulator
from vehicle_eom.runtime.model import load_model


@pytest.fixture(scope="module")
def paper():
    return load_scenario("paper")


def test_every_backend_has_the_protocol():
    for name, backend in BACKENDS.items():
        assert backend.name == name
        assert callable(backend.check) and callable(backend.integrator)
    assert next(iter(BACKENDS)) == "idas" == SolverOptions().backend


def test_an_unknown_backend_is_named_with_the_choices():
    with pytest.raises(ParameterError, match=r"backend must be one of idas, cvodes, got 'rk4'"):
        SolverOptions(backend="rk4")


def test_cvodes_refuses_a_variable_dof_variant():
    with pytest.raises(ParameterError, match="run on IDAS"):
        Simulator(load_model("a1-mf-vdof"), SolverOptions(backend="cvodes"))


@pytest.mark.parametrize("variant", ["a1-mf", "a2s-tanh"])
def test_cvodes_on_the_ode_form_converges_to_the_idas_run(model, variant, paper):
    """Two integrators of two forms of one model (DAE M z = f, ODE z = M^-1 f): their runs
    agree to the tolerance, and closer as it tightens."""
    m = model if variant == "a1-mf" else load_model(variant)
    p = m.pack_parameters({})
    gaps = []
    for rtol in (1e-6, 1e-9):  # atol 1e-8 at most: IDACalcIC of the fuel state (1e-5 scale) fails tighter
        runs = [
            Simulator(m, SolverOptions(backend=b, rtol=rtol, atol=max(rtol, 1e-8))).run_scenario(
                paper, p, outputs=["v", "y_c", "ax_b", "N1"]
            )
            for b in ("idas", "cvodes")
        ]
        assert all(r.status == 0 for r in runs)
        gaps.append(
            max(
                np.max(np.abs(runs[0][c] - runs[1][c]) / (1.0 + np.abs(runs[0][c]))) for c in ("v", "y_c", "ax_b", "N1")
            )
        )
    assert gaps[0] < 1e-3
    assert gaps[1] < 1e-6
    assert gaps[1] <= gaps[0]


def test_forward_sensitivities_run_through_either_backend(paper):
    """The segment functions are the backend's: CVODES's sensitivities (through CasADi)
    equal IDAS's to the tolerance."""
    m = load_model("a2-mf")
    p = m.pack_parameters({})
    k = m.state_names.index("x_c_dot")
    seeds = np.diag([1.0, 1500.0])
    out = []
    for b in ("idas", "cvodes"):
        sim = Simulator(m, SolverOptions(backend=b))
        X, dX = sim.state_sensitivities(sim.plan(paper.inputs, 2.0, 0.1), p, paper.initial_speed, ["mu", "m"], seeds)
        out.append(dX[k, :, -1])
    np.testing.assert_allclose(out[1], out[0], rtol=1e-3)


def test_simulate_takes_the_backend_on_the_command_line(tmp_path):
    """`simulate --backend` offers exactly the table's backends and runs through ve.simulate."""
    import json

    from vehicle_eom.runtime.app.cli import build_parser, main

    base = ["simulate", "--scenario", "paper", "--out", str(tmp_path)]
    assert [build_parser().parse_args([*base, "--backend", b]).backend for b in BACKENDS] == list(BACKENDS)
    with pytest.raises(SystemExit):
        build_parser().parse_args([*base, "--backend", "rk4"])
    finals = {}
    for b in BACKENDS:
        out = tmp_path / b
        args = ["simulate", "--scenario", "paper", "--out", str(out), "--backend", b, "--interpreted", "--no-plots"]
        assert main(args) == 0
        finals[b] = json.loads((out / "summary.json").read_text())["v_final"]
    assert abs(finals["cvodes"] - finals["idas"]) < 1e-3


class _CountingIdas:
    """A user's backend: IDAS, counting the integrators it builds (the protocol only, no base class)."""

    name = "counting-idas"

    def __init__(self):
        from vehicle_eom.runtime.integrate.idas import IdasBackend

        self.inner = IdasBackend()
        self.built = 0

    def check(self, model) -> None:
        self.inner.check(model)

    def integrator(self, functions, options, grid, **kw):
        self.built += 1
        return self.inner.integrator(functions, options, grid, **kw)


def test_a_backend_object_or_class_of_ones_own_runs_the_scenario(model, paper):
    import vehicle_eom as ve

    p = model.pack_parameters({})
    reference = Simulator(model, SolverOptions()).run_scenario(paper, p, outputs=["v", "y_c"])
    mine = _CountingIdas()
    run = Simulator(model, SolverOptions(backend=mine)).run_scenario(paper, p, outputs=["v", "y_c"])
    assert mine.built >= 1 and run.status == 0
    np.testing.assert_allclose(run["v"], reference["v"], rtol=1e-12)
    made = SolverOptions(backend=_CountingIdas)  # a class is made once, with no arguments
    assert isinstance(made.backend, _CountingIdas) and made.backend_name == "counting-idas"
    assert Simulator(model, made).backend is made.backend
    sol = ve.simulate("paper", approach="1", compiled=False, options=SolverOptions(backend=mine))
    assert sol.status == 0 and mine.built >= 2


def test_a_backend_that_lacks_the_protocol_is_named_with_what_it_lacks():
    class Half:
        name = "half"

        def check(self, model):
            pass

    with pytest.raises(ParameterError, match=r"lacks integrator; give it name, check\(model\) and integrator"):
        SolverOptions(backend=Half())
    with pytest.raises(ParameterError, match=r"lacks name \(a string\), check, integrator"):
        SolverOptions(backend=object())

    class NeedsArgs(_CountingIdas):
        def __init__(self, scale):
            super().__init__()

    with pytest.raises(ParameterError, match="cannot be made with no arguments.*pass an instance"):
        SolverOptions(backend=NeedsArgs)


def test_the_command_line_reads_its_choices_from_the_tables(monkeypatch, capsys):
    """--backend from `BACKENDS` (a row added there is offered, with its help), --dof from the
    model set's manifest (the help) and the model choice's table (the check)."""
    from vehicle_eom.runtime.app import cli
    from vehicle_eom.runtime.integrate.backend import Entry

    base = ["simulate", "--scenario", "paper", "--out", "unused"]
    monkeypatch.setitem(BACKENDS.entries, "mine", Entry("idas", "IdasBackend", "a row of one's own"))
    parser = cli.build_parser()
    assert parser.parse_args([*base, "--backend", "mine"]).backend == "mine"
    monkeypatch.setattr(cli, "_shipped_choices", lambda: {"approach": ["1"], "tyre": ["mf"], "dof": ["smooth", "x"]})
    with pytest.raises(SystemExit):
        cli.main(["simulate", "--help"])
    shown = " ".join(capsys.readouterr().out.split())
    assert "mine (a row of one's own)" in shown
    assert "degrees of freedom: smooth (12 DOF" in shown and ", x (a --generated DIR" in shown
    monkeypatch.undo()
    assert cli.main([*base, "--dof", "bogus", "--no-plots"]) != 0
    assert "dof 'bogus' is not a choice; choose one of smooth, variable" in capsys.readouterr().err
