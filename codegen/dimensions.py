"""The dimension record: every size and name of a generated library, once.

Computed from the derived model in one place; the header's macros, the
signatures, the thin C layer, the plant header and meta.json all print from
it, and every consumer downstream reads meta.json instead of typing a size
or a name again.
"""

from __future__ import annotations

from dataclasses import dataclass

from hmgen.derive.mechanism import Slider
from hmgen.derive.model import DerivedModel


@dataclass(frozen=True)
class Coordinate:
    name: str
    kind: str          # angle | displacement
    unit: str          # rad | m
    independent: bool


@dataclass(frozen=True)
class Dimensions:
    """Sizes and names of one mechanism's library.

    Attributes
    ----------
    nq, ndep : int
        Independent (actuated) and dependent coordinates.
    nloops, ndyads : int
        Loop-closing joints and closed-form solvers.
    np, ntheta : int
        Parameters (length of ``p[]``) and base parameters.
    q_names, qdep_names, param_names, theta_names : tuple of str
        In storage order.
    coordinates : tuple of Coordinate
        ``q_ind`` then ``q_dep``, with kind and unit.
    """

    nq: int
    ndep: int
    nloops: int
    ndyads: int
    np: int
    ntheta: int
    q_names: tuple
    qdep_names: tuple
    param_names: tuple
    theta_names: tuple
    coordinates: tuple

    @property
    def sizes(self) -> dict:
        return {"nq": self.nq, "ndep": self.ndep, "nloops": self.nloops, "ndyads": self.ndyads,
                "np": self.np, "ntheta": self.ntheta}


def dimensions(model: DerivedModel) -> Dimensions:
    mech = model.mechanism
    kinds = {ln.coordinate: ("displacement", "m") if isinstance(ln, Slider) else ("angle", "rad")
             for ln in mech.links}
    coords = tuple(Coordinate(str(q), *kinds[q], independent=q in mech.q_ind) for q in (*mech.q_ind, *mech.q_dep))
    return Dimensions(
        nq=len(mech.q_ind), ndep=len(mech.q_dep), nloops=len(mech.loops), ndyads=len(mech.solvers),
        np=len(mech.parameters), ntheta=len(model.base.retained),
        q_names=tuple(str(q) for q in mech.q_ind), qdep_names=tuple(str(q) for q in mech.q_dep),
        param_names=tuple(str(p.symbol) for p in mech.parameters), theta_names=tuple(model.base.names),
        coordinates=coords)
