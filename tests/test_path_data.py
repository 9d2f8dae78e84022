"""A driver path's geometry is data: one graph (one compiled library) serves every path of a kind."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

from vehicle_eom.runtime.choice import ModelCache
from vehicle_eom.runtime.driver import ClosedLoop, closed_loop_model
from vehicle_eom.runtime.driver.paths import Circle, LaneChange, ObstacleAvoidance, Straight, Table
from vehicle_eom.runtime.integrate.functions import run_dae

PAIRS = [
    (Circle(50.0), Circle(-120.0)),
    (LaneChange(width=1.8), LaneChange(width=2.2, lead=35.0)),
    (ObstacleAvoidance(width=1.9), ObstacleAvoidance(width=2.1, lead=10.0)),
    (Straight(0.0), Straight(2.5)),
    (Table((0.0, 10.0, 20.0, 30.0), (0.0, 0.0, 1.0, 2.0)), Table((0.0, 5.0, 30.0, 60.0, 90.0), (0, 1, -1, 3, 0))),
]


@dataclass(frozen=True)
class BakedCircle(Circle):
    """A circle whose radius is a constant of the graph (how paths were composed before they were data)."""

    kind = "baked-circle"

    def parameters(self):
        return {}

    def key(self):
        return (self.kind, self.radius)  # the radius is in the graph

    def geometry(self, x, y, q):
        R = float(self.radius)
        d = ca.sqrt(x**2 + (y - R) ** 2)
        return np.sign(R) * (abs(R) - d), (1.0 / R) + 0 * x


@pytest.mark.parametrize("one, two", PAIRS, ids=[p[0].kind for p in PAIRS])
def test_two_paths_of_a_kind_compose_one_graph(model, one, two):
    graphs = [run_dae(closed_loop_model(model, ClosedLoop(path=p, speed_control=True))).serialize()
              for p in (one, two)]  # fmt: skip
    assert graphs[0] == graphs[1]
    assert one.parameters() != two.parameters()
    cache = ModelCache()
    cm = cache.closed_loop(model, ClosedLoop(path=one))
    assert cache.closed_loop(model, ClosedLoop(path=two)) is cm
    assert set(one.parameters()) <= set(cm.parameter_names)


def test_the_composed_rows_follow_the_path_parameters(model):
    """The driver's rows with the path's numbers as parameters equal those of the path baked in."""
    loop = ClosedLoop(path=Circle(60.0), speed_control=True)
    cm = closed_loop_model(model, loop)
    rng = np.random.default_rng(3)
    x = np.zeros(cm.nx)
    x[cm.state_names.index("x_c")], x[cm.state_names.index("y_c")] = 12.0, 3.0
    x[cm.state_names.index("psi")] = 0.2
    x[cm.state_names.index("x_c_dot")] = 15.0
    z, u = 0.1 * rng.standard_normal(cm.nz), np.zeros(len(cm.input_names))
    for radius in (40.0, -75.0):
        baked = closed_loop_model(model, ClosedLoop(path=BakedCircle(radius), speed_control=True))
        p = cm.pack_parameters(Circle(radius).parameters())
        pb = baked.pack_parameters({})
        ode = np.asarray(cm.dae(0.0, x, z, u, p)[0]).ravel()
        ode_b = np.asarray(baked.dae(0.0, x, z, u, pb)[0]).ravel()
        assert np.allclose(ode, ode_b, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_two_circles_and_two_lane_changes_run_on_one_compiled_library(tmp_path, monkeypatch):
    """Compiled runs of two circles and two lane changes: one library per kind; results as with the
    radius baked into the graph (interpreted) within the integration tolerance."""
    from vehicle_eom.runtime.driver import gear_for_speed
    from vehicle_eom.runtime.inputs.maneuvers import Constant
    from vehicle_eom.runtime.procedures import common

    monkeypatch.setenv("VEHICLE_EOM_CACHE", str(tmp_path / "cache"))
    cache = ModelCache()
    car = common.vehicle(compiled=True)
    car.cache = cache
    P = car.values
    v = 15.0
    inputs = {"gear": Constant(gear_for_speed(P, v)), "v_ref": Constant(v)}

    def libraries():
        return sorted(p.name for p in (tmp_path / "cache").glob("*.so"))

    def kind_runs(paths):
        sols, counts = [], []
        for path in paths:
            sols.append(common.run(car, ClosedLoop(path=path), inputs, 4.0, v, dt=0.05))
            counts.append(len(libraries()))
        return sols, counts

    circles, counts = kind_runs([Circle(40.0), Circle(90.0)])
    assert counts[0] == counts[1] > 0  # the second circle compiled nothing
    before = len(libraries())
    lanes, counts = kind_runs([LaneChange(width=1.8, lead=5.0), LaneChange(width=2.2, lead=8.0)])
    assert counts[0] == counts[1] > before
    assert abs(circles[0]["yaw_rate"][-1] - circles[1]["yaw_rate"][-1]) > 0.05  # different paths, different runs
    assert np.max(np.abs(lanes[0]["e_path"] - lanes[1]["e_path"])) > 1e-3
    # against the radius baked in, run interpreted
    ref = common.vehicle(compiled=False)
    ref.cache = cache
    for radius, sol in zip((40.0, 90.0), circles):
        baked = common.run(ref, ClosedLoop(path=BakedCircle(radius)), inputs, 4.0, v, dt=0.05)
        for name in ("yaw_rate", "e_path", "delta_sw"):
            scale = max(np.max(np.abs(baked[name])), 1e-3)
            assert np.max(np.abs(sol[name] - baked[name])) <= 1e-3 * scale, name
