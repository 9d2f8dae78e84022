"""Sweeps across processes: a real Dask cluster with multi-threaded workers, and pool workers
that never outlive the sweep (Ctrl-C, SIGTERM, SIGKILL of the parent)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from vehicle_eom.runtime.studies.sweep import Task, make_design, run_sweep

pytestmark = pytest.mark.slow  # the whole module: see the README's Tests section

RANGES = {"alpha": (0.5, 2.0), "mu": (0.6, 1.0)}
TASK = Task("paper", "2", None, (), None, tuple(RANGES), True, 0.1)


def _wait_for(predicate, timeout: float, what: str):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _children(pid: int) -> list[int]:
    """Child processes of ``pid`` (from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_dask_cluster_with_two_threads_per_worker_equals_serial(tmp_path):
    """`dask scheduler` and one `dask worker --nthreads 2` on loopback: a 64-run sweep, no failed sample."""
    design = make_design("lhs", RANGES, 64, seed=5)
    serial = run_sweep(design, TASK, tmp_path / "serial", batch_size=4, progress=False)
    file = tmp_path / "scheduler.json"
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON="False")
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "dask",
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(file),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
        )
    ]
    try:
        address = _wait_for(
            lambda: file.exists() and json.loads(file.read_text() or "{}").get("address"), 60, "the scheduler"
        )
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "dask",
                    "worker",
                    address,
                    "--nthreads",
                    "2",
                    "--nworkers",
                    "1",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                env=env,
            )
        )
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=60)
            assert sum(w["nthreads"] for w in client.scheduler_info()["workers"].values()) == 2
            dk = run_sweep(design, TASK, tmp_path / "dask", scheduler=client, batch_size=4, progress=False)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    assert not bool(dk["failed"].any())
    np.testing.assert_array_equal(dk["v"].values, serial["v"].values)
    np.testing.assert_array_equal(dk["v_final"].values, serial["v_final"].values)


def _start_pool_sweep(tmp_path: Path) -> tuple[subprocess.Popen, Path, list[int]]:
    ranges = tmp_path / "ranges.toml"
    ranges.write_text("[ranges]\nalpha = [0.5, 2.0]\nmu = [0.6, 1.0]\n")
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "vehicle_eom.runtime.app.cli", "sweep", "--design", "random", "--n", "20000",
           "--ranges", str(ranges), "--scenario", "paper", "--approach", "2", "--out", str(out), "--workers", "2",
           "--batch-size", "8", "--output-step", "0.5"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def two_workers():
        alive = [c for c in _children(proc.pid) if _alive(c)]
        return alive if len(alive) >= 2 else None

    workers = _wait_for(two_workers, 60, "two pool workers")
    _wait_for(lambda: list((out / "runs").glob("batch_*.npz")), 120, "a finished batch")
    return proc, out, workers


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_pool_workers_end_with_the_sweep(tmp_path, sig):
    proc, out, workers = _start_pool_sweep(tmp_path)
    t0 = time.monotonic()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    _wait_for(lambda: not any(_alive(w) for w in workers), 10, f"the workers to end after {sig.name}")
    if sig != signal.SIGKILL:
        assert proc.returncode == 130, err[-2000:]
        assert time.monotonic() - t0 < 5.0
    # what was finished is on disk, whole
    for f in (out / "runs").glob("batch_*.npz"):
        with np.load(f) as batch:
            assert batch["signals"].shape[0] == 8
