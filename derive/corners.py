"""The four corners of the car, in one place: index, axle, side and the suffix of their inputs.

Wheel i is 1 front left, 2 front right, 3 rear left, 4 rear right (the README's model
section). Every element and every per-wheel name (N1, mu_fl, M_b_rr, ...) takes the
corners from `CORNERS`. SymPy-free, so the runtime may read it too.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Corner:
    """One corner of the car.

    Parameters
    ----------
    index : int
        1 front left, 2 front right, 3 rear left, 4 rear right.
    axle : {"front", "rear"}
    side : {"left", "right"}
    """

    index: int
    axle: str
    side: str

    @property
    def front(self) -> bool:
        return self.axle == "front"

    @property
    def left(self) -> bool:
        return self.side == "left"

    @property
    def axle_short(self) -> str:
        """``f`` or ``r``: the suffix of per-axle parameters (c_ok_f, k_arb_r)."""
        return self.axle[0]

    @property
    def suffix(self) -> str:
        """``fl``, ``fr``, ``rl`` or ``rr``: the suffix of per-wheel inputs (mu_fl, M_b_rr)."""
        return self.axle[0] + self.side[0]

    @property
    def label(self) -> str:
        """``front left`` ... for descriptions."""
        return f"{self.axle} {self.side}"

    @property
    def y_sign(self) -> int:
        """+1 on the left (N.y and B.y point left), -1 on the right."""
        return 1 if self.left else -1


CORNERS: tuple[Corner, ...] = (
    Corner(1, "front", "left"),
    Corner(2, "front", "right"),
    Corner(3, "rear", "left"),
    Corner(4, "rear", "right"),
)
#: wheel indices, all and by axle
WHEELS: tuple[int, ...] = tuple(c.index for c in CORNERS)
FRONT: tuple[int, ...] = tuple(c.index for c in CORNERS if c.front)
REAR: tuple[int, ...] = tuple(c.index for c in CORNERS if not c.front)
LEFT: tuple[int, ...] = tuple(c.index for c in CORNERS if c.left)
#: the suffix of each wheel's inputs (M_b_fl, mu_fl, ...)
WHEEL_SUFFIX: dict[int, str] = {c.index: c.suffix for c in CORNERS}
#: the two axles, front first, with their wheels
AXLES: dict[str, tuple[int, ...]] = {"front": FRONT, "rear": REAR}


def corner(i: int) -> Corner:
    """The corner of wheel ``i``."""
    for c in CORNERS:
        if c.index == i:
            return c
    raise ValueError(f"no wheel {i!r}; the wheels are {', '.join(map(str, WHEELS))}")
