"""The modes of a linearised model (runtime/studies/modes.py): a typed result with a table and a chart.

Each eigenvalue lambda of A is a mode: undamped frequency |lambda| / 2 pi, damped frequency
|Im lambda| / 2 pi, damping ratio -Re lambda / |lambda|; a complex pair is one mode (the
member with Im lambda > 0). What moves in a mode is given by participation factors
p_k = |v_k w_k| / sum |v_j w_j| (v the right, w the left eigenvector, w v = 1): they do not
depend on the units or the scaling of the states, and they add up to 1 over the states.
Those of a coordinate and its rate are summed into the coordinate's share.

Rigid-body modes are real zero eigenvalues: a state that no derivative depends on (the
position x_c, y_c, the wheel angles gamma_i, the crank angle phi_d: a column of zeros in A)
is one each; a zero eigenvalue of the others (the heading psi with the velocity turned
with it) is one too when |lambda| <= `RIGID_TOL` max |lambda|. They are kept in
``Modes.rigid`` and left out of the sequence, the table and the chart.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.display import html_table
from vehicle_eom.runtime.errors import ParameterError

#: a zero eigenvalue of the states that are not pure integrators: |lambda| <= RIGID_TOL max |lambda|
RIGID_TOL = 1e-8
#: what a coordinate's motion is called in a mode's name
MOTIONS = {
    "x_c": "surge", "y_c": "lateral", "z_c": "heave", "psi": "yaw", "theta": "pitch", "phi": "roll",
    "gamma1": "wheel spin FL", "gamma2": "wheel spin FR", "gamma3": "wheel spin RL", "gamma4": "wheel spin RR",
    "z_u1": "wheel hop FL", "z_u2": "wheel hop FR", "z_u3": "wheel hop RL", "z_u4": "wheel hop RR",
    "delta": "steering", "phi_d": "engine", "dl_twist": "driveline twist", "q_fuel": "fuel delivery",
}  # fmt: skip
#: a coordinate named in a mode's name when its share is at least this
NAMED_SHARE = 0.2


@dataclass(frozen=True)
class Mode:
    """One mode: its eigenvalue (1/s), frequencies (Hz), damping ratio and participation by coordinate."""

    eigenvalue: complex
    participation: dict  # coordinate (or extra state) -> share, largest first, adding up to 1
    rigid: bool = False

    @property
    def frequency(self) -> float:
        """Undamped natural frequency |lambda| / 2 pi, Hz."""
        return abs(self.eigenvalue) / (2 * math.pi)

    @property
    def damped_frequency(self) -> float:
        """|Im lambda| / 2 pi, Hz (0 for a real mode)."""
        return abs(self.eigenvalue.imag) / (2 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """-Re lambda / |lambda| (1 for a decaying real mode, negative when unstable; nan if rigid)."""
        return -self.eigenvalue.real / abs(self.eigenvalue) if abs(self.eigenvalue) > 0 else math.nan

    @property
    def oscillatory(self) -> bool:
        return self.eigenvalue.imag != 0

    @property
    def kind(self) -> str:
        return "rigid-body" if self.rigid else "oscillatory" if self.oscillatory else "real"

    @property
    def name(self) -> str:
        """The motions of the coordinates with a share of at least `NAMED_SHARE`, e.g. ``roll + yaw``."""
        named = [c for c, s in self.participation.items() if s >= NAMED_SHARE] or list(self.participation)[:1]
        return " + ".join(dict.fromkeys(_motion(c) for c in named))

    def dominant(self, n: int = 3) -> list[str]:
        """The ``n`` coordinates with the largest shares."""
        return list(self.participation)[:n]

    def share(self, *coordinates: str) -> float:
        """The summed share of ``coordinates`` in this mode."""
        return float(sum(self.participation.get(c, 0.0) for c in coordinates))

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "eigenvalue_real_1_s": self.eigenvalue.real,
                "eigenvalue_imag_rad_s": self.eigenvalue.imag, "frequency_hz": self.frequency,
                "damped_frequency_hz": self.damped_frequency,
                "damping_ratio": None if self.rigid else self.damping_ratio,
                "participation": dict(self.participation)}  # fmt: skip

    def cells(self) -> tuple:
        """The row of the modes table (`HEADER`)."""
        moves = ", ".join(f"{c} {100 * s:.0f}%" for c, s in list(self.participation.items())[:3])
        lam = self.eigenvalue
        ev = f"{lam.real:.4g}" + (f" ± {abs(lam.imag):.4g}j" if lam.imag else "")
        zeta = f"{self.damping_ratio:.3f}"
        return self.name, f"{self.frequency:.4g}", f"{self.damped_frequency:.4g}", zeta, ev, moves


def _motion(coordinate: str) -> str:
    if coordinate.startswith("M_brake"):
        return f"brake actuator {coordinate[7:]}"
    return MOTIONS.get(coordinate, coordinate)


HEADER = ("mode", "f_n [Hz]", "f_d [Hz]", "zeta [-]", "eigenvalue [1/s]", "moves most (participation)")


@dataclass(frozen=True, eq=False)
class Modes(Sequence):
    """The modes of a `Linearisation`, sorted by undamped frequency; rigid-body modes in ``rigid``.

    Reads as a sequence of `Mode` (``modes[0]``, ``len(modes)``); ``find(...)`` the mode a set
    of coordinates moves most in; ``plot()`` a chart; ``save(folder)`` modes.json and modes.png.
    """

    modes: tuple
    rigid: tuple
    linearisation: object

    def __getitem__(self, k):
        return self.modes[k]

    def __len__(self) -> int:
        return len(self.modes)

    @property
    def point(self):
        return self.linearisation.point

    def find(self, *coordinates: str, n: int = 1) -> list[Mode]:
        """The ``n`` modes in which ``coordinates`` have the largest summed share."""
        known = {c for m in self.modes for c in m.participation}
        for c in coordinates:
            if c not in known:
                raise ParameterError(f"coordinate {c!r} moves in no mode; the coordinates: {', '.join(sorted(known))}")
        return sorted(self.modes, key=lambda m: -m.share(*coordinates))[:n]

    def _title(self) -> str:
        p = self.point
        return (f"Modes of {p.variant} at {p.describe()} (gear {p.gear}): {len(self)} modes, "
                f"{len(self.rigid)} rigid-body left out (.rigid)")  # fmt: skip

    def table(self) -> str:
        """The modes as a fixed-width text table (the command line prints it)."""
        rows = [HEADER] + [m.cells() for m in self.modes]
        widths = [max(len(r[k]) for r in rows) for k in range(len(HEADER))]
        return "\n".join("  ".join(c.ljust(w) if k in (0, 5) else c.rjust(w) for k, (c, w) in
                                   enumerate(zip(r, widths))).rstrip() for r in rows)  # fmt: skip

    def __repr__(self) -> str:
        return self._title() + "\n" + self.table()

    def _repr_html_(self) -> str:
        rigid = ", ".join(m.dominant(1)[0] for m in self.rigid)
        return html_table(HEADER, [m.cells() for m in self.modes], caption=self._title(),
                          note=f"rigid-body modes (zero eigenvalues): {rigid}")  # fmt: skip

    def to_dict(self) -> dict:
        """Every mode (rigid-body ones too) with units, and the operating point."""
        return {"operating_point": self.point.to_dict(),
                "units": {"eigenvalue_real_1_s": "1/s", "eigenvalue_imag_rad_s": "rad/s", "frequency_hz": "Hz",
                          "damped_frequency_hz": "Hz", "damping_ratio": "-", "participation": "-"},
                "modes": [m.to_dict() for m in self.modes],
                "rigid_body_modes": [m.to_dict() for m in self.rigid]}  # fmt: skip

    def plot(self):
        """A matplotlib Figure: the eigenvalues in the complex plane with lines of constant damping
        ratio, and the damping ratio of each mode over its undamped frequency."""
        from vehicle_eom.runtime.reports.modal_chart import modes_figure

        return modes_figure(self)

    def save(self, folder: Path, plots: bool = True) -> list[Path]:
        """Write modes.json (and modes.png) into ``folder``, each file whole or not at all."""
        import json

        from vehicle_eom.runtime.files import atomic_write_text, output_path

        folder = output_path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "modes.json"
        atomic_write_text(path, json.dumps(self.to_dict(), indent=2) + "\n")
        written = [path]
        if plots:
            from vehicle_eom.runtime.reports.plots import save_figure

            written.append(save_figure(self.plot(), folder / "modes.png"))
        return written


def coordinate_of(state: str, coordinates) -> str:
    """The coordinate a state belongs to (q_i and q_i_dot -> q_i); an extra state is its own."""
    if state.endswith("_dot") and state[:-4] in coordinates:
        return state[:-4]
    return state


def modes_of(lin) -> Modes:
    """The `Modes` of a `Linearisation` (module docstring)."""
    A = lin.A
    names = list(lin.states)
    integrators = [j for j in range(A.shape[1]) if not np.any(A[:, j])]
    keep = [j for j in range(A.shape[1]) if j not in integrators]
    lam, V = np.linalg.eig(A[np.ix_(keep, keep)])
    W = np.linalg.inv(V)  # rows: the left eigenvectors, scaled so that W V = I
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    modes, rigid = [], [Mode(0j, {coordinate_of(names[j], lin.coordinates): 1.0}, rigid=True) for j in integrators]
    for k, value in enumerate(lam):
        if value.imag < 0:
            continue  # the conjugate of a mode already listed
        p = np.abs(V[:, k] * W[k, :])
        shares: dict = {}
        for j, pj in zip(keep, p / p.sum()):
            c = coordinate_of(names[j], lin.coordinates)
            shares[c] = shares.get(c, 0.0) + float(pj)
        shares = dict(sorted(shares.items(), key=lambda kv: -kv[1]))
        if abs(value) <= RIGID_TOL * scale:
            rigid.append(Mode(complex(0.0), shares, rigid=True))
        else:
            modes.append(Mode(complex(value), shares))
    modes.sort(key=lambda m: (m.frequency, -m.eigenvalue.imag))
    return Modes(tuple(modes), tuple(rigid), lin)
