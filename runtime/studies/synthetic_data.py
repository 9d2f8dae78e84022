"""The synthetic measurement shipped with the package for trying `fit` (README "Parameter
identification"): the paper scenario run by Approach 2 at known alpha and q1 (eq 18), sampled
every 0.1 s, with seeded Gaussian noise on the speed v and the engine speed n_d.

    python -m vehicle_eom.runtime.studies.synthetic_data [--out FILE.csv]

regenerates it (by default into runtime/inputs/measurements/, over the shipped file); the same
seed gives the same file. It is a simulation, not a measurement of a car: the file's name says so.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.inputs.data import MEASUREMENTS_DIR

NAME = "paper_a2_synthetic_noisy"
SCENARIO, APPROACH = "paper", "2"
TRUE = {"alpha": 0.8, "q1": 7.0e-6}  # 1/s and kg per stroke; the scenario's own: alpha 1.0, q1 5.99e-6
NOISE = {"v": 0.05, "n_d": 10.0}  # standard deviations in m/s and rpm
SEED = 2026
OUTPUT_STEP = 0.1  # s


def write(path: Path | None = None) -> Path:
    """Run the paper scenario at `TRUE` and write its noisy samples of v and n_d to ``path``."""
    from vehicle_eom.runtime.integrate.simulator import Simulator
    from vehicle_eom.runtime.run import prepare
    from vehicle_eom.runtime.studies.fit import synthetic_experiment, write_measurement_csv

    sc, model, p, _ = prepare(SCENARIO, approach=APPROACH, overrides=TRUE)
    exp = synthetic_experiment(Simulator(model), sc.inputs, p, sc.duration, OUTPUT_STEP, NOISE,
                               np.random.default_rng(SEED), initial_speed=sc.initial_speed)  # fmt: skip
    path = Path(path) if path is not None else MEASUREMENTS_DIR / f"{NAME}.csv"
    write_measurement_csv(path, exp)
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vehicle_eom.runtime.studies.synthetic_data",
                                     description=__doc__.split("\n\n")[0])  # fmt: skip
    parser.add_argument("--out", type=Path, default=None, metavar="FILE.csv",
                        help=f"where to write it (default: the shipped {NAME}.csv)")  # fmt: skip
    print(f"wrote {write(parser.parse_args(argv).out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
