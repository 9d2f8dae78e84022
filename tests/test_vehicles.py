"""The vehicle library: shipped tyre files by name, vehicles by name, their layering and checks."""

from __future__ import annotations

import json
import shutil

import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.choice import tyre_files
from vehicle_eom.runtime.inputs.shipped import TYRES_DIR, locate_tyre, shipped_tyres

SAMPLE = "externdata_sample_225_50R17"
CHRONO = "chrono_pac2002_185_80R14"


def test_shipped_tyre_by_name():
    assert set(shipped_tyres()) == {p.stem for p in TYRES_DIR.glob("*.tir")}
    assert tyre_files(SAMPLE) == (TYRES_DIR / f"{SAMPLE}.tir",) * 2
    assert tyre_files(f"{SAMPLE}.tir,{CHRONO}") == (TYRES_DIR / f"{SAMPLE}.tir", TYRES_DIR / f"{CHRONO}.tir")
    assert tyre_files({"front": CHRONO})[1] == TYRES_DIR / f"{CHRONO}.tir"
    assert ve.Tyre.from_tir(CHRONO).path == TYRES_DIR / f"{CHRONO}.tir"


def test_wrong_tyre_name_suggests_the_closest():
    with pytest.raises(ve.TyreFileError, match=f"'externdata_sampl'.*did you mean '{SAMPLE}'"):
        tyre_files("externdata_sampl")
    with pytest.raises(ve.TyreFileError, match=f"did you mean '{CHRONO}'"):
        tyre_files(f"{SAMPLE},chrono_pac2002")


def test_a_file_that_exists_wins_over_a_name(tmp_path, monkeypatch):
    shutil.copyfile(TYRES_DIR / f"{CHRONO}.tir", tmp_path / SAMPLE)  # a local file named like a shipped one
    monkeypatch.chdir(tmp_path)
    assert locate_tyre(SAMPLE).resolve() == (tmp_path / SAMPLE).resolve()
    assert tyre_files(SAMPLE)[0].resolve() == (tmp_path / SAMPLE).resolve()


def test_tyres_table_takes_a_shipped_name(tmp_path):
    from vehicle_eom.runtime.inputs.params import parameter_file_tyres

    f = tmp_path / "p.toml"
    f.write_text(f'[tyres]\nfront = "{SAMPLE}"\nrear = "{CHRONO}.tir"\n[parameters]\nm = 1500.0\n')
    assert parameter_file_tyres(f) == (TYRES_DIR / f"{SAMPLE}.tir", TYRES_DIR / f"{CHRONO}.tir")
    f.write_text('[tyres]\nfront = "nope"\n')
    with pytest.raises(ve.ParameterError, match="nope"):
        parameter_file_tyres(f)


BMW = "commonroad_bmw320i"


def test_library_lists_every_car_with_source_and_licence():
    table = ve.vehicles()
    assert len(table) >= 6 and "paper" in table and BMW in table
    for row in table.rows():
        assert row["source"] and row["licence"] and row["mass_kg"] > 0 and row["wheelbase_m"] > 0
    assert table["default"].key == "paper"  # an alias
    assert BMW in repr(table) and "<table>" in table._repr_html_()
    bmw = table[BMW]
    assert bmw.parameters["m_u_f"] > 0 and bmw.parameters["c_t_f"] > bmw.parameters["c_ok_f"]  # the -hop variants'


def test_wrong_vehicle_name_suggests_the_closest():
    with pytest.raises(ve.ParameterError, match=f"'commonroad_bmw32'.*did you mean '{BMW}'"):
        ve.ModelChoice(vehicle="commonroad_bmw32")


def test_layering_defaults_vehicle_scenario_params(tmp_path):
    """defaults < vehicle < scenario [parameters] < params, each source winning over the one before."""
    car = ve.vehicles()[BMW].parameters
    default = ve.ModelChoice().resolve().values
    r = ve.ModelChoice(vehicle=BMW).resolve()
    assert r.values["m"] == car["m"] != default["m"] and r.values["k_s"] == default["k_s"]
    sc = tmp_path / "s.toml"
    sc.write_text(f'[scenario]\nduration = 1.0\nvehicle = "{BMW}"\n[parameters]\nm = 1200.0\nt_f = 1.4\n')
    scenario = ve.load_scenario(sc)
    r = ve.ModelChoice().resolve(scenario)  # the scenario's vehicle, its [parameters] on top
    assert r.values["m"] == 1200.0 and r.values["I_zz"] == car["I_zz"]
    r = ve.ModelChoice(params={"m": 1300.0}).resolve(scenario)
    assert (r.values["m"], r.values["t_f"], r.values["a"]) == (1300.0, 1.4, car["a"])
    r = ve.ModelChoice(vehicle="paper", params={"t_f": 1.45}).resolve(scenario)  # a vehicle given wins
    assert (r.values["m"], r.values["a"], r.values["t_f"]) == (1200.0, default["a"], 1.45)


def test_scenario_with_an_unknown_vehicle(tmp_path):
    sc = tmp_path / "s.toml"
    sc.write_text('[scenario]\nduration = 1.0\nvehicle = "bmw3"\n')
    with pytest.raises(ve.ScenarioError, match="vehicle 'bmw3'.*did you mean"):
        ve.load_scenario(sc)


def test_vehicle_file_errors_name_the_file(tmp_path):
    from vehicle_eom.runtime.inputs.vehicles import read_vehicle

    f = tmp_path / "car.toml"
    f.write_text('[vehicle]\nname = "x"\nclass = "c"\nsource = "s"\n[parameters]\nm = 1000.0\n')
    with pytest.raises(ve.ParameterError, match="car.toml.*licence"):
        read_vehicle(f)
    f.write_text('[vehicle]\nname = "x"\nclass = "c"\nsource = "s"\nlicence = "MIT"\n[parameters]\nmass = 1.0\n')
    with pytest.raises(ve.ParameterError, match="'mass'.*did you mean 'm'"):
        ve.ModelChoice(vehicle=f).resolve()


def test_cli_vehicle_option_and_listing(capsys):
    from vehicle_eom.runtime.app.cli import main

    assert main(["params", "--vehicle", BMW, "--format", "json"]) == 0
    import json

    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["k_arb_f"]["value"] == ve.vehicles()[BMW].parameters["k_arb_f"] > 0
    assert main(["vehicles"]) == 0 and BMW in capsys.readouterr().out
    assert main(["vehicles", "--tyres"]) == 0 and SAMPLE in capsys.readouterr().out


#: cars whose roll gradient lies above 8 deg/g, and why (the README's "Vehicles" section)
SOFT_IN_ROLL = {
    "paper": "the paper's car has no anti-roll bars",
    "commonroad_bmw320i": "US DOT data: CommonRoad's own multibody model gives 8.9 deg/g; here the whole mass rolls",
    "commonroad_ford_escort": "US DOT data, bar on the front alone; here the whole mass rolls",
}
#: cars whose ride figures lie outside 1-2 Hz (body) or 8-16 Hz (wheel hop), and why (README "Vehicles")
OVERDAMPED_RIDE = {
    "chrono_sedan": "Chrono's dampers and tyre damping (2000 N s/m) overdamp the wheel hop: no oscillating hop mode",
    "chrono_vw_microbus": "Chrono's front damper (43 kN s/m at its mount) overdamps the wheel hop and the body",
}


def test_hop_values_join_the_parameters_and_hop_overrides_do_not(tmp_path):
    from vehicle_eom.runtime.inputs.vehicles import read_vehicle

    f = tmp_path / "car.toml"
    head = '[vehicle]\nname = "x"\nclass = "c"\nsource = "s"\nlicence = "MIT"\n'
    f.write_text(head + "[parameters]\nk_arb_f = 1000.0\n[unsprung]\nm_u_f = 50.0\nk_arb_f = 1500.0\nm_s = 900.0\n")
    car = read_vehicle(f)
    assert car.parameters == {"k_arb_f": 1000.0, "m_u_f": 50.0}  # the lumped bar stays; m_s is data only
    assert car.hop_parameters == {"m_u_f": 50.0, "k_arb_f": 1500.0}
    r = ve.ModelChoice(vehicle=f, variant="a1-mf-hop").resolve()  # a -hop variant takes [unsprung] over them
    assert (r.values["m_u_f"], r.values["k_arb_f"]) == (50.0, 1500.0)
    assert ve.ModelChoice(vehicle=f, variant="a1-mf").resolve().values["k_arb_f"] == 1000.0
    over = ve.ModelChoice(vehicle=f, variant="a1-mf-hop", params={"k_arb_f": 1200.0}).resolve()
    assert over.values["k_arb_f"] == 1200.0  # --params still wins
    f.write_text(head + "[parameters]\nm_u_f = 45.0\n[unsprung]\nm_u_f = 50.0\n")
    with pytest.raises(ve.ParameterError, match="car.toml.*'m_u_f'.*both"):
        read_vehicle(f)


def test_table_marks_figures_outside_and_missing():
    from vehicle_eom.runtime.studies.vehicle_check import VehicleCheck, VehicleChecks

    kpis = {"understeer_gradient_deg_per_g": 1.0, "roll_gradient_deg_per_g": 9.0, "sideslip_gradient_deg_per_g": -2.0}
    lumped = VehicleCheck("a", "A", "c", 1000.0, 2.5, kpis, "s", "MIT")
    hop = VehicleCheck("b", "B", "c", 1000.0, 2.5, {**kpis, "body_frequency_low_hz": 1.2, "body_frequency_high_hz": 1.5,
                                                    "wheel_hop_low_hz": 7.0, "wheel_hop_high_hz": 12.0}, "s", "MIT")
    assert lumped.outside == ["roll_gradient_deg_per_g"]
    assert hop.outside == ["roll_gradient_deg_per_g", "wheel_hop_low_hz"]
    table = VehicleChecks((lumped, hop)).markdown().splitlines()
    assert "sideslip gradient (deg/g)" in table[0] and "wheel hop (Hz)" in table[0]
    assert "| 9.00 (outside) | -2.00 | - | - |" in table[2]
    assert "| 1.20-1.50 | 7.0-12.0 (outside) |" in table[3]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ve.vehicles()))
def test_each_car_checked(name):
    """ISO 4138 on each car: understeer gradient 0.5-6 deg/g; roll gradient 2-8 deg/g, or within
    10 % above 8 for the cars of SOFT_IN_ROLL (strict: a soft car that comes inside 2-8 fails here);
    with unsprung data, the -hop variant's body modes 1-2 Hz and wheel hops 8-16 Hz, or outside for
    the cars of OVERDAMPED_RIDE (strict too)."""
    from vehicle_eom.runtime.studies.vehicle_check import RIDE_KPIS, check_vehicle

    c = check_vehicle(name)
    assert 0.5 <= c.kpis["understeer_gradient_deg_per_g"] <= 6.0
    assert c.kpis["sideslip_gradient_deg_per_g"] < 0  # the rear slips more as the turn tightens
    roll = c.kpis["roll_gradient_deg_per_g"]
    if name in SOFT_IN_ROLL:
        assert 8.0 < roll <= 8.9 * 1.1, SOFT_IN_ROLL[name]  # 10 % above CommonRoad's own 8.9
    else:
        assert 2.0 <= roll <= 8.0
    car = ve.vehicles()[name]
    if "m_u_f" not in car.unsprung and "m_u_f" not in car.parameters:
        assert not set(RIDE_KPIS) & set(c.kpis)
        return
    ride = [k for k in c.outside if k in RIDE_KPIS]
    assert bool(ride) == (name in OVERDAMPED_RIDE), (ride, OVERDAMPED_RIDE.get(name))
    assert c.kpis["body_frequency_low_hz"] <= c.kpis["body_frequency_high_hz"] < c.kpis["wheel_hop_high_hz"]


def _procedure_figures(**over) -> dict:
    from vehicle_eom.runtime.studies.vehicle_procedures import PROCEDURE_KPIS

    nan = float("nan")
    base = dict.fromkeys(PROCEDURE_KPIS, nan)
    base.update({"swd_passed_esc": True, "swd_ratio_1s_esc": -0.0003, "swd_ratio_1_75s_esc": 0.0,
                 "swd_passed_no_esc": False, "swd_ratio_1s_no_esc": float("inf"), "swd_ratio_1_75s_no_esc": 0.52,
                 "swd_side_lift_factor_no_esc": 4.5, "braking_stopping_distance_m": 41.31,
                 "braking_mfdd_m_per_s2": 9.974, "fishhook_passed_esc": True, "fishhook_peak_roll_deg_esc": 7.49,
                 "fishhook_passed_no_esc": False, "fishhook_wheel_lift_kmh_no_esc": 64.0,
                 "fishhook_peak_roll_deg_no_esc": 257.8})  # fmt: skip
    return {**base, **over}


def test_table_procedure_columns():
    """The columns of `check_vehicles(full=True)`: pass/fail with both ratios and where a side lifts, the
    ABS stop, the fishhook's lift speeds and rolls; "(outside)" after a cell whose figure is; "-" for a car
    checked without them, and no such columns when no car ran them."""
    from vehicle_eom.runtime.studies.vehicle_check import VehicleCheck, VehicleChecks

    kpis = {"understeer_gradient_deg_per_g": 1.0, "roll_gradient_deg_per_g": 5.0, "sideslip_gradient_deg_per_g": -2.0}
    full = VehicleCheck("a", "A", "c", 1000.0, 2.5, {**kpis, **_procedure_figures()}, "s", "MIT")
    short = VehicleCheck("b", "B", "c", 1000.0, 2.5, kpis, "s", "MIT")
    assert full.outside == ["fishhook_passed_no_esc"]
    head, _, row, other = VehicleChecks((full, short)).markdown().splitlines()
    assert "| sine with dwell, ESC (ratio 1 s / 1.75 s) | sine with dwell, no ESC (ratio 1 s / 1.75 s) |" in head
    assert head.endswith("| fishhook peak roll, ESC / no ESC (deg) | source | licence |")
    assert ("| pass 0.00 / 0.00 | fail ∞ / 0.52, side lifts from 4.5 A | 41.3 | 9.97 | none / 64 (outside) "
            "| 7.5 / 257.8 (outside) | s | MIT |") in row
    assert other.endswith("| -2.00 | - | - | - | - | - | - | - | - | s | MIT |")
    slow = VehicleCheck("c", "C", "c", 1000.0, 2.5, {**kpis, **_procedure_figures(
        swd_passed_esc=False, braking_mfdd_m_per_s2=7.2, braking_stopping_distance_m=55.0)}, "s", "MIT")  # fmt: skip
    assert set(slow.outside) == {"swd_passed_esc", "braking_mfdd_m_per_s2", "braking_stopping_distance_m",
                                 "fishhook_passed_no_esc"}  # fmt: skip
    assert "| fail 0.00 / 0.00 (outside) |" in VehicleChecks((slow,)).markdown()
    assert "sine with dwell" not in VehicleChecks((short,)).markdown()
    data = json.loads(json.dumps(VehicleChecks((full,)).to_json(), allow_nan=False))  # strict JSON: null for none
    assert data["vehicles"][0]["fishhook_wheel_lift_kmh_esc"] is None
    assert data["vehicles"][0]["braking_mfdd_m_per_s2"] == 9.974 and data["ranges"]["swd_passed_esc"] == [1.0, 1.0]


#: cars with a procedure figure outside the range of passenger cars, and why (the README's "Vehicles" section)
PROCEDURES_OUTSIDE = {
    "commonroad_bmw320i": ({"swd_passed_esc", "fishhook_passed_esc", "fishhook_passed_no_esc"},
                           "t/2h 1.20 over (1 + roll gradient) is 1.03 g, below the tyre's mu 1.05: a side lifts"),
    "commonroad_ford_escort": ({"fishhook_passed_esc", "fishhook_passed_no_esc"},
                               "t/2h 1.26: 1.09 g quasi-static, within the roll overshoot of mu 1.05"),
    "commonroad_vw_vanagon": ({"swd_passed_esc", "fishhook_passed_esc", "fishhook_passed_no_esc"},
                              "a van: t/2h 1.04 over (1 + roll gradient) is 0.935 g, below the tyre's mu 1.05"),
    "chrono_vw_microbus": ({"fishhook_passed_esc", "fishhook_passed_no_esc"},
                           "the near-rigid front bar (77 % of the roll stiffness) lifts the inner front wheel first"),
}  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ve.vehicles()))
def test_each_car_through_the_procedures(name):
    """Sine with dwell, ABS stop and fishhook on each car (`procedure_figures`): inside `PROCEDURE_RANGES`
    but the figures of PROCEDURES_OUTSIDE, which must lie outside (strict both ways). Independent of
    the ranges: the MFDD at most the friction's mu g (and at least 0.8 of it), the stop the distance
    v^2 / 2 MFDD plus the brake's 0.2 s rise within 10 %, a side lifts in the sine with dwell only on
    a car it lifts in the fishhook, and a car that lifts no side rolls less than 15 deg."""
    from vehicle_eom.runtime.procedures.common import vehicle
    from vehicle_eom.runtime.studies.vehicle_procedures import PROCEDURE_RANGES, procedure_figures

    k = procedure_figures(name, compiled=True)
    expected, why = PROCEDURES_OUTSIDE.get(name, (set(), ""))
    for key, (low, high) in PROCEDURE_RANGES.items():
        inside = low <= float(k[key]) <= high
        assert inside == (key not in expected), (key, k[key], why)
    P = vehicle(vehicle=name).values
    v0 = 100.0 / 3.6
    assert 0.8 * P["mu"] * P["g"] <= k["braking_mfdd_m_per_s2"] <= 1.01 * P["mu"] * P["g"]
    s_estimate = v0**2 / (2 * k["braking_mfdd_m_per_s2"]) + v0 * 0.2 / 2
    assert k["braking_stopping_distance_m"] == pytest.approx(s_estimate, rel=0.1)
    lifts = not (k["fishhook_passed_esc"] and k["fishhook_passed_no_esc"])
    swd_lifts = any(k[f"swd_side_lift_factor_{r}"] == k[f"swd_side_lift_factor_{r}"] for r in ("esc", "no_esc"))
    assert lifts or not swd_lifts
    if not lifts:
        assert max(k["fishhook_peak_roll_deg_esc"], k["fishhook_peak_roll_deg_no_esc"]) < 15.0


def test_cli_full_goes_with_check(capsys):
    from vehicle_eom.runtime.app.cli import main

    assert main(["vehicles", "--full"]) != 0
    assert "--full go with --check" in capsys.readouterr().err


def _slow_steer_lifts(name: str, params: dict | None = None) -> dict:
    """A slowly increasing steer (13.5 deg/s, 60 km/h held) on the car ``name``: {wheel: a_y in g at
    which it first falls below 1 % of its static load}, and "side": the a_y at which both wheels of
    a side do (None: never), "peak": the largest a_y before that."""
    import numpy as np

    from vehicle_eom.runtime.driver import ClosedLoop, gear_for_speed
    from vehicle_eom.runtime.inputs.maneuvers import Constant, Ramp
    from vehicle_eom.runtime.procedures.common import run, vehicle
    from vehicle_eom.runtime.procedures.rollover import LIFT, static_loads

    car = vehicle(vehicle=name, compiled=True, **({"params": params} if params else {}))
    v = 60.0 / 3.6
    inputs = {"gear": Constant(gear_for_speed(car.values, v)), "v_ref": Constant(v),
              "delta_sw": Ramp(1.0, 31.0, 0.0, np.radians(13.5 * 30.0))}  # fmt: skip
    sol = run(car, ClosedLoop(path=None, speed_control=True), inputs, 31.0, v, dt=0.02, throw=False)
    ay = np.abs(sol["ay_b"]) / car.values["g"]
    off = {i: sol[f"N{i}"] < LIFT * n for i, n in static_loads(car.values).items()}
    side = (off[1] & off[3]) | (off[2] & off[4])
    k = int(np.argmax(side)) if side.any() else len(ay)
    out = {i: float(ay[int(np.argmax(o))]) for i, o in off.items() if o[:k + 1].any()}
    return {**out, "side": float(ay[k]) if k < len(ay) else None, "peak": float(np.max(ay[:k])), "mu": car.values["mu"]}


@pytest.mark.slow
def test_why_a_side_lifts():
    """The causes the README gives for the fishhook's lifts: the BMW 320i and the Vanagon tip up in
    a slowly increasing steer below their tyres' mu (t/2h 1.20 and 1.04); the microbus's inner front
    wheel lifts first (its front bar: 77 % of the roll stiffness) and its side below its mu 0.83,
    while with a quarter of that bar no wheel lifts up to its grip limit."""
    for name in ("commonroad_bmw320i", "commonroad_vw_vanagon"):
        lifts = _slow_steer_lifts(name)
        assert lifts["side"] is not None and lifts["side"] < lifts["mu"], (name, lifts)
    bus = _slow_steer_lifts("chrono_vw_microbus")
    assert bus["side"] is not None and bus["side"] < bus["mu"], bus
    inner_front = min(v for w, v in bus.items() if w in (1, 2))
    assert inner_front < min(v for w, v in bus.items() if w in (3, 4)) and inner_front < 0.9 * bus["side"], bus
    softer = _slow_steer_lifts("chrono_vw_microbus", {"k_arb_f": 20000.0})
    assert softer["side"] is None and not {1, 2, 3, 4} & set(softer), softer
