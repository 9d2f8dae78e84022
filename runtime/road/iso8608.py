"""ISO 8608 random road profiles: the standard's classes A-H, as a sum of cosines by an inverse FFT.

ISO 8608:2016 gives the displacement PSD of a road class as
Gd(n) = Gd(n0) (n / n0)^-w, n0 = 0.1 cycles/m, waviness w = 2, with the geometric means of
Gd(n0) below (m^3). A profile of length L is the sum over the spatial frequencies
n_k = k / L of the band (1/100 .. 1/0.3 cycles/m) of cosines of amplitude
sqrt(2 Gd(n_k) / L) and phases drawn uniform in [0, 2 pi) from
``numpy.random.default_rng(seed)`` (PCG64, the same stream on every machine), summed by
numpy's inverse real FFT: its periodogram over L is the class line at every n_k.

Two tracks: the right track's phases are drawn after the left's; with a ``coherence`` c
in [0, 1] the right track is c z_left + sqrt(1 - c^2) z_own, so both tracks keep the
class's PSD and their coherence (correlation at every wavelength) is c (0: independent).
"""

from __future__ import annotations

import numpy as np

from vehicle_eom.runtime.errors import ParameterError

N0 = 0.1  # cycles/m
WAVINESS = 2.0
#: geometric means of Gd(n0) (m^3) of ISO 8608's classes
CLASSES = {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6, "F": 16384e-6, "G": 65536e-6,
           "H": 262144e-6}  # fmt: skip
WAVELENGTHS = (0.3, 100.0)  # m: the band generated


def class_psd(road_class: str, n) -> np.ndarray:
    """The class line Gd(n) (m^3) at spatial frequencies ``n`` (cycles/m)."""
    return CLASSES[check_class(road_class)] * (np.asarray(n, float) / N0) ** -WAVINESS


def check_class(road_class) -> str:
    c = str(road_class).upper()
    if c not in CLASSES:
        raise ParameterError(f"iso8608 road: class must be one of {', '.join(CLASSES)}, got {road_class!r}")
    return c


def profiles(road_class: str, length: float, step: float, seed: int, coherence: float = 0.0):
    """(x, z_left, z_right): two tracks of a class over [0, length] m at ``step`` m.

    ``step`` at most 0.1 m (a third of the shortest wavelength); the profile's period is
    ``length`` (its ends meet).
    """
    check_class(road_class)
    if not (np.isfinite(length) and length >= WAVELENGTHS[1]):
        raise ParameterError(f"iso8608 road: length must be at least {WAVELENGTHS[1]:g} m (the longest "
                             f"wavelength), got {length!r}")  # fmt: skip
    if not (np.isfinite(step) and 0 < step <= 0.1):
        raise ParameterError(f"iso8608 road: step must be in (0, 0.1] m (the shortest wavelength is 0.3 m), "
                             f"got {step!r}")  # fmt: skip
    if not (0.0 <= coherence <= 1.0):
        raise ParameterError(f"iso8608 road: coherence must be in [0, 1], got {coherence!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ParameterError(f"iso8608 road: seed must be a whole number, got {seed!r}")
    n = int(round(length / step))
    length = n * step
    rng = np.random.default_rng(int(seed))
    k = np.arange(n // 2 + 1)
    freq = k / length
    band = (freq >= 1 / WAVELENGTHS[1]) & (freq <= 1 / WAVELENGTHS[0])
    amp = np.zeros_like(freq)
    amp[band] = np.sqrt(2 * class_psd(road_class, freq[band]) / length)

    def track():
        phase = rng.uniform(0.0, 2 * np.pi, len(freq))
        spectrum = amp * np.exp(1j * phase) * n / 2  # irfft's scaling: cosine amplitude amp
        return np.fft.irfft(spectrum, n)

    left, own = track(), track()
    right = coherence * left + np.sqrt(1 - coherence**2) * own
    x = step * np.arange(n + 1)
    return x, np.append(left, left[0]), np.append(right, right[0])
