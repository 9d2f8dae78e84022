"""KPI gradients through the chassis controllers (IDAS adjoints) against central differences of
the procedure itself: the ABS stop's distance and the ESC's sine-with-dwell yaw-rate ratio."""

from __future__ import annotations

import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.procedures.record import PROCEDURES

pytestmark = pytest.mark.slow


def _central(kpi, run, P, name, rel):
    h = rel * P[name]
    return (run({name: P[name] + h}).kpis[kpi] - run({name: P[name] - h}).kpis[kpi]) / (2 * h)


def test_the_abs_stops_gradient_matches_central_differences():
    """Braking at mu g with ABS: dS/d(mu, m, abs_slip) within 1 % (steps of 1 %: a smaller one moves
    the stop by less than the integration's own noise)."""
    dec = 0.9 * 9.81

    def run(params):
        return ve.procedures.braking(deceleration=dec, abs=True, params=params)

    base = run({})
    g = PROCEDURES["braking"].gradients(base, free=["mu", "m", "abs_slip"])["stopping_distance"]["gradient"]
    P = base.data["car"].values
    for name in ("mu", "m", "abs_slip"):
        assert g[name] == pytest.approx(_central("stopping_distance", run, P, name, 1e-2), rel=0.01), name


def test_the_esc_sine_with_dwell_gradient_matches_central_differences():
    """The BMW 320i with ESC, the series up to 4.5 A (its worst run is the 4.5 A one, where the ESC
    acts): d(yaw_rate_ratio_1s)/d(mu, m, esc_k_yaw) within 1 %, A held."""
    src = [ve.procedures.published_vehicle()]
    first = ve.procedures.sine_with_dwell(esc=True, max_factor=4.5, params=src)
    A = first.kpis["steering_angle_0_3g_deg"]

    def run(params):
        return ve.procedures.sine_with_dwell(esc=True, max_factor=4.5, steering_angle_0_3g_deg=A,
                                             params=src + [params])  # fmt: skip

    base = run({})
    assert base.kpis["yaw_rate_ratio_1s"] > 0.05  # the ESC shapes this run's yaw rate
    g = PROCEDURES["sine-with-dwell"].gradients(base, free=["mu", "m", "esc_k_yaw"])["yaw_rate_ratio_1s"]["gradient"]
    P = base.data["car"].values
    for name in ("mu", "m", "esc_k_yaw"):
        assert g[name] == pytest.approx(_central("yaw_rate_ratio_1s", run, P, name, 1e-3), rel=0.01), name
