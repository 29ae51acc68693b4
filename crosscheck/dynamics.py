"""Checks of Sec. 2.1 (Lagrange's equations, K, P) and Sec. 2.3.1 (the dynamic model D, C, G and the procedure).

Findings are written here once; the numbers in them are computed, never typed in.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from . import finite_diff as fd
from . import paper as P
from . import verdict as V
from .core import Check, Part, State, corrected_check, fmt_err, register, simplify_zero
from .kinematics import mass_centres

half = sp.Rational(1, 2)


def _vec(st, key):
    return st.t[key].ravel()


def tree_kinetic_energy(ctx):
    """1/2 qdot_all^T H qdot_all: the open-tree kinetic energy, qdot3, qdot4 free."""
    m = ctx.model
    dqv = sp.Matrix([P.dq1, P.dq2, P.dq3, P.dq4])
    return half * (dqv.T * m.physical(m.dynamics.tree_inertia) * dqv)[0, 0]


# ================================================================ Sec. 2.1
@register
class Eq1(Check):
    id = "(1)"
    compared = ("Euler-Lagrange operator of the reduced Lagrangian L(q12, qdot12) = 1/2 qdot^T D qdot - P, "
                "by central finite differences in time and in q (loop re-solved at every point), vs the model's "
                "D qddot + C qdot + G")
    tol = V.TOL_FD
    condition = ("for i = 1, 2 with q3, q4 eliminated (L the reduced Lagrangian); for the dependent angles "
                 "i = 3, 4 the equation needs Lagrange multipliers of the loop constraint")
    finding_agree = "holds for the independent coordinates of the reduced Lagrangian (finite differences)"
    library = "inverse_dynamics"

    def parts(self, ctx, st):
        lhs = fd.ddt_dL_ddq(ctx, st) - fd.dL_dq(ctx, st)
        return [Part("tau", lhs, _vec(st, "tau"))]


@register
class Eq2(Check):
    id = "(2)"
    compared = ("1/2 sum_i [I_i qdot_i^2 + m_i (xdot_i^2 + ydot_i^2)] with the model's mass-centre velocities and "
                "qdot3, qdot4 from the loop, vs the model's 1/2 qdot12^T D qdot12")
    finding_agree = "right, with I_i about the mass centre and (x_i, y_i) the mass centre"
    library = "energy"

    def parts(self, ctx, st):
        v = _vec(st, "vcom")
        inertia = [ctx.param(st, f"I{i}") for i in range(1, 5)]
        mass = [ctx.param(st, f"m{i}") for i in range(1, 5)]
        dqa = list(st.dq) + list(st.dq34)
        K = 0.5 * sum(inertia[i] * dqa[i] ** 2 + mass[i] * (v[2 * i] ** 2 + v[2 * i + 1] ** 2) for i in range(4))
        return [Part("K", K, st.t["K"][0, 0])]

    def symbolic(self, ctx):
        v = [c.jacobian((P.q1, P.q2, P.q3, P.q4)) * sp.Matrix([P.dq1, P.dq2, P.dq3, P.dq4])
             for c in mass_centres(ctx)]
        I, mm = ctx.eq(self.id, "I"), ctx.eq(self.id, "m")
        dqa = (P.dq1, P.dq2, P.dq3, P.dq4)
        K = half * sum(I[i] * dqa[i] ** 2 + mm[i] * (v[i][0] ** 2 + v[i][1] ** 2) for i in range(4))
        return (simplify_zero(K - tree_kinetic_energy(ctx))
                + " (against the open-tree kinetic energy, qdot3, qdot4 free)")


@register
class Eq3(Check):
    id = "(3)"
    compared = "g sum_i m_i y_i with y_i from (12) vs the model's potential energy"
    finding_agree = "right (y measured upwards, O1 and O2 on the x axis)"
    library = "energy"

    def parts(self, ctx, st):
        return [Part("P", ctx.ev(ctx.eq("(3)", "P"), st), st.t["P"][0, 0])]

    def symbolic(self, ctx):
        m = ctx.model
        return simplify_zero(ctx.eq("(3)", "P") - m.physical(m.dynamics.potential_energy))


@register
class Eq4(Check):
    id = "(4)"
    compared = ("D qddot + Ddot qdot - dK/dQ12 + G with dK/dQ12 the partial of the reduced K(q12, qdot12) by "
                "central differences, vs the model's D qddot + C qdot + G; and C qdot = Ddot qdot - dK/dQ12")
    tol = V.TOL_FD
    condition = ("dK/dQ12 is the partial derivative of the *reduced* kinetic energy (q3, q4 and qdot3, qdot4 "
                 "expressed through q12, qdot12), not of (22) at fixed qdot34")
    finding_agree = "right for the reduced kinetic energy; C is fixed only through C qdot"
    library = "inverse_dynamics"

    def parts(self, ctx, st):
        t = st.t
        dq, ddq = np.array(st.dq), np.array(st.ddq)
        dKdq = fd.dK_dq(ctx, st)
        lhs = t["D"] @ ddq + t["Ddot"] @ dq - dKdq + t["G"].ravel()
        return [Part("tau", lhs, _vec(st, "tau")),
                Part("C qdot", t["Ddot"] @ dq - dKdq, t["C"] @ dq, scale=max(np.max(np.abs(t["C"] @ dq)), 1e-3))]


# ================================================================ Sec. 2.3.1: K and D
@register
class KMatrix(Check):
    id = "kinetic-energy-matrix-form"
    compared = "the printed sum with the true Qdot34, Xdot, Ydot vs the model's kinetic energy"
    finding_agree = "right (I12, I34 about the mass centres, M12 = diag(m1, m2))"
    library = "energy"

    def parts(self, ctx, st):
        return [Part("K", ctx.ev(ctx.eq(self.id, "K"), st), st.t["K"][0, 0])]


def _corrected_D():
    """(24) with the crank lengths where the proximal joints of links 3, 4 need them."""
    AsL, AcL = sp.diag(P.L1 * P.S1, P.L2 * P.S2), sp.diag(P.L1 * P.C1, P.L2 * P.C2)
    V_ = P.A34inv * P.A12
    Ks, Kc = P.As34 * V_ + AsL, P.Ac34 * V_ + AcL
    return (P.I12 + V_.T * P.I34 * V_ + P.As.T * P.M12 * P.As + Ks.T * P.M34 * Ks + P.Ac.T * P.M12 * P.Ac
            + Kc.T * P.M34 * Kc)


D_FIXED = _corrected_D()
K_FIXED = (P.Q12d.T * D_FIXED * P.Q12d)[0, 0] / 2
DDOT_FIXED = sum((sp.diff(D_FIXED, q) * dq for q, dq in zip((P.q1, P.q2, P.q3, P.q4), (P.dq1, P.dq2, P.dq3, P.dq4))),
                 sp.zeros(2, 2))

K22_FIXED = half * ((P.I1 + P.m1 * P.Lc1**2 + P.m3 * P.L1**2) * P.dq1**2 + (P.I2 + P.m2 * P.Lc2**2
                    + P.m4 * P.L2**2) * P.dq2**2 + 2 * P.m3 * P.L1 * P.Lc3 * P.C13 * P.dq1 * P.dq3
                    + (P.I3 + P.m3 * P.Lc3**2) * P.dq3**2 + 2 * P.m4 * P.L2 * P.Lc4 * P.C24 * P.dq2 * P.dq4
                    + (P.I4 + P.m4 * P.Lc4**2) * P.dq4**2)


@register
class Eq21(Check):
    id = "(21)"
    compared = "the printed quadratic form vs the model's kinetic energy"
    corrected = ("as printed with As, Ac inside the M34 terms replaced by AsL = diag(L1 S1, L2 S2), "
                 "AcL = diag(L1 C1, L2 C2) (inherits (15), (16))")
    finding_disagree = "inherits the As/Ac error of (15), (16): wrong K for every parameter set"
    library = "energy"

    def parts(self, ctx, st):
        return [Part("K", ctx.ev(ctx.eq(self.id, "K"), st), st.t["K"][0, 0])]

    def extra(self, ctx, states):
        return {"corrected_check": corrected_check(ctx, K_FIXED, states, lambda st: st.t["K"][0, 0])}


@register
class Eq22(Check):
    id = "(22)"
    compared = "printed K in all four velocities vs the open-tree kinetic energy (symbolic) and the model's K"
    corrected = ("K = 1/2[(I1 + m1Lc1^2 + m3L1^2) q1dot^2 + (I2 + m2Lc2^2 + m4L2^2) q2dot^2 "
                 "+ 2 m3 L1 Lc3 C_{1-3} q1dot q3dot + (I3 + m3Lc3^2) q3dot^2 + 2 m4 L2 Lc4 C_{2-4} q2dot q4dot "
                 "+ (I4 + m4Lc4^2) q4dot^2]")
    finding_disagree = "two typos: m3 Lc2^2 for m2 Lc2^2, and m3 L2 Lc4 C_{1-3} for m3 L1 Lc3 C_{1-3}"
    library = "energy"

    def parts(self, ctx, st):
        return [Part("K", ctx.ev(ctx.eq(self.id, "K"), st), st.t["K"][0, 0])]

    def symbolic(self, ctx):
        return simplify_zero(ctx.eq(self.id, "K") - tree_kinetic_energy(ctx))

    def extra(self, ctx, states):
        out = {"corrected_check": corrected_check(ctx, K22_FIXED, states, lambda st: st.t["K"][0, 0])}
        if ctx.sizes.symbolic:
            out["corrected_symbolic"] = simplify_zero(K22_FIXED - tree_kinetic_energy(ctx))
        return out


@register
class Eq23(Check):
    id = "(23)"
    compared = ("the three printed forms of dK/dQ12 (with the true dq3/dq_j) vs the partial of the reduced "
                "kinetic energy, 1/2 qdot^T (dD/dq_k) qdot")
    corrected = ("dK/dq_k = 1/2 Qdot12^T (dD/dq_k) Qdot12 (total derivative of D along the loop); "
                 "equivalently dK/dq_k of (22) plus dK/dq3 dq3/dq_k + dK/dq4 dq4/dq_k *and* "
                 "dK/dqdot34 d(A34^-1 A12 Qdot12)/dq_k")
    finding_disagree = ("wrong: a factor 2 too many (the 1/2 of K is lost), no dependence of Qdot34 = "
                        "A34^-1 A12 Qdot12 on q12 (still wrong with the factor fixed), and the 'where' block "
                        "writes L1 A34^-1 Sc2 where (10) gives -L2 A34^-1 Sc2")
    cex_part = "partials_form"

    def parts(self, ctx, st):
        want = fd.dK_dq_model(st)
        sc = max(np.max(np.abs(want)), V.TINY)
        return [Part(k, ctx.ev(ctx.eq(self.id, k), st).ravel(), want, scale=sc)
                for k in ("partials_form", "reduced_form", "where_form")]

    def extra(self, ctx, states):
        halved = ctx.memo("(23) halved", lambda: ctx.eq(self.id, "partials_form") / 2)
        w = 0.0
        for st in states:
            want = fd.dK_dq_model(st)
            w = max(w, float(np.max(np.abs(ctx.ev(halved, st).ravel() - want))) / max(np.max(np.abs(want)), V.TINY))
        return {"factor_2_removed": fmt_err(w)}


@register
class Eq24(Check):
    id = "(24)"
    compared = "printed D vs the model's mass matrix"
    corrected = "D as printed with As, Ac inside the M34 terms replaced by AsL = diag(L1 S1, L2 S2), AcL = diag(L1 C1, L2 C2)"
    finding_disagree = "inherits (15), (16): As, Ac where diag(L1 S1, L2 S2), diag(L1 C1, L2 C2) belong"
    library = "mass_matrix"

    def parts(self, ctx, st):
        return [Part("D", ctx.ev(ctx.eq(self.id, "D"), st), st.t["D"])]

    def extra(self, ctx, states):
        return {"corrected_check": corrected_check(ctx, D_FIXED, states, lambda st: st.t["D"])}


# ================================================================ Sec. 2.3.1: Ddot and the A-matrix derivatives
@register
class Ddot(Check):
    id = "Ddot"
    compared = "printed Ddot (with the true time derivatives of the A-matrices) vs the model's Ddot"
    corrected = ("Ddot = sym(2 X) with X the printed sum, sym(X) = (X + X^T)/2 (d/dt (B^T M B) = Bdot^T M B + "
                 "B^T M Bdot), and As, Ac inside the M34 terms replaced as in (24)")
    finding_disagree = ("not symmetric: d/dt(B^T M B) is written 2 B^T M Bdot instead of Bdot^T M B + B^T M Bdot; "
                        "also inherits the As/Ac error of (24)")
    library = "mass_matrix_dot"

    def parts(self, ctx, st):
        return [Part("Ddot", ctx.ev(ctx.eq(self.id, "Ddot"), st), st.t["Ddot"])]

    def extra(self, ctx, states):
        asym = 0.0
        for st in states:
            X = ctx.ev(ctx.eq(self.id, "Ddot"), st)
            asym = max(asym, float(np.max(np.abs(X - X.T))) / max(float(np.max(np.abs(st.t["Ddot"]))), V.TINY))
        return {"corrected_check": corrected_check(ctx, DDOT_FIXED, states, lambda st: st.t["Ddot"]),
                "printed_asymmetry": fmt_err(asym)}


class _Adot(Check):
    """A printed time derivative of an A-matrix vs d/dt of the printed matrix (chain rule)."""

    def parts(self, ctx, st):
        want = ctx.ev(ctx.time_derivative(ctx.eq(self.id, "of")), st)
        return [Part("Adot", ctx.ev(ctx.eq(self.id, "Adot"), st), want,
                     scale=max(float(np.max(np.abs(want))), V.TINY))]

    def symbolic(self, ctx):
        return simplify_zero(ctx.eq(self.id, "Adot") - ctx.time_derivative(ctx.eq(self.id, "of")))


@register
class Adot12(_Adot):
    id = "Adot12"
    compared = "printed A12dot vs d/dt A12"
    corrected = "A12dot = [L1C1q1dot -L2C2q2dot; -L1S1q1dot L2S2q2dot]"
    finding_disagree = "entry (2,1) has q2dot where q1dot belongs"


@register
class AdotS(_Adot):
    id = "Adot-s"
    compared = "printed Asdot vs d/dt As"
    corrected = "Asdot = diag(Lc1C1q1dot, Lc2C2q2dot)"
    finding_disagree = "sign: d/dt (Lc S) = +Lc C qdot"


@register
class AdotC(_Adot):
    id = "Adot-c"
    compared = "printed Acdot vs d/dt Ac"
    finding_agree = "right"


@register
class AdotS34(_Adot):
    id = "Adot-s34"
    compared = "printed As34dot vs d/dt As34"
    finding_agree = "right"


@register
class AdotC34(_Adot):
    id = "Adot-c34"
    compared = "printed Ac34dot vs d/dt Ac34"
    finding_agree = "right"


@register
class Adot34(_Adot):
    id = "Adot34"
    compared = "printed A34dot (explicit matrix) vs d/dt A34"
    condition = "the second form [Qdot34^T A_{-34}; Qdot34^T A_{3-4}] uses undefined matrices and is not checked"
    finding_agree = "the explicit matrix is right"


# ================================================================ Sec. 2.3.1: Ddot in dd_ij/dq_k, dK/dQ, C, G
@register
class Eq25(Check):
    id = "(25)"
    compared = "printed Ddot from the true dd_ij/dq_k vs the model's Ddot"
    finding_agree = "right, with dd_ij/dq_k total derivatives along the loop"
    library = "mass_matrix_dot"

    def parts(self, ctx, st):
        return [Part("Ddot", ctx.ev(ctx.eq(self.id, "Ddot"), st), st.t["Ddot"])]


@register
class DdotDq(Check):
    id = "Ddot-dq"
    compared = "both printed forms of Ddot Qdot12 vs the model's Ddot qdot"
    finding_agree = "right"

    def parts(self, ctx, st):
        want = st.t["Ddot"] @ np.array(st.dq)
        return [Part(f"form {k + 1}", ctx.ev(seg, st).ravel(), want) for k, seg in enumerate(ctx.eq(self.id, "chain"))]


@register
class DKdQ(Check):
    id = "dK-dQ"
    compared = ("the two printed forms of dK/dQ12 vs 1/2 qdot^T (dD/dq_k) qdot; the line 'Ddot Qdot - dK/dQdot12 = "
                "...' with dK/dQdot12 = D Qdot12 vs its right-hand side")
    corrected = ("dK/dQ12 = 1/2 [Qd^T (dD/dq1) Qd; Qd^T (dD/dq2) Qd] (the second printed form); the next line "
                 "should read Ddot Qdot12 - dK/dQ12")
    finding_disagree = ("the first form is 1/2 Ddot Qdot, not dK/dQ12 (the second form is right); "
                        "the next line writes dK/dQdot12 (= D Qdot12) where dK/dQ12 is meant")
    cex_part = "form1"

    def parts(self, ctx, st):
        want = fd.dK_dq_model(st)
        sc = max(np.max(np.abs(want)), V.TINY)
        rhs = ctx.ev(ctx.eq(self.id, "line_rhs"), st).ravel()
        return [Part("form1", ctx.ev(ctx.eq(self.id, "form1"), st).ravel(), want, scale=sc),
                Part("form2", ctx.ev(ctx.eq(self.id, "form2"), st).ravel(), want, scale=sc),
                Part("line", ctx.ev(ctx.eq(self.id, "line_lhs"), st).ravel(), rhs,
                     scale=max(np.max(np.abs(rhs)), V.TINY))]


_r = lambda v: (P.Q12d.T * sp.Matrix(v))[0, 0]  # noqa: E731  Qdot12^T [column]
C26_FIXED = half * sp.Matrix([[_r([P.d11_1, P.d11_2]), _r([P.d11_2, 2 * P.d12_2 - P.d22_1])],
                              [_r([2 * P.d12_1 - P.d11_2, P.d22_1]), _r([P.d22_1, P.d22_2])]])


def skew_defect(Ddot, C, x):
    """x^T (Ddot - 2C) x: zero for every x iff Ddot - 2C is skew-symmetric."""
    return float(x @ (Ddot - 2 * C) @ x)


@register
class Eq26(Check):
    id = "(26)"
    compared = ("printed C (from the true dd_ij/dq_k) vs the Christoffel C of the model; C Qdot12 vs the model's; "
                "x^T (Ddot - 2C) x for x = e1; the trailing '= Ddot - C_K Q' (C_KQ of (23)) vs C")
    corrected = ("C_kj = sum_i c_ijk qdot_i with c_ijk = 1/2 (dd_kj/dq_i + dd_ki/dq_j - dd_ij/dq_k): "
                 "C = 1/2 [Qd^T [dd11/dq1; dd11/dq2]  Qd^T [dd11/dq2; 2dd12/dq2 - dd22/dq1]; "
                 "Qd^T [2dd12/dq1 - dd11/dq2; dd22/dq1]  Qd^T [dd22/dq1; dd22/dq2]]")
    finding_disagree = ("C Qdot12 is right, so (4) holds, but C is not the Christoffel matrix: Ddot - 2C is not "
                        "skew-symmetric (needed for s != Qdot12 in the proof of Theorem 1); '= Ddot - C_K Q' is wrong")
    library = "coriolis_matrix"
    cex_part = "C"

    def parts(self, ctx, st):
        C = ctx.ev(ctx.eq(self.id, "C"), st)
        dq = np.array(st.dq)
        sc = max(float(np.max(np.abs(st.t["C"]))), V.TINY)
        e1 = np.array([1.0, 0.0])
        return [Part("C", C, st.t["C"], scale=sc),
                Part("C qdot", C @ dq, st.t["C"] @ dq, scale=max(float(np.max(np.abs(st.t["C"] @ dq))), V.TINY)),
                Part("e1^T (Ddot - 2C) e1", skew_defect(st.t["Ddot"], C, e1), 0.0, scale=sc),
                Part("tail", ctx.ev(ctx.eq(self.id, "tail"), st), st.t["C"], scale=sc)]

    def extra(self, ctx, states):
        w, cq = 0.0, 0.0
        for st in states:
            C = ctx.ev(ctx.eq(self.id, "C"), st)
            dq = np.array(st.dq)
            w = max(w, abs(skew_defect(st.t["Ddot"], C, dq)) / max(float(np.max(np.abs(st.t["Ddot"]))) * (dq @ dq),
                                                                    V.TINY))
            cq = max(cq, V.discrepancy(C @ dq, st.t["C"] @ dq)[0])
        return {"along_qdot_Ddot_minus_2C": fmt_err(w),
                "corrected_check": corrected_check(ctx, C26_FIXED, states, lambda st: st.t["C"]),
                "C_qdot_only": fmt_err(cq)}


@register
class Eq27(Check):
    id = "(27)"
    compared = "both printed forms of G (true dq_i/dq_j) vs the model's gravity vector"
    condition = ("the second row of the final form is truncated in print; it agrees when 'B' is read as B2 and 'A' "
                 "as A34^-1 Sc2 (A is otherwise the scalar of (7))")
    finding_agree = "right under that reading"
    library = "gravity_vector"

    def parts(self, ctx, st):
        want = st.t["G"].ravel()
        return [Part("first", ctx.ev(ctx.eq(self.id, "first"), st).ravel(), want),
                Part("final", ctx.ev(ctx.eq(self.id, "final"), st).ravel(), want)]


# ================================================================ the computation procedure
def procedure_tau(ctx, st):
    """tau12 by the paper's procedure, every step as printed: q3 (7), q4 (8), qdot34 (11), D (24), C (26) with
    dd_ij/dq_k by central differences of the procedure's own D(q1, q2), G (27), tau (4)."""
    def paper_conf(q):
        s = State(st.set, st.p, st.mode, tuple(q), st.dq, st.ddq, (0.0, 0.0), (0.0, 0.0))
        q3 = ctx.ev(ctx.eq("(7)", "q3"), s, {})
        s = State(st.set, st.p, st.mode, tuple(q), st.dq, st.ddq, (q3, 0.0), (0.0, 0.0))
        q4 = ctx.ev(ctx.eq("(8)", "q4"), s, {})
        s = State(st.set, st.p, st.mode, tuple(q), st.dq, st.ddq, (q3, q4), (0.0, 0.0))
        dq34 = tuple(ctx.ev(ctx.eq("(11)", "rhs"), s, {}).ravel())
        return State(st.set, st.p, st.mode, tuple(q), st.dq, st.ddq, (q3, q4), dq34)

    def D_of(q):
        return ctx.ev(ctx.eq("(24)", "D"), paper_conf(q), {})

    s = paper_conf(st.q)
    D = D_of(st.q)
    dD = []
    for k in range(2):
        h = np.zeros(2)
        h[k] = fd.FD_H
        dD.append((D_of(np.array(st.q) + h) - D_of(np.array(st.q) - h)) / (2 * fd.FD_H))
    ph = {P.d11_1: dD[0][0, 0], P.d11_2: dD[1][0, 0], P.d12_1: dD[0][0, 1], P.d12_2: dD[1][0, 1],
          P.d22_1: dD[0][1, 1], P.d22_2: dD[1][1, 1]}
    C = ctx.ev(ctx.eq("(26)", "C"), s, ph)
    G = ctx.ev(ctx.eq("(27)", "final"), s, {}).ravel()
    return D @ np.array(st.ddq) + C @ np.array(st.dq) + G


@register
class Procedure(Check):
    id = "procedure"
    compared = "tau12 computed by steps 1)-2f) exactly as printed vs the model's inverse dynamics"
    tol = 1e-6
    corrected = ("inputs also need L5 and g; b) q3, q4 by the corrected (7), (8) (arcsin/atan2, branch by mode); "
                 "c) D by (24) with AsL, AcL; d) the Christoffel C (or any C with the right C qdot); "
                 "then e), f) as printed")
    finding_disagree = ("gives wrong torques: inherits (7), (8) and (24); step 1 omits L5 and g, and step d) "
                        "needs dd_ij/dq_k, which the procedure never computes")
    library = "inverse_dynamics"

    def parts(self, ctx, st):
        return [Part("tau", procedure_tau(ctx, st), st.t["tau"].ravel())]
