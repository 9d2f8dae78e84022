"""The Magic Formula tyre alone (derive/mf61.py, runtime/inputs/tir.py, runtime/tyre.py).

Identities of the published equations (Pacejka 2012, section 4.3.2), each against numbers
computed here from the file's coefficients; the axes and the mirror; the reader's units
and its errors. Pure NumPy, no integration.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from vehicle_eom.derive import mf61
from vehicle_eom.runtime.errors import TyreFileError
from vehicle_eom.runtime.inputs.tir_keys import DIMENSIONS
from vehicle_eom.runtime.tyre import Tyre

TYRES = Path(__file__).resolve().parents[1] / "runtime" / "inputs" / "tyres"
MF61_FILE = TYRES / "externdata_sample_225_50R17.tir"
PAC_FILE = TYRES / "chrono_pac2002_185_80R14.tir"
FILES = pytest.mark.parametrize("path", [MF61_FILE, PAC_FILE], ids=["mf61", "pac2002"])


def scaled(tyre: Tyre, **changes) -> Tyre:
    """The same tyre with some coefficients changed (scaling factors, mostly)."""
    return Tyre(dataclasses.replace(tyre.data, coefficients={**tyre.data.coefficients, **changes}))


@pytest.fixture(scope="module")
def sample() -> Tyre:
    return Tyre.from_tir(MF61_FILE)


def test_the_sample_file_reads_as_model_md_says(sample):
    c = sample.coefficients
    assert sample.fmt == "MF61" and sample.data.side == "left" and c["PKY1"] == -15.324 and c["FNOMIN"] == 4000
    K = c["PKY1"] * c["FNOMIN"] * math.sin(c["PKY4"] * math.atan(1 / c["PKY2"]))
    assert K == pytest.approx(-53.4e3, abs=0.05e3)  # MODEL.md: about -53.4 kN/rad in the file's convention
    assert "K_yalpha -53.4 kN/rad" in repr(sample) and "MF61" in repr(sample)


@FILES
@pytest.mark.parametrize("changes", [{}, {"LKY": 1.3, "LFZO": 1.1}])
def test_cornering_stiffness_at_nominal_load_is_pky1_fz0_sin_pky4_atan_1_over_pky2(path, changes):
    tyre = scaled(Tyre.from_tir(path), **changes)
    c = tyre.coefficients
    Fz0p = c["LFZO"] * c["FNOMIN"]  # Fz = Fz0', so dfz = 0
    expected = c["PKY1"] * Fz0p * math.sin(c["PKY4"] * math.atan(1 / c["PKY2"])) * c["LKY"]
    assert tyre.cornering_stiffness(Fz0p) == pytest.approx(expected, rel=1e-12)
    # and it is the slope of the force itself at alpha_y = alpha + S_Hy = 0
    shift = float(tyre.terms(0.0, 0.0, Fz0p)["SHy"])
    h = 1e-6
    Fy = tyre.forces(0.0, np.array([-shift - h, -shift + h]), Fz0p).Fy
    assert (Fy[1] - Fy[0]) / (2 * h) == pytest.approx(expected, rel=1e-6)


@FILES
@pytest.mark.parametrize("lmuy", [1.0, 0.8])
def test_lateral_friction_at_the_peak_is_pdy1_lmuy(path, lmuy):
    tyre = scaled(Tyre.from_tir(path), LMUY=lmuy)
    c = tyre.coefficients
    Fz = c["LFZO"] * c["FNOMIN"]
    D = lambda a: np.abs((t := tyre.terms(0.0, a, Fz))["Fy0"] - t["SVy"]) / Fz  # noqa: E731  the sine, no shift
    coarse = np.linspace(0.0, 0.5, 2001)
    best = coarse[np.argmax(D(coarse))]
    peak = np.max(D(np.linspace(best - 3e-4, best + 3e-4, 2001)))  # the peak D_y / Fz
    assert peak == pytest.approx(c["PDY1"] * lmuy, rel=1e-6)
    assert float(tyre.peak_friction(Fz).mu_y) == pytest.approx(c["PDY1"] * lmuy, rel=1e-12)


@FILES
@pytest.mark.parametrize("lkx", [1.0, 0.7])
def test_longitudinal_slip_stiffness_at_nominal_load_is_fnomin_pkx1_lkx(path, lkx):
    tyre = scaled(Tyre.from_tir(path), LKX=lkx)
    c = tyre.coefficients
    Fz0 = c["FNOMIN"]
    assert tyre.longitudinal_stiffness(Fz0) == pytest.approx(Fz0 * c["PKX1"] * lkx, rel=1e-12)
    shift = float(tyre.terms(0.0, 0.0, Fz0)["SHx"])
    h = 1e-6
    Fx = tyre.forces(np.array([-shift - h, -shift + h]), 0.0, Fz0).Fx
    assert (Fx[1] - Fx[0]) / (2 * h) == pytest.approx(Fz0 * c["PKX1"] * lkx, rel=1e-6)


@FILES
def test_combined_slip_weights_are_one_at_zero_of_the_other_slip_and_fall_with_it(path):
    tyre = Tyre.from_tir(path)
    Fz = tyre.nominal_load
    kappa = np.linspace(-0.3, 0.3, 13)
    alpha = np.radians(np.linspace(-10, 10, 11))
    np.testing.assert_allclose(tyre.terms(kappa, 0.0, Fz)["Gxa"], 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tyre.terms(0.0, alpha, Fz)["Gyk"], 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tyre.terms(0.0, alpha, Fz)["SVyk"], 0.0, atol=1e-9)
    c = tyre.coefficients
    grow = np.linspace(0.0, 0.3, 31)
    # G_xalpha falls with |alpha| from its peak at alpha = -R_HX1, G_ykappa with |kappa| from -(R_HY1 + R_HY2 dfz)
    Gxa = tyre.terms(0.1, -c["RHX1"] + grow, Fz)["Gxa"]
    Gyk = tyre.terms(-(c["RHY1"]) + grow, 0.05, Fz)["Gyk"]
    assert np.all(np.diff(Gxa) < 0) and np.all(np.diff(Gyk) < 0) and Gxa[-1] < 0.9 and Gyk[-1] < 0.9
    # the forces themselves: combined |Fx| and |Fy| below the pure-slip ones
    f = tyre.terms(0.1, np.radians(5.0), Fz)
    assert abs(f["Fx"]) < abs(f["Fx0"]) and abs(f["Fy"] - f["SVyk"]) < abs(f["Fy0"])


@FILES
def test_fy_opposes_alpha_and_a_right_wheel_is_the_mirror_image(path):
    tyre = Tyre.from_tir(path)
    Fz = tyre.nominal_load
    alpha = np.radians(np.array([-8.0, -3.0, -1.0, 1.0, 3.0, 8.0]))
    left = tyre.forces(0.05, alpha, Fz, camber=0.02)
    assert np.all(np.sign(left.Fy) == -np.sign(alpha))  # ISO: K_yalpha < 0, Fy opposes the lateral sliding
    small = alpha[
        np.abs(alpha) < 0.06
    ]  # below the peak of Mz, the aligning moment turns the wheel towards its velocity
    assert np.all(np.sign(tyre.forces(0.0, small, Fz).Mz) == np.sign(small))
    right = tyre.forces(0.05, -alpha, Fz, camber=-0.02, side="right")
    np.testing.assert_allclose(right.Fx, left.Fx, rtol=1e-13)
    np.testing.assert_allclose(right.My, left.My, rtol=1e-13)
    for k in ("Fy", "Mz", "Mx"):
        np.testing.assert_allclose(getattr(right, k), -getattr(left, k), rtol=1e-13, atol=1e-9)
    # the shifts (ply steer, conicity) change side: Fy at zero slip differs between the sides
    assert tyre.forces(0.0, 0.0, Fz).Fy == pytest.approx(-tyre.forces(0.0, 0.0, Fz, side="right").Fy, rel=1e-13)
    assert abs(tyre.forces(0.0, 0.0, Fz).Fy) > 1.0
    # cornering stiffness has no side
    assert tyre.cornering_stiffness(Fz) < 0


def test_tyreside_right_or_a_negative_use_mode_mirrors_the_file(tmp_path, sample):
    text = MF61_FILE.read_text()
    right = tmp_path / "right.tir"
    right.write_text(text.replace("TYRESIDE                 = 'Left'", "TYRESIDE = 'RIGHT'"))
    mirrored = tmp_path / "mirrored.tir"
    mirrored.write_text(text.replace("USE_MODE                 = 14", "USE_MODE = -14"))
    args = (0.05, np.radians([-4.0, 2.0]), 3500.0, 0.03)
    for path in (right, mirrored):
        tyre = Tyre.from_tir(path)
        assert tyre.data.side == "right"
        for a, b in zip(tyre.forces(*args, side="right"), sample.forces(*args, side="left")):
            np.testing.assert_allclose(a, b, rtol=1e-13)


def test_cornering_stiffness_is_concave_in_load(sample):
    """Load sensitivity: moving load from one wheel of an axle to the other lowers the axle's stiffness."""
    Fz0 = sample.nominal_load
    K = lambda fz: abs(sample.cornering_stiffness(fz))  # noqa: E731
    for mean, transfer in ((Fz0, 0.3 * Fz0), (Fz0, 0.8 * Fz0), (0.7 * Fz0, 0.5 * Fz0)):
        assert K(mean - transfer) + K(mean + transfer) < 2 * K(mean)
    Fz = np.linspace(0.1, 2.5, 50) * Fz0
    assert np.all(np.diff(np.abs(sample.cornering_stiffness(Fz)), 2) < 0)


@FILES
def test_forces_are_finite_and_shifts_vanish_at_standstill(path):
    tyre = Tyre.from_tir(path)
    Fz = tyre.nominal_load
    still = tyre.forces(0.0, 0.0, Fz, speed=0.0)
    assert all(np.isfinite(v) for v in still)
    assert still.Fx == 0 and still.Fy == 0 and still.Mz == 0 and still.My == 0  # no creep at rest
    loads, speeds = np.array([0.0, 1.0, Fz])[:, None, None], np.array([0.0, 1e-3, 0.5])[:, None, None]
    grid = tyre.forces(np.linspace(-1, 1, 21)[:, None], np.linspace(-1.5, 1.5, 31), loads, speed=speeds)
    assert all(np.all(np.isfinite(v)) for v in grid)
    assert np.all(grid.Fx[0] == 0) and np.all(grid.Fy[0] == 0)  # no load, no force
    # above 3 VXLOW the fade is complete
    assert tyre.forces(0.0, 0.0, Fz, speed=3 * tyre.coefficients["VXLOW"]).Fy == pytest.approx(
        tyre.forces(0.0, 0.0, Fz).Fy, rel=1e-6
    )


def _to_mm_kn_deg(text: str) -> str:
    """The same file in millimetres, kilonewtons and degrees."""
    L, F, A = 1e-3, 1e3, math.pi / 180
    out = []
    for line in text.splitlines():
        m = re.match(r"^\s*([A-Z_0-9]+)\s*=\s*([-+0-9.eE]+)(.*)$", line)
        if line.strip().startswith("LENGTH"):
            line = "LENGTH = 'millimeter'"
        elif line.strip().startswith("FORCE"):
            line = "FORCE = 'kN'"
        elif line.strip().startswith("ANGLE"):
            line = "ANGLE = 'deg'"
        elif m and m.group(1) in DIMENSIONS:
            ll, ff, mm, tt, aa = DIMENSIONS[m.group(1)]
            factor = L**ll * F**ff * A**aa  # SI per file unit (mass and time stay kg and s)
            line = f"{m.group(1)} = {float(m.group(2)) / factor!r} {m.group(3)}"
        out.append(line)
    return "\n".join(out) + "\n"


def test_a_file_in_mm_kn_and_degrees_gives_the_same_tyre(tmp_path, sample):
    other = tmp_path / "mm_kn.tir"
    other.write_text(_to_mm_kn_deg(MF61_FILE.read_text()))
    assert "FNOMIN = 4.0" in other.read_text() and "UNLOADED_RADIUS = 313.5" in other.read_text()
    tyre = Tyre.from_tir(other)
    assert tyre.coefficients == pytest.approx(sample.coefficients, rel=1e-12)
    assert tyre.data.ranges["slip_angle"] == pytest.approx((-0.5, 0.5), rel=1e-12)
    args = (np.linspace(-0.2, 0.2, 5)[:, None], np.radians(np.linspace(-10, 10, 7)), 5000.0, 0.02)
    for a, b in zip(tyre.forces(*args), sample.forces(*args)):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-9)


def _edit(tmp_path, old: str, new: str, source: Path = MF61_FILE) -> Path:
    text = source.read_text()
    assert old in text
    path = tmp_path / "bad.tir"
    path.write_text(text.replace(old, new, 1))
    return path


def _line_of(path: Path, needle: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if needle in line)


@pytest.mark.parametrize(
    "old, new, key, needle, message",
    [
        ("PKY1                     = -15.324", "", "PKY1", "[LATERAL_COEFFICIENTS]",
         "missing: the Magic Formula needs"),
        ("PDY1                     =  0.8785", "PDY1 = 0.87.85", "PDY1", "PDY1 =", "'0.87.85' is not a number"),
        ("FITTYP                   = 61", "FITTYP = 52", "FITTYP", "FITTYP", "unknown FITTYP 52"),
        ("[LATERAL_COEFFICIENTS]", "[LATERAL_COEFICIENTS]", "[LATERAL_COEFICIENTS]", "[LATERAL_COEFICIENTS]",
         "unknown section; did you mean LATERAL_COEFFICIENTS?"),
        ("PCX1                     =  1.579", "PCX1 = 1.579\nPKY6 = 1", "PKY6", "PKY6 = 1",
         "belongs in [LATERAL_COEFFICIENTS], not in [LONGITUDINAL_COEFFICIENTS]"),
        ("PKY2                     =  1.715", "PKYY2 = 1.715", "PKYY2", "PKYY2",
         "unknown key in [LATERAL_COEFFICIENTS]; did you mean PKY2?"),
        ("LENGTH              = 'meter'", "LENGTH = 'furlong'", "LENGTH", "furlong", "unknown unit 'furlong'"),
        ("TYRESIDE                 = 'Left'", "TYRESIDE = 'Lfet'", "TYRESIDE", "Lfet", "did you mean left?"),
        ("PCY1                     =  1.337", "PCY1 = 1.337\nPCY1 = 1.4", "PCY1", "PCY1 = 1.4", "given twice"),
    ],
    ids=["missing", "not-a-number", "fittyp", "section", "misplaced-key", "misspelled-key", "unit", "side", "twice"],
)  # fmt: skip
def test_each_bad_file_gives_one_line_naming_file_line_and_key(tmp_path, old, new, key, needle, message):
    path = _edit(tmp_path, old, new)
    with pytest.raises(TyreFileError) as err:
        Tyre.from_tir(path)
    text = str(err.value)
    assert "\n" not in text and text.startswith(f"{path}:{_line_of(path, needle)}: {key}: "), text
    assert message in text, text


def test_a_missing_file_and_a_pac2002_pressure_are_clear_errors(tmp_path):
    with pytest.raises(TyreFileError, match="does not exist"):
        Tyre.from_tir(tmp_path / "none.tir")
    from vehicle_eom.runtime.errors import ParameterError

    with pytest.raises(ParameterError, match="no pressure terms"):
        Tyre.from_tir(PAC_FILE).forces(0.0, 0.0, 3000.0, pressure=2e5)


def test_notes_list_defaults_and_what_the_equations_do_not_use(sample):
    notes = "\n".join(sample.notes)
    assert "taken as 0: LMUV" in notes and "inertia" in notes and "BELT_MASS" in notes
    pac = "\n".join(Tyre.from_tir(PAC_FILE).notes)
    assert "PAC2002 fixes PKY4 = 2, QSY7 = 1" in pac and "[SHAPE]" in pac and "relaxation" in pac


def test_pressure_moves_the_cornering_stiffness_as_ppy1_says(sample):
    c = sample.coefficients
    p0 = c["NOMPRES"]
    dpi = 0.1
    ratio = sample.cornering_stiffness(c["FNOMIN"], pressure=p0 * (1 + dpi)) / sample.cornering_stiffness(c["FNOMIN"])
    x = 1 / (c["PKY2"] * (1 + c["PPY2"] * dpi))
    expected = (
        (1 + c["PPY1"] * dpi) * math.sin(c["PKY4"] * math.atan(x)) / math.sin(c["PKY4"] * math.atan(1 / c["PKY2"]))
    )
    assert ratio == pytest.approx(expected, rel=1e-12)


def test_the_same_equations_evaluate_in_casadi_and_sympy(sample):
    import casadi as ca
    import sympy as sp

    c, fmt = sample.coefficients, sample.fmt
    point = (0.07, 0.05, 4500.0, 0.02, 2.1e5, 12.0)
    ref = mf61.steady_state(mf61.Math.of(np), c, *point, fmt=fmt)
    x = ca.SX.sym("x", 6)
    out = mf61.steady_state(mf61.Math.of(ca), c, *(x[i] for i in range(6)), fmt=fmt)
    f = ca.Function("tyre", [x], [ca.vertcat(*(out[k] for k in ("Fx", "Fy", "Mz", "Mx", "My")))])
    np.testing.assert_allclose(np.array(f(point)).ravel(), [ref[k] for k in ("Fx", "Fy", "Mz", "Mx", "My")],
                               rtol=1e-12)  # fmt: skip
    sym = mf61.steady_state(mf61.Math.of(sp), c, *(sp.Float(v) for v in point), fmt=fmt)
    assert float(sym["Fy"]) == pytest.approx(float(ref["Fy"]), rel=1e-12)
    jac = ca.Function("J", [x], [ca.jacobian(out["Fy"], x)])(point)
    assert np.all(np.isfinite(np.array(jac)))
    at_rest = ca.Function("J0", [x], [ca.jacobian(ca.vertcat(out["Fx"], out["Fy"], out["Mz"]), x)])
    assert np.all(np.isfinite(np.array(at_rest([0.0, 0.0, 4000.0, 0.0, 2e5, 0.0]))))


def test_to_json_and_the_command_write_the_summary_and_charts(tmp_path, sample):
    from vehicle_eom.runtime.app.cli import main

    summary = sample.to_json()
    nominal = summary["at_nominal_load"]
    assert nominal["cornering_stiffness"]["value"] == pytest.approx(-53353.127, rel=1e-6)
    assert nominal["longitudinal_stiffness"]["value"] == pytest.approx(4000 * 21.687, rel=1e-12)
    assert nominal["peak_friction_y"]["value"] == pytest.approx(0.8785, rel=1e-12)
    # d mu_y / dFz = PDY2 / Fz0' at dfz = 0
    assert nominal["peak_friction_y"]["per_load"] == pytest.approx(-0.06452 / 4000, rel=1e-6)
    assert 0 < nominal["cornering_stiffness"]["normalised"] < 1  # less than proportional to the load
    assert main(["tyre", "--tir", str(PAC_FILE), "--out", str(tmp_path)]) == 0
    written = json.loads((tmp_path / "tyre.json").read_text())
    assert written["format"] == "PAC2002" and written["units"]["cornering_stiffness"]["value"] == "N/rad"
    assert (tmp_path / "tyre.png").stat().st_size > 50_000


def test_the_shipped_samples_are_found_by_name_with_their_sources():
    from vehicle_eom.runtime.errors import ParameterError
    from vehicle_eom.runtime.tyre import SAMPLE_DIR, SAMPLES, Tyre

    sources = (SAMPLE_DIR / "SOURCES.md").read_text()
    for name in SAMPLES:
        assert Tyre.sample(name).nominal_load > 0
        assert f"{name}.tir" in sources
    with pytest.raises(ParameterError, match="the samples are"):
        Tyre.sample("nope")
