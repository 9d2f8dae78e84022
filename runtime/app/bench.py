"""Benchmarks: ``vehicle-eom bench derive``, ``simulate``, ..., ``startup``, ``tir``, ``road``.

Each prints a table of medians (and JSON with --json). ``simulate`` measures the paper
scenario (10 s simulated, both approaches) interpreted and compiled (12 DOF, with unsprung
masses, -hop, and on the mf61 tyre), and a baseline in
the same run: the same equations through sympy.lambdify and scipy's solve_ivp (BDF),
integrated segment by segment between the same input breakpoints. The baseline is the
one place the runtime reaches into derive/ (it measures the SymPy route). The same
runs with a variable number of DOF are timed against the smooth ones.
"""

from __future__ import annotations

import functools
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.errors import ParameterError


def _machine() -> str:
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def bench_derive(repeat: int) -> dict:
    """Time `vehicle-eom derive` from scratch (fresh process) and `derive --check`."""
    rows = {}
    totals, stages = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeat):
            out = Path(tmp) / f"set{k}"
            t0 = time.perf_counter()
            proc = subprocess.run(
                [sys.executable, "-m", "vehicle_eom.runtime.app.cli", "derive", "--out", str(out), "--no-progress"],
                capture_output=True,
                text=True,
                check=True,
            )
            totals.append(time.perf_counter() - t0)
            stages.append(
                {
                    line.rsplit(None, 2)[0].strip(): float(line.split()[-2])
                    for line in proc.stdout.splitlines()[1:]
                    if line.strip().endswith(" s")
                }
            )
        checks = []
        for _ in range(max(3, repeat)):
            t0 = time.perf_counter()
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "vehicle_eom.runtime.app.cli",
                    "derive",
                    "--check",
                    "--out",
                    str(Path(tmp) / "set0"),
                ],
                capture_output=True,
                check=True,
            )
            checks.append(time.perf_counter() - t0)
    for name in stages[0]:
        rows[f"derive: {name}"] = statistics.median(s[name] for s in stages)
    rows["derive all variants, fresh process (wall)"] = statistics.median(totals)
    rows["derive --check, fresh process (wall)"] = statistics.median(checks)
    return {
        "machine": _machine(),
        "repeat": repeat,
        "seconds": rows,
        "targets": {
            "derive all variants, fresh process (wall) [s]": ("<=", 30.0),
            "derive --check, fresh process (wall) [s]": ("<=", 2.0),
        },
    }


def _median_time(fn, repeat: int) -> float:
    """The median wall time of ``repeat`` calls of ``fn()`` (s)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _paper_runs():
    from vehicle_eom.runtime.inputs.scenario import load_scenario
    from vehicle_eom.runtime.run import prepare

    sc = load_scenario("paper")
    return sc, {a: prepare(sc, approach=a) for a in ("1", "2")}


def _time_runs(sim, sc, p, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        sol = sim.run_scenario(sc, p)
        times.append(time.perf_counter() - t0)
    return times, sol


def _repeated_simulate(csim, sc, p, approach: str, repeat: int) -> tuple[float, float]:
    """Medians of a kept compiled Simulator's run and of a repeated ``ve.simulate`` of the same
    run (which resolves the model choice and finds its simulator in the cache), alternating."""
    from vehicle_eom.runtime.public import simulate

    simulate(sc, approach=approach)  # the first call builds what the next ones reuse
    kept, again = [], []
    for _ in range(repeat):
        kept += _time_runs(csim, sc, p, 1)[0]
        again.append(_median_time(functools.partial(simulate, sc, approach=approach), 1))
    return statistics.median(kept), statistics.median(again)


def _baseline(spec_approach, sc, p, model, x0, repeat=3, rtol=1e-6, atol=1e-6):
    """solve_ivp (BDF) on lambdified equations, between the same breakpoints, same tolerances.

    Returns (median integration time, lambdify time, final state, right-hand-side calls).
    """
    from scipy.integrate import solve_ivp

    from vehicle_eom.derive.baseline import lambdified_rhs
    from vehicle_eom.derive.variants import ModelSpec
    from vehicle_eom.runtime.inputs.maneuvers import Constant
    from vehicle_eom.runtime.integrate.plan import default_input

    t_build = time.perf_counter()
    rhs, _ = lambdified_rhs(ModelSpec(approach=spec_approach, tyre=sc.tyre), model.parameter_names)
    build = time.perf_counter() - t_build
    # every input the scenario leaves unset at the value a run gives it (clutch closed, gear 2)
    man = [sc.inputs.get(name, Constant(default_input(name))) for name in model.input_names]
    breaks = sorted({b for m in man for b in m.breakpoints() if 0 < b < sc.duration})
    bounds = [0.0, *breaks, sc.duration]
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        x = np.array(x0, dtype=float)
        nfev = 0
        for a, b in zip(bounds[:-1], bounds[1:]):
            u_of = [m.piece_at(a) for m in man]

            def f(t, y, u_of=u_of):
                return rhs(t, y, [pc.value(t) for pc in u_of], p)

            res = solve_ivp(f, (a, b), x, method="BDF", rtol=rtol, atol=atol)
            if not res.success:
                raise RuntimeError(f"baseline solve_ivp failed: {res.message}")
            nfev += res.nfev
            x = res.y[:, -1]
        times.append(time.perf_counter() - t0)
    return statistics.median(times), build, x, nfev


def _step_counts(sim, sc, p) -> dict:
    """Steps and right-hand-side (residual) calls of one run of ``sim``'s backend, over its segments."""
    import casadi as ca

    from vehicle_eom.runtime.integrate.cvodes import cvodes_options
    from vehicle_eom.runtime.integrate.idas import idas_integrator, idas_options

    m = sim.model
    plan = sim.plan(sc.inputs, sc.duration, sc.output_step)
    x, _ = sim.trim(p, sim.start_inputs(plan), sc.initial_speed, plan.gear0(), plan.t0)
    z = np.zeros(m.nz)
    steps = calls = 0
    for seg in plan.segments(sim.options.max_chunk):
        if sim.options.backend_name == "idas":
            F = idas_integrator("idas", sim.functions.dae(), seg.key, idas_options(m, sim.options))
            res = F(x0=x, z0=z, p=p, u=seg.U)
            z = np.array(res["zf"])[:, -1]
        else:
            F = ca.integrator("cvodes", "cvodes", sim.functions.ode(), seg.key[0], list(seg.key[1:]),
                              cvodes_options(m, sim.options))  # fmt: skip
            res = F(x0=x, p=p, u=seg.U)
        x = np.array(res["xf"])[:, -1]
        stats = F.stats()
        steps += stats["nsteps"]
        calls += stats["nfevals"]
    return {"steps": steps, "calls": calls}


def _backend_rows(a, model, sc, p, repeat, rows, extra) -> None:
    """The compiled paper run on each integrator backend, alternating, with their step counts."""
    from vehicle_eom.runtime.integrate.backend import BACKENDS
    from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions

    sims = {b: Simulator(model, SolverOptions(compiled=True, backend=b)) for b in BACKENDS}
    times = {b: [] for b in sims}
    finals = {}
    for b, sim in sims.items():
        finals[b] = float(_time_runs(sim, sc, p, 1)[1]["v"][-1])  # builds (and compiles) first
    for _ in range(repeat):
        for b, sim in sims.items():
            times[b] += _time_runs(sim, sc, p, 1)[0]
    for b, sim in sims.items():
        rows[f"Approach {a}: compiled, backend {b}"] = statistics.median(times[b])
        counts = _step_counts(sim, sc, p)
        extra[f"approach{a}_{b}_steps"] = counts["steps"]
        extra[f"approach{a}_{b}_rhs_calls"] = counts["calls"]
    extra[f"approach{a}_ratio_cvodes_over_idas"] = (
        rows[f"Approach {a}: compiled, backend cvodes"] / rows[f"Approach {a}: compiled, backend idas"]
    )
    extra[f"approach{a}_cvodes_v_final_minus_idas"] = finals["cvodes"] - finals["idas"]


#: variants run against the 12-DOF mf run of the same approach in `bench_simulate`, alternating in
#: the same minute: suffix -> (the base run's row, the variant's row, the ratio's key)
AGAINST_MF = {
    "mf61": ("compiled, mf tyre (alternating with mf61)", "compiled, mf61 tyre (Magic Formula 6.1)",
             "ratio_mf61_over_mf_compiled"),
    "mf-hop": ("compiled, 12 DOF (alternating with -hop)", "compiled, unsprung masses (-hop, 16 DOF)",
               "ratio_hop_over_12dof_compiled"),
}  # fmt: skip


def _against_mf_rows(a, suffix, csim, sc, p, repeat, rows, extra) -> None:
    """The paper run of ``a{a}-{suffix}`` (`AGAINST_MF`) against the mf run, both compiled,
    alternating in the same minute."""
    from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
    from vehicle_eom.runtime.run import prepare

    base_row, row, ratio = AGAINST_MF[suffix]
    _, model, vp, _ = prepare(sc, variant=f"a{a}-{suffix}")
    vsim = Simulator(model, SolverOptions(compiled=True))
    _time_runs(vsim, sc, vp, 1)
    base, other = [], []
    for _ in range(repeat):
        base += _time_runs(csim, sc, p, 1)[0]
        other += _time_runs(vsim, sc, vp, 1)[0]
    rows[f"Approach {a}: {base_row}"] = statistics.median(base)
    rows[f"Approach {a}: {row}"] = statistics.median(other)
    extra[f"approach{a}_{ratio}"] = statistics.median(other) / statistics.median(base)


def bench_simulate(repeat: int, baseline: bool = True) -> dict:
    from vehicle_eom.runtime.integrate.events import VariableDofSimulator
    from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
    from vehicle_eom.runtime.integrate.trim import trim_state
    from vehicle_eom.runtime.run import prepare

    sc, prepared = _paper_runs()
    rows, extra = {}, {}
    for a, (_, model, p, _) in prepared.items():
        sim = Simulator(model)
        first, sol = _time_runs(sim, sc, p, 1)
        rows[f"Approach {a}: interpreted, first run (builds integrators)"] = first[0]
        warm, sol = _time_runs(sim, sc, p, repeat)
        rows[f"Approach {a}: interpreted"] = statistics.median(warm)
        csim = Simulator(model, SolverOptions(compiled=True))
        t0 = time.perf_counter()
        csim.functions.dae()
        rows[f"Approach {a}: compile (cached after the first time)"] = time.perf_counter() - t0
        _, sol_c = _time_runs(csim, sc, p, 1)
        extra[f"approach{a}_compile_message"] = csim.compile_message
        extra[f"approach{a}_v_final"] = float(sol["v"][-1])
        # the same run with a variable number of DOF (rolling constraints, event handling);
        # compiled smooth and variable-DOF runs alternate, so the VM's drift between
        # minutes does not enter their ratio
        _, vmodel, vp, _ = prepare(sc, approach=a, dof="variable")
        vsim = VariableDofSimulator(vmodel)
        _time_runs(vsim, sc, vp, 1)
        vtimes, _ = _time_runs(vsim, sc, vp, repeat)
        rows[f"Approach {a}: variable DOF, interpreted"] = statistics.median(vtimes)
        vcsim = VariableDofSimulator(vmodel, SolverOptions(compiled=True))
        _time_runs(vcsim, sc, vp, 1)
        ctimes, vctimes = [], []
        for _ in range(repeat):
            ctimes += _time_runs(csim, sc, p, 1)[0]
            vctimes += _time_runs(vcsim, sc, vp, 1)[0]
        rows[f"Approach {a}: compiled"] = statistics.median(ctimes)
        rows[f"Approach {a}: variable DOF, compiled"] = statistics.median(vctimes)
        extra[f"approach{a}_ratio_variable_dof_over_smooth_compiled"] = (
            rows[f"Approach {a}: variable DOF, compiled"] / rows[f"Approach {a}: compiled"]
        )
        _backend_rows(a, model, sc, p, repeat, rows, extra)
        for suffix in AGAINST_MF:
            _against_mf_rows(a, suffix, csim, sc, p, repeat, rows, extra)
        kept, again = _repeated_simulate(csim, sc, p, a, repeat)
        rows[f"Approach {a}: repeated ve.simulate call (its simulator kept)"] = again
        extra[f"approach{a}_ratio_repeated_call_over_kept_run"] = again / kept
        if baseline:
            plan = csim.plan(sc.inputs, sc.duration, sc.output_step)
            u0 = csim.start_inputs(plan)
            x0, _ = trim_state(model, p, u0, sc.initial_speed, u0[model.input_names.index("gear")])
            bt, build, xb, nfev = _baseline(a, sc, p, model, x0)
            # compiled runs right after the baseline's, for a ratio of the same minute
            rows[f"Approach {a}: compiled"] = statistics.median(ctimes + _time_runs(csim, sc, p, repeat)[0])
            rows[f"Approach {a}: baseline lambdify + solve_ivp BDF"] = bt
            rows[f"Approach {a}: baseline, lambdify build"] = build
            vx = xb[model.state_names.index("x_c_dot")]
            vx_compiled = float(sol_c.x[model.state_names.index("x_c_dot"), -1])
            if abs(vx - vx_compiled) > 1e-3:
                raise RuntimeError(
                    f"the baseline of Approach {a} ends at vx = {vx:.6g} m/s and the compiled run at "
                    f"{vx_compiled:.6g} m/s: they do not integrate the same problem"
                )
            extra[f"approach{a}_baseline_vx_final"] = float(vx)
            extra[f"approach{a}_baseline_speed_difference"] = float(vx - vx_compiled)
            extra[f"approach{a}_baseline_nfev"] = nfev
            extra[f"approach{a}_ratio_baseline_over_compiled"] = bt / rows[f"Approach {a}: compiled"]
            extra[f"approach{a}_ratio_baseline_over_interpreted"] = bt / rows[f"Approach {a}: interpreted"]
    return {
        "machine": _machine(),
        "repeat": repeat,
        "seconds": rows,
        "extra": extra,
        "targets": {
            "compiled, per 10 s run [s]": ("<=", 0.005),
            "baseline / compiled": (">=", 50.0),
            "variable DOF / smooth, compiled": ("<=", 3.0),
            "mf61 tyre / mf tyre, compiled": ("<=", 2.0),
            "-hop (16 DOF) / 12 DOF, compiled": ("<=", 2.0),
            "repeated ve.simulate call / kept Simulator.run": ("<=", 1.5),
        },
    }


def bench_fit(repeat: int) -> dict:
    """Fits to a synthetic 10 s trace of v and n_d (Approach 2, paper scenario, seeded noise)."""
    from vehicle_eom.runtime.inputs.maneuvers import Constant
    from vehicle_eom.runtime.integrate.simulator import Simulator
    from vehicle_eom.runtime.run import prepare
    from vehicle_eom.runtime.studies.fit import fit, synthetic_experiment

    sc, model, p_true, _ = prepare("paper", approach="2")
    sim = Simulator(model)
    rng = np.random.default_rng(2026)
    noise = {"v": 0.05, "n_d": 10.0}
    exp = synthetic_experiment(sim, sc.inputs, p_true, 10.0, 0.1, noise, rng)
    # one 10 s trace cannot separate six map coefficients (they act along one curve of
    # (q, omega_d)); three traces in gears 2, 3 and 4 can
    gears = [
        synthetic_experiment(
            sim, sc.inputs | {"gear": Constant(g)}, p_true, 10.0, 0.1, noise, rng, initial_speed=v0, name=f"gear {g}"
        )
        for g, v0 in ((2, 5.0), (3, 8.0), (4, 11.0))
    ]
    cases = {
        "alpha, q0, q1": (["alpha", "q0", "q1"], [0.6, 1.2, 0.7], [exp]),
        "a1..a6 and alpha (3 traces)": (
            [f"a{i}" for i in range(1, 7)] + ["alpha"],
            [1.1, 0.95, 1.2, 0.9, 1.1, 0.9, 0.7],
            gears,
        ),
    }
    rows, extra = {}, {}
    for label, (free, factors, exps) in cases.items():
        idx = [model.parameter_names.index(n) for n in free]
        start = p_true.copy()
        start[idx] = p_true[idx] * np.array(factors)
        times = []
        for _ in range(repeat):
            r = fit([Simulator(model) for _ in exps], exps, start, free, progress=lambda s: None)
            times.append(r.seconds)
        rows[f"fit {label}"] = statistics.median(times)
        extra[f"{label}: iterations"] = r.iterations
        extra[f"{label}: simulations"] = r.simulations
        extra[f"{label}: sensitivity runs"] = r.sensitivity_runs
        extra[f"{label}: converged"] = r.converged
        extra[f"{label}: max |estimate - true| / std. error"] = float(
            max(abs(r.estimate[n] - p_true[j]) / r.std_error[n] for n, j in zip(free, idx))
        )
    return {
        "machine": _machine(),
        "repeat": repeat,
        "seconds": rows,
        "extra": extra,
        "targets": {"fit alpha, q0, q1 [s]": ("<=", 5.0), "fit a1..a6 and alpha (3 traces) [s]": ("<=", 60.0)},
    }


def bench_sweep(repeat: int) -> dict:
    """Sweep throughput (paper scenario, compiled): pool start-up, then study-sized sweeps serial
    and with 2 workers (start-up included); local sensitivities of all used parameters."""
    from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
    from vehicle_eom.runtime.run import prepare
    from vehicle_eom.runtime.studies.sensitivity import local_sensitivities
    from vehicle_eom.runtime.studies.sweep import Task, make_design, run_sweep

    ranges = {"alpha": (0.5, 2.0), "mu": (0.7, 1.0), "m": (1300.0, 1500.0)}
    rows, extra = {}, {}
    # start-up of a 2-worker pool (spawn, import, load and warm the model), measured alone
    startup = []
    for _ in range(repeat):
        task = Task("paper", "2", None, (), None, tuple(ranges), True, 0.02)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            two = make_design("random", ranges, 2, seed=3)
            run_sweep(two, task, Path(tmp), workers=2, batch_size=1, progress=False)
            startup.append(time.perf_counter() - t0)
    rows["2-worker pool start-up (a sweep of 2 runs)"] = statistics.median(startup)
    # throughput of a study-sized sweep; the pool's start-up is included
    for workers, n in ((1, 256), (2, 1024)):
        design = make_design("random", ranges, n, seed=1)
        task = Task("paper", "2", None, (), None, tuple(ranges), True, 0.02)
        run_sweep(
            make_design("random", ranges, 2, seed=9), task, Path(tempfile.mkdtemp()), workers=1, progress=False
        )  # compile once, outside the timing
        rates = []
        for _ in range(repeat):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                run_sweep(design, task, Path(tmp), workers=workers, batch_size=32, progress=False)
                rates.append(n / (time.perf_counter() - t0))
        extra[f"sweep, {workers} worker(s): runs per second"] = statistics.median(rates)
        rows[f"sweep of {n} runs, {workers} worker(s)"] = n / statistics.median(rates)
    sc, model, p, _ = prepare("paper", approach="2")
    sim = Simulator(model)
    names = [n for n in model.parameter_names if n not in model.info["unused_parameters"]]
    outs = ["v", "y_c", "yaw_rate"]
    t0 = time.perf_counter()
    res = local_sensitivities(sim, sc, p, outs, names, dt=sc.output_step)
    first = time.perf_counter() - t0  # builds the sensitivity integrators
    again = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        local_sensitivities(sim, sc, p, outs, names, dt=sc.output_step)
        again.append(time.perf_counter() - t0)
    sens = statistics.median(again)
    # the plain run in the same mode as the sensitivities (compiled unless they fell back)
    compiled = res["method"].startswith("compiled")
    psim = Simulator(model, SolverOptions(compiled=compiled))
    _time_runs(psim, sc, p, 1)
    plain, _ = _time_runs(psim, sc, p, 5)
    label = "compiled" if compiled else "interpreted"
    rows[f"one plain run ({label})"] = statistics.median(plain)
    rows[f"local sensitivities to all {len(names)} parameters, first call"] = first
    rows[f"local sensitivities to all {len(names)} parameters, again"] = sens
    extra["sensitivities: outputs"] = ", ".join(outs)
    extra["sensitivities: DAE"] = res["method"]
    extra["ratio_sensitivities_first_call_over_plain_run"] = first / statistics.median(plain)
    extra["ratio_sensitivities_over_plain_run"] = sens / statistics.median(plain)
    return {
        "machine": _machine(),
        "repeat": repeat,
        "seconds": rows,
        "extra": extra,
        "targets": {
            "sweep, 2 workers: runs per second": (">=", 400.0),
            "sensitivities (again) / plain run": ("<=", 10.0),
        },
    }


def bench_fmu(repeat: int) -> dict:
    """The exported FMU (paper experiment, Approaches 1 and 2): export, one derivative call
    through FMPy's FMI 2.0 interface, FMPy's CVODE run against vehicle-eom's compiled IDAS run
    of the same (held) inputs at the same tolerances."""
    import ctypes
    import tempfile

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    from vehicle_eom.runtime.fmu.export import export_fmu
    from vehicle_eom.runtime.fmu.simulate import held_inputs, simulate_fmu
    from vehicle_eom.runtime.integrate.plan import input_list
    from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions

    sc, prepared = _paper_runs()
    rows, extra = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for a, (_, model, p, _) in prepared.items():
            names = model.driver_inputs
            inputs0 = {n: float(m(0.0)[0]) for n, m in zip(names, input_list(names, sc.inputs))}
            path = Path(tmp) / f"a{a}.fmu"
            t0 = time.perf_counter()
            export_fmu(model, path, parameters=p, inputs0=inputs0, initial_speed=sc.initial_speed)
            rows[f"Approach {a}: export-fmu (C code, gcc)"] = time.perf_counter() - t0
            md = read_model_description(str(path))
            fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(str(path), unzipdir=Path(tmp) / f"u{a}"),
                            modelIdentifier=md.modelExchange.modelIdentifier, instanceName="bench")  # fmt: skip
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            fmu.enterContinuousTimeMode()
            nx = md.numberOfContinuousStates
            x, dx = (ctypes.c_double * nx)(), (ctypes.c_double * nx)()
            fmu.getContinuousStates(x, nx)
            per_call = []
            for _ in range(max(repeat, 5)):
                n = 2000
                t0 = time.perf_counter()
                for _ in range(n):
                    fmu.setContinuousStates(x, nx)  # a new point each call (no cached derivatives)
                    fmu.getDerivatives(dx, nx)
                per_call.append((time.perf_counter() - t0) / n)
            fmu.terminate()
            fmu.freeInstance()
            rows[f"Approach {a}: FMU derivative call (fmi2GetDerivatives via FMPy)"] = statistics.median(per_call)
            runs = []
            for _ in range(repeat):
                t0 = time.perf_counter()
                simulate_fmu(path, sc.inputs, sc.duration, interval=0.02, rtol=1e-6, outputs=["v"])
                runs.append(time.perf_counter() - t0)
            rows[f"Approach {a}: FMPy (CVODE) run of the FMU, 10 s"] = statistics.median(runs)
            held = held_inputs(sc.inputs, sc.duration, 0.02)
            sim = Simulator(model, SolverOptions(rtol=1e-6, atol=1e-6, compiled=True))
            sim.run(inputs=held, parameters=p, duration=sc.duration, output_step=0.02, initial_speed=sc.initial_speed)
            ours = []
            for _ in range(repeat):
                t0 = time.perf_counter()
                sim.run(inputs=held, parameters=p, duration=sc.duration, output_step=0.02,
                        initial_speed=sc.initial_speed)  # fmt: skip
                ours.append(time.perf_counter() - t0)
            rows[f"Approach {a}: vehicle-eom compiled run, same held inputs"] = statistics.median(ours)
            own = _time_runs(sim, sc, p, repeat)[0]
            rows[f"Approach {a}: vehicle-eom compiled run, the scenario's own inputs"] = statistics.median(own)
            extra[f"approach{a}_ratio_fmpy_over_compiled"] = (
                rows[f"Approach {a}: FMPy (CVODE) run of the FMU, 10 s"]
                / rows[f"Approach {a}: vehicle-eom compiled run, same held inputs"]
            )
    return {"machine": _machine(), "repeat": repeat, "seconds": rows, "extra": extra, "targets": {}}


def bench_gradient(repeat: int) -> dict:
    """Gradient of the paper run's final speed and lateral displacement with respect to every
    parameter the variant uses, by adjoints, next to a plain run of the same mode (compiled)."""
    from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
    from vehicle_eom.runtime.public import gradient as ve_gradient
    from vehicle_eom.runtime.public import used_parameters
    from vehicle_eom.runtime.studies.gradient import gradients, parse_results, result_function

    sc, prepared = _paper_runs()
    rows, extra = {}, {}
    for a, (_, model, p, _) in prepared.items():
        sim = Simulator(model, SolverOptions(compiled=True))
        free = used_parameters(model)
        results = parse_results("v@10,y_c@10", model.output_names, sc.duration)
        gradients(sim, sc, p, results, free)  # builds and loads what it needs
        whole = _median_time(functools.partial(gradients, sim, sc, p, results, free), repeat)
        run = sim.twin(compiled=True, max_chunk=sc.duration)  # the first try of `gradients` (one output time)
        F = result_function(run, sc, p, results, free, sc.output_step)
        theta = np.array([p[model.parameter_names.index(n)] for n in free])
        values = np.array(F(theta)).ravel()
        R = F.reverse(len(values))
        seeds = np.eye(len(values))
        R(theta, values, seeds)
        sweep = _median_time(functools.partial(R, theta, values, seeds), repeat)
        plain = statistics.median(_time_runs(sim, sc, p, repeat)[0])
        rows[f"Approach {a}: plain compiled run, 10 s"] = plain
        rows[f"Approach {a}: gradient of v, y_c at 10 s to {len(free)} parameters, adjoint sweep"] = sweep
        rows[f"Approach {a}: the same, whole ve.gradient call (graph, values, sweep)"] = whole
        extra[f"approach{a}_ratio_adjoint_sweep_over_plain_run"] = sweep / plain
        extra[f"approach{a}_ratio_whole_gradient_over_plain_run"] = whole / plain
        # the public function again: the model choice resolved, its simulator and built functions kept
        call = functools.partial(ve_gradient, sc, "v@10,y_c@10", approach=a)
        call()
        rows[f"Approach {a}: the same, repeated ve.gradient call"] = _median_time(call, repeat)
        extra[f"approach{a}_ratio_repeated_gradient_over_adjoint_sweep"] = (
            rows[f"Approach {a}: the same, repeated ve.gradient call"] / sweep
        )
    # a KPI: the step steer's yaw-rate gain, with respect to every parameter the variant uses
    from vehicle_eom.runtime.procedures import step_steer, step_steer_gradient

    res = step_steer()
    step_steer_gradient(res)
    proc, kpi = [], []
    for _ in range(max(3, repeat // 2)):
        t0 = time.perf_counter()
        res = step_steer()
        proc.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        step_steer_gradient(res)
        kpi.append(time.perf_counter() - t0)
    rows["step steer, whole procedure (amplitude search + run)"] = statistics.median(proc)
    rows["step steer: gradient of yaw_rate_gain to every parameter"] = statistics.median(kpi)
    extra["ratio_kpi_gradient_over_procedure"] = statistics.median(kpi) / statistics.median(proc)
    return {
        "machine": _machine(),
        "repeat": repeat,
        "seconds": rows,
        "extra": extra,
        "targets": {
            "gradient of v, y_c (all parameters) / plain run": ("<=", 5.0),
            "step-steer KPI gradient / procedure": ("<=", 5.0),
            "repeated ve.gradient call / adjoint sweep": ("<=", 1.5),
        },
    }


def bench_procedures(repeat: int) -> dict:
    """The test procedures, compiled, warm (libraries built and loaded): one double lane change
    at 80 km/h, a whole sine-with-dwell series, its 11 runs at the car's A without and with ESC
    (and their ratio), the whole steady-state-circular procedure, the step steer, braking and
    0-100 km/h."""
    from vehicle_eom.runtime.driver import gear_for_speed
    from vehicle_eom.runtime.driver.paths import LaneChange
    from vehicle_eom.runtime.procedures import avoidance, common, handling, longitudinal

    car = common.vehicle()
    P = car.values
    width = max(P["t_f"], P["t_r"]) + 0.25
    path = LaneChange(width=width)
    v = 80 / 3.6
    args = (car, v, gear_for_speed(P, v), path, P["a"] + avoidance.OVERHANG_FRONT, P["b"] + avoidance.OVERHANG_REAR,
            width)  # fmt: skip
    avoidance.lane_change_run(*args)
    rows = {}

    def timed(fn):
        return _median_time(fn, repeat)

    rows["double lane change, one run at 80 km/h (compiled)"] = timed(lambda: avoidance.lane_change_run(*args))
    avoidance.sine_with_dwell()
    rows["sine with dwell, whole series (slowly increasing steer + 11 runs)"] = timed(avoidance.sine_with_dwell)
    A = avoidance.sine_with_dwell().kpis["steering_angle_0_3g_deg"]
    for esc, label in ((False, "without"), (True, "with")):
        avoidance.sine_with_dwell(esc=esc, compare=False, steering_angle_0_3g_deg=A)
        rows[f"sine with dwell, series of 11 runs at the car's A, {label} ESC"] = timed(
            lambda esc=esc: avoidance.sine_with_dwell(esc=esc, compare=False, steering_angle_0_3g_deg=A)
        )
    handling.steady_state_circular()
    rows["steady-state circular, whole procedure (about 250 s driven)"] = timed(handling.steady_state_circular)
    handling.step_steer()
    rows["step steer, whole procedure (amplitude search + run)"] = timed(handling.step_steer)
    longitudinal.braking()
    rows["braking from 100 km/h to standstill, whole procedure"] = timed(longitudinal.braking)
    longitudinal.acceleration()
    rows["0-100 km/h, whole procedure (a run per shift)"] = timed(longitudinal.acceleration)
    swd = [v for k, v in rows.items() if k.startswith("sine with dwell, series")]
    return {
        "machine": _machine(),
        "repeat": repeat,
        "seconds": rows,
        "extra": {"sine-with-dwell series with ESC / without ratio": swd[1] / swd[0]},
        "targets": {
            "double lane change run [s]": ("<=", 0.02),
            "sine-with-dwell series [s]": ("<=", 1.0),
            "sine-with-dwell series with ESC / without": ("<=", 2.0),
            "steady-state circular [s]": ("<=", 1.0),
        },
    }


def bench_startup(repeat: int) -> dict:
    """Wall time of ``vehicle-eom --help``, ``--version`` and ``procedure --help``, each a fresh
    process (the parser imports none of the numerics; each command imports what it needs)."""
    commands = {"--help": ["--help"], "--version": ["--version"], "procedure --help": ["procedure", "--help"]}
    rows = {}
    for name, argv in commands.items():
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "vehicle_eom.runtime.app.cli", *argv], capture_output=True,
                           check=True)  # fmt: skip
            times.append(time.perf_counter() - t0)
        rows[f"vehicle-eom {name}, fresh process (wall)"] = statistics.median(times)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    rows["python -c pass, fresh process (wall; the interpreter's own start)"] = time.perf_counter() - t0
    return {
        "machine": _machine(),
        "repeat": repeat,
        "seconds": rows,
        "targets": {"vehicle-eom --help and --version [s]": ("<=", 0.5)},
    }


def vendor_file(path: Path, n_keys: int) -> Path:
    """The shipped MF 6.1 sample with ``n_keys`` keys this reader does not know added to [MODEL]
    (a vendor's extras), written to ``path``."""
    from vehicle_eom.runtime.inputs.tyre_params import DEFAULT_FILE

    lines = DEFAULT_FILE.read_text(encoding="latin-1").split("\n")
    at = next(i for i, line in enumerate(lines) if line.strip().upper().startswith("[MODEL]")) + 1
    extra = [f"VENDOR_KEY_{k} = {k}" for k in range(n_keys)]
    path.write_text("\n".join(lines[:at] + extra + lines[at:]), encoding="latin-1")
    return path


def bench_tir(repeat: int) -> dict:
    """Reading a tyre property file (``read_tir``): the shipped MF 6.1 sample, its check of the
    forces over the file's ranges alone, and the sample with 10,000 and 100,000 unknown keys."""
    from vehicle_eom.runtime.inputs import tir_check
    from vehicle_eom.runtime.inputs.tir import read_tir, sample_coefficients
    from vehicle_eom.runtime.inputs.tyre_params import DEFAULT_FILE

    sample = read_tir(DEFAULT_FILE, check=False)
    rows = {
        "read_tir, the MF 6.1 sample": _median_time(lambda: read_tir(DEFAULT_FILE), repeat),
        "  its forces' check over the file's ranges alone": _median_time(
            lambda: tir_check.check_forces(sample, sample_coefficients), repeat
        ),
    }
    with tempfile.TemporaryDirectory() as tmp:
        for n in (10_000, 100_000):
            path = vendor_file(Path(tmp) / f"vendor{n}.tir", n)
            rows[f"read_tir, the sample with {n:,} unknown keys"] = _median_time(lambda p=path: read_tir(p), repeat)
    return {
        "machine": _machine(),
        "repeat": repeat,
        "seconds": rows,
        "targets": {"read_tir with 100,000 unknown keys [s]": ("<", 2.0), "the forces' check [s]": ("<", 0.1)},
    }


def bench_road(repeat: int, length: float = 1000.0) -> dict:
    """A compiled ride over ``length`` m of ISO 8608 class C on a1-mf-hop at 72 km/h (the ride
    procedure's run, `procedures.comfort`: path-following driver, steps at most 0.01 s) against the
    compiled paper run (a1-mf) of the same invocation: medians, the steps each needs, their ratio;
    the road library's build (once), and a second road of the kind (another seed), which must
    compile nothing (the cache's libraries counted before and after)."""
    from types import SimpleNamespace

    from vehicle_eom.runtime.driver import ClosedLoop
    from vehicle_eom.runtime.driver.closed_loop import gear_for_speed
    from vehicle_eom.runtime.driver.paths import Straight
    from vehicle_eom.runtime.inputs.maneuvers import Constant
    from vehicle_eom.runtime.integrate.compiled import cache_dir
    from vehicle_eom.runtime.integrate.simulator import Simulator, SolverOptions
    from vehicle_eom.runtime.procedures import comfort
    from vehicle_eom.runtime.procedures.common import run, vehicle
    from vehicle_eom.runtime.road.kinds import ISO8608

    sc, prepared = _paper_runs()
    _, model, p, _ = prepared["1"]
    csim = Simulator(model, SolverOptions(compiled=True))
    _time_runs(csim, sc, p, 1)
    paper = statistics.median(_time_runs(csim, sc, p, repeat)[0])
    counts = _step_counts(csim, sc, p)
    v = 72 / 3.6

    def libraries() -> int:
        return len(list(cache_dir().glob("*.so")))

    loop = ClosedLoop(path=Straight(), speed_control=True)  # the ride procedure's run (`comfort.ride`)

    def ride(seed: int) -> tuple:
        road = ISO8608(class_="C", length=length + 20.0, seed=seed, start=comfort.ROAD_START,
                      lead_in=comfort.LEAD_IN)
        car = vehicle(variant="a1-mf-hop", compiled=True, road=road)
        inputs = {"gear": Constant(gear_for_speed(car.values, v)), "v_ref": Constant(v)}
        return car, road, lambda: run(car, loop, inputs, length / v, v, dt=comfort.STEP, max_step=0.01,
                                      tolerances=comfort.RIDE_TOLERANCES)  # fmt: skip

    before = libraries()
    t0 = time.perf_counter()
    car, road, go = ride(1)
    go()
    first = time.perf_counter() - t0
    built = libraries() - before
    ride_time = _median_time(go, repeat)
    sim, pr = car.simulator(loop, 0.01, comfort.RIDE_TOLERANCES)  # the ride's longest step and tolerances
    inputs = {"gear": Constant(gear_for_speed(car.values, v)), "v_ref": Constant(v)}
    ride_counts = _step_counts(sim, SimpleNamespace(inputs=inputs, duration=length / v, output_step=comfort.STEP,
                                                    initial_speed=v), pr)  # fmt: skip
    before = libraries()
    t0 = time.perf_counter()
    ride(2)[2]()
    second = time.perf_counter() - t0
    rows = {"paper run a1-mf, compiled (10 s simulated)": paper,
            f"ride a1-mf-hop, {length:g} m class C at 72 km/h, compiled ({length / v:g} s)": ride_time,
            "  its first run (composing the road, building the libraries)": first,
            "  a second road of the kind (seed 2), first run": second}  # fmt: skip
    extra = {"ratio ride / paper run": ride_time / paper, "paper_run_steps": counts["steps"],
             "paper_run_residuals": counts["calls"], "ride_steps": ride_counts["steps"],
             "ride_residuals": ride_counts["calls"], "road_data_values": len(road.surface().data()),
             "libraries built by the first road": built, "libraries built by the second road": libraries() - before,
             "paper run per step (ms)": 1e3 * paper / max(counts["steps"], 1),
             "ride per step (ms)": 1e3 * ride_time / max(ride_counts["steps"], 1)}  # fmt: skip
    return {"machine": _machine(), "repeat": repeat, "seconds": rows, "extra": extra,
            "targets": {"compiled ride over 1 km class C / compiled paper run": ("<=", 100.0)}}  # fmt: skip


def _print(result: dict) -> None:
    print(f"machine: {result['machine']}; medians of {result['repeat']} runs")
    print(f"{'benchmark':62s} {'median':>12s}")
    for name, sec in result["seconds"].items():
        if sec < 1e-3:
            print(f"{name:62s} {sec * 1e6:10.2f} us")
        else:
            print(f"{name:62s} {sec * 1e3:10.2f} ms" if sec < 1 else f"{name:62s} {sec:10.3f} s ")
    for name, value in result.get("extra", {}).items():
        if "ratio" in name and not name.endswith("iterations"):
            print(f"{name:62s} {value:10.1f} x")
        elif "difference" in name or "minus" in name:
            print(f"{name:62s} {value:12.2e}")
        elif not name.endswith("message") and "baseline_vx" not in name and "v_final" not in name:
            print(f"{name:62s} {value!s:>12s}")
    for name, (op, target) in result.get("targets", {}).items():
        print(f"target: {name} {op} {target}")


def run_bench(what: str, repeat: int | None = None, as_json: bool = False) -> int:
    if repeat is not None and (isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1):
        raise ParameterError(f"--repeat must be a whole number >= 1 (repetitions), got {repeat!r}; leave it out for "
                             "the benchmark's default")  # fmt: skip
    if what == "derive":
        result = bench_derive(repeat or 1)
    elif what == "fit":
        result = bench_fit(repeat or 1)
    elif what == "sweep":
        result = bench_sweep(repeat or 3)
    elif what == "fmu":
        result = bench_fmu(repeat or 7)
    elif what == "gradient":
        result = bench_gradient(repeat or 7)
    elif what == "procedures":
        result = bench_procedures(repeat or 5)
    elif what == "startup":
        result = bench_startup(repeat or 9)
    elif what == "tir":
        result = bench_tir(repeat or 5)
    elif what == "road":
        result = bench_road(repeat or 5)
    else:
        result = bench_simulate(repeat or 7)
    if as_json:
        print(json.dumps(result, indent=2))
    else:
        _print(result)
    return 0
