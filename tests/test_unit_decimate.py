"""Figures draw long runs decimated (runtime/reports/plots.py, `decimated`): at most about MAX_POINTS
points per line, with every bucket's extremes, so a figure stays cheaper than a fine-stepped run."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_eom.runtime.reports import plots
from vehicle_eom.runtime.reports.plots import MAX_POINTS, decimated, overview_figure


@pytest.mark.parametrize("n", [10, MAX_POINTS, MAX_POINTS + 1, 123457])
def test_decimated_keeps_order_ends_and_extremes(n):
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 10.0, n)
    y = np.sin(t) + 0.01 * rng.normal(size=n)
    spike = n // 3
    y[spike] = 50.0  # a single-sample peak must survive
    xd, yd = decimated(t, y)
    assert len(xd) <= max(n if n <= MAX_POINTS else 0, MAX_POINTS)
    assert np.all(np.diff(xd) > 0) and xd[0] == t[0] and xd[-1] == t[-1]
    assert yd.max() == 50.0 and yd.min() == y.min()
    assert set(xd) <= set(t)  # points of the run, never interpolated ones


def test_decimated_keeps_gaps_and_both_coordinates_of_a_path():
    n = 50000
    s = np.linspace(0, 2 * np.pi, n)
    x, y = np.cos(s), np.sin(3 * s)
    y[1000:1010] = np.nan
    xd, yd = decimated(x, y)
    assert len(xd) <= MAX_POINTS + 10
    assert np.isnan(yd).sum() == 10
    assert xd.min() == x.min() and xd.max() == x.max() and np.nanmax(yd) == np.nanmax(y)


class _Run:
    """A run of ``n`` output times with every column the overview draws (synthetic)."""

    def __init__(self, n):
        self.t = np.linspace(0.0, 100.0, n)
        self._rng = np.random.default_rng(0)

    def __getitem__(self, name):
        if name == "gear":
            return np.minimum(1 + self.t // 25, 4)
        return np.sin(self.t * (1 + hash(name) % 7)) + self._rng.normal(0, 0.01, len(self.t))


def test_the_overview_draws_at_most_max_points_per_line_with_units_and_legends_off_the_data():
    fig = overview_figure(_Run(200001), "long")
    lines = [line for ax in fig.axes for line in ax.get_lines()]
    assert len(lines) >= 30 and max(len(line.get_xdata()) for line in lines) <= MAX_POINTS
    for ax in fig.axes:
        assert "[" in ax.get_ylabel() and (ax.get_xlabel() == "" or "[" in ax.get_xlabel())
        legend = ax.get_legend()
        if legend is not None:  # under the axes: anchored below their bottom edge
            assert legend.get_bbox_to_anchor().transformed(ax.transAxes.inverted()).y1 < 0


def test_figures_of_short_runs_are_drawn_as_they_are(monkeypatch):
    fig = overview_figure(_Run(501))
    assert {len(line.get_xdata()) for ax in fig.axes for line in ax.get_lines()} == {501}
    assert plots.MAX_POINTS >= 1000
