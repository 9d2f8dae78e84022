"""A road's cost (runtime/road/compose.py, surface.py): composed in MX, its look-ups read the data in
place; the composed functions equal the car's own with the road under each wheel; two roads of a
size class share one graph and one compiled library."""

from __future__ import annotations

import re

import numpy as np
import pytest

from vehicle_eom.runtime.road.kinds import ISO8608, Bump


def _state(model, rng):
    x = np.zeros(model.nx)
    names = model.state_names
    x[names.index("x_c")], x[names.index("y_c")], x[names.index("psi")] = 37.3, 0.21, 0.07
    x[names.index("x_c_dot")] = 20.0
    for n in names:
        if n.startswith("z_w") or n in ("z_c", "theta", "phi"):
            x[names.index(n)] = 0.01 * rng.standard_normal()
    return x


@pytest.mark.parametrize("road", [ISO8608(class_="C", length=120.0, seed=3), Bump(height=0.05, length=0.4,
                                                                                 position=39.0, track="left")])
def test_a_composed_road_model_equals_the_car_with_the_road_under_each_wheel(road):
    """The MX composition's residual and outputs against the car's own SX functions fed with the road's
    height and slopes from `Surface.at` (numpy) at the contact points computed here, to 1e-12."""
    import vehicle_eom as ve
    from vehicle_eom.runtime.road.compose import road_model, road_parameters

    car = ve.load_model("a1-mf-hop")
    m = road_model(car, road)
    assert m.dae.is_a("MXFunction") and car.dae.is_a("SXFunction")
    rng = np.random.default_rng(5)
    x, z = _state(m, rng), 0.1 * rng.standard_normal(m.nz)
    u = 0.1 * rng.standard_normal(len(m.input_names))
    p = m.pack_parameters(road_parameters(road))
    P = car.defaults()
    X = dict(zip(m.state_names, x))
    c, s = np.cos(X["psi"]), np.sin(X["psi"])
    corners = ((P["a"], P["t_f"] / 2), (P["a"], -P["t_f"] / 2), (-P["b"], P["t_r"] / 2), (-P["b"], -P["t_r"] / 2))
    U = dict(zip(m.input_names, u))
    heights = []
    for i, (lx, ly) in enumerate(corners, 1):
        r = road.at(X["x_c"] + c * lx - s * ly, X["y_c"] + s * lx + c * ly)
        U |= {f"z_road{i}": float(r["z"]), f"sx_road{i}": float(r["dz_dx"]), f"sy_road{i}": float(r["dz_dy"])}
        heights.append(float(r["z"]))
    uc = np.array([U[n] for n in car.input_names])
    pc = car.pack_parameters({})
    ode, alg = (np.array(v).ravel() for v in m.dae(0.3, x, z, u, p))
    ode_ref, alg_ref = (np.array(v).ravel() for v in car.dae(0.3, x, z, uc, pc))
    assert np.all(np.isfinite(ode_ref)) and np.all(np.isfinite(alg_ref))
    np.testing.assert_allclose(ode, ode_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(alg, alg_ref, rtol=1e-12, atol=1e-12)
    y = np.array(m.outputs(0.3, x, z, u, p)).ravel()
    y_ref = np.array(car.outputs(0.3, x, z, uc, pc)).ravel()
    np.testing.assert_allclose(y[: len(y_ref)], y_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose([y[m.output_names.index(f"z_road{i}")] for i in range(1, 5)], heights, atol=1e-12)


def test_the_data_are_only_what_the_road_needs():
    """A profile on both tracks: two rows across, no friction block, less than 1/4 padding along x."""
    from vehicle_eom.runtime.road.surface import HEAD, size_class

    s = ISO8608(class_="C", length=1000.0, seed=1).surface()
    nx, ny = s.shape
    assert ny == 2 and not s.friction
    nc = s.key()[0]
    assert nx <= nc < 1.25 * nx
    assert len(s.data()) == HEAD + (nc + 2) * ny
    assert [size_class(n) for n in (4, 256, 257, 20001, 32768)] == [256, 256, 320, 20480, 32768]


def _closed_loop_run_dae(road):
    from vehicle_eom.runtime.driver import ClosedLoop
    from vehicle_eom.runtime.driver.paths import Straight
    from vehicle_eom.runtime.integrate.functions import run_dae
    from vehicle_eom.runtime.procedures.common import vehicle

    car = vehicle(variant="a1-mf-hop", compiled=False, road=road)
    sim, p = car.simulator(ClosedLoop(path=Straight(), speed_control=True), 0.01)
    return sim.model, run_dae(sim.model), p


def test_two_random_profiles_of_one_size_class_give_one_run_dae_without_copies_of_the_data():
    """The compiled library's key is a sha256 of the run DAE's serialised graph (compiled.py): two
    profiles of one size class give one graph; its generated C reads the data in place (no loop
    over the data's length outside the look-ups)."""
    import casadi as ca

    a, b = ISO8608(class_="C", length=210.0, seed=1), ISO8608(class_="D", length=230.0, seed=2)
    assert a.surface().shape != b.surface().shape and a.key() == b.key()
    ma, fa, pa = _closed_loop_run_dae(a)
    mb, fb, pb = _closed_loop_run_dae(b)
    assert fa.serialize() == fb.serialize() and not np.array_equal(pa, pb)
    n_data = len(a.surface().data())
    assert n_data > 8000
    code = ca.CodeGenerator("road_cost_check.c", {"with_header": False})
    code.add(fa)
    text = code.dump()
    reads = copies = 0
    for line in text.splitlines():
        if "? wr" in line and "casadi_nan" in line:  # a look-up: one value read at a computed index
            reads += 1
        elif "casadi_copy(" in line or line.lstrip().startswith("for ("):
            copies += 1
            assert max(map(int, re.findall(r"\b\d+\b", line)), default=0) < 1000, line  # no copy of the data
    assert reads >= 8 and copies > 0  # the look-up function (called per wheel) reads 8 coefficients


@pytest.mark.slow
def test_a_second_road_of_a_size_class_compiles_nothing():
    """Two 1 km class C profiles (the ride of `vehicle-eom bench road`): the second's compiled run DAE
    is the first's library, and no library is built for it."""
    from vehicle_eom.runtime.integrate.compiled import cache_dir
    from vehicle_eom.runtime.integrate.functions import ModelFunctions

    libraries = []
    for seed in (1, 2):
        model, _, _ = _closed_loop_run_dae(ISO8608(class_="C", length=1020.0, seed=seed, start=-5.0))
        before = set(cache_dir().glob("*.so"))
        fns = ModelFunctions(model, compiled=True)
        assert fns.dae().is_a("External"), fns.compile_message
        libraries.append((fns.compile_message, set(cache_dir().glob("*.so")) - before))
    assert libraries[0][0] == libraries[1][0]  # "compiled model <the same library>"
    assert libraries[1][1] == set()
