"""ISO 2631-1 weightings against the standard's table of weighting factors, r.m.s. and VDV against hand values."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_eom.runtime.road import iso2631

# ISO 2631-1:1997 Table 3: weighting factors x 1000 at one-third-octave centre frequencies (Hz)
TABLE_WK = {0.5: 418, 0.63: 459, 0.8: 477, 1.0: 482, 1.25: 484, 1.6: 494, 2.0: 531, 2.5: 631, 3.15: 804,
            4.0: 967, 5.0: 1039, 6.3: 1054, 8.0: 1036, 10.0: 988, 12.5: 902, 16.0: 768, 20.0: 636, 25.0: 513,
            31.5: 405, 40.0: 314, 50.0: 246, 63.0: 186, 80.0: 132}  # fmt: skip
TABLE_WD = {0.5: 853, 0.63: 944, 0.8: 992, 1.0: 1011, 1.25: 1008, 1.6: 968, 2.0: 890, 2.5: 776, 3.15: 642,
            4.0: 512, 5.0: 409, 6.3: 323, 8.0: 253, 10.0: 212, 12.5: 161, 16.0: 125, 20.0: 100, 25.0: 80.0,
            31.5: 63.2, 40.0: 50.0}  # fmt: skip (above 40 Hz: values not typed in, not known for sure)


@pytest.mark.parametrize("name, table", [("Wk", TABLE_WK), ("Wd", TABLE_WD)])
def test_gain_matches_the_standards_table_within_half_a_db(name, table):
    f = np.array(list(table))
    want = np.array(list(table.values())) / 1000
    db = 20 * np.log10(iso2631.gain(name, f) / want)
    assert np.max(np.abs(db)) < 0.5, dict(zip(f, np.round(db, 2)))


@pytest.mark.parametrize("name, f", [("Wk", 1.0), ("Wk", 6.3), ("Wd", 2.0)])
def test_weighted_rms_and_vdv_of_a_sine(name, f):
    fs, T, A = 1000.0, 60.0, 0.8
    t = np.arange(0, T, 1 / fs)
    a = A * np.sin(2 * np.pi * f * t)
    g = float(iso2631.gain(name, f))
    aw = iso2631.weight(a, fs, name)
    steady = aw[t >= 20.0]  # after the band-limit's transient
    assert np.sqrt(np.mean(steady**2)) == pytest.approx(A * g / np.sqrt(2), rel=0.01)
    # a sine of amplitude B over T: rms B / sqrt(2), VDV (3 B^4 T / 8)^(1/4)
    assert iso2631.weighted_rms(a, fs, name) == pytest.approx(A * g / np.sqrt(2), rel=0.02)
    assert iso2631.vdv(a, fs, name) == pytest.approx((3 * (A * g) ** 4 * T / 8) ** 0.25, rel=0.02)
