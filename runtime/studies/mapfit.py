"""Static engine-map fits (eq 14, 15, 16) by linear least squares with covariance.

Each map is linear in its coefficients, so ordinary least squares gives the estimate,
the covariance sigma^2 (X^T X)^-1 with sigma^2 = RSS / (n - k), standard errors, 95 %
intervals (Student t), R^2 and the residuals. Columns of the data table (SI units):

- ``eq15``: q (kg per stroke), omega_d (rad/s), M (N*m)  -> a1..a6
- ``eq16``: omega_p (rad/s), h (m), q_c (kg per stroke)  -> b1..b6
- ``eq14``: n_d (rpm, as the paper's full-load curve), M (N*m) -> a_fl1..a_fl3
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vehicle_eom.runtime.errors import DataError, FitError
from vehicle_eom.runtime.inputs.data import read_table

MAPS = {
    "eq15": {
        "inputs": ("q", "omega_d"),
        "output": "M",
        "names": ("a1", "a2", "a3", "a4", "a5", "a6"),
        "design": lambda q, w: [np.ones_like(q), q, w, q**2, w**2, q * w],
    },
    "eq16": {
        "inputs": ("omega_p", "h"),
        "output": "q_c",
        "names": ("b1", "b2", "b3", "b4", "b5", "b6"),
        "design": lambda w, h: [np.ones_like(w), w, h, w**2, h**2, w * h],
    },
    "eq14": {
        "inputs": ("n_d",),
        "output": "M",
        "names": ("a_fl1", "a_fl2", "a_fl3"),
        "design": lambda n: [np.ones_like(n), n, n**2],
    },
}


@dataclass
class MapFit:
    map: str
    estimate: dict[str, float]
    std_error: dict[str, float]
    interval95: dict[str, tuple[float, float]]
    r2: float
    sigma: float
    n: int
    residuals: np.ndarray = field(repr=False)
    correlation: np.ndarray = field(repr=False)

    def to_json(self) -> dict:
        return {
            "map": self.map,
            "estimate": self.estimate,
            "std_error": self.std_error,
            "interval95": {k: list(v) for k, v in self.interval95.items()},
            "r2": self.r2,
            "sigma": self.sigma,
            "n": self.n,
            "correlation": self.correlation.tolist(),
        }


def detect_map(columns) -> str:
    for name, spec in MAPS.items():
        if set(spec["inputs"]) | {spec["output"]} <= set(columns):
            return name
    raise DataError(
        "cannot tell which map the data is for; columns must be q, omega_d, M (eq15), "
        "omega_p, h, q_c (eq16) or n_d, M (eq14)"
    )


def fit_map(columns: dict[str, np.ndarray], which: str) -> MapFit:
    """Least-squares fit of one map to data columns."""
    from scipy.stats import t as student

    spec = MAPS[which]
    X = np.column_stack(spec["design"](*(np.asarray(columns[c], dtype=float) for c in spec["inputs"])))
    y = np.asarray(columns[spec["output"]], dtype=float)
    n, k = X.shape
    if n <= k:
        raise FitError(f"{which}: {n} data points cannot determine {k} coefficients; give at least {k + 1}")
    s = np.abs(X).max(axis=0)
    s[s == 0] = 1.0
    Xs = X / s  # column scaling: the coefficients differ by many orders of magnitude
    coef_s, *_ = np.linalg.lstsq(Xs, y, rcond=None)
    resid = y - Xs @ coef_s
    dof = n - k
    sigma2 = float(resid @ resid) / dof
    cov_s = sigma2 * np.linalg.pinv(Xs.T @ Xs)
    coef = coef_s / s
    cov = cov_s / np.outer(s, s)
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    q = float(student.ppf(0.975, dof))
    tss = float(((y - y.mean()) ** 2).sum())
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    names = spec["names"]
    return MapFit(
        which,
        dict(zip(names, map(float, coef))),
        dict(zip(names, map(float, se))),
        {nm: (float(c - q * e), float(c + q * e)) for nm, c, e in zip(names, coef, se)},
        1.0 - float(resid @ resid) / tss if tss > 0 else float("nan"),
        float(np.sqrt(sigma2)),
        n,
        resid,
        corr,
    )


def fit_map_file(path, which: str | None = None) -> MapFit:
    table = read_table(path)
    which = which or detect_map(table.columns)
    if which not in MAPS:
        raise FitError(f"unknown map {which!r}; choose one of {', '.join(MAPS)}")
    spec = MAPS[which]
    missing = [c for c in (*spec["inputs"], spec["output"]) if c not in table.columns]
    if missing:
        raise DataError(f"data file {path}: map {which} needs column(s) {missing}")
    return fit_map(table.columns, which)


def synthetic_table(values: dict, which: str, rng: np.random.Generator, n: int = 60, noise: float = 0.0) -> dict:
    """Steady-state points of a map from parameter values, with seeded noise (output units)."""
    spec = MAPS[which]
    if which == "eq15":
        cols = {"q": rng.uniform(5e-6, 5.5e-5, n), "omega_d": rng.uniform(90, 450, n)}
    elif which == "eq16":
        cols = {"omega_p": rng.uniform(45, 225, n), "h": rng.uniform(0.0, 0.012, n)}
    else:
        cols = {"n_d": rng.uniform(900, 4500, n)}
    X = np.column_stack(spec["design"](*(cols[c] for c in spec["inputs"])))
    coef = np.array([values[k] for k in spec["names"]])
    cols[spec["output"]] = X @ coef + rng.normal(0.0, noise, n)
    return cols
