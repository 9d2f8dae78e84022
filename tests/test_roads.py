"""Roads (runtime/road/): each kind against an independent answer, and a road composed into the DAE."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_eom.runtime.errors import ParameterError
from vehicle_eom.runtime.road import iso8608, road_from_dict
from vehicle_eom.runtime.road.kinds import Bump, Grade, MuJump, Pothole, Sine, SplitMu, Step


def _octave_bands(n_lo, n_hi):
    centre = 2.0 ** np.arange(-7, 3)  # cycles/m
    return [(c / math.sqrt(2), c * math.sqrt(2)) for c in centre if c / math.sqrt(2) >= n_lo and c * math.sqrt(2)
            <= n_hi]  # fmt: skip


@pytest.mark.parametrize("road_class", ["A", "C", "F"])
def test_iso8608_psd_is_within_10_percent_of_the_class_line_in_every_octave_band(road_class):
    road = road_from_dict({"kind": "iso8608", "class": road_class, "length": 400.0, "seed": 7, "step": 0.05})
    x = np.arange(0.0, 400.0, 0.05)
    for y in (0.75, -0.75):  # left and right tracks, sampled through the road's own spline
        z = road.at(x, np.full_like(x, y))["z"]
        spec = np.fft.rfft(z)
        n = np.fft.rfftfreq(len(z), 0.05)
        periodogram = 2 * np.abs(spec) ** 2 * 0.05 / len(z)  # one-sided PSD, m^3
        for lo, hi in _octave_bands(1 / 100, 1 / 0.3):
            band = (n >= lo) & (n < hi)
            got = np.mean(periodogram[band])
            want = np.mean(iso8608.CLASSES[road_class] * (n[band] / 0.1) ** -2)
            assert abs(got / want - 1) < 0.10, (road_class, y, lo, got / want)


def test_iso8608_same_seed_same_road_and_coherence():
    a = iso8608.profiles("C", 200.0, 0.05, 3)
    b = iso8608.profiles("C", 200.0, 0.05, 3)
    c = iso8608.profiles("C", 200.0, 0.05, 4)
    assert all(np.array_equal(u, v) for u, v in zip(a, b))
    assert not np.array_equal(a[1], c[1])
    _, left, right = iso8608.profiles("C", 2000.0, 0.05, 3, coherence=0.6)
    assert np.corrcoef(left, right)[0, 1] == pytest.approx(0.6, abs=0.05)
    _, left, right = iso8608.profiles("C", 2000.0, 0.05, 3)
    assert abs(np.corrcoef(left, right)[0, 1]) < 0.1


def test_obstacles_against_their_formulas_and_tracks():
    x = np.linspace(9.0, 12.0, 301)
    bump = Bump(height=0.05, length=0.8, position=10.0, track="left")
    want = np.where((x >= 10) & (x <= 10.8), 0.025 * (1 - np.cos(2 * np.pi * (x - 10) / 0.8)), 0.0)
    assert np.max(np.abs(bump.at(x, 0.75)["z"] - want)) < 2e-4
    assert np.max(np.abs(bump.at(x, -0.75)["z"])) < 1e-12  # the right track is untouched
    hole = Pothole(depth=0.04, length=0.6, position=10.0, track="right")
    assert hole.at(10.3, -0.75)["z"] == pytest.approx(-0.04, abs=1e-4)
    assert abs(hole.at(10.3, 0.75)["z"]) < 1e-12
    step = Step(height=0.05, ramp=0.2, position=10.0)
    assert step.at(11.5, 0.0)["z"] == pytest.approx(0.05, abs=1e-6)
    assert step.at(10.1, 0.0)["z"] == pytest.approx(0.025, abs=5e-4)
    sine = Sine(amplitude=0.01, wavelength=4.0, length=40.0, position=0.0)
    xs = np.linspace(1.0, 39.0, 97)
    r = sine.at(xs, 0.75)
    assert np.max(np.abs(r["z"] - 0.01 * np.sin(2 * np.pi * xs / 4))) < 1e-6
    assert np.max(np.abs(r["dz_dx"] - 0.01 * 2 * np.pi / 4 * np.cos(2 * np.pi * xs / 4))) < 1e-4


def test_friction_maps():
    split = SplitMu(mu_left=0.8, mu_right=0.2, start=5.0, mu_before=1.0)
    assert split.at(50.0, 0.75)["mu"] == pytest.approx(0.8)
    assert split.at(50.0, -0.75)["mu"] == pytest.approx(0.2)
    assert split.at(0.0, -0.75)["mu"] == pytest.approx(1.0)
    jump = MuJump(position=20.0, mu_before=1.0, mu_after=0.3, transition=0.5)
    assert jump.at(19.0, 0.0)["mu"] == pytest.approx(1.0) and jump.at(21.0, 0.0)["mu"] == pytest.approx(0.3)
    patches = road_from_dict({"kind": "friction_map", "mu": 0.9, "step": 0.25,
                              "patches": [{"x": [10, 20], "y": [-1, 1], "mu": 0.2}]})  # fmt: skip
    assert patches.at(15.0, 0.0)["mu"] == pytest.approx(0.2)
    assert patches.at(25.0, 0.0)["mu"] == pytest.approx(0.9)


def test_grade_slopes_and_height_are_the_tables():
    road = Grade(distance=(0.0, 50.0, 100.0), grade=(0.0, 0.1, 0.1), bank=(0.02, 0.02, 0.02))
    r = road.at(np.array([75.0, 90.0]), np.array([1.0, -2.0]))
    assert np.allclose(r["dz_dx"], 0.1, atol=1e-6) and np.allclose(r["dz_dy"], 0.02, atol=1e-12)
    # height: the grade's integral (2.5 m over the ramp, 0.1 per m after) plus bank times y
    assert r["z"][0] == pytest.approx(2.5 + 2.5 + 0.02, abs=1e-3)


def test_road_tables_name_the_bad_key():
    with pytest.raises(ParameterError, match="unknown road kind 'bmup'.*did you mean 'bump'"):
        road_from_dict({"kind": "bmup"})
    with pytest.raises(ParameterError, match="no key 'heigth'"):
        road_from_dict({"kind": "bump", "heigth": 0.1})
    with pytest.raises(ParameterError, match="class must be one of"):
        road_from_dict({"kind": "iso8608", "class": "Z"})
    with pytest.raises(ParameterError, match="track must be one of"):
        road_from_dict({"kind": "bump", "track": "middle"})


def test_a_new_road_of_a_kind_has_the_same_graph():
    from vehicle_eom.runtime.road.surface import surface_function

    a = road_from_dict({"kind": "iso8608", "class": "C", "length": 200.0, "seed": 1})
    b = road_from_dict({"kind": "iso8608", "class": "D", "length": 200.0, "seed": 2})
    assert a.key() == b.key()
    f = surface_function(*a.surface().key())
    assert f.serialize() == surface_function(*b.surface().key()).serialize()
    assert not np.array_equal(a.surface().data(), b.surface().data())  # the data differ, not the graph
    assert Bump(height=0.1, length=2.0).key() == Bump(height=0.03, length=0.3, position=50.0).key()


def test_two_random_profiles_of_one_size_class_share_one_graph_and_the_data_are_not_differentiated():
    """Roads of different lengths in one size class give one run DAE (the compiled library's key is a
    sha256 of its serialised graph, runtime/integrate/compiled.py) whose p-Jacobian has no entry in
    the data's columns; each run's heights are its own road's."""
    import vehicle_eom as ve
    from vehicle_eom.runtime.integrate.functions import run_dae
    from vehicle_eom.runtime.road.compose import road_model, road_parameters
    from vehicle_eom.runtime.road.kinds import ISO8608

    a, b = ISO8608(class_="C", length=210.0, seed=1), ISO8608(class_="D", length=250.0, seed=2)
    assert a.surface().shape != b.surface().shape and a.key() == b.key()
    car = ve.load_model("a1-mf-hop")
    ma, mb = road_model(car, a), road_model(car, b)
    fa, fb = run_dae(ma), run_dae(mb)
    assert fa.serialize() == fb.serialize()
    n_car = len(car.parameter_names) + 1  # and road_mu_nominal
    assert ma.parameter_names[n_car] == "road_0"
    for k in (0, 1):  # ode and alg of the run DAE (t, x, z, p, u) with respect to p
        assert not any(c >= n_car for c in fa.sparsity_jac(3, k).get_col())
    J = ma.jac_dae.sparsity_out(2)
    assert J.shape[1] == len(ma.parameter_names) and not any(c >= n_car for c in J.get_col())
    assert J.nnz() > 0  # the car's parameters are differentiated
    for road, m in ((a, ma), (b, mb)):
        p = m.pack_parameters(road_parameters(road))
        x = np.zeros(m.nx)
        x[m.state_names.index("x_c")] = 37.3
        y = np.array(m.outputs(0.0, x, np.zeros(m.nz), np.zeros(len(m.input_names)), p)).ravel()
        P = m.defaults()
        z_fl = y[m.output_names.index("z_road1")]
        assert z_fl == pytest.approx(float(road.at(37.3 + P["a"], P["t_f"] / 2)["z"]), abs=1e-12)


def _run(model, inputs, p, duration=3.0, step=0.05):
    from vehicle_eom.runtime.integrate import SolverOptions, make_simulator

    sim = make_simulator(model, SolverOptions(compiled=False))
    return sim.run(inputs=inputs, parameters=p, duration=duration, output_step=step, initial_speed=10.0)


def test_a_constant_grade_and_bank_equal_the_plane_slopes_run(model):
    from vehicle_eom.runtime.inputs.maneuvers import Constant, Step
    from vehicle_eom.runtime.road.compose import road_model, road_parameters

    ax, ay = 0.03, -0.02  # alpha positive downhill: grade -tan(alpha)
    road = Grade(distance=(-50.0, 200.0), grade=(-math.tan(ax),) * 2, bank=(-math.tan(ay),) * 2)
    rm = road_model(model, road)
    inputs = {"gear": Constant(2), "delta_sw": Step(0.5, 0.0, 0.5), "phi_p": Constant(0.1)}
    a = _run(model, inputs, model.pack_parameters({"alpha_x": ax, "alpha_y": ay}))
    b = _run(rm, inputs, rm.pack_parameters(road_parameters(road)))
    for name in ("x_c", "y_c", "psi", "phi", "theta"):
        assert np.max(np.abs(a.state(name) - b.state(name))) <= 1e-9 * max(1.0, np.max(np.abs(a.state(name))))
    flat = _run(model, inputs, model.pack_parameters({}))
    assert np.max(np.abs(flat.state("x_c") - a.state("x_c"))) > 1e-3  # the slopes matter


def test_split_mu_road_drives_the_friction_factors(model):
    """The road's friction under each wheel equals the run with the factor inputs set by hand
    (mu_road / mu of the left and right wheels)."""
    from vehicle_eom.runtime.inputs.maneuvers import Constant, Step
    from vehicle_eom.runtime.road.compose import road_model, road_parameters

    mu = float(dict(zip(model.parameter_names, model.pack_parameters({})))["mu"])
    road = SplitMu(mu_left=0.8, mu_right=0.3)
    rm = road_model(model, road)
    assert "mu_fl" not in rm.input_names
    inputs = {"gear": Constant(2), "M_b": Step(0.2, 0.0, 1500.0)}
    b = _run(rm, inputs, rm.pack_parameters(road_parameters(road)), 1.5)
    scripted = {**inputs, "mu_fl": Constant(0.8 / mu), "mu_rl": Constant(0.8 / mu), "mu_fr": Constant(0.3 / mu),
                "mu_rr": Constant(0.3 / mu)}  # fmt: skip
    a = _run(model, scripted, model.pack_parameters({}), 1.5)
    assert np.max(np.abs(a.state("psi") - b.state("psi"))) < 1e-6
    assert abs(b.state("psi")[-1]) > 1e-3  # braking on split mu yaws the car
    assert np.allclose(b["mu_road1"], 0.8) and np.allclose(b["mu_road2"], 0.3)


def test_a_road_with_relief_enters_the_wheels_and_equals_its_heights_under_them(model):
    from vehicle_eom.runtime.inputs.maneuvers import Constant
    from vehicle_eom.runtime.model import Model
    from vehicle_eom.runtime.road.compose import road_model, road_parameters

    bump = Bump(height=0.05, length=0.5, position=5.0, track="left")
    rm = road_model(model, bump)
    assert not {"z_road1", "sx_road1", "sy_road4"} & set(rm.input_names)
    sol = _run(rm, {"gear": Constant(2)}, rm.pack_parameters(road_parameters(bump)), 1.0, step=0.002)
    P = dict(zip(model.parameter_names, model.pack_parameters({})))
    w = bump.under_wheels(sol, {k: P[k] for k in ("a", "b", "t_f", "t_r")})
    assert np.max(w["z_road1"]) == pytest.approx(0.05, abs=2e-3)  # front left crosses the bump
    assert np.max(np.abs(w["z_road2"])) < 1e-9  # front right does not
    assert np.max(np.abs(sol["z_road1"] - w["z_road1"])) < 1e-12  # the composed heights are the road's
    flat = _run(model, {"gear": Constant(2)}, model.pack_parameters({}), 1.0, step=0.002)
    assert np.max(sol["N1"] - flat["N1"]) > 500.0  # the bump loads the front-left wheel
    # a model without the road inputs keeps its plane: the relief is refused, naming the inputs
    info = dict(model.info, inputs=[i for i in model.info["inputs"] if "_road" not in i["name"]])
    plane = Model(model.variant, model.model_dir, dict(model.manifest, variants={model.variant: info}), model.dae,
                  model.outputs, model.energy)  # fmt: skip
    with pytest.raises(ParameterError, match="no road-height inputs .*z_road1"):
        road_model(plane, bump)


def test_the_casadi_function_equals_the_numpy_evaluation():
    road = road_from_dict({"kind": "iso8608", "class": "D", "length": 120.0, "seed": 5, "coherence": 0.3})
    s = road.surface()
    rng = np.random.default_rng(0)
    for x, y in zip(rng.uniform(-5, 125, 20), rng.uniform(-1.5, 1.5, 20)):
        a, b = s.casadi_at(x, y), s.at(x, y)
        assert all(abs(a[k] - float(b[k])) < 1e-12 for k in a)


def test_the_envelope_averages_a_step_over_the_contact_length():
    from vehicle_eom.runtime.road.kinds import enveloped

    sharp = Step(height=0.05, ramp=0.001, position=5.0, step=0.001)
    soft = Step(height=0.05, ramp=0.001, position=5.0, step=0.001, envelope=0.2)
    x = np.arange(4.7, 5.31, 0.01)
    z_sharp, z_soft = (r.at(x, np.full_like(x, 0.75))["z"].ravel() for r in (sharp, soft))
    # a step averaged over 0.2 m is a ramp from 0.1 m before to 0.1 m after it (centred window)
    want = 0.05 * np.clip((x - 5.0005 + 0.1) / 0.2, 0.0, 1.0)
    assert np.max(np.abs(z_soft - want)) < 1e-3
    assert np.max(np.diff(z_sharp)) > 0.04 and np.max(np.diff(z_soft)) < 0.05 * 0.01 / 0.2 * 1.1
    assert np.array_equal(enveloped(np.arange(5.0), 1.0, 0.4), np.arange(5.0))  # shorter than a step: as it is
    with pytest.raises(ParameterError, match="envelope must be >= 0"):
        Step(envelope=-0.1).surface()
