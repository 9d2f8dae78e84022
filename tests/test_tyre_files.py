"""Tyre property files in runs (runtime/inputs/tyre_params.py, the model choice's ``tir``, [tyres]).

The mapping from a .tir file to the mf61 variants' parameters against the file's own values;
``--tir`` on every command that loads a model and [tyres] in parameter and scenario files;
the order (tyre files first, then every named value); the errors naming file, line and key;
the range warnings on a synthetic run; the sweep's key; what rankings leave out. No
integration: the runs with tyre files are in tests/test_tyre_runs.py.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from vehicle_eom.derive import mf61
from vehicle_eom.runtime.app.cli import _model, build_parser, main
from vehicle_eom.runtime.choice import ModelChoice
from vehicle_eom.runtime.errors import ParameterError, ScenarioError, TyreFileError
from vehicle_eom.runtime.inputs.params import parameter_file_tyres, read_parameter_file
from vehicle_eom.runtime.inputs.scenario import load_scenario, scenario_from_dict
from vehicle_eom.runtime.inputs.tir import read_tir
from vehicle_eom.runtime.inputs.tyre_params import RELAXATION, left_out_of_rankings, tyre_parameters, tyre_setup
from vehicle_eom.runtime.solution import Solution
from vehicle_eom.runtime.tyre import NUMPY, Tyre

TYRES = Path(__file__).resolve().parents[1] / "runtime" / "inputs" / "tyres"
MF61_FILE = TYRES / "externdata_sample_225_50R17.tir"
PAC_FILE = TYRES / "chrono_pac2002_185_80R14.tir"
#: every command that loads a model, with the arguments it needs besides --tir
COMMANDS = {
    "simulate": ["--scenario", "paper", "--out", "o"],
    "compare": [],
    "fit": ["--data", "d.csv", "--scenario", "paper", "--free", "m", "--out", "o"],
    "sensitivity": ["--scenario", "paper", "--out", "o"],
    "gradient": ["--scenario", "paper", "--of", "v@1", "--out", "o"],
    "sweep": ["--design", "lhs", "--n", "4", "--ranges", "r.toml", "--scenario", "paper", "--out", "o"],
    "procedure": ["braking", "--out", "o"],
    "optimise": ["--procedure", "step-steer", "--target", "yaw_rate_gain=0.3", "--free", "k_s", "--out", "o"],
    "export-fmu": ["--out", "o.fmu"],
}


def edited(tmp_path: Path, source: Path, changes: dict[str, str], name: str = "edited.tir") -> Path:
    """A copy of ``source`` with the values of some keys replaced (``KEY = value`` lines)."""
    lines = []
    for line in source.read_text(encoding="latin-1").splitlines():
        key = line.split("=", 1)[0].strip().upper()
        lines.append(f"{key} = {changes[key]}" if "=" in line and key in changes else line)
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="latin-1")
    return path


def test_an_mf61_file_maps_to_its_own_coefficients_and_neutral_pac2002_terms():
    tir = read_tir(MF61_FILE)
    p = tyre_parameters(MF61_FILE)
    for axle in ("front", "rear"):  # rear defaults to front
        for name in mf61.coefficient_names(mf61.MF61):
            assert p[f"{axle}.{name}"] == tir.coefficients[name], name
        # LGAX, LGAY, LGAZ = 1 and PHY3 = 0: PAC2002's camber terms are then MF 6.1's
        assert [p[f"{axle}.{n}"] for n in ("LGAX", "LGAY", "LGAZ", "PHY3")] == [1.0, 1.0, 1.0, 0.0]
        assert p[f"{axle}.pac2002"] == 0.0 and p[f"{axle}.side"] == 1.0  # TYRESIDE = 'Left'
        assert p[f"{axle}.INFLPRES"] == tir.values["INFLPRES"] == 2.0e5
        assert [p[f"{axle}.{n}"] for n in RELAXATION] == [tir.values[n] for n in RELAXATION]
        assert not any(k.endswith((".camber", ".camber_gain")) for k in p)  # the car's, not the tyre's
    assert_model_equations_are_the_files(p, "front", MF61_FILE)


def assert_model_equations_are_the_files(p: dict, axle: str, path: Path) -> None:
    """The model's form of the equations (PAC2002 weight and side as numbers, every coefficient
    given) at the mapped parameters equals the file's own format, on both sides of the car."""
    c = {k.removeprefix(f"{axle}."): v for k, v in p.items() if k.startswith(f"{axle}.")}
    tyre = Tyre.from_tir(path)
    kappa, alpha, gamma = np.array([0.03, -0.1, 0.0]), np.radians([-4.0, 1.0, 6.0]), np.array([0.04, -0.02, 0.0])
    for side, sign in (("left", 1.0), ("right", -1.0)):
        ours = mf61.iso8855(NUMPY, c, kappa, alpha, 5200.0, gamma, c["INFLPRES"], 20.0, fmt=c["pac2002"],
                            sign=sign * c["side"])  # fmt: skip
        theirs = tyre.forces(kappa, alpha, 5200.0, gamma, side=side, speed=20.0)
        for k in ("Fx", "Fy", "Mz", "Mx", "My"):
            np.testing.assert_allclose(ours[k], getattr(theirs, k), rtol=1e-12, atol=1e-9, err_msg=f"{k} {side}")


def test_a_pac2002_file_maps_its_absent_terms_to_what_its_equations_amount_to():
    tir = read_tir(PAC_FILE)
    p = tyre_parameters(MF61_FILE, PAC_FILE)
    for name in mf61.coefficient_names(mf61.PAC2002):
        assert p[f"rear.{name}"] == tir.coefficients[name], name
    for name, value in mf61.PAC2002_ABSENT.items():
        if name != "NOMPRES":
            assert p[f"rear.{name}"] == value, name
    # the equations divide by NOMPRES: it is positive, and INFLPRES equals it, so dpi = 0
    assert p["rear.NOMPRES"] > 0 and p["rear.INFLPRES"] == p["rear.NOMPRES"]
    assert p["rear.pac2002"] == 1.0 and p["rear.PKY4"] == 2.0 and p["rear.QSY7"] == 1.0
    assert p["rear.PHY3"] == tir.values["PHY3"] != 0  # PAC2002's own lateral camber shift
    assert p["front.FNOMIN"] == 4000.0 and p["rear.FNOMIN"] == 3800.0  # one file per axle
    assert_model_equations_are_the_files(p, "rear", PAC_FILE)


def test_the_side_follows_tyreside_and_use_mode_and_missing_relaxation_is_noted(tmp_path):
    right = edited(tmp_path, MF61_FILE, {"TYRESIDE": "'Right'"}, "right.tir")
    assert tyre_parameters(right)["front.side"] == -1.0
    mirrored = edited(tmp_path, MF61_FILE, {"TYRESIDE": "'Right'", "USE_MODE": "-14"}, "mirrored.tir")
    assert tyre_parameters(mirrored)["front.side"] == 1.0  # a negative USE_MODE mirrors the right tyre
    text = "".join(line + "\n" for line in MF61_FILE.read_text(encoding="latin-1").splitlines()
                   if not line.strip().startswith(("PTX", "PTY")))  # fmt: skip
    (tmp_path / "bare.tir").write_text(text, encoding="latin-1")
    setup = tyre_setup(tmp_path / "bare.tir")
    sample = read_tir(MF61_FILE).values
    assert all(setup.values[f"front.{n}"] == sample[n] for n in ("PTX1", "PTX2", "PTX3", "PTY1", "PTY2"))
    assert any("no relaxation coefficients PTX1, PTX2, PTX3, PTY1, PTY2" in n for n in setup.notes)
    assert not any("not used, relaxation" in n for n in setup.notes)  # the -relax variants use them


def test_every_command_that_loads_a_model_takes_tir():
    parser = build_parser()
    for command, rest in COMMANDS.items():
        args = parser.parse_args([command, *rest, "--tir", "f.tir,r.tir"])
        assert args.tir == "f.tir,r.tir", command
        if command != "compare":  # compare passes it to run_comparison by name
            assert _model(args)["tir"] == "f.tir,r.tir", command


def test_tir_takes_one_file_or_a_pair_and_refuses_another_tyre_law(tmp_path):
    one = ModelChoice(tir=MF61_FILE)
    assert one.tir == (MF61_FILE, MF61_FILE) and one.tyre == "mf61"  # without --tyre: the mf61 tyre
    pair = ModelChoice(tir=f"{MF61_FILE},{PAC_FILE}")
    assert pair.tir == (MF61_FILE, PAC_FILE) == ModelChoice(tir={"front": MF61_FILE, "rear": PAC_FILE}).tir
    assert ModelChoice(tir=[MF61_FILE, PAC_FILE]) == pair
    with pytest.raises(ParameterError, match=r"--tir \(tir=\) .* --tyre tanh .* leave --tyre out .* --tyre mf61"):
        ModelChoice(tir=MF61_FILE, tyre="tanh")
    with pytest.raises(ParameterError, match=r"--variant a2-mf has the mf tyre; leave --tir out or choose a mf61"):
        ModelChoice(tir=MF61_FILE, variant="a2-mf")
    with pytest.raises(ParameterError, match="FRONT.tir or FRONT.tir,REAR.tir"):
        ModelChoice(tir=[MF61_FILE, PAC_FILE, MF61_FILE])


def test_a_bad_tyre_file_is_one_line_naming_file_line_and_key(tmp_path, capsys):
    bad = edited(tmp_path, MF61_FILE, {"PKY1": "-15.3x"})
    line = next(k for k, t in enumerate(bad.read_text(encoding="latin-1").splitlines(), 1) if t.startswith("PKY1"))
    with pytest.raises(TyreFileError, match=rf"{bad}:{line}: PKY1: '-15.3x' is not a number"):
        ModelChoice(tir=bad)
    # on the command line: one line, exit 2, before any model is loaded or run
    code = main(["simulate", "--scenario", "paper", "--out", str(tmp_path / "o"), "--tir", f"{MF61_FILE},{bad}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == [f"error: {bad}:{line}: PKY1: '-15.3x' is not a number"]
    assert not (tmp_path / "o").exists()


def test_tyres_tables_and_dotted_tables_in_parameter_and_scenario_files(tmp_path):
    (tmp_path / "tyres").mkdir()
    front = (tmp_path / "tyres" / "f.tir").resolve()
    front.write_bytes(MF61_FILE.read_bytes())
    car = tmp_path / "car.toml"
    car.write_text('[tyres]\nfront = "tyres/f.tir"\n\n[parameters]\nm = 1500.0\n\n[parameters.front]\nLMUY = 0.9\n')
    assert parameter_file_tyres(car) == (tmp_path / "tyres/f.tir", tmp_path / "tyres/f.tir")  # relative to the file
    manifest = {"parameters": [
        {"name": n, "unit": "-", "description": n, "default": 1.0, "low": 0.0, "high": 1e4} for n in ("m", "front.LMUY")
    ]}  # fmt: skip
    assert read_parameter_file(car, manifest) == {"m": 1500.0, "front.LMUY": 0.9}
    top = tmp_path / "top.toml"
    top.write_text('[front]\nLMUY = 0.8\n[tyres]\nfront = "tyres/f.tir"\nrear = "tyres/f.tir"\n')
    assert read_parameter_file(top, manifest) == {"front.LMUY": 0.8}
    for text, match in (
        ('[tyres]\nfornt = "a.tir"\n', "fornt: unknown key; did you mean 'front'"),
        ('[tyres]\nrear = "a.tir"\n', "needs front"),
        ("[tyres]\nfront = 3\n", "path of a .tir"),
        ('[tyres]\nfront = "no.tir"\n', r"front = 'no.tir': no file .*no.tir \(a path relative to the file's folder"),
    ):
        top.write_text(text)
        with pytest.raises(ParameterError, match=match):
            parameter_file_tyres(top)
    scenario = {"scenario": {"duration": 1.0}, "tyres": {"front": "tyres/f.tir"},
                "parameters": {"rear": {"LKY": 1.1}}}  # fmt: skip
    sc = scenario_from_dict(scenario, "sc.toml", tmp_path)
    assert sc.tyres == (tmp_path / "tyres/f.tir",) * 2 and sc.tyre == "mf61" and sc.parameters == {"rear.LKY": 1.1}
    from vehicle_eom.runtime.studies.sweep import read_ranges

    (tmp_path / "ranges.toml").write_text("[ranges]\nfront.LMUY = [0.8, 1.0]\n[ranges.rear]\nLKY = [0.9, 1.1]\n")
    assert read_ranges(tmp_path / "ranges.toml") == {"front.LMUY": (0.8, 1.0), "rear.LKY": (0.9, 1.1)}
    with pytest.raises(ScenarioError, match=r'\[tyres\] gives tyre files, which need tyre = "mf61", not \'mf\''):
        scenario_from_dict({**scenario, "scenario": {"duration": 1.0, "tyre": "mf"}}, "sc.toml", tmp_path)


def test_tyre_files_apply_first_and_every_named_value_overrides_them(tmp_path):
    """Defaults, then the tyre files (the last source of them), then scenario and --params values."""
    sc = load_scenario("paper")
    car = tmp_path / "car.toml"
    car.write_text(f'[tyres]\nfront = "{MF61_FILE}"\n[parameters]\n"front.LMUY" = 0.7\n')
    r = ModelChoice(tir=f"{MF61_FILE},{PAC_FILE}", params=[car, {"rear.LKY": 1.2}]).resolve(sc)
    assert r.variant == "a1-mf61" and r.tyres.files == {"front": MF61_FILE, "rear": PAC_FILE}  # --tir wins
    assert r.values["front.LMUY"] == 0.7 and r.values["rear.LKY"] == 1.2  # named values over the files
    expected = tyre_parameters(MF61_FILE, PAC_FILE)
    per_axle = {n for n in r.model.parameter_names if n.split(".")[0] in ("front", "rear")}
    assert set(expected) == per_axle - {f"{a}.{n}" for a in ("front", "rear") for n in ("camber", "camber_gain")}
    differ = {n for n, v in expected.items() if n in r.values and r.values[n] != v}
    assert differ == {"front.LMUY", "rear.LKY"}
    # only the parameter file's [tyres]: its files, relative to it
    r2 = ModelChoice(tyre="mf61", params=[car]).resolve(sc)
    assert r2.tyres.files["rear"] == MF61_FILE and r2.values["front.LMUY"] == 0.7
    with pytest.raises(ParameterError, match=r"parameter file .*car.toml \[tyres\] names tyre files, which need"):
        ModelChoice(tyre="mf", params=[car]).resolve(sc)
    # what a run records for its range warnings: the files, or the defaults' file; nothing without the tyre
    from vehicle_eom.runtime.tyre_ranges import run_tyres

    assert run_tyres(r)["rear"]["file"] == str(PAC_FILE) and run_tyres(r)["rear"]["side"] == 1.0
    assert run_tyres(ModelChoice(tyre="mf61").resolve(sc))["front"]["file"].endswith("externdata_sample_225_50R17.tir")
    assert run_tyres(ModelChoice().resolve(sc)) is None  # the paper's a1-mf


def _synthetic_run(tyres: dict) -> Solution:
    t = np.linspace(0.0, 2.0, 201)
    ramp = np.clip((t - 0.5) / 1.0, 0.0, 1.0)
    c = {"t": t, "v": np.full_like(t, 20.0)}
    for i in (1, 2, 3, 4):
        c[f"N{i}"] = np.full_like(t, 4000.0)
        c[f"kappa{i}"] = np.zeros_like(t)
        c[f"alpha{i}"] = 0.4 * ramp  # the same slip angle on both sides: 0.4 rad at 1.5 s
        c[f"incl{i}"] = np.zeros_like(t)
    c["N1"] = 4000.0 + 8000.0 * ramp  # 12 kN at 1.5 s
    c["kappa3"] = -0.2 - 1.2 * ramp
    return Solution(t=t, columns=c, x=np.zeros((0, len(t))), state_names=[], meta={"tyres": tyres})


def test_range_warnings_name_wheel_range_first_time_and_extreme_and_mirror_the_other_side(tmp_path):
    # an asymmetric slip-angle range: -0.3..0.5 rad in the file's axes (a left tyre's)
    path = edited(tmp_path, MF61_FILE, {"ALPMIN": "-0.3", "ALPMAX": "0.5"})
    setup = tyre_setup(path)
    ranges = {k: list(v) for k, v in setup.ranges("front").items()}
    tyres = {axle: {"file": str(path), "side": 1.0, "pressure": 2.5e5, "ranges": ranges} for axle in ("front", "rear")}
    s = _synthetic_run(tyres).summary()
    ours = {w["kind"]: w for w in s["warnings"] if "tyre" in w["kind"]}
    assert set(ours) == {
        "wheel 1 normal load outside the tyre file's range",  # above FZMAX = 10 kN
        "wheel 3 slip ratio outside the tyre file's range",  # below KPUMIN = -1
        "wheel 2 slip angle outside the tyre file's range",  # right wheels: -0.5..0.3 rad in ISO axes
        "wheel 4 slip angle outside the tyre file's range",
        "front tyre pressure outside the tyre file's range",  # 250 kPa above PRESMAX = 230 kPa
        "rear tyre pressure outside the tyre file's range",
    }
    t = np.linspace(0.0, 2.0, 201)
    load = ours["wheel 1 normal load outside the tyre file's range"]
    assert load["t"] == pytest.approx(t[np.flatnonzero(4000.0 + 8000.0 * np.clip((t - 0.5), 0, 1) > 1e4)[0]])
    assert load["extreme"] == 12000.0 and load["range"] == [100.0, 10000.0]
    slip = ours["wheel 2 slip angle outside the tyre file's range"]
    assert slip["range"] == [-0.5, 0.3] and slip["extreme"] == pytest.approx(0.4)
    assert slip["t"] == pytest.approx(0.5 + 0.3 / 0.4, abs=0.011) and "mirrored for this side" in slip["message"]
    assert ours["wheel 3 slip ratio outside the tyre file's range"]["extreme"] == pytest.approx(-1.4)
    assert ours["front tyre pressure outside the tyre file's range"]["t"] == 0.0
    json.dumps(s)  # summary.json takes it as it is
    # a procedure's runs: the same warnings, named by run, in its report.md
    from vehicle_eom.runtime.procedures.common import ProcedureResult

    result = ProcedureResult("braking", "ISO 21994", {}, {}, runs={"braking": _synthetic_run(tyres)})
    assert {w["message"] for w in result.warnings} == {f"braking: {w['message']}" for w in ours.values()}
    assert "## Warnings\n\n- braking: wheel 1 (front left): normal load outside" in result.report([])
    # a right-side file: the left wheels are the mirrored ones
    tyres = {a: {**v, "side": -1.0, "pressure": 2.0e5} for a, v in tyres.items()}
    kinds = {w["kind"] for w in _synthetic_run(tyres).summary()["warnings"] if "slip angle" in w["kind"]}
    assert kinds == {
        "wheel 1 slip angle outside the tyre file's range",
        "wheel 3 slip angle outside the tyre file's range",
    }


def test_a_sweep_key_covers_the_content_of_the_tir_files(tmp_path):
    from vehicle_eom.runtime.studies.sweep import Task, claim_folder, definition, make_design

    tir = tmp_path / "t.tir"
    tir.write_bytes(MF61_FILE.read_bytes())
    design = make_design("lhs", {"mu": (0.6, 1.0)}, 4, 0)
    task = Task("paper", "1", "mf61", (), None, ("mu",), False, 0.5, None, (str(tir), str(tir)))
    first = definition(design, task, 2)
    assert first["tir"] == [first["tir"][0]] * 2 and len(first["tir"][0]) == 64
    out = tmp_path / "sweep"
    out.mkdir()
    claim_folder(out, first)
    claim_folder(out, definition(design, task, 2))  # the same files: resumed
    tir.write_text(tir.read_text(encoding="latin-1").replace("PKY1                     = -15.324", "PKY1 = -15.0"),
                   encoding="latin-1")  # fmt: skip
    with pytest.raises(ScenarioError, match="differs in tir"):
        claim_folder(out, definition(design, task, 2))
    # a sweep without tyre files keeps its key: an older record without "tir" still resumes
    plain = definition(design, Task("paper", "1", None, (), None, ("mu",), False, 0.5), 2)
    record = {k: v for k, v in plain.items() if k != "tir"}
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "sweep.json").write_text(json.dumps(record))
    claim_folder(tmp_path / "old", plain)


def test_rankings_leave_out_the_tyre_switches_and_the_coefficients_a_file_has_at_zero():
    from vehicle_eom.runtime.public import used_parameters

    r = ModelChoice(tir=PAC_FILE).resolve(load_scenario("paper"))
    out = left_out_of_rankings(r.values)
    zero = {f"{a}.{n}" for a in ("front", "rear") for n, v in read_tir(PAC_FILE).coefficients.items() if v == 0}
    assert {"front.side", "front.pac2002", "rear.side", "rear.pac2002"} <= set(out)
    assert zero <= set(out) and "front.PPX1" in out  # PAC2002 has no pressure terms
    assert "front.PKY1" not in out and "front.camber" not in out  # a physical parameter at 0 stays
    ranked = used_parameters(r.model, values=r.values)
    assert "front.PKY1" in ranked and not set(out) & set(ranked) and "m" in ranked
    assert set(out) & set(used_parameters(r.model))  # without the run's values nothing is left out
    assert math.isfinite(r.values["front.INFLPRES"])


def test_params_lists_the_values_tyre_files_set_under_the_named_ones(tmp_path, capsys):
    car = tmp_path / "car.toml"
    car.write_text("[front]\nLKY = 1.25\n")
    assert main(["params", "--format", "json", "--tir", str(PAC_FILE), "--params", str(car)]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    pac = read_tir(PAC_FILE).coefficients
    assert rows["front.PKY1"]["value"] == pac["PKY1"] and rows["front.PKY1"]["source"] == str(PAC_FILE)
    assert rows["rear.pac2002"]["value"] == 1.0 and rows["front.LKY"]["value"] == 1.25  # the named value wins
    assert rows["front.LKY"]["source"] == str(car)
    assert rows["m"]["source"] != str(PAC_FILE)
