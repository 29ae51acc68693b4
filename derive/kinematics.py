"""Positions, loop closure and velocity maps of a planar closed chain.

Following the textbook workflow for closed chains: write the open tree in
*all* coordinates (independent and dependent), add the holonomic loop
constraints, and obtain the dependent velocities by implicit
differentiation of the constraints - never by differentiating a closed-form
solution, which would be much larger and lose accuracy near singularities.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .mechanism import Mechanism, MechanismError, RRPDyad, RRRDyad, Slider


@dataclass(frozen=True)
class Kinematics:
    """Kinematic quantities, all in terms of the full coordinate vector.

    Attributes
    ----------
    q_all : tuple of Symbol
        ``q_ind + q_dep``.
    points : dict name -> Matrix (2, 1)
        Position of every named point [m].
    com : dict link name -> Matrix (2, 1)
        Mass-centre position of every link [m].
    holonomic_constraints : Matrix (n_dep, 1)
        Loop-closure residuals phi(q_all) = 0 [m].
    phi_ind, phi_dep : Matrix
        Jacobians of the constraints w.r.t. ``q_ind`` and ``q_dep``.
    dep_jacobian : Matrix (n_dep, n_ind)
        d q_dep / d q_ind = -phi_dep^-1 phi_ind.
    velocity_map : Matrix (n_all, n_ind)
        d q_all / d q_ind = [I; dep_jacobian].
    q_dep_solution : Matrix (n_dep, 1)
        Closed-form dependent coordinates in terms of ``q_ind`` and mode.
    q_dep_trig : dict Symbol -> (Expr, Expr)
        Closed-form (cos q, sin q) of each dependent angle (not of slider
        displacements), algebraic in the
        inputs: the model uses these instead of cos(atan2(...)), which is
        both cheaper and no less accurate.
    closure_margins : tuple of Expr
        One per solver; >= 0 exactly where that loop can close.
    singularity_measure : Expr
        det phi_dep divided by the product of its column norms (+-1 for
        orthogonal columns, 0 at a singular configuration); for the five-bar
        this is sin(q4 - q3) up to sign.
    """

    q_all: tuple
    points: dict
    com: dict
    holonomic_constraints: sp.Matrix
    phi_ind: sp.Matrix
    phi_dep: sp.Matrix
    dep_jacobian: sp.Matrix
    velocity_map: sp.Matrix
    q_dep_solution: sp.Matrix
    q_dep_trig: dict
    closure_margins: tuple
    singularity_measure: sp.Expr

    def total_derivative(self, expr: sp.Expr, k: int) -> sp.Expr:
        """d expr / d q_ind[k] along the constraint manifold (chain rule
        through the implicit function q_dep(q_ind))."""
        n_ind = self.velocity_map.shape[1]
        out = sp.Integer(0)
        for j, qj in enumerate(self.q_all):
            coeff = sp.Integer(1 if j == k else 0) if j < n_ind else self.dep_jacobian[j - n_ind, k]
            if coeff != 0:
                out += sp.diff(expr, qj) * coeff
        return out


def _unit(angle: sp.Symbol) -> sp.Matrix:
    return sp.Matrix([sp.cos(angle), sp.sin(angle)])


def point_positions(mech: Mechanism) -> tuple[dict, dict]:
    """Positions of all named points and of every link's mass centre."""
    points = {g.name: sp.Matrix([g.x, g.y]) for g in mech.ground}
    com = {}
    for ln in mech.links:
        base = points[ln.proximal]
        if isinstance(ln, Slider):
            points[ln.pin] = base + ln.displacement * _unit(ln.direction)
            com[ln.name] = points[ln.pin]
            continue
        points[ln.distal] = base + ln.length * _unit(ln.angle)
        com[ln.name] = base + ln.com_offset * _unit(ln.angle)
    return points, com


def _inverse(m: sp.Matrix) -> sp.Matrix:
    # The adjugate form keeps one shared determinant in every entry, which is
    # what the singularity check tests and what CSE in the generated C reuses.
    det = m.det(method="berkowitz")
    return m.adjugate() / det


def _solve_rrr(mech: Mechanism, dyad: RRRDyad, points: dict, solved: dict, s) -> tuple[dict, dict, sp.Expr]:
    """Closed form of an RRR dyad, valid for every input angle.

    With d = B - A (proximal points of links a and b, lengths la, lb),
    r2 = |d|^2, u = (la^2 + r2 - lb^2)/2 and
    w2 = ((la + lb)^2 - r2)(r2 - (la - lb)^2)/4 = r2 la^2 - u^2, the joint
    direction of link a satisfies r2 la e_a = u d + sigma sqrt(w2) perp(d),
    perp(d) = d rotated by +90 deg.  atan2 of that (scale-free) vector gives
    the angle in the correct quadrant everywhere; the factored w2 keeps
    precision near the assembly limits.  Everything is computed in units of
    la + lb.  Returns the angles and the dimensionless w2, the closure
    margin (the loop closes iff w2 >= 0).
    """
    la, lb = mech.link(dyad.link_a), mech.link(dyad.link_b)
    a = points[la.proximal].subs(solved)
    b = points[lb.proximal].subs(solved)
    # Work in units of la + lb: w2 is a length to the fourth power and would
    # under- or overflow for mechanisms far from metre scale (1e-80 m links
    # gave wrong angles with an OK status before this).  atan2 is scale-free,
    # so the angles are unchanged, and the margin becomes dimensionless.
    unit = la.length + lb.length
    ka, kb = la.length / unit, lb.length / unit
    dx, dy = (b[0] - a[0]) / unit, (b[1] - a[1]) / unit
    r2 = dx**2 + dy**2
    u = (ka**2 + r2 - kb**2) / 2
    w2 = (1 - r2) * (r2 - (ka - kb) ** 2) / 4
    w = sp.sqrt(w2)
    ya, xa = u * dy + s * w * dx, u * dx - s * w * dy
    # Link b points from B to the joint: r2 (J - B) = (u - r2) d + sigma w perp(d).
    yb, xb = (u - r2) * dy + s * w * dx, (u - r2) * dx - s * w * dy
    # |(xa, ya)| = r2 ka and |(xb, yb)| = r2 kb exactly (u^2 + w2 = r2 ka^2).
    trig = {la.angle: (xa / (r2 * ka), ya / (r2 * ka)), lb.angle: (xb / (r2 * kb), yb / (r2 * kb))}
    return {la.angle: sp.atan2(ya, xa), lb.angle: sp.atan2(yb, xb)}, trig, w2


def _solve_rrp(mech: Mechanism, dyad: RRPDyad, points: dict, solved: dict, s) -> tuple[dict, dict, sp.Expr]:
    """Closed form of a link (length l, from known point A) whose distal
    point slides on the line O + s u(alpha).

    With d = A - O and n = u rotated by +90 deg, the perpendicular balance
    l sin(theta - alpha) = -d.n gives h = sin(theta - alpha) = -d.n / l and
    cos(theta - alpha) = sigma sqrt(1 - h^2); then s = d.u + l cos(theta - alpha).
    The loop closes iff 1 - h^2 >= 0 (the margin returned).
    """
    ln, sl = mech.link(dyad.link), mech.link(dyad.slider)
    if not isinstance(sl, Slider):
        raise MechanismError(f"{mech.name}: RRPDyad slider {dyad.slider!r} is not a Slider")
    a = points[ln.proximal].subs(solved)
    o = points[sl.origin]
    ca_, sa_ = sp.cos(sl.direction), sp.sin(sl.direction)
    dx, dy = a[0] - o[0], a[1] - o[1]
    h = -(-sa_ * dx + ca_ * dy) / ln.length
    margin = 1 - h**2
    c = s * sp.sqrt(margin)
    cos_t, sin_t = ca_ * c - sa_ * h, sa_ * c + ca_ * h
    s_val = ca_ * dx + sa_ * dy + ln.length * c
    return ({ln.angle: sp.atan2(sin_t, cos_t), sl.displacement: s_val},
            {ln.angle: (cos_t, sin_t)}, margin)


def derive_kinematics(mech: Mechanism) -> Kinematics:
    points, com = point_positions(mech)
    q_all = tuple(mech.q_ind) + tuple(mech.q_dep)
    phi = sp.Matrix.vstack(*[points[lp.a] - points[lp.b] for lp in mech.loops])
    phi_ind = phi.jacobian(mech.q_ind)
    phi_dep = phi.jacobian(mech.q_dep)
    dep_jac = -_inverse(phi_dep) * phi_ind
    vel_map = sp.Matrix.vstack(sp.eye(len(mech.q_ind)), dep_jac)

    solved: dict = {}
    trig: dict = {}
    margins = []
    for j, solver in enumerate(mech.solvers):
        if isinstance(solver, RRRDyad):
            angles, angle_trig, margin = _solve_rrr(mech, solver, points, solved, mech.solver_mode(j))
        elif isinstance(solver, RRPDyad):
            angles, angle_trig, margin = _solve_rrp(mech, solver, points, solved, mech.solver_mode(j))
        else:  # a new joint type needs a new closed-form solver here
            raise MechanismError(f"{mech.name}: no closed-form solver for {type(solver).__name__}")
        solved.update(angles)
        trig.update(angle_trig)
        margins.append(margin)
    missing = [q for q in mech.q_dep if q not in solved]
    if missing:
        raise MechanismError(f"{mech.name}: solvers leave {missing} undetermined")
    q_dep_solution = sp.Matrix([solved[q] for q in mech.q_dep])

    det = phi_dep.det(method="berkowitz")
    norms = sp.Integer(1)
    for j in range(phi_dep.shape[1]):
        col = phi_dep[:, j]
        norms *= sp.sqrt(sum(c**2 for c in col))
    # sqrt(cos^2 + sin^2) is exactly 1: let SymPy see it so the measure
    # stays cheap (for the five-bar: L3 L4 |sin(q4 - q3)| / (L3 L4)).
    norms = sp.trigsimp(norms)
    sing = det / norms
    return Kinematics(q_all, points, com, phi, phi_ind, phi_dep, dep_jac, vel_map, q_dep_solution,
                      {q: trig[q] for q in mech.q_dep if q in trig}, tuple(margins), sing)
