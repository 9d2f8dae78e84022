"""The FMI 2.0 Model Exchange FMU, checked with FMPy (validation, runs, derivatives, rebuild)."""

from __future__ import annotations

import ctypes
import re
import shlex
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu

import vehicle_eom as ve
from vehicle_eom.runtime.app.cli import main
from vehicle_eom.runtime.fmu.functions import ode_function
from vehicle_eom.runtime.fmu.simulate import held_inputs, simulate_fmu
from vehicle_eom.runtime.integrate.plan import default_input
from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
from vehicle_eom.runtime.public import resolve

pytestmark = pytest.mark.slow  # the whole module: see the README's Tests section

README = Path(__file__).resolve().parents[1] / "README.md"
INTERVAL = 0.02
#: both integrators at this tolerance (CVODE at 1e-6 is about 1 mm off on the path; at 1e-8 the runs agree to 0.05 mm)
RTOL = 1e-8


@pytest.fixture(scope="module", params=["1", "2"])
def exported(request, tmp_path_factory):
    """(approach, FMU path, scenario, model, parameters) of the paper experiment."""
    path = tmp_path_factory.mktemp("fmu") / f"a{request.param}.fmu"
    info = ve.export_fmu(path, scenario="paper", approach=request.param)
    sc, model, p, _ = resolve("paper", approach=request.param)
    return request.param, info, sc, model, p


def _reference(model, sc, p, duration=None):
    sim = Simulator(model, SolverOptions(rtol=RTOL, atol=RTOL))
    duration = duration or sc.duration
    return sim.run(inputs=held_inputs(sc.inputs, duration, INTERVAL), parameters=p, duration=duration,
                   output_step=INTERVAL, initial_speed=sc.initial_speed)  # fmt: skip


def _fmpy_run(path, sc, duration=None, start_values=None):
    res = simulate_fmu(path, sc.inputs, duration or sc.duration, interval=INTERVAL, rtol=RTOL,
                       start_values=start_values, outputs=["v", "x_c", "y_c", "yaw_rate"])  # fmt: skip
    return res[np.r_[np.diff(res["time"]) > 0, True]]  # one row per time (a step's second row)


def test_the_fmu_passes_fmpy_validation_and_lists_units(exported, capsys):
    _, info, _, model, _ = exported
    assert validate_fmu(str(info.path)) == []
    fmpy.dump(str(info.path))
    text = capsys.readouterr().out
    assert "Model Exchange" in text and f"Continuous States  {model.nx}" in text
    for unit in ("m/s", "N*m", "rad/s"):
        assert f" {unit} " in text
    md = read_model_description(str(info.path))
    names = {v.name for v in md.modelVariables}
    assert {"delta_sw", "phi_p", "M_b", "gear", "h_rack"} <= names
    used = [n for n in model.parameter_names if n not in model.info["unused_parameters"]]
    exposed = [v.name for v in md.modelVariables if v.causality == "parameter"]
    assert exposed == [*used, "initial_speed", "trim"] and not any(n.startswith("front.") for n in exposed)
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", md.generationDateAndTime)
    assert "Generation Date None" not in text and f"Generation Date    {md.generationDateAndTime}" in text
    assert md.modelExchange.providesDirectionalDerivative
    with zipfile.ZipFile(info.path) as zf:
        listed = set(zf.namelist())
    assert {"sources/fmi2_model.c", "sources/functions.c", "sources/model_data.h", "modelDescription.xml"} <= listed


def test_fmpy_runs_the_paper_experiment_as_vehicle_eom_does(exported):
    """FMPy's CVODE through the FMU against vehicle-eom's IDAS, the same inputs and tolerances."""
    _, info, sc, model, p = exported
    res = _fmpy_run(info.path, sc)
    sol = _reference(model, sc, p)
    np.testing.assert_allclose(res["time"], sol.t, atol=1e-12)
    for name in ("v", "yaw_rate"):
        err = np.abs(res[name] - sol[name]).max() / np.abs(sol[name]).max()
        assert err < 1e-4, (name, err)
    path = np.hypot(res["x_c"] - sol["x_c"], res["y_c"] - sol["y_c"]).max()
    assert path < 1e-3, path
    assert sol["v"][-1] > 12  # the run went somewhere: 5 -> 13 / 15 m/s


def test_a_parameter_set_through_fmi_changes_the_run_as_in_vehicle_eom(exported):
    _, info, sc, model, p = exported
    duration = 4.0
    base = _fmpy_run(info.path, sc, duration)
    changed = _fmpy_run(info.path, sc, duration, start_values={"mu": 0.6, "m": 1600.0})
    q = p.copy()
    q[model.parameter_names.index("mu")] = 0.6
    q[model.parameter_names.index("m")] = 1600.0
    ref = _reference(model, sc, q, duration)
    effect = np.abs(changed["v"] - base["v"]).max()
    agreement = np.abs(changed["v"] - ref["v"]).max()
    assert effect > 0.05 and agreement < 1e-4 * np.abs(ref["v"]).max(), (effect, agreement)
    assert np.hypot(changed["x_c"] - ref["x_c"], changed["y_c"] - ref["y_c"]).max() < 1e-3


class Instance:
    """One FMU instance through FMPy's low-level FMI 2.0 interface, in continuous-time mode."""

    def __init__(self, path: Path, unzipped: Path | None = None, start: dict | None = None):
        self.md = read_model_description(str(path))
        self.dir = unzipped or extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Model(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName="test")  # fmt: skip
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        for n, v in (start or {}).items():
            self.fmu.setReal([self.vr[n]], [v])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.fmu.enterContinuousTimeMode()
        self.nx = self.md.numberOfContinuousStates

    def states(self) -> np.ndarray:
        buf = (ctypes.c_double * self.nx)()
        self.fmu.getContinuousStates(buf, self.nx)
        return np.array(buf)

    def set_states(self, x) -> None:
        self.fmu.setContinuousStates((ctypes.c_double * self.nx)(*x), self.nx)

    def derivatives(self) -> np.ndarray:
        buf = (ctypes.c_double * self.nx)()
        self.fmu.getDerivatives(buf, self.nx)
        return np.array(buf)

    def real(self, names) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def set_real(self, values: dict) -> None:
        self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_the_fmu_starts_trimmed_and_equals_the_model_equations(exported):
    approach, info, sc, model, p = exported
    inst = Instance(info.path)
    try:
        sol = Simulator(model).run(inputs=sc.inputs, parameters=p, duration=0.02, output_step=0.02,
                                   initial_speed=sc.initial_speed)  # fmt: skip
        np.testing.assert_allclose(inst.states(), sol.x[:, 0], rtol=1e-10, atol=1e-12)
        # the ODE at a perturbed state and other inputs: the FMU's C code against the CasADi function
        rng = np.random.default_rng(3)
        x = inst.states() + 1e-3 * rng.standard_normal(inst.nx)
        inst.set_states(x)
        inst.set_real({"delta_sw": 0.3, "phi_p": 0.07, "M_b": 150.0})
        inst.fmu.setTime(0.7)
        u = np.array(
            [
                {"delta_sw": 0.3, "phi_p": 0.07, "M_b": 150.0, "gear": 2.0}.get(n, default_input(n))
                for n in model.input_names
            ]
        )
        xdot, y = (np.array(a).ravel() for a in ode_function(model)(0.7, x, u, p))
        np.testing.assert_allclose(inst.derivatives(), xdot, rtol=1e-12, atol=1e-12)
        for n in ("v", "ax_b", "N3", "kappa3", "M_e"):
            assert inst.real([n])[0] == pytest.approx(y[model.output_names.index(n)], rel=1e-12, abs=1e-12)
        assert inst.real(["h_rack"])[0] == pytest.approx(y[model.output_names.index("h")], rel=1e-12)
    finally:
        inst.close()


def test_directional_derivatives_equal_central_differences(exported):
    _, info, _, model, _ = exported
    inst = Instance(info.path)
    try:
        inst.set_real({"delta_sw": 0.2, "phi_p": 0.07})
        x0 = inst.states()
        ders = [f"der({n})" for n in model.state_names]
        outs = ["v", "ax_b", "ay_b", "N1", "M_e"]
        unknown = [inst.vr[n] for n in ders + outs]

        def f(x=None, **inputs):
            inst.set_states(x0 if x is None else x)
            inst.set_real(inputs or {"delta_sw": 0.2})
            return np.concatenate([inst.derivatives(), inst.real(outs)])

        seeds = {"gamma3_dot": 1e-4, "delta": 1e-6, "z_c": 1e-6, "psi_dot": 1e-5}
        for name, h in seeds.items():
            k = model.state_names.index(name)
            e = np.zeros(inst.nx)
            e[k] = h
            fd = (f(x0 + e) - f(x0 - e)) / (2 * h)
            f()
            dd = np.array(inst.fmu.getDirectionalDerivative(unknown, [inst.vr[name]], [1.0]))
            scale = max(np.abs(fd).max(), 1.0)
            assert np.abs(dd - fd).max() <= 1e-5 * scale, (name, np.abs(dd - fd).max(), scale)
        for name, h in {"delta_sw": 1e-6, "phi_p": 1e-6}.items():
            base = {"delta_sw": 0.2, "phi_p": 0.07}
            fd = (f(**{**base, name: base[name] + h}) - f(**{**base, name: base[name] - h})) / (2 * h)
            f(**base)
            dd = np.array(inst.fmu.getDirectionalDerivative(unknown, [inst.vr[name]], [1.0]))
            assert np.abs(dd - fd).max() <= 1e-5 * max(np.abs(fd).max(), 1.0), name
        # two knowns at once are the sum of both directions
        both = np.array(inst.fmu.getDirectionalDerivative(unknown, [inst.vr["delta"], inst.vr["z_c"]], [1.0, 2.0]))
        one = np.array(inst.fmu.getDirectionalDerivative(unknown, [inst.vr["delta"]], [1.0]))
        two = np.array(inst.fmu.getDirectionalDerivative(unknown, [inst.vr["z_c"]], [1.0]))
        np.testing.assert_allclose(both, one + 2 * two, rtol=1e-12, atol=1e-9)
    finally:
        inst.close()


def _readme_build_command() -> str:
    text = README.read_text()
    lines = [ln.strip() for ln in text.splitlines() if ln.strip().startswith("gcc ") and "sources/" in ln]
    assert lines, "the README shows the command that builds an FMU from its sources"
    return lines[0]


def test_the_fmu_built_from_its_own_sources_behaves_identically(exported, tmp_path):
    _, info, sc, _, _ = exported
    unzipped = tmp_path / "unzipped"
    with zipfile.ZipFile(info.path) as zf:
        zf.extractall(unzipped)
    binary = unzipped / "binaries" / info.platform / f"{info.identifier}.so"
    shipped = binary.read_bytes()
    binary.unlink()
    cmd = _readme_build_command().replace("IDENTIFIER", info.identifier)
    subprocess.run(shlex.split(cmd) if "*" not in cmd else cmd, shell="*" in cmd, cwd=unzipped, check=True)
    (unzipped / f"{info.identifier}.so").rename(binary)
    assert binary.read_bytes() != b"" and len(binary.read_bytes()) > 0.5 * len(shipped)
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as zf:
        for f in sorted(unzipped.rglob("*")):
            if f.is_file():
                zf.write(f, f.relative_to(unzipped).as_posix())
    a = _fmpy_run(info.path, sc, 3.0)
    b = _fmpy_run(rebuilt, sc, 3.0)
    for n in ("v", "x_c", "y_c", "yaw_rate"):
        np.testing.assert_array_equal(a[n], b[n])


def test_bad_values_through_fmi_are_errors_naming_them(exported):
    _, info, _, _, _ = exported
    from fmpy.fmi1 import FMICallException

    inst = Instance(info.path)
    try:
        with pytest.raises(FMICallException):
            inst.fmu.setInteger([inst.vr["gear"]], [9])
        with pytest.raises(FMICallException):
            inst.set_real({"mu": -1.0})
        assert inst.real(["mu"])[0] > 0  # left as it was
    finally:
        inst.close()


@pytest.mark.parametrize(
    "args",
    [
        ["--variant", "a1-mf-vdof"],
        ["--initial-speed", "-3"],
        ["--approach", "7"],
    ],
)
def test_export_errors_exit_2_with_one_line(args, tmp_path, capsys):
    assert main(["export-fmu", "--out", str(tmp_path / "m.fmu"), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "m.fmu").exists()


def test_export_refuses_an_out_that_is_not_an_fmu_file(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("x")
    assert main(["export-fmu", "--out", str(tmp_path)]) == 2
    assert main(["export-fmu", "--out", str(tmp_path / "model.zip")]) == 2
    assert (tmp_path / "keep.txt").read_text() == "x"
