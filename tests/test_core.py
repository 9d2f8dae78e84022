"""The integration core: segment-wise runs against interval-wise runs, threads, interrupts, the public API."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import vehicle_eom as ve
from vehicle_eom.runtime.integrate.segments import integrate_segments, integrate_stepwise
from vehicle_eom.runtime.public import resolve

ROOT = Path(__file__).resolve().parents[1]


def test_segment_run_equals_interval_by_interval_run():
    """A run restarted at every breakpoint equals the same run restarted at every grid time (the retry's path)."""
    sc, model, p, _ = resolve("paper", approach="1")
    sim = ve.Simulator(model, ve.SolverOptions(rtol=1e-10, atol=1e-10))
    plan = sim.plan(sc.inputs, 3.0, 0.1)
    x0, _ = sim.trim(p, plan.inputs_at(0.0)[:, 0], sc.initial_speed, plan.gear0())
    X, _ = integrate_segments(sim, plan, x0, np.zeros(model.nz), p)
    Xs, _, failure = integrate_stepwise(sim, plan, x0, np.zeros(model.nz), p)
    assert failure is None and len(plan.breaks) >= 1
    scale = np.maximum(1.0, np.abs(X).max(axis=1))[:, None]
    assert np.max(np.abs(X - Xs) / scale) < 1e-7


def test_simulator_shared_by_threads_gives_the_serial_results():
    sc, model, p, _ = resolve("paper", approach="2")
    sim = ve.Simulator(model, ve.SolverOptions(compiled=True))
    mus = np.linspace(0.6, 1.0, 8)

    def run(mu):
        q = p.copy()
        q[model.parameter_names.index("mu")] = mu
        return sim.run_scenario(sc, q).x[:, -1]

    serial = [run(mu) for mu in mus]
    results = [None] * len(mus)

    def worker(k0):
        for k in range(k0, len(mus), 2):
            for _ in range(3):  # interleave the two threads' IDAS calls
                results[k] = run(mus[k])

    threads = [threading.Thread(target=worker, args=(k,)) for k in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(serial, results):
        assert np.array_equal(a, b)


@pytest.mark.slow
def test_ctrl_c_stops_a_long_simulate_at_once(tmp_path):
    scenario = tmp_path / "long.toml"
    scenario.write_text(
        '[scenario]\nname = "long"\nduration = 50000.0\noutput_step = 10.0\n[inputs]\nphi_p = 0.05\n'
        '[inputs.delta_sw]\nkind = "sine"\namplitude = 0.3\nfrequency = 1.0\n'
    )
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "vehicle_eom.runtime.app.cli",
            "simulate",
            "--scenario",
            str(scenario),
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(5.0)  # loaded and integrating
    assert proc.poll() is None, proc.communicate()
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert time.perf_counter() - t0 < 1.5
    assert "interrupted" in err and "error:" not in err  # not reported as a solver failure
    assert not out.exists() or not list(out.glob("timeseries.csv"))  # nothing half-written


def test_solution_summary_repr_and_units():
    sol = ve.simulate("paper", approach="2")
    text = repr(sol)
    assert len(text.splitlines()) <= 6 and "a2-mf" in text and "15" in text
    df = sol.to_dataframe()
    assert df.attrs["units"]["v"] == "m/s" and df.attrs["units"]["N1"] == "N"
    ds = sol.to_xarray()
    assert all("units" in ds[n].attrs and "long_name" in ds[n].attrs for n in ds.data_vars)
    assert ds["n_d"].attrs["units"] == "rpm"


@pytest.mark.slow
def test_a_new_tyre_law_is_one_registered_function(tmp_path):
    """Register a law, derive it into a scratch folder, run it with --tyre NAME --generated DIR."""
    out = tmp_path / "models"
    code = f"""
import sympy as sp
from vehicle_eom.derive.elements.tyre import TYRE_LAWS
from vehicle_eom.runtime.app.cli import main
TYRE_LAWS["atan"] = lambda sigma, p: 2 / sp.pi * sp.atan(p["K_s"] * sigma / p["mu"])
raise SystemExit(main(["derive", "--variant", "a1-atan", "--out", {str(out)!r}, "--no-progress"]))
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    from vehicle_eom.runtime.app.cli import main

    run = tmp_path / "run"
    args = ["simulate", "--scenario", "paper", "--tyre", "atan", "--generated", str(out), "--out", str(run),
            "--interpreted"]  # fmt: skip
    assert main([*args, "--no-plots"]) == 0
    atan = (run / "timeseries.csv").read_text().splitlines()
    assert len(atan) == 502
    assert (
        main(["simulate", "--scenario", "paper", "--tyre", "nosuch", "--generated", str(out), "--out", str(run)]) == 2
    )
