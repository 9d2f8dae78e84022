"""ISO 2631-1:1997 frequency weightings W_k (vertical) and W_d (horizontal), weighted r.m.s. and VDV.

The weightings are the standard's (Annex A) products of analogue filters, p = j 2 pi f:

- band limiting: high-pass p^2 / (p^2 + p w1 / Q1 + w1^2) and low-pass
  w2^2 / (p^2 + p w2 / Q2 + w2^2), Q1 = Q2 = 1 / sqrt(2);
- acceleration-velocity transition: (1 + p / w3) / (1 + p / (Q4 w4) + p^2 / w4^2);
- upward step (W_k only): (1 + p / (Q5 w5) + p^2 / w5^2) / (1 + p / (Q6 w6) + p^2 / w6^2) (w5 / w6)^2.

Parameters (Hz): W_k f1 0.4, f2 100, f3 12.5, f4 12.5, Q4 0.63, f5 2.37, Q5 0.91, f6 3.35,
Q6 0.91; W_d f1 0.4, f2 100, f3 2.0, f4 2.0, Q4 0.63. A signal sampled at fs is filtered by
the bilinear transform of that analogue filter (scipy.signal), as second-order sections.
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_eom.runtime.errors import ParameterError

Q_BAND = 1 / math.sqrt(2)
WEIGHTINGS = {
    "Wk": {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "Q4": 0.63, "f5": 2.37, "Q5": 0.91, "f6": 3.35, "Q6": 0.91},
    "Wd": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "Q4": 0.63},
}


def _w(f):
    return 2 * math.pi * f


def analogue(weighting: str) -> tuple[np.ndarray, np.ndarray]:
    """(numerator, denominator) polynomials in p (highest power first) of ``weighting`` ("Wk" or "Wd")."""
    if weighting not in WEIGHTINGS:
        raise ParameterError(f"weighting must be one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    c = WEIGHTINGS[weighting]
    w1, w2, w3, w4 = (_w(c[k]) for k in ("f1", "f2", "f3", "f4"))
    num = np.polymul([1.0, 0.0, 0.0], [w2**2])
    den = np.polymul([1.0, w1 / Q_BAND, w1**2], [1.0, w2 / Q_BAND, w2**2])
    num = np.polymul(num, [1 / w3, 1.0])
    den = np.polymul(den, [1 / w4**2, 1 / (c["Q4"] * w4), 1.0])
    if "f5" in c:
        w5, w6 = _w(c["f5"]), _w(c["f6"])
        num = np.polymul(num, np.array([1 / w5**2, 1 / (c["Q5"] * w5), 1.0]) * (w5 / w6) ** 2)
        den = np.polymul(den, [1 / w6**2, 1 / (c["Q6"] * w6), 1.0])
    return num, den


def gain(weighting: str, f) -> np.ndarray:
    """|W(j 2 pi f)| of the analogue weighting at frequencies ``f`` (Hz)."""
    num, den = analogue(weighting)
    p = 1j * 2 * np.pi * np.asarray(f, float)
    return np.abs(np.polyval(num, p) / np.polyval(den, p))


def weight(signal, fs: float, weighting: str = "Wk") -> np.ndarray:
    """``signal`` (m/s^2, sampled at ``fs`` Hz) through the weighting: the bilinear transform of the
    analogue filter, as second-order sections (fs well above 200 Hz keeps the band limit's shape)."""
    from scipy import signal as sig

    return sig.sosfilt(sections(weighting, fs), np.asarray(signal, float))


def sections(weighting: str, fs: float) -> np.ndarray:
    """The second-order sections (rows b0 b1 b2 1 a1 a2) of ``weighting`` at ``fs`` Hz that `weight`
    runs: the bilinear transform of the analogue filter."""
    from scipy import signal as sig

    if not (isinstance(fs, (int, float)) and fs > 0):
        raise ParameterError(f"fs must be a positive sampling rate in Hz, got {fs!r}")
    num, den = analogue(weighting)
    b, a = sig.bilinear(num, den, fs)
    return sig.tf2sos(b, a)


def weighted_rms(signal, fs: float, weighting: str = "Wk") -> float:
    """The frequency-weighted r.m.s. a_w (m/s^2) of ``signal`` (ISO 2631-1 eq 1)."""
    aw = weight(signal, fs, weighting)
    return float(np.sqrt(np.mean(aw**2)))


def vdv(signal, fs: float, weighting: str = "Wk") -> float:
    """The vibration dose value (m/s^1.75): (integral of a_w^4 dt)^(1/4) (ISO 2631-1 eq 5)."""
    aw = weight(signal, fs, weighting)
    return float((np.sum(aw**4) / fs) ** 0.25)
