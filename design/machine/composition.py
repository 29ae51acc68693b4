"""A link's bar plus point counterweights -> the link's mass, mass centre and inertia.

Every link of a description carries one mass ``m``, a mass centre at
``Lc`` along the link from its proximal joint, and an inertia ``I`` about
that centre.  A counterweight is a mass ``m_j`` at a signed position
``s_j`` along the same axis (negative: behind the proximal joint), with its
own inertia ``I_j`` about its centre (a disc of radius r: m r^2 / 2).  The
composite has the parts' zeroth, first and second moments about the
proximal joint:

    m  = m_b + sum m_j
    Lc = (m_b Lc_b + sum m_j s_j) / m
    I  = I_b + m_b (Lc_b - Lc)^2 + sum (I_j + m_j (s_j - Lc)^2)

(parallel-axis theorem), so ``I + m Lc^2`` equals the parts' inertia about
the joint.  The functions work on floats and on CasADi symbols alike.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Part:
    """A rigid part on a link's axis: mass [kg], position of its centre
    along the link from the proximal joint [m], inertia about its centre [kg m^2]."""

    mass: object
    position: object
    inertia: object = 0.0


def compose(bar: Part, weights) -> Part:
    """The composite of ``bar`` and the parts ``weights`` (see the module docstring)."""
    m = bar.mass
    first = bar.mass * bar.position
    for w in weights:
        m = m + w.mass
        first = first + w.mass * w.position
    c = first / m
    inertia = bar.inertia + bar.mass * (bar.position - c) ** 2
    for w in weights:
        inertia = inertia + w.inertia + w.mass * (w.position - c) ** 2
    return Part(m, c, inertia)


def scaled_bar(bar: Part, length, length0) -> Part:
    """A bar of uniform cross-section stretched from ``length0`` to ``length``:
    mass and mass-centre offset scale with the length, inertia with its cube."""
    r = length / length0
    return Part(bar.mass * r, bar.position * r, bar.inertia * r ** 3)


def disc_inertia(mass, radius):
    """A disc's inertia about its centre [kg m^2]."""
    return 0.5 * mass * radius ** 2
