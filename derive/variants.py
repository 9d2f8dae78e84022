"""Model variants: which engine approach, tyre law, steering geometry, driven axle, DOF and tyre relaxation.

Kept free of SymPy so that ``vehicle-eom derive --check`` starts fast.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from .errors import DerivationError

#: Short names of the engine approaches, as used on the command line and in variants.
APPROACHES = {"1": "quasi_steady", "1l": "quasi_steady_linear", "2": "transient_fuel", "2s": "fuel_state"}
#: Tyre laws of the variants shipped in generated/ (the laws themselves are registered in
#: derive.elements.tyre.TYRE_LAWS; a model set's manifest lists those it holds).
SHIPPED_TYRES = ("mf", "tanh")
#: The Magic Formula 6.1 / PAC2002 tyre with its coefficients from .tir files (derive/mf61.py,
#: derive/elements/mf61_tyre.py); its variants may carry tyre relaxation.
MF61_TYRE = "mf61"


def variant_name(
    approach: str = "1",
    tyre: str = "mf",
    steering: str = "parallel",
    driven_axle: str = "rear",
    dof: str = "smooth",
    relaxation: bool = False,
    hop: bool = False,
) -> str:
    """The variant name of these options, e.g. ``a1-mf``, ``a2-tanh-ackermann-vdof`` or ``a1-mf61-relax-hop``.

    The one place variant names are built (ModelSpec.name, scenarios, the command line).
    """
    parts = [f"a{approach}", tyre]
    if steering != "parallel":
        parts.append(steering)
    if driven_axle != "rear":
        parts.append(f"{driven_axle}wd")
    if dof == "variable":
        parts.append("vdof")
    if relaxation:
        parts.append("relax")
    if hop:
        parts.append("hop")
    return "-".join(parts)


@dataclass(frozen=True)
class ModelSpec:
    """One variant of the model.

    Parameters
    ----------
    approach : {"1", "1l", "2", "2s"}
        Engine representation: Approach 1 on eq 15-16 or on eq 13; Approach 2 by eq 18
        or by its fuel-delivery state form.
    tyre : {"mf", "tanh", "mf61"}
        Tyre law: Magic Formula of the combined slip, the smooth saturating tanh law, or
        Magic Formula 6.1 / PAC2002 with coefficients per axle (from .tir files).
    steering : {"parallel", "ackermann"}
    driven_axle : {"rear", "front"}
    dof : {"smooth", "variable"}
        ``smooth``: twelve DOF, every tyre force from the slip law. ``variable``: per
        wheel a rolling constraint whose multiplier is the longitudinal tyre force, on
        or off by the mode inputs mode1..mode4 (the runtime switches them).
    relaxation : bool
        ``mf61`` only: first-order relaxation of each wheel's slip ratio and slip angle
        (eight states beside the twelve DOF).
    hop : bool
        Unsprung masses: per corner a wheel carrier with its own vertical coordinate
        z_u_i, suspension and tyre springs and dampers (16 DOF, derive/elements/hop.py).
        Not with a variable number of DOF.
    """

    approach: str = "1"
    tyre: str = "mf"
    steering: str = "parallel"
    driven_axle: str = "rear"
    dof: str = "smooth"
    relaxation: bool = False
    hop: bool = False

    def __post_init__(self):
        if self.approach not in APPROACHES:
            raise DerivationError(f"unknown approach {self.approach!r}; choose one of {sorted(APPROACHES)}")
        if self.tyre not in SHIPPED_TYRES + (MF61_TYRE,):
            from .elements.tyre import TYRE_LAWS  # SymPy: only for a law not shipped

            if self.tyre not in TYRE_LAWS:
                raise DerivationError(
                    f"unknown tyre law {self.tyre!r}; registered laws: {', '.join(sorted(TYRE_LAWS))} "
                    "(register a function g(sigma, p) in vehicle_eom.derive.elements.tyre.TYRE_LAWS)"
                )
        if self.steering not in ("parallel", "ackermann"):
            raise DerivationError(f"unknown steering {self.steering!r}; use 'parallel' or 'ackermann'")
        if self.driven_axle not in ("rear", "front"):
            raise DerivationError(f"unknown driven axle {self.driven_axle!r}; use 'rear' or 'front'")
        if self.dof not in ("smooth", "variable"):
            raise DerivationError(f"unknown dof {self.dof!r}; use 'smooth' or 'variable'")
        if self.tyre == MF61_TYRE and self.dof != "smooth":
            raise DerivationError("the mf61 tyre has no variable-DOF variant; use dof 'smooth'")
        if self.relaxation and self.tyre != MF61_TYRE:
            raise DerivationError(f"tyre relaxation comes with the mf61 tyre only, not {self.tyre!r}")
        if self.hop and self.dof != "smooth":
            raise DerivationError(
                "the unsprung masses (-hop) come with the smooth twelve-DOF tyre forces only; drop '-vdof' or '-hop'"
            )

    @property
    def name(self) -> str:
        """Variant name, e.g. ``a1-mf`` (options other than the defaults are appended)."""
        return variant_name(
            self.approach, self.tyre, self.steering, self.driven_axle, self.dof, self.relaxation, self.hop
        )

    @classmethod
    def from_name(cls, name: str) -> ModelSpec:
        bits = name.split("-")
        if len(bits) < 2 or not bits[0].startswith("a"):
            raise DerivationError(f"cannot read variant name {name!r}; expected e.g. 'a1-mf' or 'a2-tanh-ackermann'")
        kw = {"approach": bits[0][1:], "tyre": bits[1]}
        for b in bits[2:]:
            if b == "ackermann":
                kw["steering"] = b
            elif b == "frontwd":
                kw["driven_axle"] = "front"
            elif b == "vdof":
                kw["dof"] = "variable"
            elif b == "relax":
                kw["relaxation"] = True
            elif b == "hop":
                kw["hop"] = True
            else:
                raise DerivationError(f"unknown option {b!r} in variant name {name!r}")
        return cls(**kw)


#: The variants exported to generated/: every engine approach with both tyre laws, the
#: paper's two approaches with a variable number of DOF, and the paper's two approaches
#: with the Magic Formula 6.1 tyre, without and with relaxation; and with unsprung masses
#: (-hop) the paper's two approaches on the Magic Formula and Approach 1 on Magic Formula 6.1.
VARIANTS: tuple[ModelSpec, ...] = (
    tuple(ModelSpec(approach=a, tyre=t) for a, t in itertools.product(APPROACHES, SHIPPED_TYRES))
    + (ModelSpec(approach="1", dof="variable"), ModelSpec(approach="2", dof="variable"))
    + tuple(ModelSpec(approach=a, tyre=MF61_TYRE, relaxation=r) for r in (False, True) for a in ("1", "2"))
    + (ModelSpec(approach="1", hop=True), ModelSpec(approach="2", hop=True), ModelSpec(tyre=MF61_TYRE, hop=True))
)
