"""Closed-form inverse kinematics of the output point, where it applies.

It applies to a five-bar-like description: one RRR dyad whose meeting
joint is the output, each of its two links hinged at the distal point of a
crank that turns about a ground point with an independent coordinate.  The
output X then fixes each crank through its own "proximal dyad" (crank of
length lc from the ground pivot G, coupler of length lk from X): two
circles meeting at the crank's distal point E, the same construction as an
RRR dyad with the target as the second hinge.

Branch of a proximal dyad, sign beta: +1 puts E to the left of the
directed line G -> X (the RRR dyad's convention with the target in the
place of the second hinge).  Where the description does not have this
shape, :func:`inverse_kinematics` returns the reason instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .mechanism import Link, Mechanism, RRRDyad


@dataclass(frozen=True)
class Chain:
    """One proximal dyad: the crank (independent coordinate ``coordinate``,
    pivot ``ground``, distal point ``elbow``) and the coupler from the
    elbow to the output."""

    coordinate: sp.Symbol
    index: int          # position of the coordinate in q_ind
    ground: str
    elbow: str
    crank_length: sp.Expr
    coupler: str
    coupler_length: sp.Expr


@dataclass(frozen=True)
class InverseKinematics:
    """SymPy expressions in the parameters, the target (x, y), the branch
    signs beta (one per chain, in q_ind order) and, for the servo form, the
    CV coordinate.

    q : the independent coordinates, in q_ind order
    margins : per chain, >= 0 iff it reaches the target (dimensionless)
    measures : per chain |sin| between crank and coupler; and the dyad's
    fk_measure, fk_mode : the assembled configuration's singularity
        measure and its assembly-mode sign (+1 / -1, the RRR convention)
    servo : {cv index: (servo angle, gap [m], servo margin, servo measure,
        fk measure)} with the CV coordinate given as ``q_cv``
    """

    chains: tuple
    target: tuple
    beta: tuple
    q_cv: sp.Symbol
    q: tuple
    margins: tuple
    measures: tuple
    fk_measure: sp.Expr
    fk_mode: sp.Expr
    servo: dict


def _meet(A, la, B, lb, s):
    """Angle of the segment from A (length la) to the point E where it
    meets a segment of length lb from B; s = +1 puts E left of A -> B.
    Returns (angle, (cos, sin) of it, margin w2 >= 0 iff they meet, |sin|
    at E).  In units
    of la + lb, as the RRR dyad (derive/kinematics.py) does, so the margin
    is dimensionless."""
    unit = la + lb
    ka, kb = la / unit, lb / unit
    dx, dy = (B[0] - A[0]) / unit, (B[1] - A[1]) / unit
    r2 = dx**2 + dy**2
    u = (ka**2 + r2 - kb**2) / 2
    w2 = (1 - r2) * (r2 - (ka - kb) ** 2) / 4
    w = sp.sqrt(w2)
    ya, xa = u * dy + s * w * dx, u * dx - s * w * dy
    # |(xa, ya)| = r2 ka exactly; cross(E - A, B - E) = w (la + lb)^2, so the sine at E is w / (ka kb)
    return sp.atan2(ya, xa), (xa / (r2 * ka), ya / (r2 * ka)), w2, w / (ka * kb)


def _chains(mech: Mechanism):
    if mech.output is None:
        return None, "the description names no output point"
    if len(mech.solvers) != 1 or not isinstance(mech.solvers[0], RRRDyad):
        return None, "generated IK covers one RRR dyad meeting at the output (a five-bar); this has " + \
            ", ".join(type(s).__name__ for s in mech.solvers)
    dyad = mech.solvers[0]
    la, lb = mech.link(dyad.link_a), mech.link(dyad.link_b)
    ends = {la.distal, lb.distal}
    partners = {p for lp in mech.loops for p in (lp.a, lp.b) if {lp.a, lp.b} & ends}
    if mech.output not in ends | partners:
        return None, f"the output {mech.output} is not the joint where the dyad's links meet"
    ground = {g.name for g in mech.ground}
    out = []
    for link in (la, lb):
        crank = mech.link_ending_at(link.proximal)
        if not isinstance(crank, Link) or crank.proximal not in ground or crank.angle not in mech.q_ind:
            return None, f"link {link.name} is not hinged to a crank driven from the ground"
        out.append(Chain(crank.angle, mech.q_ind.index(crank.angle), crank.proximal, crank.distal,
                         crank.length, link.name, link.length))
    if sorted(c.index for c in out) != list(range(len(mech.q_ind))):
        return None, "the two cranks are not the independent coordinates"
    return tuple(sorted(out, key=lambda c: c.index)), ""


def inverse_kinematics(mech: Mechanism) -> InverseKinematics | str:
    """The closed forms, or a sentence saying why they do not apply."""
    chains, why = _chains(mech)
    if chains is None:
        return why
    G = {g.name: (g.x, g.y) for g in mech.ground}
    X = sp.symbols("ik_x ik_y", real=True)
    beta = sp.symbols(f"ik_beta1:{len(chains) + 1}", real=True)
    q_cv = sp.Symbol("ik_q_cv", real=True)
    q, trig, margins, measures = [], [], [], []
    for c, b in zip(chains, beta):
        ang, cs, w2, meas = _meet(G[c.ground], c.crank_length, X, c.coupler_length, b)
        q.append(ang)
        trig.append(cs)
        margins.append(w2)
        measures.append(meas)
    dyad = mech.solvers[0]
    by_link = {c.coupler: c for c in chains}
    ca_, cb_ = by_link[dyad.link_a], by_link[dyad.link_b]

    def elbow(c, cs):
        g = G[c.ground]
        return (g[0] + c.crank_length * cs[0], g[1] + c.crank_length * cs[1])

    def fk(ea, eb):
        # RRR convention: +1 puts the joint left of the directed line Ea -> Eb
        side = (eb[0] - ea[0]) * (X[1] - ea[1]) - (eb[1] - ea[1]) * (X[0] - ea[0])
        cross = (X[0] - ea[0]) * (X[1] - eb[1]) - (X[1] - ea[1]) * (X[0] - eb[0])
        return sp.Abs(cross) / (ca_.coupler_length * cb_.coupler_length), side / sp.Abs(side)

    fk_measure, fk_mode = fk(elbow(ca_, trig[ca_.index]), elbow(cb_, trig[cb_.index]))
    servo = {}
    if len(chains) == 2:
        for cv in chains:
            sv = next(c for c in chains if c is not cv)
            e_cv = elbow(cv, (sp.cos(q_cv), sp.sin(q_cv)))
            gap = sp.sqrt((X[0] - e_cv[0]) ** 2 + (X[1] - e_cv[1]) ** 2) - cv.coupler_length
            ang, cs, w2, meas = _meet(G[sv.ground], sv.crank_length, X, sv.coupler_length, beta[0])
            e_sv = elbow(sv, cs)
            fm, _ = fk(e_cv, e_sv) if cv is ca_ else fk(e_sv, e_cv)
            servo[cv.index] = (ang, gap, w2, meas, fm)
    return InverseKinematics(chains, X, beta, q_cv, tuple(q), tuple(margins), tuple(measures), fk_measure,
                             fk_mode, servo)
