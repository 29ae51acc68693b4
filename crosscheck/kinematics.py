"""Checks of Sec. 2.2: loop closure, position solution, velocities, mass centres and their derivatives.

Findings are written here once; the numbers in them (worst discrepancies,
counterexamples) are computed, never typed in.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from . import paper as P
from . import verdict as V
from .core import Check, Part, corrected_check, fmt, fmt_err, register, simplify_zero


def mass_centres(ctx):
    return [ctx.model.kinematics.com[f"link{i}"] for i in range(1, 5)]


def mass_centre_velocities(ctx):
    return [c.jacobian((P.q1, P.q2, P.q3, P.q4)) * sp.Matrix([P.dq1, P.dq2, P.dq3, P.dq4])
            for c in mass_centres(ctx)]


def lengths(ctx, st):
    return [ctx.param(st, n) for n in ctx.meta.with_role("length")]


def link_lengths(ctx, p):
    """(L1, L2, L3, L4, L5): the lengths the paper's loop equations (5), (6) use, by their symbols' names."""
    return tuple(ctx.param(p, str(s)) for s in (P.L1, P.L2, P.L3, P.L4, P.L5))


# ================================================================ loop closure
class _Residual(Check):
    """A printed equation 'lhs = 0' evaluated at consistent states."""

    eq_part = "lhs"
    scale_terms: tuple = ()

    def parts(self, ctx, st):
        val = np.atleast_1d(ctx.ev(ctx.eq(self.id, self.eq_part), st))
        scale = max(sum(abs(float(ctx.ev(t, st))) for t in self.scale_terms), V.TINY)
        return [Part("residual", val, np.zeros_like(val), scale=scale)]


@register
class Eq5(_Residual):
    id = "(5)"
    compared = "residual of (5) at consistent states, relative to the sum of |terms|; symbolic vs the model's constraint"
    scale_terms = (P.L1 * P.C1, P.L3 * P.C3, P.L2 * P.C2, P.L4 * P.C4, P.L5)
    finding_agree = "right: x component of the loop closure P1 + L3 e3 = P2 + L4 e4 with O2 = (L5, 0)"

    def symbolic(self, ctx):
        return simplify_zero(ctx.eq("(5)", "lhs") - ctx.model.kinematics.holonomic_constraints[0])


@register
class Eq6(_Residual):
    id = "(6)"
    compared = "residual of (6) at consistent states; symbolic vs the model's constraint"
    scale_terms = (P.L1 * P.S1, P.L3 * P.S3, P.L2 * P.S2, P.L4 * P.S4)
    finding_agree = "right: y component of the loop closure"

    def symbolic(self, ctx):
        return simplify_zero(ctx.eq("(6)", "lhs") - ctx.model.kinematics.holonomic_constraints[1])


# ================================================================ position solution
def _q3_arcsin_branches(ctx):
    """The two corrected forms of (7): sin(q3 + beta1) = A/C with beta1 = atan2(a, b)."""
    def build():
        a, b, A, C = (ctx.eq("(7)", k) for k in ("a", "b", "A", "C"))
        return sp.asin(A / C) - sp.atan2(a, b), sp.pi - sp.asin(A / C) - sp.atan2(a, b)
    return ctx.memo("(7) arcsin branches", build)


@register
class Eq7(Check):
    id = "(7)"
    compared = "q3 printed (arctan, beta1 = arctan(a/b)) vs the model's closed-form q3, both modes, angles mod 2 pi"
    library = "dependent_angles"
    finding_disagree = ("arctan where arcsin is needed (sin(q3 + beta1) = A/C), and beta1 = arctan(a/b) loses the "
                        "quadrant when b < 0: atan2(a, b) is needed; no branch choice makes the printed form right")
    condition = "never exact: arctan(x) and arcsin(x) agree only at x = 0"

    def parts(self, ctx, st):
        return [Part("q3", ctx.ev(ctx.eq("(7)", "q3"), st), st.q34[0], scale=1.0, angle=True)]

    def extra(self, ctx, states):
        # Which corrected branch matches which assembly mode, and is it exact everywhere?
        worst = {1: [0.0, 0.0], -1: [0.0, 0.0]}
        for st in states:
            for j, f in enumerate(_q3_arcsin_branches(ctx)):
                e = abs(float((ctx.ev(f, st) - st.q34[0] + math.pi) % (2 * math.pi) - math.pi))
                worst[st.mode][j] = max(worst[st.mode][j], e)
        match = {mo: ("arcsin(A/C) - atan2(a, b)" if w[0] < V.TOL else
                      "pi - arcsin(A/C) - atan2(a, b)" if w[1] < V.TOL else "neither")
                 for mo, w in worst.items()}
        b_neg = sum(1 for st in states if float(ctx.ev(ctx.eq("(7)", "b"), st)) < 0)
        return {"corrected": (f"a cos q3 + b sin q3 = A/(2 L3), so sin(q3 + beta1) = A/C with beta1 = atan2(a, b): "
                              f"q3 = {match[1]} for mode +1 (the paper's branch) and q3 = {match[-1]} for mode -1 "
                              f"(mod 2 pi); verified at every sampled state"),
                "corrected_check": {"mode +1": fmt_err(min(worst[1])), "mode -1": fmt_err(min(worst[-1]))},
                "states_with_b_negative": b_neg}


@register
class Eq8(Check):
    id = "(8)"
    compared = "q4 printed (arctan of the ratio, with the true q3) vs the model's q4, mod 2 pi"
    library = "dependent_angles"
    corrected = "q4 = atan2(b + L3 S3, a + L3 C3) (from L4 C4 = a + L3 C3, L4 S4 = b + L3 S3)"
    condition = "right only where cos q4 > 0 (a + L3 C3 > 0); elsewhere off by pi. Always right mod pi"
    finding_disagree = "needs atan2: arctan of the ratio is off by pi whenever cos q4 < 0, as in the paper's branch"

    def parts(self, ctx, st):
        return [Part("q4", ctx.ev(ctx.eq("(8)", "q4"), st), st.q34[1], scale=1.0, angle=True)]

    def extra(self, ctx, states):
        mod_pi = max(abs(math.sin(ctx.ev(ctx.eq("(8)", "q4"), st) - st.q34[1])) for st in states)
        n_neg = sum(1 for st in states if math.cos(st.q34[1]) < 0)
        return {"worst_mod_pi": fmt_err(mod_pi), "states_with_cos_q4_negative": n_neg}


# ================================================================ velocities
@register
class Eq9(Check):
    id = "(9)"
    compared = ("the two differentiated loop equations (residual with the true dq3/dq1, dq4/dq1) and "
                "L1 A34^-1 Sc1 vs the model's dq_dep/dq1")
    finding_agree = "right (and the two equations before it)"

    def parts(self, ctx, st):
        J = st.t["J"]
        pre = ctx.ev(ctx.eq("(9)", "pre"), st).ravel()
        scale = ctx.param(st, "L1") + ctx.param(st, "L3") * abs(J[0, 0]) + ctx.param(st, "L4") * abs(J[1, 0])
        return [Part("pre", pre, np.zeros(2), scale=scale),
                Part("dq34/dq1", ctx.ev(ctx.eq("(9)", "rhs"), st).ravel(), J[:, 0])]

    def symbolic(self, ctx):
        return simplify_zero(ctx.eq("(9)", "rhs") - ctx.dep_jacobian()[:, 0])


@register
class Eq10(Check):
    id = "(10)"
    compared = "-L2 A34^-1 Sc2 vs the model's dq_dep/dq2"
    finding_agree = "right"

    def parts(self, ctx, st):
        return [Part("dq34/dq2", ctx.ev(ctx.eq("(10)", "rhs"), st).ravel(), st.t["J"][:, 1])]

    def symbolic(self, ctx):
        return simplify_zero(ctx.eq("(10)", "rhs") - ctx.dep_jacobian()[:, 1])


@register
class LoopVelX(Check):
    id = "loop-velocity-x"
    compared = "each link of the printed chain a = b = 0 at consistent velocities, relative to the sum of |terms|"
    corrected = "L1 S1 q1dot - L2 S2 q2dot + L3 S3 q3dot - L4 S4 q4dot = 0"
    finding_disagree = ("'=' printed where '-' belongs: L1 S1 q1dot = L2 S2 q2dot + ... is false; the matrix form "
                        "that follows (and (11)) uses the correct sign")
    _terms = (P.L1 * P.S1 * P.dq1, P.L2 * P.S2 * P.dq2, P.L3 * P.S3 * P.dq3, P.L4 * P.S4 * P.dq4)
    _fixed = P.L1 * P.S1 * P.dq1 - P.L2 * P.S2 * P.dq2 + P.L3 * P.S3 * P.dq3 - P.L4 * P.S4 * P.dq4

    def parts(self, ctx, st):
        a, b, z = (ctx.ev(x, st) for x in ctx.eq(self.id, "chain"))
        scale = sum(abs(ctx.ev(t, st)) for t in self._terms)
        return [Part("a - b", a - b, 0.0, scale=scale), Part("b - 0", b - z, 0.0, scale=scale)]

    def extra(self, ctx, states):
        w = max(abs(ctx.ev(self._fixed, st)) / sum(abs(ctx.ev(t, st)) for t in self._terms) for st in states)
        return {"corrected_check": fmt_err(w)}


@register
class LoopVelY(_Residual):
    id = "loop-velocity-y"
    compared = "residual at consistent velocities, relative to the sum of |terms|"
    scale_terms = (P.L1 * P.C1 * P.dq1, P.L2 * P.C2 * P.dq2, P.L3 * P.C3 * P.dq3, P.L4 * P.C4 * P.dq4)
    finding_agree = "right"


@register
class Eq11(Check):
    id = "(11)"
    compared = "A34^-1 A12 Qdot12 vs the model's dependent velocities"
    finding_agree = "right (as is the matrix equation before it)"

    def parts(self, ctx, st):
        return [Part("Qdot34", ctx.ev(ctx.eq("(11)", "rhs"), st).ravel(), np.array(st.dq34))]

    def symbolic(self, ctx):
        return simplify_zero(ctx.eq("(11)", "rhs") - ctx.dq34_sym())


# ================================================================ singularities
def singular_parameters(ctx):
    """A parameter set that reaches the stretched configuration: Table 1 with L3 = L4 = 0.2 (Lc3 = Lc4 = 0.1)."""
    return ctx.params_with(ctx.tables["Table 1"], L3=0.2, L4=0.2, Lc3=0.1, Lc4=0.1)


SINGULAR_SET_LABEL = "Table 1 with L3 = L4 = 0.2 (and Lc3 = Lc4 = 0.1)"


def stretched_configuration(ctx, p):
    """(q1, q2, q3, q4) with q2 = 0 and links 3, 4 stretched (q4 = q3 + pi)."""
    L1, L2, L3, L4, L5 = link_lengths(ctx, p)
    # q2 = 0: |P2 - P1|^2 = (L5 + L2)^2 + L1^2 - 2 (L5 + L2) L1 cos q1 = (L3 + L4)^2
    c = ((L5 + L2) ** 2 + L1 ** 2 - (L3 + L4) ** 2) / (2 * (L5 + L2) * L1)
    q1 = math.acos(c)
    p1 = np.array([L1 * math.cos(q1), L1 * math.sin(q1)])
    p2 = np.array([L5 + L2, 0.0])
    d = p2 - p1
    q3 = math.atan2(d[1], d[0])
    return q1, 0.0, q3, q3 + math.pi


@register
class Singularity(Check):
    id = "singularity-remark"
    compared = ("det A34 symbolically; a reachable configuration with q3 != q4 where det A34 = 0; the reachable "
                "range of |P1P2| for Tables 1 and 2")
    method = "symbolic + numeric"
    corrected = ("det A34 = L3 L4 sin(q4 - q3): A34 is singular iff q4 - q3 = 0 or pi (mod 2 pi), i.e. links 3 "
                 "and 4 folded (|P1P2| = |L3 - L4|) or stretched (|P1P2| = L3 + L4); avoid both")
    finding_disagree = ("q3 != q4 is not enough: A34 is also singular at q4 = q3 + pi (links 3, 4 stretched); "
                        "neither case is reachable with Tables 1 or 2")

    def eval_state(self, ctx, q):
        """(det A34 by the printed formula, loop-closure residual) at (q1, q2, q3, q4) of the singular set."""
        p = singular_parameters(ctx)
        L1, L2, L3, L4, L5 = link_lengths(ctx, p)
        q1, q2, q3, q4 = q
        det = float(sp.lambdify((P.L3, P.L4, P.q3, P.q4), ctx.eq(self.id, "det"))(L3, L4, q3, q4))
        resid = max(abs(L1 * math.cos(q1) + L3 * math.cos(q3) - L2 * math.cos(q2) - L4 * math.cos(q4) - L5),
                    abs(L1 * math.sin(q1) + L3 * math.sin(q3) - L2 * math.sin(q2) - L4 * math.sin(q4)))
        return det, resid

    def run(self, ctx, states):
        sym = simplify_zero(ctx.eq(self.id, "det") - P.L3 * P.L4 * sp.sin(P.q4 - P.q3))
        p_sing = singular_parameters(ctx)
        q = stretched_configuration(ctx, p_sing)
        det, resid = self.eval_state(ctx, q)
        rng = {}
        for label, p in ctx.tables.items():
            L1, L2, L3, L4, L5 = link_lengths(ctx, p)
            rng[label] = {"|P1P2| range": [fmt(L5 - L1 - L2), fmt(L5 + L1 + L2)],
                          "singular at |P1P2|": [fmt(abs(L3 - L4)), fmt(L3 + L4)]}
        return {"status": V.DISAGREES, "compared": self.compared, "method": self.method,
                "worst_discrepancy": None, "symbolic": "det A34 - L3 L4 sin(q4 - q3): " + sym,
                "reachable_range": rng,
                "counterexample": {"state": {"set": SINGULAR_SET_LABEL, "p": list(p_sing),
                                             "q1234": [fmt(x, 17) for x in q]},
                                   "quantity": "det A34", "printed": "nonzero (q3 != q4)",
                                   "correct": fmt(det), "q4_minus_q3": fmt(q[3] - q[2]),
                                   "closure_residual": fmt_err(resid)}}

    def recheck(self, ctx, cex, fb=None):
        return self.eval_state(ctx, cex["state"]["q1234"])


# ================================================================ mass centres
@register
class Eq12(Check):
    id = "(12)"
    compared = "printed mass-centre positions vs the model's (O1 = (0, 0), O2 = (L5, 0) as in (5))"
    corrected = "x2 = L5 + Lc2 C2, x4 = L5 + Lc4 C4 + L2 C2 (y_i and x1, x3 as printed)"
    finding_disagree = ("x2 and x4 omit the offset L5 of joint O2 that (5) puts at (L5, 0); a constant, so harmless "
                        "for every velocity, for K and for P (which uses y only)")

    def parts(self, ctx, st):
        com = st.t["com"].ravel()
        sc = max(lengths(ctx, st))
        return [Part("x", ctx.ev(ctx.eq(self.id, "x"), st).ravel(), com[0::2], scale=sc),
                Part("y", ctx.ev(ctx.eq(self.id, "y"), st).ravel(), com[1::2], scale=sc)]

    def symbolic(self, ctx):
        return simplify_zero(sp.Matrix.hstack(ctx.eq(self.id, "x"), ctx.eq(self.id, "y"))
                             - sp.Matrix([[c[0], c[1]] for c in mass_centres(ctx)]))


@register
class McVel(Check):
    id = "mass-centre-velocities"
    compared = "the eight printed velocities vs the model's mass-centre velocities (qdot3, qdot4 from the loop)"
    corrected = "x4dot = -Lc4 S4 q4dot - L2 S2 q2dot"
    finding_disagree = "x4dot has Lc3 where Lc4 belongs (invisible with Table 1, where Lc3 = Lc4)"

    def parts(self, ctx, st):
        v = st.t["vcom"].ravel()
        sc = max(np.max(np.abs(v)), V.TINY)
        return [Part("xdot", ctx.ev(ctx.eq(self.id, "xdot"), st).ravel(), v[0::2], scale=sc),
                Part("ydot", ctx.ev(ctx.eq(self.id, "ydot"), st).ravel(), v[1::2], scale=sc)]

    def symbolic(self, ctx):
        return simplify_zero(sp.Matrix.hstack(ctx.eq(self.id, "xdot"), ctx.eq(self.id, "ydot"))
                             - sp.Matrix([[c[0], c[1]] for c in mass_centre_velocities(ctx)]))


class _VelMat(Check):
    """A printed matrix form of mass-centre velocities, rows ``rows`` of coordinate ``coord`` (0 = x, 1 = y)."""

    rows: tuple = ()
    coord: int = 0
    qname = ""

    def parts(self, ctx, st):
        v = st.t["vcom"].ravel()
        want = np.array([v[2 * r + self.coord] for r in self.rows])
        return [Part(self.qname, ctx.ev(ctx.eq(self.id, "rhs"), st).ravel(), want,
                     scale=max(np.max(np.abs(v)), V.TINY))]

    def symbolic(self, ctx):
        v = mass_centre_velocities(ctx)
        want = sp.Matrix([v[r][self.coord] for r in self.rows])
        if self.rows[0] >= 2:   # links 3, 4: state qdot34 through the loop
            want = want.xreplace(dict(zip((P.dq3, P.dq4), ctx.dq34_sym())))
        return simplify_zero(ctx.eq(self.id, "rhs") - want)


@register
class Eq13(_VelMat):
    id, rows, coord, qname = "(13)", (0, 1), 0, "Xdot12"
    compared = "-As Qdot12 vs the model's x velocities of the mass centres of links 1, 2"
    finding_agree = "right"


@register
class Eq14(_VelMat):
    id, rows, coord, qname = "(14)", (0, 1), 1, "Ydot12"
    compared = "Ac Qdot12 vs the model's y velocities of the mass centres of links 1, 2"
    finding_agree = "right"


# The corrected (15), (16): the proximal joints of links 3, 4 move with the full crank lengths.
XDOT34_FIXED = -(P.As34 * P.A34inv * P.A12 + sp.diag(P.L1 * P.S1, P.L2 * P.S2)) * P.Q12d
YDOT34_FIXED = (P.Ac34 * P.A34inv * P.A12 + sp.diag(P.L1 * P.C1, P.L2 * P.C2)) * P.Q12d


@register
class Eq15(_VelMat):
    id, rows, coord, qname = "(15)", (2, 3), 0, "Xdot34"
    compared = "-(As34 A34^-1 A12 + As) Qdot12 vs the model's x velocities of the mass centres of links 3, 4"
    corrected = "Xdot34 = -(As34 A34^-1 A12 + AsL) Qdot12 with AsL = diag(L1 S1, L2 S2)"
    finding_disagree = ("reuses As = diag(Lc1 S1, Lc2 S2), but the proximal joints of links 3, 4 move with "
                        "diag(L1 S1, L2 S2) (the full crank lengths)")

    def symbolic(self, ctx):
        return None  # the numeric verdict is decisive; see the corrected form check

    def extra(self, ctx, states):
        return {"corrected_check": corrected_check(ctx, XDOT34_FIXED, states, lambda st: st.t["vcom"].ravel()[[4, 6]])}


@register
class Eq16(_VelMat):
    id, rows, coord, qname = "(16)", (2, 3), 1, "Ydot34"
    compared = "(Ac34 A34^-1 A12 + Ac) Qdot12 vs the model's y velocities of the mass centres of links 3, 4"
    corrected = "Ydot34 = (Ac34 A34^-1 A12 + AcL) Qdot12 with AcL = diag(L1 C1, L2 C2)"
    finding_disagree = "reuses Ac = diag(Lc1 C1, Lc2 C2) where diag(L1 C1, L2 C2) belongs"

    def symbolic(self, ctx):
        return None

    def extra(self, ctx, states):
        return {"corrected_check": corrected_check(ctx, YDOT34_FIXED, states, lambda st: st.t["vcom"].ravel()[[5, 7]])}


def _a_products(ctx):
    """As Qdot12, Ac Qdot12, As34 Qdot34, Ac34 Qdot34 of the printed A-matrices (built once per context)."""
    def build():
        return {k: ctx.eq("A-matrices", k) * (P.Q12d if k in ("As", "Ac") else P.Q34d)
                for k in ("As", "Ac", "As34", "Ac34")}
    return ctx.memo("A-matrices products", build)


@register
class AMatrices(Check):
    id = "A-matrices"
    compared = ("As Qdot12, Ac Qdot12 vs -Xdot12, Ydot12 and As34 Qdot34, Ac34 Qdot34 vs the links' own terms "
                "-(xdot3 + L1 S1 q1dot, xdot4 + L2 S2 q2dot), (ydot3 - L1 C1 q1dot, ydot4 - L2 C2 q2dot)")
    finding_agree = "the four definitions are right; the error of (15), (16) is reusing As, Ac there"

    def parts(self, ctx, st):
        v = st.t["vcom"].ravel()
        L1, L2 = ctx.param(st, "L1"), ctx.param(st, "L2")
        q1, q2 = st.q
        dq1, dq2 = st.dq
        sc = max(np.max(np.abs(v)), V.TINY)
        own_x = -np.array([v[4] + L1 * math.sin(q1) * dq1, v[6] + L2 * math.sin(q2) * dq2])
        own_y = np.array([v[5] - L1 * math.cos(q1) * dq1, v[7] - L2 * math.cos(q2) * dq2])
        prod = _a_products(ctx)
        return [Part("As Qdot12", ctx.ev(prod["As"], st).ravel(), -v[[0, 2]], scale=sc),
                Part("Ac Qdot12", ctx.ev(prod["Ac"], st).ravel(), v[[1, 3]], scale=sc),
                Part("As34 Qdot34", ctx.ev(prod["As34"], st).ravel(), own_x, scale=sc),
                Part("Ac34 Qdot34", ctx.ev(prod["Ac34"], st).ravel(), own_y, scale=sc)]


# ================================================================ dy/dq
def dy_dq(ctx, st):
    """d y_i / d q_j along the loop (4 x 2): the model's mass-centre Jacobian times the velocity map."""
    f = ctx.lambdify_model("com jacobian", lambda m: sp.Matrix.vstack(*mass_centres(ctx)).jacobian(
        (P.q1, P.q2, P.q3, P.q4)), cse=False)
    comj = np.array(f(*st.values()), dtype=float)
    S = np.vstack([np.eye(2), st.t["J"]])
    return np.array([[float(x) for x in row] for row in (comj[1::2, :] @ S)])


@register
class DyList(Check):
    id = "dy-list"
    compared = "the eight printed dy_i/dq_j (with the true dq3/dq_j, dq4/dq_j) vs the model's total derivatives"
    finding_agree = "right (total derivatives along the loop)"

    def parts(self, ctx, st):
        want = dy_dq(ctx, st)
        return [Part("dy/dq", ctx.ev(ctx.eq(self.id, "dy"), st), want, scale=max(np.max(np.abs(want)), V.TINY))]


class _DY(Check):
    """dY/dq_col of links ``rows``: a single form ('rhs') or a printed chain of segments ('chain')."""

    col: int = 0
    rows: tuple = ()

    def parts(self, ctx, st):
        want = dy_dq(ctx, st)
        sc = max(np.max(np.abs(want)), V.TINY)
        col = want[list(self.rows), self.col]
        if "chain" in ctx.equations[self.id].parts:
            out = []
            for k, seg in enumerate(ctx.eq(self.id, "chain")):
                val = ctx.ev(seg, st)
                out.append(Part(f"segment {k + 1}", val, col.reshape(2, 1) if np.asarray(val).shape != (2,) else col,
                                scale=sc))
            return out
        return [Part("dY/dq", ctx.ev(ctx.eq(self.id, "rhs"), st), col.reshape(2, 1), scale=sc)]


@register
class Eq17(_DY):
    id, col, rows = "(17)", 0, (0, 1)
    compared = "Lc1 C1 B1 (B1 read as [1 0]^T) vs the model's dY12/dq1"
    condition = "B1 = [1 0]^T, B2 = [0 1]^T are used but never defined"
    finding_agree = "right, reading B1 = [1 0]^T"


@register
class Eq18(_DY):
    id, col, rows = "(18)", 1, (0, 1)
    compared = "Lc2 C2 B2 (B2 read as [0 1]^T) vs the model's dY12/dq2"
    condition = "B2 = [0 1]^T is never defined"
    finding_agree = "right, reading B2 = [0 1]^T"


@register
class Eq19(_DY):
    id, col, rows = "(19)", 0, (2, 3)
    compared = "each segment of the printed chain vs the model's dY34/dq1"
    corrected = "dY34/dq1 = Ac34 [dq3/dq1; dq4/dq1] + [L1 C1; 0] = L1 Ac34 A34^-1 Sc1 + L1 C1 B1"
    finding_disagree = ("the final form is right, but the chain prints '=' between Ac34 and [dq3/dq1; dq4/dq1] "
                        "where a product is meant: read literally, a 2x2 matrix 'equals' a 2-vector that lacks Ac34")


@register
class Eq20(_DY):
    id, col, rows = "(20)", 1, (2, 3)
    compared = "each segment of the printed chain vs the model's dY34/dq2"
    corrected = "dY34/dq2 = Ac34 [dq3/dq2; dq4/dq2] + [0; L2 C2] = -L2 Ac34 A34^-1 Sc2 + L2 C2 B2"
    finding_disagree = "same as (19): '=' where a product belongs, final form right"
