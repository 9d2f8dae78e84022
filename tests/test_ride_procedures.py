"""The ride and bump procedures (runtime/procedures/ride.py) and their records."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.procedures import PROCEDURES, bump, ride


def test_the_records_list_the_ride_kpis_and_the_options():
    for name in ("ride", "bump"):
        record = PROCEDURES[name]
        assert {"aw_z", "vdv_z", "dlc1", "N_min4", "travel_rms1", "travel_peak4"} <= set(record.kpis)
        assert record.differentiated == tuple(record.kpis) and not record.not_differentiable
    assert [o.flag for o in PROCEDURES["ride"].options] == ["class", "speed", "length"]
    assert PROCEDURES["ride"].options[0].type is str


def test_bad_settings_name_the_option():
    with pytest.raises(ParameterError, match="road_class.*ISO 8608 class"):
        ride(road_class="Z")
    with pytest.raises(ParameterError, match="--length 30 m lasts"):
        ride(length=30.0)


def test_a_bump_under_the_hop_car_lifts_its_wheels_and_shakes_the_seat(tmp_path):
    res = bump(height=0.05, length=0.5, speed_kmh=30.0, variant="a1-mf-hop", compiled=False, out=tmp_path)
    k, sol = res.kpis, res.runs["bump"]
    static = float(np.mean(sol["N1"][sol.t < 1.0]))
    assert np.max(sol["z_road1"]) == pytest.approx(0.05, abs=1e-3) and np.max(sol["z_road3"]) == pytest.approx(
        0.05, abs=1e-3)  # fmt: skip
    assert k["N_min1"] < 0.1 * static  # the wheel leaves the road behind the bump
    assert 0.01 < k["travel_peak1"] < 0.05 + 0.02  # the carrier travels, by about the bump's height
    assert k["aw_z"] > 10 * k["aw_y"] > 0  # a bump across both tracks: vertical, barely lateral
    assert {p.name for p in tmp_path.iterdir()} == {"kpis.json", "report.md", "bump.png"}


@pytest.mark.slow
def test_a_rougher_class_scales_the_weighted_rms_by_its_amplitude():
    a = ride(road_class="B", speed_kmh=72.0, length=120.0, variant="a1-mf-hop", compiled=False).kpis
    c = ride(road_class="C", speed_kmh=72.0, length=120.0, variant="a1-mf-hop", compiled=False).kpis
    # the same seed: class C's profile is class B's times 2 (Gd four times), so a near-linear car's r.m.s. doubles
    assert c["aw_z"] / a["aw_z"] == pytest.approx(2.0, rel=0.1)
    assert c["travel_rms1"] / a["travel_rms1"] == pytest.approx(2.0, rel=0.1)


@pytest.mark.slow
def test_the_ride_tolerances_keep_the_kpis_of_the_default_tolerances(monkeypatch):
    """The ride's looser integration (fewer steps a road cell) gives the KPIs of the solver's default."""
    from vehicle_eom.runtime.integrate.options import SolverOptions
    from vehicle_eom.runtime.procedures import comfort

    kwargs = {"road_class": "C", "length": 100.0, "speed_kmh": 72.0, "variant": "a1-mf-hop", "compiled": False}
    loose = ride(**kwargs)
    assert loose.data["tolerances"] == comfort.RIDE_TOLERANCES
    default = SolverOptions()
    assert comfort.RIDE_TOLERANCES[0] >= 10 * default.rtol  # the two runs differ in their tolerances
    monkeypatch.setattr(comfort, "RIDE_TOLERANCES", (default.rtol, default.atol))
    tight = ride(**kwargs)
    for k in ("aw_z", "vdv_z", "dlc1", "dlc3", "N_min1", "travel_rms1", "travel_peak3"):
        assert loose.kpis[k] == pytest.approx(tight.kpis[k], rel=1e-3), k


def test_the_lead_in_fades_the_profile_in_from_the_level_road():
    """The iso8608 road's ``lead_in``: level (0) before and at its start, the raised cosine of the
    same profile over the lead-in, the profile itself after it."""
    from vehicle_eom.runtime.road.kinds import ISO8608

    plain = ISO8608(class_="C", length=100.0, seed=4, start=3.0).surface()
    faded = ISO8608(class_="C", length=100.0, seed=4, start=3.0, lead_in=5.0).surface()
    x = np.array([-2.0, 3.0, 4.0, 5.5, 7.0, 8.0, 20.0, 50.0])
    for y in (0.75, -0.75):
        zp, zf = plain.at(x, np.full_like(x, y))["z"], faded.at(x, np.full_like(x, y))["z"]
        assert np.all(zf[:2] == 0.0) and np.all(np.abs(zp[:2]) > 0)  # the car stands on level ground
        fade = 0.5 * (1 - np.cos(np.pi * np.clip((x - 3.0) / 5.0, 0, 1)))
        np.testing.assert_allclose(zf, zp * fade, atol=2e-4 * np.max(np.abs(zp)))  # spline between the nodes
        np.testing.assert_allclose(zf[-3:], zp[-3:], rtol=1e-9, atol=1e-12)
    with pytest.raises(ParameterError, match="lead_in"):
        ISO8608(length=100.0, lead_in=120.0).surface()


def test_the_ride_starts_on_level_ground_whatever_the_profile():
    """A profile whose first metres twist the car (80 m of class C, seed 1: 2-4 cm between the
    wheels' heights) trims and runs: the car stands before the road's lead-in."""
    res = ride(length=80.0, seed=1, variant="a1-mf-hop", compiled=False)
    sol = res.runs["ride"]
    assert all(abs(sol[f"z_road{i}"][0]) < 1e-12 for i in range(1, 5))
    assert 0.2 < res.kpis["aw_z"] < 2.0 and all(res.kpis[f"N_min{i}"] > 0 for i in range(1, 5))
