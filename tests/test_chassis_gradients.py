"""KPI gradients through the chassis controllers (IDAS adjoints) against central differences of
the procedure itself: the ABS stop's distance and a step steer's yaw-rate gain with ESC acting."""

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


def test_an_esc_kpi_gradient_matches_central_differences():
    """Step steer to 4 m/s^2 with ESC acting through the whole steady state (dead band 0.002
    rad/s: a steady brake intervention of some 700 N*m): d(yaw_rate_gain)/d(mu, m, esc_k_yaw)
    within 1 % (the search of the step's amplitude included). The sine with dwell's ratio is
    not used here: with ESC its yaw-rate peak can sit on an intervention's onset, a kink, where
    the sampled peak's derivative is not the KPI's."""

    def run(params):
        return ve.procedures.step_steer(esc=True, params={"esc_deadband": 0.002, **params})

    base = run({})
    sol = base.runs[list(base.runs)[-1]]
    assert max(float(abs(sol[f"M_b_ctrl{i}"]).max()) for i in (1, 2, 3, 4)) > 100.0  # the ESC acts
    g = PROCEDURES["step-steer"].gradients(base, free=["mu", "m", "esc_k_yaw"], kpis=["yaw_rate_gain"])
    P = base.data["car"].values
    for name in ("mu", "m", "esc_k_yaw"):
        cd = _central("yaw_rate_gain", run, P, name, 1e-3)
        assert g["yaw_rate_gain"]["gradient"][name] == pytest.approx(cd, rel=0.01), name


def test_optimise_tunes_a_controller_parameter_by_its_gradient():
    """abs_slip moved from the tyre's peak slip until the stop at 12 m/s^2 of demand is 46 m long."""
    from vehicle_eom.runtime.studies.optimise import optimise

    res = optimise("braking", {"stopping_distance": 46.0}, ["abs_slip"], {"abs_slip": (0.05, 0.3)}, abs=True,
                   settings={"deceleration": 12.0}, max_evaluations=12, progress=None)  # fmt: skip
    assert res.success and res.kpis["stopping_distance"] == pytest.approx(46.0, abs=0.05)
    assert res.optimum["abs_slip"] < res.start["abs_slip"]  # a lower target slip: less force, a longer stop
