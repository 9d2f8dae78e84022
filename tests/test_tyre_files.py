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
from vehicle_eom.runtime.inputs.tir_keys import VALUE_RANGES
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
        args = parser.parse_args([command, *rest, "--tir", str(MF61_FILE), "--tir", str(PAC_FILE)])
        assert args.tir == [str(MF61_FILE), str(PAC_FILE)], command
        if command != "compare":  # compare passes it to run_comparison by name
            assert _model(args)["tir"] == (str(MF61_FILE), str(PAC_FILE)), command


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
    with pytest.raises(ParameterError, match="FRONT.tir, or FRONT.tir and REAR.tir"):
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
    with pytest.raises(ParameterError, match=r"parameter file .*car.toml \[tyres\] gives Magic Formula 6.1 tyres"):
        ModelChoice(tyre="mf", params=[car]).resolve(sc)
    assert ModelChoice(params=[car]).resolve(sc).variant == "a1-mf61"  # the files alone choose the mf61 tyre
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


# --- files that read well but poison every result ------------------------------------------


def with_value(tmp_path: Path, key: str, value: str, source: Path = MF61_FILE, name: str = "v.tir") -> Path:
    """A copy of ``source`` with ``KEY = value``: the line replaced, or added after its section's header."""
    from vehicle_eom.runtime.inputs.tir import _KEY_SECTIONS

    lines = source.read_text(encoding="latin-1").splitlines()
    at = [i for i, line in enumerate(lines) if line.split("=", 1)[0].strip().upper() == key and "=" in line]
    if at:
        lines[at[0]] = f"{key} = {value}"
    else:
        section = _KEY_SECTIONS[key][0]
        head = next((i for i, line in enumerate(lines) if line.strip().upper() == f"[{section}]"), None)
        if head is None:  # a section the file does not have
            lines += [f"[{section}]", f"{key} = {value}"]
        else:
            lines.insert(head + 1, f"{key} = {value}")
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="latin-1")
    return path


def _line(path: Path, key: str) -> int:
    return next(i for i, t in enumerate(path.read_text(encoding="latin-1").split("\n"), 1)
                if t.split("=", 1)[0].strip() == key)  # fmt: skip


@pytest.mark.parametrize("key, value", [("PDY1", "nan"), ("PKY1", "-inf"), ("PDX1", "1e400"), ("QSX1", "-NaN")])
def test_a_value_that_is_not_finite_is_an_error_naming_file_line_and_key(tmp_path, capsys, key, value):
    path = with_value(tmp_path, key, value)
    expected = rf"^{path}:{_line(path, key)}: {key}: '{value}' is not a finite number; write"
    for read in (read_tir, Tyre.from_tir, tyre_parameters):
        with pytest.raises(TyreFileError, match=expected):
            read(path)
    out = tmp_path / "out"
    assert main(["tyre", "--tir", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{path}:{_line(path, key)}: {key}:" in err[0] and not (out / "tyre.json").exists()


def test_a_value_that_overflows_in_si_units_is_an_error(tmp_path):
    text = MF61_FILE.read_text(encoding="latin-1").replace("LENGTH              = 'meter'", "LENGTH = 'km'")
    path = tmp_path / "km.tir"
    path.write_text(text.replace("UNLOADED_RADIUS          = 0.3135", "UNLOADED_RADIUS = 1e306"), encoding="latin-1")
    with pytest.raises(TyreFileError, match=rf"{path}:\d+: UNLOADED_RADIUS: '1e306' overflows in SI units"):
        read_tir(path)


def _bad_value(bound: str) -> str:
    return "-1" if bound == ">= 0" else "0"


@pytest.mark.parametrize("key", sorted(VALUE_RANGES))
def test_every_value_the_equations_divide_by_is_range_checked_with_the_range_in_the_message(tmp_path, key):
    bound, _, _ = VALUE_RANGES[key]
    path = with_value(tmp_path, key, _bad_value(bound))
    with pytest.raises(TyreFileError) as err:
        read_tir(path, check=False)  # the values are checked even without the forces' check
    text = str(err.value)
    assert text.startswith(f"{path}:{_line(path, key)}: {key}: {_bad_value(bound)} is out of range: it must be "
                           f"{bound} (range "), text  # fmt: skip
    assert "\n" not in text
    # the file's own value, and a value just inside the range, read
    inside = with_value(tmp_path, key, "0" if bound == ">= 0" else "1.5", name="in.tir")
    assert read_tir(inside, check=False).values[key] == float("0" if bound == ">= 0" else "1.5")


def test_a_zero_nominal_load_or_pressure_never_reaches_the_equations(tmp_path, capsys):
    for key in ("FNOMIN", "NOMPRES"):
        path = with_value(tmp_path, key, "0", name=f"{key}.tir")
        code = main(["simulate", "--scenario", "paper", "--out", str(tmp_path / "o"), "--tir", str(path)])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and f"{path}:{_line(path, key)}: {key}: 0 is out of range" in err[0]
    pac = with_value(tmp_path, "NOMPRES", "0", source=PAC_FILE, name="pac.tir")  # PAC2002's NOMPRES divides too
    with pytest.raises(TyreFileError, match=r"NOMPRES: 0 is out of range"):
        tyre_parameters(pac)
    swapped = with_value(tmp_path, "FZMIN", "20000", name="fz.tir")
    with pytest.raises(TyreFileError, match=rf"{swapped}:{_line(swapped, 'FZMIN')}: FZMIN: 20000 is not below FZMAX"):
        read_tir(swapped)


@pytest.mark.parametrize(
    "source, key, value, quantity",
    [(MF61_FILE, "PKX3", "-20000", "Fx is nan"), (PAC_FILE, "PKX3", "-20000", "Fx is nan"),
     (MF61_FILE, "PDY1", "30", "|Fy| / Fz = 30"), (MF61_FILE, "QSX1", "1e4", "Mx ="),
     (MF61_FILE, "QDZ1", "1e3", "Mz =")],
    ids=["overflow", "overflow-pac2002", "friction", "overturning", "aligning"],
)  # fmt: skip
def test_forces_that_overflow_or_no_tyre_has_name_the_file_and_the_coefficient(tmp_path, source, key, value, quantity):
    path = with_value(tmp_path, key, value, source=source)
    with pytest.raises(TyreFileError) as err:
        Tyre.from_tir(path)
    text = str(err.value)
    assert text.startswith(f"{path}: the tyre's forces over the file's own ranges are not plausible: ")
    assert "\n" not in text
    assert quantity in text and f"{key} = {value} (line {_line(path, key)}) makes it so" in text, text
    tyre = Tyre(read_tir(path, check=False))  # check=False reads it, to look at
    with np.errstate(all="ignore"):
        forces = tyre.forces(np.linspace(-1, 1, 21), 0.3, np.linspace(200, 9000, 21))
    f = getattr(forces, quantity[:2]) if quantity[:2] in ("Fx", "Mx", "Mz") else forces.Fy
    assert not np.all(np.isfinite(f)) or np.max(np.abs(f)) > 5 * 200  # the check does not see ghosts


def test_the_shipped_files_pass_the_forces_check_on_a_small_grid_over_their_ranges(tmp_path):
    from vehicle_eom.runtime.inputs import tir_check
    from vehicle_eom.runtime.inputs.tir_keys import RANGE_PAIRS

    for path in (MF61_FILE, PAC_FILE):
        tir = read_tir(path)  # checked
        g = tir_check.grid(tir)
        assert len(g["Fz"]) <= np.prod(tir_check.GRID) * 2**3  # zero added to three axes, three pressures
        assert g["Fz"].min() >= tir.ranges["load"][0] and g["Fz"].max() == tir.ranges["load"][1]
        assert g["kappa"].min() == tir.ranges["slip_ratio"][0] and 0.0 in g["alpha"]
    # a file without ranges is checked over the defaults
    limits = {k for pair in RANGE_PAIRS for k in pair}
    text = "".join(line + "\n" for line in MF61_FILE.read_text(encoding="latin-1").splitlines()
                   if line.split("=")[0].strip() not in limits)  # fmt: skip
    (tmp_path / "t.tir").write_text(text, encoding="latin-1")
    tir = read_tir(tmp_path / "t.tir")
    assert tir.ranges == {} and tir_check.grid(tir)["Fz"].max() == 2.0 * tir.coefficients["FNOMIN"]


# --- encodings and line ends ------------------------------------------------------------------


@pytest.mark.parametrize("mark", [b"\x85", b"\x0b", b"\x0c", b"\x1c", "\u2028".encode(), b"\x85\xe9"])
def test_line_numbers_count_only_newlines_whatever_a_comment_holds(tmp_path, mark):
    data = MF61_FILE.read_bytes().replace(b"$Free tyre radius", b"$Free tyre radius" + mark + b"see below", 1)
    data = data.replace(b"PKY1                     = -15.324", b"PKY1 = -15.3x", 1)
    path = tmp_path / "t.tir"
    path.write_bytes(data)
    line = data[: data.index(b"PKY1 = -15.3x")].count(b"\n") + 1
    with pytest.raises(TyreFileError, match=rf"^{path}:{line}: PKY1: '-15.3x' is not a number"):
        read_tir(path)
    path.write_bytes(data.replace(b"-15.3x", b"-15.3"))
    assert read_tir(path).lines["PKY2"] == line + 1


def test_a_file_is_decoded_as_it_says_or_as_windows_1252(tmp_path):
    from vehicle_eom.runtime.inputs.tir import _decode

    text = MF61_FILE.read_text(encoding="latin-1").replace("$Free tyre radius", "$Free tyre radius \u2026 \u20ac", 1)
    for name, data in (("cp1252", text.encode("cp1252")), ("utf8", text.encode("utf-8")),
                       ("bom", b"\xef\xbb\xbf" + text.encode("utf-8")), ("utf16", text.encode("utf-16")),
                       ("declared", ("$ coding: latin-1\n" + text.replace(" \u2026 \u20ac", " \xe9")).encode("cp1252")),
                       ("crlf", text.replace("\n", "\r\n").encode("cp1252"))):  # fmt: skip
        path = tmp_path / f"{name}.tir"
        path.write_bytes(data)
        assert ("\u2026 \u20ac" in _decode(path)) == (name != "declared"), name
        shift = name == "declared"
        assert read_tir(path).lines["PKY1"] == _line(MF61_FILE, "PKY1") + shift, name
    path = tmp_path / "wrong.tir"
    path.write_bytes(b"$ coding: utf-8\n" + text.encode("cp1252"))
    with pytest.raises(TyreFileError, match=rf"{path}:\d+: coding: byte 0x85 is not utf-8 text, as the file declares"):
        read_tir(path)
    path.write_bytes(b"$ coding: klingon\n" + text.encode("utf-8"))
    with pytest.raises(TyreFileError, match=rf"{path}:1: coding: unknown encoding 'klingon'"):
        read_tir(path)


# --- tyre file names with commas, --tir twice ----------------------------------------------------


def test_a_file_that_exists_as_given_is_never_split_and_tir_may_be_given_twice(tmp_path, capsys):
    odd = tmp_path / "my,tyre.tir"
    odd.write_bytes(MF61_FILE.read_bytes())
    assert ModelChoice(tir=str(odd)).tir == (odd, odd)
    args = build_parser().parse_args(["simulate", "--scenario", "paper", "--out", "o", "--tir", str(odd)])
    assert _model(args)["tir"] == (str(odd),)
    assert ModelChoice(tir=_model(args)["tir"]).tir == (odd, odd)
    args = build_parser().parse_args(["simulate", "--scenario", "paper", "--out", "o", "--tir", str(odd),
                                      "--tir", str(PAC_FILE)])  # fmt: skip
    assert ModelChoice(tir=_model(args)["tir"]).tir == (odd, PAC_FILE)
    args = build_parser().parse_args(["simulate", "--scenario", "paper", "--out", "o", "--tir",
                                      f"{MF61_FILE},{PAC_FILE}"])  # fmt: skip
    assert ModelChoice(tir=_model(args)["tir"]).tir == (MF61_FILE, PAC_FILE)  # FRONT,REAR still reads
    with pytest.raises(TyreFileError, match=r"'a,b.tir': no file of that name, nor 'a' nor 'b.tir' .* --tir FRONT.tir "
                       "--tir REAR.tir"):  # fmt: skip
        ModelChoice(tir="a,b.tir")
    code = main(["simulate", "--scenario", "paper", "--out", str(tmp_path / "o"), "--tir", str(odd), "--tir",
                 str(odd), "--tir", str(odd)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "FRONT.tir, or FRONT.tir and REAR.tir" in err and len(err.strip().splitlines()) == 1


# --- vendors' keys ----------------------------------------------------------------------------------


def test_reading_is_linear_in_a_vendors_keys_and_notes_them_once_per_section(tmp_path, monkeypatch):
    import difflib

    from vehicle_eom.runtime.app.bench import vendor_file

    calls = {"n": 0}
    real = difflib.SequenceMatcher.ratio

    def counted(self):
        calls["n"] += 1
        return real(self)

    monkeypatch.setattr(difflib.SequenceMatcher, "ratio", counted)
    counts = {}
    for n in (1_000, 10_000):
        tir = read_tir(vendor_file(tmp_path / f"v{n}.tir", n))
        counts[n], calls["n"] = calls["n"], 0
        vendor = [note for note in tir.notes if "VENDOR_KEY_0" in note]
        assert vendor == [f"[MODEL] {', '.join(f'VENDOR_KEY_{k} (line {18 + k})' for k in range(8))} and {n - 8} more "
                          "are not keys this reader knows; not read"]  # fmt: skip
    assert counts[10_000] <= counts[1_000] + 10  # the exact comparison runs only for near misses, not per key
    # a misspelled key among them is still found, at its line
    path = vendor_file(tmp_path / "typo.tir", 5_000)
    path.write_text(path.read_text(encoding="latin-1").replace("VENDOR_KEY_4000 ", "TYRESIDEE "), encoding="latin-1")
    with pytest.raises(TyreFileError, match=rf"{path}:{18 + 4000}: TYRESIDEE: unknown key in \[MODEL\]; did you mean "
                       "TYRESIDE"):  # fmt: skip
        read_tir(path)


def test_the_misspelling_check_agrees_with_difflib():
    import difflib
    import random

    from vehicle_eom.runtime.inputs import tir_keys
    from vehicle_eom.runtime.inputs.tir import _misspelled

    rng = random.Random(7)
    for section in ("MODEL", "VERTICAL", "DIMENSION", "STRUCTURAL", "INERTIA"):
        known = tir_keys.SECTIONS[section]
        for _ in range(300):
            k = list(rng.choice(known))
            for _ in range(rng.randint(0, 4)):
                i, op = rng.randrange(len(k)), rng.random()
                if op < 0.4:
                    k[i] = rng.choice("ABXZ_0139")
                elif op < 0.7:
                    k.insert(i, rng.choice("AQ_9\u00c9"))
                elif len(k) > 2:
                    del k[i]
            name = "".join(k)
            assert (_misspelled([name], known) is not None) == bool(difflib.get_close_matches(name, known, 1, 0.85))


def test_a_file_with_100000_vendor_keys_reads(tmp_path):
    from vehicle_eom.runtime.app.bench import vendor_file

    tir = read_tir(vendor_file(tmp_path / "v.tir", 100_000))
    assert tir.coefficients == read_tir(MF61_FILE).coefficients
    assert tir.lines["PKY1"] == _line(MF61_FILE, "PKY1") + 100_000
    assert sum("and 99992 more" in n for n in tir.notes) == 1


def test_peak_friction_and_forces_print_plain_floats_with_units():
    tyre = Tyre.from_tir(MF61_FILE)
    mu = tyre.peak_friction(4000.0)
    assert repr(mu) == f"PeakFriction(mu_x={float(mu.mu_x):.6g} (-), mu_y={float(mu.mu_y):.6g} (-))"
    assert "np." not in repr(tyre.peak_friction(np.array([3000.0, 4000.0])))
    text = repr(tyre.forces(0.05, 0.02, 4000.0))
    assert "np." not in text and text.startswith("TyreForces(Fx=") and " N, Fy=" in text and " N*m)" in text
