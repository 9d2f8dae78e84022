"""Unit tests of runtime/studies/reference.py: rankings list the parameters at zero apart,
and every score is signed."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from vehicle_eom.runtime.studies.gradient import GradientResult
from vehicle_eom.runtime.studies.reference import SIGNED, bar_rows, draw_bars, ranked_apart
from vehicle_eom.runtime.studies.sensitivity import SensitivityResult, ranking, ranking_at_zero


def test_a_parameter_at_zero_with_the_largest_score_does_not_lead():
    scores = {"b4": 7.7, "m": -0.5, "a2": 0.57, "k_arb_f": -1e-4}
    ranked, apart = ranked_apart(scores, {"b4": 2.5e-9, "k_arb_f": 5e4})
    assert ranked == [("a2", 0.57), ("m", -0.5)]  # by |score|, signs kept
    assert apart == [("b4", 7.7), ("k_arb_f", -1e-4)]
    rows, n_plain = bar_rows(scores, {"b4": 2.5e-9, "k_arb_f": 5e4}, top=3)
    assert n_plain == 1 and [k for k, _ in rows] == ["a2", "b4", "k_arb_f"]  # room kept for the apart ones


def test_sensitivity_scores_are_signed_and_zero_parameters_ranked_apart():
    t = np.linspace(0.0, 1.0, 11)
    S = np.column_stack([-0.4 * np.ones_like(t), 0.2 * np.ones_like(t), 9.0 * t, 0.3 - t])
    res = SensitivityResult(t=t, names=["m", "mu", "b4", "i_s"], y={"v": 1 + t}, dy_dp={"v": S}, S={"v": S},
                            method="forward", reference={"b4": (2.5e-9, "map scale")})  # fmt: skip
    top = ranking(res, "v")
    assert [n for n, _ in top] == ["m", "i_s", "mu"] and top[0][1] == pytest.approx(-0.4)
    # i_s: mean |0.3 - t| over [0, 1] is 0.29, with the sign of S where |S| is largest (t = 1: -0.7)
    assert top[1][1] == pytest.approx(-0.29, abs=0.01)
    assert ranking_at_zero(res, "v") == [("b4", pytest.approx(4.5))]
    assert ranking(res, "v", times=[0.0])[0] == ("m", pytest.approx(-0.4))  # at t = 0 b4 has S = 0 anyway
    text = repr(res)
    assert SIGNED in text and "m -0.4" in text and "at zero: b4* 4.5" in text
    assert text.index("m -0.4") < text.index("b4* 4.5")


def test_gradient_result_ranks_and_draws_the_parameters_at_zero_apart():
    normalised = {"v@10": {"m": -0.497, "a2": 0.826, "b4": 2.46}}
    g = GradientResult(["v@10"], ["m", "a2", "b4"], {"v@10": 13.0}, normalised, normalised, "adjoint", 0.1,
                       reference={"b4": 2.46e-9})  # fmt: skip
    assert g.ranking("v@10") == [("a2", 0.826), ("m", -0.497)] and g.ranking_at_zero("v@10") == [("b4", 2.46)]
    assert "largest (p/y) dy/dp: a2 +0.826" in repr(g)
    with pytest.raises(KeyError, match="results: v@10"):
        g.ranking("v@5")
    fig = Figure()
    ax = fig.subplots()
    assert draw_bars(ax, normalised["v@10"], g.reference)
    labels = [tk.get_text() for tk in ax.get_yticklabels()]
    assert labels == ["b4 *", "m", "a2"]  # bottom up: the parameter at zero below the line
    assert ax.get_xlim()[1] < 2.46  # the axis is that of the parameters normalised by their own value
    assert any(t.get_text().strip() == "2.46" for t in ax.texts)  # the cut bar's value is written
