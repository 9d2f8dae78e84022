"""OpenCRG roads (runtime/road/crg.py, `kind = "crg"`): the heights against the reader's own
evaluation, a hand-written file of a known shape, bad files, and a car over the shipped road."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.road.crg import ROADS_DIR, open_dataset

pycrg = pytest.importorskip("pycrg")

SAMPLE = ROADS_DIR / "handmade_straight.crg"


def write_crg(path, z, du, v, start=(0.0, 0.0), phi=0.0, headings=None, mods=None):
    """An OpenCRG file in the LDFI text format, written here by its specification (not by a library).

    ``z`` (nu, nv) heights over u = 0, du, ... and the long sections at ``v`` (m, to the left);
    the reference line starts at ``start`` (m) with heading ``phi`` (rad), or follows the
    ``headings`` (rad) channel of a curved one; ``mods``: the lines of a $ROAD_CRG_MODS block.
    """
    channels = ([] if headings is None else ["D:reference line phi,rad"]) + \
        [f"D:long section at v = {vi:.3f},m" for vi in v]  # fmt: skip
    lines = ["$CT", "written by tests/test_crg.py", "$", "$ROAD_CRG",
             "REFERENCE_LINE_START_U = 0.0", f"REFERENCE_LINE_START_X = {start[0]!r}",
             f"REFERENCE_LINE_START_Y = {start[1]!r}", f"REFERENCE_LINE_START_PHI = {phi!r}",
             f"REFERENCE_LINE_END_U = {du * (len(z) - 1)!r}", f"REFERENCE_LINE_INCREMENT = {du!r}",
             f"LONG_SECTION_V_RIGHT = {v[0]!r}", f"LONG_SECTION_V_LEFT = {v[-1]!r}", "$",
             *([] if mods is None else ["$ROAD_CRG_MODS", *mods, "$"]), "$KD_Definition", "#:LDFI",
             *channels, "$", "$$$$"]  # fmt: skip
    for i, row in enumerate(z):
        values = ([] if headings is None else [headings[i - 1] if i else 0.0]) + list(row)
        for k in range(0, len(values), 4):  # 80-byte records of four 20-character numbers
            lines.append("".join(f"{x:20.12e}" for x in values[k : k + 4]))
    if headings is not None:  # the heading channel of the first row is unused
        lines[lines.index("$$$$") + 1] = "**unused**".rjust(20) + lines[lines.index("$$$$") + 1][20:]
    path.write_text("\n".join(lines) + "\n", encoding="latin-1")
    return path


def _reader_uv(x, y, start, phi):
    """(u, v) of road-plane points on a straight reference line from ``start`` at heading ``phi``."""
    dx, dy = x - start[0], y - start[1]
    return dx * math.cos(phi) + dy * math.sin(phi), -dx * math.sin(phi) + dy * math.cos(phi)


@pytest.mark.parametrize("case", ["sample", "rotated"])
def test_heights_equal_the_readers_own_evaluation(case, tmp_path):
    rng = np.random.default_rng(3)
    if case == "sample":
        path, start, phi = SAMPLE, (0.0, 0.0), 0.0
    else:
        u = np.arange(0, 12.0 + 1e-9, 0.1)
        v = np.linspace(-1.5, 1.5, 13)
        z = 0.02 * np.sin(2 * np.pi * u / 3.0)[:, None] + 0.01 * rng.standard_normal((len(u), len(v)))
        start, phi = (4.0, -2.0), 0.4
        path = write_crg(tmp_path / "rotated.crg", z, 0.1, v, start, phi)
    road = ve.read_road(path)
    surface = road.surface()
    with pycrg.DataSet.open(path, apply_modifiers=False) as ds:
        ds.modifier_remove_all()
        ds.modifier_set_int(pycrg.MOD_GRID_NAN_MODE, pycrg.GRID_NAN_KEEP_LAST)
        ds.modifiers_apply()
        cp = ds.create_contact_point()
        (u0, u1), (v0, v1) = ds.u_range(), ds.v_range()
        # random grid nodes on the road: there the package's surface holds the reader's heights
        i = rng.integers(0, surface.shape[0], 400)
        j = rng.integers(0, surface.shape[1], 400)
        x, y = surface.xs[i], surface.ys[j]
        u, v = _reader_uv(x, y, start, phi)
        on = (u >= u0) & (u <= u1) & (v >= v0) & (v <= v1)
        assert on.sum() > 100
        want = np.array([cp.uv_to_z(a, b) for a, b in zip(u[on], v[on])])  # crgEvaluv2z
        assert np.max(np.abs(surface.z[i[on], j[on]] - want)) < 1e-6
        assert np.max(np.abs(road.at(x[on], y[on])["z"] - want)) < 1e-6
        if case == "sample":  # heading 0: the nodes are the file's; across y both are linear, so any y agrees
            xs = surface.xs[rng.integers(0, surface.shape[0], 300)]
            ys = rng.uniform(v0, v1, 300)
            want = np.array([cp.uv_to_z(a, b) for a, b in zip(xs, ys)])
            assert np.max(np.abs(road.at(xs, ys)["z"] - want)) < 1e-6


def test_a_hand_written_sine_road_reads_back_as_that_sine_where_the_file_puts_it(tmp_path):
    amp, lam, cross, du = 0.02, 4.0, 0.01, 0.05
    u = np.arange(0, 16.0 + 1e-9, du)
    v = np.linspace(-1.5, 1.5, 13)
    start, phi = (5.0, 2.0), 0.3

    def shape(u, v):
        return amp * np.sin(2 * np.pi * u / lam) + cross * v

    path = write_crg(tmp_path / "sine.crg", shape(u[:, None], v[None, :]), du, v, start, phi)
    road = ve.Road.of(kind="crg", file=str(path))
    rng = np.random.default_rng(7)
    # inside, so that every grid node around a point lies on the road (beyond, its edge values hold)
    uu, vv = rng.uniform(0.5, 15.5, 500), rng.uniform(-1.2, 1.2, 500)
    x = start[0] + uu * math.cos(phi) - vv * math.sin(phi)
    y = start[1] + uu * math.sin(phi) + vv * math.cos(phi)
    got = road.at(x, y)
    # the reader's linear interpolation along u (step du) and the grid's across y (step 0.25 m)
    tol = amp * (2 * np.pi / lam) ** 2 * (du**2 + (0.25 * math.sin(phi)) ** 2) / 8 * 1.5
    assert np.max(np.abs(got["z"] - shape(uu, vv))) < tol < 1e-4
    # the slopes of the shape in x, y: d/du along the heading, d/dv across it
    dzdu, dzdv = amp * 2 * np.pi / lam * np.cos(2 * np.pi * uu / lam), cross
    slope_x = dzdu * math.cos(phi) - dzdv * math.sin(phi)
    assert np.max(np.abs(got["dz_dx"] - slope_x)) < 0.01 * amp * 2 * np.pi / lam
    # a cosine bump at heading 0 from x = 3 m: its top at x = 3 + L/2 on both tracks
    ub = np.arange(0, 8.0 + 1e-9, 0.02)
    bump = np.where((ub >= 2) & (ub <= 2.5), 0.05 * (1 - np.cos(2 * np.pi * (ub - 2) / 0.5)) / 2, 0.0)
    road = ve.read_road(write_crg(tmp_path / "bump.crg", np.tile(bump[:, None], (1, 5)), 0.02,
                                  np.linspace(-1.0, 1.0, 5), (1.0, 0.0)))  # fmt: skip
    top = road.at(np.array([3.25, 3.25, 2.9, 4.0]), np.array([0.7, -0.7, 0.0, 0.0]))["z"]
    assert top == pytest.approx([0.05, 0.05, 0.0, 0.0], abs=1e-6)


def test_a_scenario_names_a_crg_file_beside_it_and_the_shipped_road_by_its_name(tmp_path):
    write_crg(tmp_path / "flat.crg", np.zeros((11, 3)), 1.0, [-1.0, 0.0, 1.0])
    sc = tmp_path / "s.toml"
    sc.write_text('[scenario]\nduration = 1.0\n\n[road]\nkind = "crg"\nfile = "flat.crg"\nmu = 0.7\n')
    road = ve.load_scenario(sc).road
    assert road.kind == "crg" and road.relief and road.at(5.0, 0.0)["mu"] == pytest.approx(0.7)
    shipped = ve.read_road("handmade_straight.crg")  # no such file here: the shipped one
    s = shipped.surface()  # the file's own grid: 1 m along, 0.5 m across, from (0, -1.5) m
    assert (s.x0, s.dx, s.y0, s.dy) == pytest.approx((0.0, 1.0, -1.5, 0.5))
    coarse = ve.Road.of(kind="crg", file="handmade_straight.crg", step=0.25).surface()
    assert (coarse.dx, coarse.dy) == pytest.approx((0.25, 0.25))


def test_a_road_high_above_the_datum_reads_as_heights_above_its_start(tmp_path):
    path = write_crg(tmp_path / "high.crg", np.full((11, 3), 0.01), 1.0, [-1.0, 0.0, 1.0], (3.0, 1.0), 0.2)
    path.write_text(path.read_text().replace("REFERENCE_LINE_START_U = 0.0", "REFERENCE_LINE_START_U = 0.0\n"
                                             "REFERENCE_LINE_START_Z = 300.0"))  # fmt: skip
    with pycrg.DataSet.open(path, apply_modifiers=False) as ds:
        assert ds.grid().ref_z[0] == 300.0
    road = ve.read_road(path)
    x, y = 3.0 + 5.0 * math.cos(0.2), 1.0 + 5.0 * math.sin(0.2)  # 5 m along the reference line
    assert road.at(x, y)["z"] == pytest.approx(0.01, abs=1e-6)


def test_the_missing_values_at_the_border_are_filled_from_their_cross_section():
    with open_dataset(SAMPLE) as ds:
        z = ds.grid().z
    assert np.all(np.isfinite(z))
    # rows 7 and 8 (u = 7, 8 m) miss their outermost values: the last valid ones of the row hold
    assert z[7, 0] == pytest.approx(z[7, 1]) and z[7, 6] == pytest.approx(z[7, 5])


def test_bad_files_give_one_line_naming_the_file_and_what_is_wrong(tmp_path):
    cases = {}
    garbage = tmp_path / "garbage.crg"
    garbage.write_text("this is not a road\n")
    cases[garbage] = "not a readable OpenCRG file"
    heads = np.linspace(0.0, 0.2, 20)  # turning left by 0.2 rad over 20 m
    curved = write_crg(tmp_path / "curved.crg", np.zeros((21, 3)), 1.0, [-1.0, 0.0, 1.0], headings=heads)
    cases[curved] = "reference line curves"
    hole = tmp_path / "hole.crg"
    write_crg(hole, np.zeros((11, 3)), 1.0, [-1.0, 0.0, 1.0], mods=["GRID_NAN_MODE = 0"])  # NaNs kept
    text = hole.read_text().splitlines()
    i = text.index("$$$$") + 6
    text[i] = text[i][:20] + "*missing*".rjust(20) + text[i][40:]  # a missing value on the reference line
    hole.write_text("\n".join(text) + "\n")
    cases[hole] = "no height at x = "
    for path, what in cases.items():
        with pytest.raises(ParameterError) as err:
            ve.read_road(path)
        msg = str(err.value)
        assert str(path) in msg and what in msg and "\n" not in msg, msg
    with pytest.raises(ParameterError, match=r"no such file 'nowhere\.crg' \(shipped roads: handmade_straight"):
        ve.read_road("nowhere.crg")
    with pytest.raises(ParameterError, match=r"grid points over the road's 22 x 3 m; give a larger step"):
        ve.Road.of(kind="crg", file=str(SAMPLE), step=0.001)
    with pytest.raises(ParameterError, match=r"crg road: step must be > 0"):
        ve.Road.of(kind="crg", file=str(SAMPLE), step=0.0)


SCENARIO = """
[scenario]
name = "crg-run"
duration = 2.2
output_step = 0.01
initial_speed = 12.0

[inputs]
gear = 3
"""


def test_a_hop_car_runs_over_the_shipped_road_from_the_command_line(tmp_path):
    from vehicle_eom.runtime.app.cli import main

    sc = tmp_path / "s.toml"
    sc.write_text(SCENARIO)
    out = tmp_path / "run"
    assert main(["simulate", "--scenario", str(sc), "--road", str(SAMPLE), "--variant", "a1-mf-hop", "--out",
                 str(out), "--interpreted", "--no-plots"]) == 0  # fmt: skip
    with open(out / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    col = {k: np.array([float(r[k]) for r in rows]) for k in ("t", "x_c", "z_road1", "z_road3", "z_u1", "N1")}
    road = ve.read_road(SAMPLE)
    assert col["x_c"][-1] > 22.0  # the whole car crossed the 22 m road
    # the heights under the front-left wheel are the road's at its contact point (roll and pitch aside)
    assert 0.005 < np.max(np.abs(col["z_road1"])) < 0.04 and np.max(np.abs(col["z_road3"])) > 0.005
    assert np.ptp(col["z_u1"]) > 0.003  # the wheel carrier follows the bumps
    assert np.all(col["N1"] > 0)
    assert road.relief
