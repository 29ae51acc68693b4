"""Minimal base inertial parameters and the regressor (property (f)).

The dynamics are linear in the standard parameters (J, MX, M) of every link,
but not all of them are identifiable: some columns of the standard
regressor are zero or linear combinations of others.  The grouping follows
from the topology by two rules, both statements that a point mass at a joint
behaves the same whichever body carries it:

1. The mass ``M`` of a link is a point mass at its proximal joint.  At a
   ground joint it never moves (its column is zero); at the distal point of
   a parent link at distance ``l`` it is equivalent to adding
   (l**2 M, l M, M) to the parent's (J, MX, M).
2. At a joint that closes a loop, a point mass may be carried by either of
   the two links that meet there; that equivalence removes one more
   parameter (the first moment of the second link).

The geometry (lengths) is known, so the grouping coefficients are
expressions in the lengths.  Minimality is not assumed: the test suite
checks that the stacked base regressor has full column rank and that
``tau = Y theta`` holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .lagrangian import Dynamics, standard_parameters
from .mechanism import Mechanism, Slider


@dataclass(frozen=True)
class BaseParameters:
    """Attributes
    ----------
    retained : tuple of Symbol
        Standard parameters whose regressor columns form the base regressor.
    theta_std : Matrix (n_theta, 1)
        Base parameters in terms of the standard parameters.
    regressor : Matrix (n_ind, n_theta)
        Y with tau = Y theta; expressions in q_all, dq, ddq, lengths and the
        intermediate dependent velocities (``Dynamics.intermediates``).
    names : tuple of str
        A readable name for each base parameter.
    """

    retained: tuple
    theta_std: sp.Matrix
    regressor: sp.Matrix
    names: tuple


def derive_base_parameters(mech: Mechanism, dyn: Dynamics) -> BaseParameters:
    std = standard_parameters(mech)
    sym = {(s.link, s.kind): s.symbol for s in std}
    # column[pi] is the regressor column of pi written as a combination of
    # (placeholders for) other columns; placeholders are the symbols themselves.
    column = {s.symbol: s.symbol for s in std}
    parent_of = {}
    for ln in mech.links:
        parent = mech.link_ending_at(ln.proximal)
        parent_of[ln.name] = parent

    def point_mass(link, distance=None):
        # A slider's pin moves with the block: a point mass there is the
        # block's own mass.
        if isinstance(link, Slider):
            return column[sym[(link.name, "M")]]
        return (column[sym[(link.name, "M")]] + distance * column[sym[(link.name, "MX")]]
                + distance**2 * column[sym[(link.name, "J")]])

    for ln in mech.links:  # tree order: parents first
        if isinstance(ln, Slider):  # its mass moves with it: nothing to transfer
            continue
        parent = parent_of[ln.name]
        column[sym[(ln.name, "M")]] = sp.Integer(0) if parent is None else point_mass(parent, parent.length)

    for lp in mech.loops:
        la, lb = mech.link_ending_at(lp.a), mech.link_ending_at(lp.b)
        if isinstance(la, Slider):
            la, lb = lb, la
        pm_a = point_mass(la, getattr(la, "length", None))
        if isinstance(lb, Slider):
            column[sym[(lb.name, "M")]] = sp.expand(pm_a)
        else:
            column[sym[(lb.name, "MX")]] = sp.expand(
                (pm_a - column[sym[(lb.name, "M")]] - lb.length**2 * column[sym[(lb.name, "J")]]) / lb.length)

    retained = tuple(s.symbol for s in std if column[s.symbol] == s.symbol)
    # Resolve chains until only retained placeholders remain.
    for _ in range(len(std)):
        changed = False
        for s in std:
            new = sp.expand(column[s.symbol].xreplace({k: v for k, v in column.items() if k not in retained}))
            if new != column[s.symbol]:
                column[s.symbol], changed = new, True
        if not changed:
            break
    theta = sp.Matrix([sp.expand(sum(s.symbol * column[s.symbol].coeff(r) for s in std)) for r in retained])
    # The projected form is linear in the same parameters and much smaller.
    Y = dyn.inverse_dynamics_projected.jacobian(retained)
    names = tuple(_name(r, theta[i]) for i, r in enumerate(retained))
    return BaseParameters(retained, theta, Y, names)


def _name(r: sp.Symbol, expr: sp.Expr) -> str:
    return f"{r}" if expr == r else f"{r}_grouped"
