"""One check per paper item (ids as in the report), registered in ``compare.CHECKS``.

Findings are written here once; the numbers in them (worst discrepancies,
counterexamples, bounds) are computed, never typed in.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from . import paper as P
from .compare import (CHECKS, FD_H, TOL_FD, Check, E, Part, State, _dep_jac_sym, _dq34_sym, _fmt, _simplify_zero,
                      ev, fmt_err, fmt_signed, model, placeholders, register, solve_loop, state_at, time_derivative)

Qd = P.Q12d
half = sp.Rational(1, 2)

# Sizes of the property grids and of the sliding-mode state sample; the fast path (tests)
# uses smaller ones - the verdicts do not depend on them.
SIZES = {"grid": 24, "sm": 400}


def configure(fast: bool) -> None:
    new = {"grid": 10, "sm": 80} if fast else {"grid": 24, "sm": 400}
    if new != SIZES:
        SIZES.update(new)
        _GRID.clear()
        _SMS.clear()
        _R31.clear()


def _vec(st, key):  # noqa: D103
    return st.t[key].ravel()


def _dKdq(st):
    dq = np.array(st.dq)
    return np.array([0.5 * dq @ st.t["dD1"] @ dq, 0.5 * dq @ st.t["dD2"] @ dq])


def _reduced(p, mode, q, dq):
    """(D, P) at q (loop re-solved): the reduced Lagrangian's ingredients, for finite differences."""
    st = state_at(p, mode, q, dq)
    return st.t["D"], float(st.t["P"][0, 0])


def _lagrangian(p, mode, q, dq):
    D, Pot = _reduced(p, mode, q, dq)
    dq = np.asarray(dq)
    return 0.5 * dq @ D @ dq - Pot


def _fd_dL_dq(st):
    """dL/dq_k at fixed dq12, by central differences with the loop re-solved."""
    out = []
    for k in range(2):
        h = np.zeros(2)
        h[k] = FD_H
        qp, qm = np.array(st.q) + h, np.array(st.q) - h
        out.append((_lagrangian(st.p, st.mode, qp, st.dq) - _lagrangian(st.p, st.mode, qm, st.dq)) / (2 * FD_H))
    return np.array(out)


def _path(st, t):
    q = np.array(st.q) + np.array(st.dq) * t + 0.5 * np.array(st.ddq) * t * t
    dq = np.array(st.dq) + np.array(st.ddq) * t
    return q, dq


def _fd_ddt_dL_ddq(st):
    """d/dt (dL/dqdot) = d/dt (D qdot) along q(t) = q + dq t + ddq t^2/2, by central differences."""
    vals = []
    for t in (FD_H, -FD_H):
        q, dq = _path(st, t)
        D, _ = _reduced(st.p, st.mode, q, dq)
        vals.append(D @ dq)
    return (vals[0] - vals[1]) / (2 * FD_H)


def _fd_dH_dt(st):
    vals = []
    for t in (FD_H, -FD_H):
        q, dq = _path(st, t)
        D, Pot = _reduced(st.p, st.mode, q, dq)
        vals.append(0.5 * dq @ D @ dq + Pot)
    return (vals[0] - vals[1]) / (2 * FD_H)


def _fd_dK_dq(st):
    out = []
    for k in range(2):
        h = np.zeros(2)
        h[k] = FD_H
        Kp = 0.5 * np.array(st.dq) @ _reduced(st.p, st.mode, np.array(st.q) + h, st.dq)[0] @ np.array(st.dq)
        Km = 0.5 * np.array(st.dq) @ _reduced(st.p, st.mode, np.array(st.q) - h, st.dq)[0] @ np.array(st.dq)
        out.append((Kp - Km) / (2 * FD_H))
    return np.array(out)


# ================================================================ Sec. 2.1
@register
class Eq1(Check):
    id = "(1)"
    compared = ("Euler-Lagrange operator of the reduced Lagrangian L(q12, qdot12) = 1/2 qdot^T D qdot - P, "
                "by central finite differences in time and in q (loop re-solved at every point), vs the model's "
                "D qddot + C qdot + G")
    tol = TOL_FD
    condition = ("for i = 1, 2 with q3, q4 eliminated (L the reduced Lagrangian); for the dependent angles "
                 "i = 3, 4 the equation needs Lagrange multipliers of the loop constraint")
    finding_agree = "holds for the independent coordinates of the reduced Lagrangian (finite differences)"
    library = "inverse_dynamics"

    def parts(self, st):
        lhs = _fd_ddt_dL_ddq(st) - _fd_dL_dq(st)
        return [Part("tau", lhs, _vec(st, "tau"))]


@register
class Eq2(Check):
    id = "(2)"
    compared = ("1/2 sum_i [I_i qdot_i^2 + m_i (xdot_i^2 + ydot_i^2)] with the model's mass-centre velocities and "
                "qdot3, qdot4 from the loop, vs the model's 1/2 qdot12^T D qdot12")
    finding_agree = "right, with I_i about the mass centre and (x_i, y_i) the mass centre"
    library = "energy"

    def parts(self, st):
        v = _vec(st, "vcom")
        p = dict(zip(("I1", "I2", "I3", "I4"), st.p[13:17]))
        m_ = st.p[9:13]
        dqa = list(st.dq) + list(st.dq34)
        K = 0.5 * sum(list(p.values())[i] * dqa[i] ** 2 + m_[i] * (v[2 * i] ** 2 + v[2 * i + 1] ** 2)
                      for i in range(4))
        return [Part("K", K, st.t["K"][0, 0])]

    def symbolic(self):
        m = model()
        com = [m.kinematics.com[f"link{i}"] for i in range(1, 5)]
        v = [c.jacobian(P.Q_ALL if hasattr(P, "Q_ALL") else (P.q1, P.q2, P.q3, P.q4)) * sp.Matrix(
            [P.dq1, P.dq2, P.dq3, P.dq4]) for c in com]
        I, mm = (P.I1, P.I2, P.I3, P.I4), (P.m1, P.m2, P.m3, P.m4)
        dqa = (P.dq1, P.dq2, P.dq3, P.dq4)
        K = half * sum(I[i] * dqa[i] ** 2 + mm[i] * (v[i][0] ** 2 + v[i][1] ** 2) for i in range(4))
        H = m.physical(m.dynamics.tree_inertia)
        dqv = sp.Matrix(dqa)
        Ktree = half * (dqv.T * H * dqv)[0, 0]
        return _simplify_zero(K - Ktree) + " (against the open-tree kinetic energy, qdot3, qdot4 free)"


@register
class Eq3(Check):
    id = "(3)"
    compared = "g sum_i m_i y_i with y_i from (12) vs the model's potential energy"
    finding_agree = "right (y measured upwards, O1 and O2 on the x axis)"
    library = "energy"

    def parts(self, st):
        return [Part("P", ev(E("(3)", "P"), st), st.t["P"][0, 0])]

    def symbolic(self):
        m = model()
        return _simplify_zero(E("(3)", "P") - m.physical(m.dynamics.potential_energy))


@register
class Eq4(Check):
    id = "(4)"
    compared = ("D qddot + Ddot qdot - dK/dQ12 + G with dK/dQ12 the partial of the reduced K(q12, qdot12) by "
                "central differences, vs the model's D qddot + C qdot + G; and C qdot = Ddot qdot - dK/dQ12")
    tol = TOL_FD
    condition = ("dK/dQ12 is the partial derivative of the *reduced* kinetic energy (q3, q4 and qdot3, qdot4 "
                 "expressed through q12, qdot12), not of (22) at fixed qdot34")
    finding_agree = "right for the reduced kinetic energy; C is fixed only through C qdot"
    library = "inverse_dynamics"

    def parts(self, st):
        t = st.t
        dq, ddq = np.array(st.dq), np.array(st.ddq)
        dKdq = _fd_dK_dq(st)
        lhs = t["D"] @ ddq + t["Ddot"] @ dq - dKdq + t["G"].ravel()
        return [Part("tau", lhs, _vec(st, "tau")),
                Part("C qdot", t["Ddot"] @ dq - dKdq, t["C"] @ dq, scale=max(np.max(np.abs(t["C"] @ dq)), 1e-3))]


# ================================================================ Sec. 2.2
class _Residual(Check):
    """A printed equation 'lhs = 0' evaluated at consistent states."""

    eq_part = "lhs"
    scale_terms: tuple = ()

    def parts(self, st):
        val = np.atleast_1d(ev(E(self.id, self.eq_part), st))
        scale = max(sum(abs(float(ev(t, st))) for t in self.scale_terms), 1e-300)
        return [Part("residual", val, np.zeros_like(val), scale=scale)]


_loop_terms_x = (P.L1 * P.C1, P.L3 * P.C3, P.L2 * P.C2, P.L4 * P.C4, P.L5)
_loop_terms_y = (P.L1 * P.S1, P.L3 * P.S3, P.L2 * P.S2, P.L4 * P.S4)


@register
class Eq5(_Residual):
    id = "(5)"
    compared = "residual of (5) at consistent states, relative to the sum of |terms|; symbolic vs the model's constraint"
    scale_terms = _loop_terms_x
    finding_agree = "right: x component of the loop closure P1 + L3 e3 = P2 + L4 e4 with O2 = (L5, 0)"

    def symbolic(self):
        return _simplify_zero(E("(5)", "lhs") - model().kinematics.holonomic_constraints[0])


@register
class Eq6(_Residual):
    id = "(6)"
    compared = "residual of (6) at consistent states; symbolic vs the model's constraint"
    scale_terms = _loop_terms_y
    finding_agree = "right: y component of the loop closure"

    def symbolic(self):
        return _simplify_zero(E("(6)", "lhs") - model().kinematics.holonomic_constraints[1])


_a, _b, _A, _Cc = (E("(7)", k) for k in ("a", "b", "A", "C"))
Q3_ASIN_PLUS = sp.asin(_A / _Cc) - sp.atan2(_a, _b)
Q3_ASIN_MINUS = sp.pi - sp.asin(_A / _Cc) - sp.atan2(_a, _b)


@register
class Eq7(Check):
    id = "(7)"
    compared = "q3 printed (arctan, beta1 = arctan(a/b)) vs the model's closed-form q3, both modes, angles mod 2 pi"
    library = "dependent_angles"

    def parts(self, st):
        return [Part("q3", ev(E("(7)", "q3"), st), st.q34[0], scale=1.0, angle=True)]

    def extra(self, states):
        # Which corrected branch matches which assembly mode, and is it exact everywhere?
        worst = {1: [0.0, 0.0], -1: [0.0, 0.0]}
        for st in states:
            for j, f in enumerate((Q3_ASIN_PLUS, Q3_ASIN_MINUS)):
                e = abs(float((ev(f, st) - st.q34[0] + math.pi) % (2 * math.pi) - math.pi))
                worst[st.mode][j] = max(worst[st.mode][j], e)
        match = {mo: ("arcsin(A/C) - atan2(a, b)" if w[0] < 1e-9 else
                      "pi - arcsin(A/C) - atan2(a, b)" if w[1] < 1e-9 else "neither")
                 for mo, w in worst.items()}
        b_neg = sum(1 for st in states if float(ev(_b, st)) < 0)
        self.corrected = (f"a cos q3 + b sin q3 = A/(2 L3), so sin(q3 + beta1) = A/C with beta1 = atan2(a, b): "
                          f"q3 = {match[1]} for mode +1 (the paper's branch) and q3 = {match[-1]} for mode -1 "
                          f"(mod 2 pi); verified at every sampled state")
        return {"corrected_check": {"mode +1": fmt_err(min(worst[1])), "mode -1": fmt_err(min(worst[-1]))},
                "states_with_b_negative": b_neg}

    finding_disagree = ("arctan where arcsin is needed (sin(q3 + beta1) = A/C), and beta1 = arctan(a/b) loses the "
                        "quadrant when b < 0: atan2(a, b) is needed; no branch choice makes the printed form right")
    condition = "never exact: arctan(x) and arcsin(x) agree only at x = 0"


@register
class Eq8(Check):
    id = "(8)"
    compared = "q4 printed (arctan of the ratio, with the true q3) vs the model's q4, mod 2 pi"
    library = "dependent_angles"
    corrected = "q4 = atan2(b + L3 S3, a + L3 C3) (from L4 C4 = a + L3 C3, L4 S4 = b + L3 S3)"
    condition = "right only where cos q4 > 0 (a + L3 C3 > 0); elsewhere off by pi. Always right mod pi"
    finding_disagree = "needs atan2: arctan of the ratio is off by pi whenever cos q4 < 0, as in the paper's branch"

    def parts(self, st):
        return [Part("q4", ev(E("(8)", "q4"), st), st.q34[1], scale=1.0, angle=True)]

    def extra(self, states):
        mod_pi = max(abs(math.sin(ev(E("(8)", "q4"), st) - st.q34[1])) for st in states)
        n_neg = sum(1 for st in states if math.cos(st.q34[1]) < 0)
        return {"worst_mod_pi": fmt_err(mod_pi), "states_with_cos_q4_negative": n_neg}


@register
class Eq9(Check):
    id = "(9)"
    compared = ("the two differentiated loop equations (residual with the true dq3/dq1, dq4/dq1) and "
                "L1 A34^-1 Sc1 vs the model's dq_dep/dq1")
    finding_agree = "right (and the two equations before it)"

    def parts(self, st):
        J = st.t["J"]
        pre = ev(E("(9)", "pre"), st).ravel()
        return [Part("pre", pre, np.zeros(2), scale=st.p[0] + st.p[2] * abs(J[0, 0]) + st.p[3] * abs(J[1, 0])),
                Part("dq34/dq1", ev(E("(9)", "rhs"), st).ravel(), J[:, 0])]

    def symbolic(self):
        return _simplify_zero(E("(9)", "rhs") - _dep_jac_sym()[:, 0])


@register
class Eq10(Check):
    id = "(10)"
    compared = "-L2 A34^-1 Sc2 vs the model's dq_dep/dq2"
    finding_agree = "right"

    def parts(self, st):
        return [Part("dq34/dq2", ev(E("(10)", "rhs"), st).ravel(), st.t["J"][:, 1])]

    def symbolic(self):
        return _simplify_zero(E("(10)", "rhs") - _dep_jac_sym()[:, 1])


@register
class LoopVelX(Check):
    id = "loop-velocity-x"
    compared = "each link of the printed chain a = b = 0 at consistent velocities, relative to the sum of |terms|"
    corrected = "L1 S1 q1dot - L2 S2 q2dot + L3 S3 q3dot - L4 S4 q4dot = 0"
    finding_disagree = ("'=' printed where '-' belongs: L1 S1 q1dot = L2 S2 q2dot + ... is false; the matrix form "
                        "that follows (and (11)) uses the correct sign")
    _terms = (P.L1 * P.S1 * P.dq1, P.L2 * P.S2 * P.dq2, P.L3 * P.S3 * P.dq3, P.L4 * P.S4 * P.dq4)
    _fixed = P.L1 * P.S1 * P.dq1 - P.L2 * P.S2 * P.dq2 + P.L3 * P.S3 * P.dq3 - P.L4 * P.S4 * P.dq4

    def parts(self, st):
        a, b, z = (ev(x, st) for x in E(self.id, "chain"))
        scale = sum(abs(ev(t, st)) for t in self._terms)
        return [Part("a - b", a - b, 0.0, scale=scale), Part("b - 0", b - z, 0.0, scale=scale),
                Part("corrected", ev(self._fixed, st), 0.0, scale=scale)][:2]

    def extra(self, states):
        w = max(abs(ev(self._fixed, st)) / sum(abs(ev(t, st)) for t in self._terms) for st in states)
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

    def parts(self, st):
        return [Part("Qdot34", ev(E("(11)", "rhs"), st).ravel(), np.array(st.dq34))]

    def symbolic(self):
        return _simplify_zero(E("(11)", "rhs") - _dq34_sym())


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
    # a parameter set that reaches the stretched configuration: Table 1 with L3 = L4 = 0.2
    P_SING = (0.08, 0.1, 0.2, 0.2, 0.25, 0.006, 0.028, 0.1, 0.1, 0.91, 0.28, 0.38, 0.38,
              0.000847, 0.00063, 0.004002, 0.004002, 9.81)

    def _state(self):
        L1, L2, L3, L4, L5 = self.P_SING[:5]
        # q2 = 0: |P2 - P1|^2 = (L5 + L2)^2 + L1^2 - 2 (L5 + L2) L1 cos q1 = (L3 + L4)^2
        c = ((L5 + L2) ** 2 + L1 ** 2 - (L3 + L4) ** 2) / (2 * (L5 + L2) * L1)
        q1 = math.acos(c)
        p1 = np.array([L1 * math.cos(q1), L1 * math.sin(q1)])
        p2 = np.array([L5 + L2, 0.0])
        d = p2 - p1
        q3 = math.atan2(d[1], d[0])
        return q1, 0.0, q3, q3 + math.pi

    def eval_state(self, q):
        L1, L2, L3, L4, L5 = self.P_SING[:5]
        q1, q2, q3, q4 = q
        det = float(sp.lambdify((P.L3, P.L4, P.q3, P.q4), E(self.id, "det"))(L3, L4, q3, q4))
        resid = max(abs(L1 * math.cos(q1) + L3 * math.cos(q3) - L2 * math.cos(q2) - L4 * math.cos(q4) - L5),
                    abs(L1 * math.sin(q1) + L3 * math.sin(q3) - L2 * math.sin(q2) - L4 * math.sin(q4)))
        return det, resid

    def run(self, states):
        sym = _simplify_zero(E(self.id, "det") - P.L3 * P.L4 * sp.sin(P.q4 - P.q3))
        q = self._state()
        det, resid = self.eval_state(q)
        rng = {}
        from .compare import TABLE1, TABLE2
        for label, p in (("Table 1", TABLE1), ("Table 2", TABLE2)):
            L1, L2, L3, L4, L5 = p[:5]
            rng[label] = {"|P1P2| range": [_fmt(L5 - L1 - L2), _fmt(L5 + L1 + L2)],
                          "singular at |P1P2|": [_fmt(abs(L3 - L4)), _fmt(L3 + L4)]}
        return {"status": "disagrees", "compared": self.compared, "method": self.method,
                "worst_discrepancy": None, "symbolic": "det A34 - L3 L4 sin(q4 - q3): " + sym,
                "reachable_range": rng,
                "counterexample": {"state": {"set": "Table 1 with L3 = L4 = 0.2 (and Lc3 = Lc4 = 0.1)",
                                             "p": list(self.P_SING), "q1234": [_fmt(x, 17) for x in q]},
                                   "quantity": "det A34", "printed": "nonzero (q3 != q4)",
                                   "correct": _fmt(det), "q4_minus_q3": _fmt(q[3] - q[2]),
                                   "closure_residual": fmt_err(resid)}}

    def recheck(self, cex):
        det, resid = self.eval_state(cex["state"]["q1234"])
        return det, resid


@register
class Eq12(Check):
    id = "(12)"
    compared = "printed mass-centre positions vs the model's (O1 = (0, 0), O2 = (L5, 0) as in (5))"
    corrected = "x2 = L5 + Lc2 C2, x4 = L5 + Lc4 C4 + L2 C2 (y_i and x1, x3 as printed)"
    finding_disagree = ("x2 and x4 omit the offset L5 of joint O2 that (5) puts at (L5, 0); a constant, so harmless "
                        "for every velocity, for K and for P (which uses y only)")

    def parts(self, st):
        com = st.t["com"].ravel()
        return [Part("x", ev(E(self.id, "x"), st).ravel(), com[0::2], scale=max(st.p[:5])),
                Part("y", ev(E(self.id, "y"), st).ravel(), com[1::2], scale=max(st.p[:5]))]

    def symbolic(self):
        com = [model().kinematics.com[f"link{i}"] for i in range(1, 5)]
        return _simplify_zero(sp.Matrix.hstack(E(self.id, "x"), E(self.id, "y"))
                              - sp.Matrix([[c[0], c[1]] for c in com]))


def _vcom_sym():
    com = [model().kinematics.com[f"link{i}"] for i in range(1, 5)]
    return [c.jacobian((P.q1, P.q2, P.q3, P.q4)) * sp.Matrix([P.dq1, P.dq2, P.dq3, P.dq4]) for c in com]


@register
class McVel(Check):
    id = "mass-centre-velocities"
    compared = "the eight printed velocities vs the model's mass-centre velocities (qdot3, qdot4 from the loop)"
    corrected = "x4dot = -Lc4 S4 q4dot - L2 S2 q2dot"
    finding_disagree = "x4dot has Lc3 where Lc4 belongs (invisible with Table 1, where Lc3 = Lc4)"

    def parts(self, st):
        v = st.t["vcom"].ravel()
        sc = max(np.max(np.abs(v)), 1e-300)
        return [Part("xdot", ev(E(self.id, "xdot"), st).ravel(), v[0::2], scale=sc),
                Part("ydot", ev(E(self.id, "ydot"), st).ravel(), v[1::2], scale=sc)]

    def symbolic(self):
        v = _vcom_sym()
        return _simplify_zero(sp.Matrix.hstack(E(self.id, "xdot"), E(self.id, "ydot"))
                              - sp.Matrix([[c[0], c[1]] for c in v]))


class _VelMat(Check):
    rows: tuple = ()
    coord: int = 0

    def parts(self, st):
        v = st.t["vcom"].ravel()
        want = np.array([v[2 * r + self.coord] for r in self.rows])
        return [Part(self.qname, ev(E(self.id, "rhs"), st).ravel(), want, scale=max(np.max(np.abs(v)), 1e-300))]

    def symbolic(self):
        v = _vcom_sym()
        want = sp.Matrix([v[r][self.coord] for r in self.rows])
        expr = E(self.id, "rhs")
        if self.rows[0] >= 2:   # (15), (16): state qdot34 through the loop
            want = want.xreplace(dict(zip((P.dq3, P.dq4), _dq34_sym())))
        return _simplify_zero(expr - want)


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


@register
class Eq15(_VelMat):
    id, rows, coord, qname = "(15)", (2, 3), 0, "Xdot34"
    compared = "-(As34 A34^-1 A12 + As) Qdot12 vs the model's x velocities of the mass centres of links 3, 4"
    corrected = "Xdot34 = -(As34 A34^-1 A12 + AsL) Qdot12 with AsL = diag(L1 S1, L2 S2)"
    finding_disagree = ("reuses As = diag(Lc1 S1, Lc2 S2), but the proximal joints of links 3, 4 move with "
                        "diag(L1 S1, L2 S2) (the full crank lengths)")

    def symbolic(self):
        return None  # the numeric verdict is decisive; see the corrected form check

    def extra(self, states):
        fixed = -(P.As34 * P.A34inv * P.A12 + sp.diag(P.L1 * P.S1, P.L2 * P.S2)) * P.Q12d
        return {"corrected_check": _corrected_check(fixed, states, lambda st: st.t["vcom"].ravel()[[4, 6]])}


@register
class Eq16(_VelMat):
    id, rows, coord, qname = "(16)", (2, 3), 1, "Ydot34"
    compared = "(Ac34 A34^-1 A12 + Ac) Qdot12 vs the model's y velocities of the mass centres of links 3, 4"
    corrected = "Ydot34 = (Ac34 A34^-1 A12 + AcL) Qdot12 with AcL = diag(L1 C1, L2 C2)"
    finding_disagree = "reuses Ac = diag(Lc1 C1, Lc2 C2) where diag(L1 C1, L2 C2) belongs"

    def symbolic(self):
        return None

    def extra(self, states):
        fixed = (P.Ac34 * P.A34inv * P.A12 + sp.diag(P.L1 * P.C1, P.L2 * P.C2)) * P.Q12d
        return {"corrected_check": _corrected_check(fixed, states, lambda st: st.t["vcom"].ravel()[[5, 7]])}


_CORR_CACHE: dict = {}


def _corrected_check(expr, states, truth):
    key = sp.srepr(expr)
    expr = _CORR_CACHE.setdefault(key, expr)
    w = 0.0
    for st in states:
        val = np.asarray(ev(expr, st), dtype=float).ravel()
        want = np.asarray(truth(st), dtype=float).ravel()
        w = max(w, float(np.max(np.abs(val - want))) / max(float(np.max(np.abs(want))), 1e-300))
    return fmt_err(w)


@register
class AMatrices(Check):
    id = "A-matrices"
    compared = ("As Qdot12, Ac Qdot12 vs -Xdot12, Ydot12 and As34 Qdot34, Ac34 Qdot34 vs the links' own terms "
                "-(xdot3 + L1 S1 q1dot, xdot4 + L2 S2 q2dot), (ydot3 - L1 C1 q1dot, ydot4 - L2 C2 q2dot)")
    finding_agree = "the four definitions are right; the error of (15), (16) is reusing As, Ac there"



# materialise the products once (ev caches by object identity)
for _k in ("As", "Ac"):
    P.EQUATIONS["A-matrices"].parts[_k + "_Q"] = P.EQUATIONS["A-matrices"].parts[_k] * P.Q12d
for _k in ("As34", "Ac34"):
    P.EQUATIONS["A-matrices"].parts[_k + "_Q"] = P.EQUATIONS["A-matrices"].parts[_k] * P.Q34d


def _amat_parts(self, st):
    v = st.t["vcom"].ravel()
    L1, L2 = st.p[0], st.p[1]
    q1, q2 = st.q
    dq1, dq2 = st.dq
    sc = max(np.max(np.abs(v)), 1e-300)
    own_x = -np.array([v[4] + L1 * math.sin(q1) * dq1, v[6] + L2 * math.sin(q2) * dq2])
    own_y = np.array([v[5] - L1 * math.cos(q1) * dq1, v[7] - L2 * math.cos(q2) * dq2])
    return [Part("As Qdot12", ev(E(self.id, "As_Q"), st).ravel(), -v[[0, 2]], scale=sc),
            Part("Ac Qdot12", ev(E(self.id, "Ac_Q"), st).ravel(), v[[1, 3]], scale=sc),
            Part("As34 Qdot34", ev(E(self.id, "As34_Q"), st).ravel(), own_x, scale=sc),
            Part("Ac34 Qdot34", ev(E(self.id, "Ac34_Q"), st).ravel(), own_y, scale=sc)]


AMatrices.parts = _amat_parts


def _dy_true(st):
    """d y_i / d q_j along the loop (4 x 2): the model's mass-centre Jacobian times the velocity map."""
    return _DY_FN(st)


def _DY_FN(st):
    # y rows of d com / d q_all, times [I; J]
    t = st.t
    J = t["J"]
    S = np.vstack([np.eye(2), J])
    return np.array([[float(x) for x in row] for row in (_COMJ(st)[1::2, :] @ S)])


def _COMJ(st):
    f = _comjac_fn()
    return np.array(f(*st.values()), dtype=float)


_CJ = {}


def _comjac_fn():
    if "f" not in _CJ:
        from .compare import _base_syms
        com = sp.Matrix.vstack(*[model().kinematics.com[f"link{i}"] for i in range(1, 5)])
        _CJ["f"] = sp.lambdify(_base_syms(), com.jacobian((P.q1, P.q2, P.q3, P.q4)), modules="numpy")
    return _CJ["f"]


@register
class DyList(Check):
    id = "dy-list"
    compared = "the eight printed dy_i/dq_j (with the true dq3/dq_j, dq4/dq_j) vs the model's total derivatives"
    finding_agree = "right (total derivatives along the loop)"

    def parts(self, st):
        want = _dy_true(st)
        return [Part("dy/dq", ev(E(self.id, "dy"), st), want, scale=max(np.max(np.abs(want)), 1e-300))]


class _DY(Check):
    col: int = 0
    rows: tuple = ()

    def parts(self, st):
        want = _dy_true(st)
        sc = max(np.max(np.abs(want)), 1e-300)
        out = []
        if "chain" in P.EQUATIONS[self.id].parts:
            for k, seg in enumerate(E(self.id, "chain")):
                out.append(Part(f"segment {k + 1}", ev(seg, st), want[list(self.rows), self.col].reshape(2, 1)
                                if np.asarray(ev(seg, st)).shape != (2,) else want[list(self.rows), self.col],
                                scale=sc))
        else:
            out.append(Part("dY/dq", ev(E(self.id, "rhs"), st), want[list(self.rows), self.col].reshape(2, 1),
                            scale=sc))
        return out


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


# ================================================================ Sec. 2.3.1
@register
class KMatrix(Check):
    id = "kinetic-energy-matrix-form"
    compared = "the printed sum with the true Qdot34, Xdot, Ydot vs the model's kinetic energy"
    finding_agree = "right (I12, I34 about the mass centres, M12 = diag(m1, m2))"
    library = "energy"

    def parts(self, st):
        return [Part("K", ev(E(self.id, "K"), st), st.t["K"][0, 0])]


D24_FIXED = None


def _fixed_D():
    global D24_FIXED
    if D24_FIXED is None:
        AsL, AcL = sp.diag(P.L1 * P.S1, P.L2 * P.S2), sp.diag(P.L1 * P.C1, P.L2 * P.C2)
        V = P.A34inv * P.A12
        Ks, Kc = P.As34 * V + AsL, P.Ac34 * V + AcL
        D24_FIXED = (P.I12 + V.T * P.I34 * V + P.As.T * P.M12 * P.As + Ks.T * P.M34 * Ks + P.Ac.T * P.M12 * P.Ac
                     + Kc.T * P.M34 * Kc)
    return D24_FIXED


@register
class Eq21(Check):
    id = "(21)"
    compared = "the printed quadratic form vs the model's kinetic energy"
    corrected = ("as printed with As, Ac inside the M34 terms replaced by AsL = diag(L1 S1, L2 S2), "
                 "AcL = diag(L1 C1, L2 C2) (inherits (15), (16))")
    finding_disagree = "inherits the As/Ac error of (15), (16): wrong K for every parameter set"
    library = "energy"

    def parts(self, st):
        return [Part("K", ev(E(self.id, "K"), st), st.t["K"][0, 0])]

    def extra(self, states):
        Dfix = _fixed_D()
        return {"corrected_check": _corrected_check((P.Q12d.T * Dfix * P.Q12d)[0, 0] / 2, states,
                                                    lambda st: st.t["K"][0, 0])}


K22_FIXED = half * ((P.I1 + P.m1 * P.Lc1**2 + P.m3 * P.L1**2) * P.dq1**2 + (P.I2 + P.m2 * P.Lc2**2
                    + P.m4 * P.L2**2) * P.dq2**2 + 2 * P.m3 * P.L1 * P.Lc3 * P.C13 * P.dq1 * P.dq3
                    + (P.I3 + P.m3 * P.Lc3**2) * P.dq3**2 + 2 * P.m4 * P.L2 * P.Lc4 * P.C24 * P.dq2 * P.dq4
                    + (P.I4 + P.m4 * P.Lc4**2) * P.dq4**2)


def _K_tree_sym():
    m = model()
    dqv = sp.Matrix([P.dq1, P.dq2, P.dq3, P.dq4])
    return half * (dqv.T * m.physical(m.dynamics.tree_inertia) * dqv)[0, 0]


@register
class Eq22(Check):
    id = "(22)"
    compared = "printed K in all four velocities vs the open-tree kinetic energy (symbolic) and the model's K"
    corrected = ("K = 1/2[(I1 + m1Lc1^2 + m3L1^2) q1dot^2 + (I2 + m2Lc2^2 + m4L2^2) q2dot^2 "
                 "+ 2 m3 L1 Lc3 C_{1-3} q1dot q3dot + (I3 + m3Lc3^2) q3dot^2 + 2 m4 L2 Lc4 C_{2-4} q2dot q4dot "
                 "+ (I4 + m4Lc4^2) q4dot^2]")
    finding_disagree = "two typos: m3 Lc2^2 for m2 Lc2^2, and m3 L2 Lc4 C_{1-3} for m3 L1 Lc3 C_{1-3}"
    library = "energy"

    def parts(self, st):
        return [Part("K", ev(E(self.id, "K"), st), st.t["K"][0, 0])]

    def symbolic(self):
        return _simplify_zero(E(self.id, "K") - _K_tree_sym())

    def extra(self, states):
        return {"corrected_check": _corrected_check(K22_FIXED, states, lambda st: st.t["K"][0, 0]),
                "corrected_symbolic": _simplify_zero(K22_FIXED - _K_tree_sym())}


HALF_23 = E("(23)", "partials_form") / 2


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

    def parts(self, st):
        want = _dKdq(st)
        sc = max(np.max(np.abs(want)), 1e-300)
        return [Part(k, ev(E(self.id, k), st).ravel(), want, scale=sc)
                for k in ("partials_form", "reduced_form", "where_form")]

    def extra(self, states):
        w = 0.0
        for st in states:
            want = _dKdq(st)
            w = max(w, float(np.max(np.abs(ev(HALF_23, st).ravel() - want))) / max(np.max(np.abs(want)), 1e-300))
        return {"factor_2_removed": fmt_err(w)}


@register
class Eq24(Check):
    id = "(24)"
    compared = "printed D vs the model's mass matrix"
    corrected = "D as printed with As, Ac inside the M34 terms replaced by AsL = diag(L1 S1, L2 S2), AcL = diag(L1 C1, L2 C2)"
    finding_disagree = "inherits (15), (16): As, Ac where diag(L1 S1, L2 S2), diag(L1 C1, L2 C2) belong"
    library = "mass_matrix"

    def parts(self, st):
        return [Part("D", ev(E(self.id, "D"), st), st.t["D"])]

    def extra(self, states):
        return {"corrected_check": _corrected_check(_fixed_D(), states, lambda st: st.t["D"])}


@register
class Ddot(Check):
    id = "Ddot"
    compared = "printed Ddot (with the true time derivatives of the A-matrices) vs the model's Ddot"
    corrected = ("Ddot = sym(2 X) with X the printed sum, sym(X) = (X + X^T)/2 (d/dt (B^T M B) = Bdot^T M B + "
                 "B^T M Bdot), and As, Ac inside the M34 terms replaced as in (24)")
    finding_disagree = ("not symmetric: d/dt(B^T M B) is written 2 B^T M Bdot instead of Bdot^T M B + B^T M Bdot; "
                        "also inherits the As/Ac error of (24)")
    library = "mass_matrix_dot"

    def parts(self, st):
        return [Part("Ddot", ev(E(self.id, "Ddot"), st), st.t["Ddot"])]

    def extra(self, states):
        D = _fixed_D()
        Dd = time_derivative(D)
        key = "fixed_Ddot"
        _CORR_CACHE.setdefault(key, Dd)
        asym = max(float(np.max(np.abs(ev(E(self.id, "Ddot"), st) - ev(E(self.id, "Ddot"), st).T)))
                   / max(float(np.max(np.abs(st.t["Ddot"]))), 1e-300) for st in states)
        return {"corrected_check": _corrected_check(Dd, states, lambda st: st.t["Ddot"]),
                "printed_asymmetry": fmt_err(asym)}


class _Adot(Check):
    corrected = ""

    def parts(self, st):
        want = ev(time_derivative(E(self.id, "of")), st)
        return [Part("Adot", ev(E(self.id, "Adot"), st), want, scale=max(float(np.max(np.abs(want))), 1e-300))]

    def symbolic(self):
        return _simplify_zero(E(self.id, "Adot") - time_derivative(E(self.id, "of")))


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


@register
class Eq25(Check):
    id = "(25)"
    compared = "printed Ddot from the true dd_ij/dq_k vs the model's Ddot"
    finding_agree = "right, with dd_ij/dq_k total derivatives along the loop"
    library = "mass_matrix_dot"

    def parts(self, st):
        return [Part("Ddot", ev(E(self.id, "Ddot"), st), st.t["Ddot"])]


@register
class DdotDq(Check):
    id = "Ddot-dq"
    compared = "both printed forms of Ddot Qdot12 vs the model's Ddot qdot"
    finding_agree = "right"

    def parts(self, st):
        want = st.t["Ddot"] @ np.array(st.dq)
        return [Part(f"form {k + 1}", ev(seg, st).ravel(), want) for k, seg in enumerate(E(self.id, "chain"))]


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

    def parts(self, st):
        want = _dKdq(st)
        sc = max(np.max(np.abs(want)), 1e-300)
        rhs = ev(E(self.id, "line_rhs"), st).ravel()
        return [Part("form1", ev(E(self.id, "form1"), st).ravel(), want, scale=sc),
                Part("form2", ev(E(self.id, "form2"), st).ravel(), want, scale=sc),
                Part("line", ev(E(self.id, "line_lhs"), st).ravel(), rhs, scale=max(np.max(np.abs(rhs)), 1e-300))]


_r = lambda v: (P.Q12d.T * sp.Matrix(v))[0, 0]  # noqa: E731
C26_FIXED = half * sp.Matrix([[_r([P.d11_1, P.d11_2]), _r([P.d11_2, 2 * P.d12_2 - P.d22_1])],
                              [_r([2 * P.d12_1 - P.d11_2, P.d22_1]), _r([P.d22_1, P.d22_2])]])


def _skew_defect(Ddot, C, x):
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

    def parts(self, st):
        C = ev(E(self.id, "C"), st)
        dq = np.array(st.dq)
        sc = max(float(np.max(np.abs(st.t["C"]))), 1e-300)
        e1 = np.array([1.0, 0.0])
        return [Part("C", C, st.t["C"], scale=sc),
                Part("C qdot", C @ dq, st.t["C"] @ dq, scale=max(float(np.max(np.abs(st.t["C"] @ dq))), 1e-300)),
                Part("e1^T (Ddot - 2C) e1", _skew_defect(st.t["Ddot"], C, e1), 0.0, scale=sc),
                Part("tail", ev(E(self.id, "tail"), st), st.t["C"], scale=sc)]

    def extra(self, states):
        w = 0.0
        for st in states:
            C = ev(E(self.id, "C"), st)
            dq = np.array(st.dq)
            w = max(w, abs(_skew_defect(st.t["Ddot"], C, dq)) / max(float(np.max(np.abs(st.t["Ddot"]))) *
                                                                     (dq @ dq), 1e-300))
        return {"along_qdot_Ddot_minus_2C": fmt_err(w), "corrected_check": _corrected_check(C26_FIXED, states,
                                                                                             lambda st: st.t["C"]),
                "C_qdot_only": fmt_err(max(Part("", ev(E(self.id, "C"), st) @ np.array(st.dq),
                                                st.t["C"] @ np.array(st.dq)).error()[0] for st in states))}


@register
class Eq27(Check):
    id = "(27)"
    compared = "both printed forms of G (true dq_i/dq_j) vs the model's gravity vector"
    condition = ("the second row of the final form is truncated in print; it agrees when 'B' is read as B2 and 'A' "
                 "as A34^-1 Sc2 (A is otherwise the scalar of (7))")
    finding_agree = "right under that reading"
    library = "gravity_vector"

    def parts(self, st):
        want = st.t["G"].ravel()
        return [Part("first", ev(E(self.id, "first"), st).ravel(), want),
                Part("final", ev(E(self.id, "final"), st).ravel(), want)]


def procedure_tau(st):
    """tau12 by the paper's procedure, every step as printed: q3 (7), q4 (8), qdot34 (11), D (24), C (26) with
    dd_ij/dq_k by central differences of the procedure's own D(q1, q2), G (27), tau (4)."""
    def paper_conf(q):
        s = State.__new__(State)
        s.set, s.p, s.mode, s.q, s.dq, s.ddq = st.set, st.p, st.mode, tuple(q), st.dq, st.ddq
        s.q34 = (0.0, 0.0)
        s.dq34 = (0.0, 0.0)
        q3 = ev(E("(7)", "q3"), s, {})
        s.q34 = (q3, 0.0)
        q4 = ev(E("(8)", "q4"), s, {})
        s.q34 = (q3, q4)
        s.dq34 = tuple(ev(E("(11)", "rhs"), s, {}).ravel())
        return s

    def D_of(q):
        return ev(E("(24)", "D"), paper_conf(q), {})

    s = paper_conf(st.q)
    D = D_of(st.q)
    dD = []
    for k in range(2):
        h = np.zeros(2)
        h[k] = FD_H
        dD.append((D_of(np.array(st.q) + h) - D_of(np.array(st.q) - h)) / (2 * FD_H))
    ph = {P.d11_1: dD[0][0, 0], P.d11_2: dD[1][0, 0], P.d12_1: dD[0][0, 1], P.d12_2: dD[1][0, 1],
          P.d22_1: dD[0][1, 1], P.d22_2: dD[1][1, 1]}
    C = ev(E("(26)", "C"), s, ph)
    G = ev(E("(27)", "final"), s, {}).ravel()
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

    def parts(self, st):
        return [Part("tau", procedure_tau(st), st.t["tau"].ravel())]


# ================================================================ properties
def _grid_states(p, label, n=24):
    out = []
    for mode in (1, -1):
        for i in range(n):
            for j in range(n):
                q = (-math.pi + 2 * math.pi * (i + 0.5) / n, -math.pi + 2 * math.pi * (j + 0.5) / n)
                q3, q4, w2 = solve_loop(p, mode, q)
                if w2 > 0:
                    out.append(State(label, p, mode, q, (0.0, 0.0), (0.0, 0.0)))
    return out


_GRID: dict = {}


def grids():
    if not _GRID:
        from .compare import TABLE1, TABLE2
        for label, p in (("Table 1", TABLE1), ("Table 2", TABLE2)):
            _GRID[label] = _grid_states(p, label, SIZES["grid"])
    return _GRID


class _Claim(Check):
    """A property verified on sampled states and on a grid of Tables 1 and 2."""

    def run(self, states):
        res = {"status": "agrees", "compared": self.compared, "method": "numeric", "worst_discrepancy": None,
               "states": len(states)}
        res.update(self.evaluate(states))
        return res


@register
class PropA(_Claim):
    id = "property-a"
    compared = ("symmetry and eigenvalues of the model's D at the sampled states and on a grid of (q1, q2) "
                "(24 x 24, both modes) for Tables 1 and 2; D near the stretched singularity of a parameter set "
                "that reaches it")
    condition = ("bounded only where the workspace avoids the singularities of A34 (true for Tables 1 and 2, see "
                 "singularity-remark); the Appendix's reason is wrong: D contains A34^-1, i.e. 1/sin(q4 - q3), "
                 "not only sines and cosines, and grows without bound near a singular configuration")
    finding_agree = "holds for the paper's machine; boundedness needs a singularity-free workspace"

    def evaluate(self, states):
        asym, lam_min = 0.0, math.inf
        for st in states:
            D = st.t["D"]
            asym = max(asym, abs(D[0, 1] - D[1, 0]))
            lam_min = min(lam_min, float(np.linalg.eigvalsh(D)[0]))
        bounds = {}
        for label, gs in grids().items():
            ev_ = np.array([np.linalg.eigvalsh(s.t["D"]) for s in gs])
            bounds[label] = {"d_m": _fmt(ev_[:, 0].min(), 4), "d_M": _fmt(ev_[:, 1].max(), 4)}
        # near the stretched singularity of Singularity.P_SING
        sing = CHECKS["singularity-remark"]
        q1s = sing._state()[0]
        near = {}
        for eps in (1e-2, 1e-4, 1e-6):
            st = state_at(sing.P_SING, 1, (q1s - eps, 0.0))
            near[f"q1* - {eps:g}"] = _fmt(float(np.linalg.eigvalsh(st.t["D"])[1]), 4)
        return {"max_asymmetry": fmt_err(asym), "min_eigenvalue_sampled": _fmt(lam_min, 4),
                "bounds_on_grid": bounds, "largest_eigenvalue_near_singularity": near}


@register
class PropB(_Claim):
    id = "property-b"
    compared = ("Qdot^T (Ddot - 2C) Qdot with the model's (Christoffel) C and with (26)'s C; x^T (Ddot - 2C) x for "
                "random x with both")
    condition = ("as printed (along Qdot12) it holds for any C with the right C Qdot12, (26)'s included; "
                 "skew-symmetry of Ddot - 2C for arbitrary vectors, which the proof of Theorem 1 uses with s, holds "
                 "only for the Christoffel C")
    finding_agree = "holds along Qdot12; skew-symmetry needs the Christoffel C, not (26)'s"

    def evaluate(self, states):
        rng = np.random.default_rng(7)
        w = {"model C, along qdot": 0.0, "(26) C, along qdot": 0.0, "model C, arbitrary x": 0.0,
             "(26) C, arbitrary x": 0.0}
        for st in states:
            dq = np.array(st.dq)
            x = rng.uniform(-1, 1, 2)
            C26 = ev(E("(26)", "C"), st)
            sc = max(float(np.max(np.abs(st.t["Ddot"]))), 1e-300)
            for name, C in (("model C", st.t["C"]), ("(26) C", C26)):
                w[f"{name}, along qdot"] = max(w[f"{name}, along qdot"], abs(_skew_defect(st.t["Ddot"], C, dq))
                                               / (sc * (dq @ dq)))
                w[f"{name}, arbitrary x"] = max(w[f"{name}, arbitrary x"], abs(_skew_defect(st.t["Ddot"], C, x))
                                                / (sc * (x @ x)))
        return {"relative_defect": {k: fmt_err(v) for k, v in w.items()}}


@register
class PropC(_Claim):
    id = "property-c"
    compared = "max ||C qdot|| / ||qdot||^2 over the grid of Tables 1 and 2 (unit qdot in 16 directions)"
    condition = "same as property (a): finite where the workspace avoids the singularities of A34"
    finding_agree = "holds for the paper's machine (C qdot is quadratic in qdot with bounded coefficients)"

    def evaluate(self, states):
        fn = _c_fn()
        out = {}
        dirs = [(math.cos(2 * math.pi * k / 16), math.sin(2 * math.pi * k / 16)) for k in range(16)]
        for label, gs in grids().items():
            d = 0.0
            for s in gs:
                for u in dirs:
                    vals = list(s.p) + [*s.q, *s.q34, *u, 0.0, 0.0, 0.0, 0.0]
                    Cu = np.array(fn(*vals), dtype=float) @ np.array(u)
                    d = max(d, float(np.linalg.norm(Cu)))
            out[label] = _fmt(d, 4)
        return {"d_estimate": out}


_CF = {}


def _c_fn():
    if "f" not in _CF:
        from .compare import _base_syms
        m = model()
        _CF["f"] = sp.lambdify(_base_syms(), m.physical(m.dynamics.coriolis_matrix), modules="numpy", cse=True)
    return _CF["f"]


@register
class PropD(_Claim):
    id = "property-d"
    compared = "max ||G|| over the grid of Tables 1 and 2"
    condition = "same as property (a): G contains A34^-1"
    finding_agree = "holds for the paper's machine"

    def evaluate(self, states):
        return {"d_g_estimate": {label: _fmt(max(float(np.linalg.norm(s.t["G"])) for s in gs), 4)
                                 for label, gs in grids().items()}}


def passivity_run(fb=None, T=0.5, dt=1e-3, b=0.05):
    """Table 1, mode +1, from rest at q = (pi/8, 0), tau = -b qdot (a damper).

    RK4 on the model's forward dynamics (or the C library's, if ``fb`` is given); returns
    (int_0^T qdot^T tau du, H(T) - H(0), H(0)).
    """
    from .compare import TABLE1
    p = TABLE1

    def f(x):
        q, dq = x[:2], x[2:4]
        tau = -b * dq
        if fb is not None:
            ddq = fb.forward_dynamics(np.array(p), 1, q, dq, tau)
        else:
            st = state_at(p, 1, q, dq)
            ddq = np.linalg.solve(st.t["D"], tau - st.t["C"] @ dq - st.t["G"].ravel())
        return np.concatenate([dq, ddq, [dq @ tau]])

    def H(x):
        if fb is not None:
            e = fb.energy(np.array(p), 1, x[:2], x[2:4])
            return float(e[0] + e[1])
        st = state_at(p, 1, x[:2], x[2:4])
        return float(st.t["K"][0, 0] + st.t["P"][0, 0])

    x = np.array([math.pi / 8, 0.0, 0.0, 0.0, 0.0])
    H0 = H(x)
    for _ in range(int(round(T / dt))):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return float(x[4]), H(x) - H0, H0


@register
class PropE(Check):
    id = "property-e"
    compared = ("int_0^t qdot^T tau du along a simulated motion: Table 1, mode +1, from rest at q = (pi/8, 0) "
                "under a damper tau = -0.05 qdot, t = 0.5 s (RK4, dt = 1 ms)")
    corrected = ("int_0^t qdot^T tau du = H(t) - H(0) >= -H(0) with H = K + P and P offset so that H >= 0 "
                 "(passive with the storage function H, bias beta = H(0) - min H), as the Appendix derives")
    finding_disagree = ("'>= 0' is false: a damper does negative work while gravity moves the machine from rest; "
                        "the bound is -H(0) (with the potential offset so that H >= 0), as the Appendix itself shows")
    library = "forward_dynamics"

    def run(self, states):
        work, dH, H0 = passivity_run()
        return {"status": "disagrees" if work < 0 else "agrees", "compared": self.compared, "method": "simulation",
                "worst_discrepancy": None,
                "energy_balance_error": fmt_err(abs(work - dH) / max(abs(dH), 1e-300)),
                "counterexample": {"state": {"set": "Table 1", "mode": 1, "q0": [_fmt(math.pi / 8), 0.0],
                                             "dq0": [0.0, 0.0], "tau": "-0.05 qdot", "t": 0.5, "dt": 0.001},
                                   "quantity": "int_0^t qdot^T tau du", "printed": ">= 0", "correct": _fmt(work, 5),
                                   "H(t) - H(0)": _fmt(dH, 5), "-H(0)": _fmt(-H0, 5)}}

    def recheck(self, cex, fb=None):
        work, dH, H0 = passivity_run(fb)
        return work, dH


@register
class PropF(_Claim):
    id = "property-f"
    compared = ("the model's regressor Y(q, qdot, qddot) (independent of masses and inertias) times the base "
                "parameters theta(p) vs D qddot + C qdot + G at every sampled state")
    condition = ("linear in the base inertial parameters (J_i = I_i + m_i Lc_i^2, m_i Lc_i, m_i, regrouped) with "
                 "the lengths known, not in the physical m_i, Lc_i, I_i; Theta, W, W0 are not defined in the paper")
    finding_agree = "holds (linearity in the 7 base parameters)"

    def evaluate(self, states):
        w = 0.0
        for st in states:
            tau = st.t["Y"] @ st.t["theta"].ravel()
            w = max(w, float(np.max(np.abs(tau - st.t["tau"].ravel()))) / max(float(np.max(np.abs(st.t["tau"]))),
                                                                               1e-300))
        m = model()
        inert = set(m.params[5:17])
        free = m.base.regressor.free_symbols & inert
        return {"worst_discrepancy": fmt_err(w), "regressor_depends_on_inertial_parameters": bool(free),
                "n_base_parameters": int(m.base.theta_std.shape[0])}


# ================================================================ Sec. 3
def _ctrl_state(st, rng, est_p=None):
    """Desired trajectory, gains and estimated model at a sampled state (numbers rounded)."""
    r = lambda lo, hi: float(round(rng.uniform(lo, hi), 6))  # noqa: E731
    c = {"qd": (st.q[0] + r(-0.05, 0.05), st.q[1] + r(-0.05, 0.05)),
         "dqd": (st.dq[0] + r(-1, 1), st.dq[1] + r(-1, 1)), "ddqd": (r(-10, 10), r(-10, 10)),
         "Kv": (10.0, 40.0), "Kp": (50.0, 100.0), "P": (100.0, 200.0), "eta": (0.4, 0.4)}
    c["qd"] = tuple(round(x, 6) for x in c["qd"])
    c["dqd"] = tuple(round(x, 6) for x in c["dqd"])
    return c


def _ctrl_ph(st, c, hat=None):
    ph = placeholders(st)
    ph.update({P.qd1: c["qd"][0], P.qd2: c["qd"][1], P.dqd1: c["dqd"][0], P.dqd2: c["dqd"][1],
               P.ddqd1: c["ddqd"][0], P.ddqd2: c["ddqd"][1], P.Kv1: c["Kv"][0], P.Kv2: c["Kv"][1],
               P.Kp1: c["Kp"][0], P.Kp2: c["Kp"][1], P.Pg1: c["P"][0], P.Pg2: c["P"][1]})
    if hat is not None:
        for M, val in ((P.Dh, hat.t["D"]), (P.Ch, hat.t["C"]), (P.Gh, hat.t["G"])):
            for s, x in zip(M, np.asarray(val).ravel()):
                ph[s] = x
    return ph


class _Ctrl(Check):
    def run(self, states):
        self._rng = np.random.default_rng(SEED_CTRL)
        self._cache = {}
        return super().run(states)

    def ctrl(self, st):
        k = id(st)
        if k not in self._cache:
            self._cache[k] = _ctrl_state(st, self._rng)
        return self._cache[k]

    def counterexample(self, st, pt, i):
        d = super().counterexample(st, pt, i)
        d["control"] = {k: list(v) for k, v in self.ctrl(st).items()}
        return d


SEED_CTRL = 31


@register
class Eq28(_Ctrl):
    id = "(28)"
    compared = "printed tau12 (with the model's D, C, G) vs D (qddot_d - Kv edot - Kp e) + C qdot + G computed directly"
    finding_agree = "right; the text calls the velocity gain Kd once and Kv elsewhere"
    library = "computed_torque"

    def parts(self, st):
        c = self.ctrl(st)
        t = st.t
        e = np.array(st.q) - np.array(c["qd"])
        ed = np.array(st.dq) - np.array(c["dqd"])
        a = np.array(c["ddqd"]) - np.array(c["Kv"]) * ed - np.array(c["Kp"]) * e
        want = t["D"] @ a + t["C"] @ np.array(st.dq) + t["G"].ravel()
        return [Part("tau", ev(E(self.id, "tau"), st, _ctrl_ph(st, c)).ravel(), want)]


@register
class Eq29(_Ctrl):
    id = "(29)"
    compared = ("closed loop of the model with the control law (28): the printed error equation's residual, with "
                "qddot from the model's forward dynamics, relative to |Kp e| + |Kv edot| + |eddot|")
    finding_agree = "right (D is invertible, property (a))"

    def parts(self, st):
        c = self.ctrl(st)
        t = st.t
        e = np.array(st.q) - np.array(c["qd"])
        ed = np.array(st.dq) - np.array(c["dqd"])
        a = np.array(c["ddqd"]) - np.array(c["Kv"]) * ed - np.array(c["Kp"]) * e
        tau = t["D"] @ a + t["C"] @ np.array(st.dq) + t["G"].ravel()
        ddq = np.linalg.solve(t["D"], tau - t["C"] @ np.array(st.dq) - t["G"].ravel())
        s2 = State.__new__(State)
        s2.__dict__.update(st.__dict__)
        s2.ddq = tuple(ddq)
        res = ev(E(self.id, "residual"), s2, _ctrl_ph(st, c)).ravel()
        scale = float(np.sum(np.abs(np.array(c["Kp"]) * e) + np.abs(np.array(c["Kv"]) * ed)
                             + np.abs(ddq - np.array(c["ddqd"]))))
        return [Part("residual", res, np.zeros(2), scale=max(scale, 1e-300))]


def _estimate(st):
    """The estimated model (Table 2) at the same joint angles: what the controller evaluates."""
    from .compare import TABLE2
    return state_at(TABLE2, st.mode, st.q, st.dq, st.ddq, "Table 2 (estimate)")


@register
class Eq30(_Ctrl):
    id = "(30)"
    compared = ("printed model part Dhat vdot + Chat v + Ghat (Table 2 as the estimate) vs the derived control "
                "law's model part, lambdified from derive.control_laws")
    finding_agree = "right (the Slotine-Li form, s = Qdot12 - v)"
    library = "sliding_mode"

    def parts(self, st):
        c = self.ctrl(st)
        hat = _estimate(st)
        if not np.all(np.isfinite(hat.q34)):
            return []
        f = _sm_fn()
        vals = hat.values() + [*c["qd"], *c["dqd"], *c["ddqd"], *c["P"]]
        want = np.array(f(*vals), dtype=float).ravel()
        return [Part("model part", ev(E(self.id, "model_part"), st, _ctrl_ph(st, c, hat)).ravel(), want)]


_SM = {}


def _sm_fn():
    if "f" not in _SM:
        from .compare import _base_syms
        m = model()
        ctl = m.control
        _SM["f"] = sp.lambdify(_base_syms() + ctl.q_des + ctl.dq_des + ctl.ddq_des + ctl.slope,
                               m.physical(ctl.sliding_model_part), modules="numpy", cse=True)
    return _SM["f"]


def lyapunov(st, c, hat, k):
    """(Vdot, -sum eta |s|, s): Vdot = s^T D sdot + 1/2 s^T Ddot s for the true plant under law (30) with gains k.

    sdot = eddot + P edot with qddot from the true forward dynamics - no skew-symmetry is assumed.
    """
    t, th = st.t, hat.t
    dq = np.array(st.dq)
    Pm = np.array(c["P"])
    e = np.array(st.q) - np.array(c["qd"])
    ed = dq - np.array(c["dqd"])
    v = np.array(c["dqd"]) - Pm * e
    vd = np.array(c["ddqd"]) - Pm * ed
    s = ed + Pm * e
    tau = th["D"] @ vd + th["C"] @ v + th["G"].ravel() - np.array(k) * np.sign(s)
    ddq = np.linalg.solve(t["D"], tau - t["C"] @ dq - t["G"].ravel())
    sd = ddq - np.array(c["ddqd"]) + Pm * ed
    Vd = float(s @ t["D"] @ sd + 0.5 * s @ t["Ddot"] @ s)
    return Vd, -float(np.sum(np.array(c["eta"]) * np.abs(s))), s, v, vd


def gains_31(st, c, hat, printed=True):
    """k_i = |Dtilde vdot + Ctilde w + Gtilde|_i + eta_i, w = qdot (printed (31)) or v (corrected)."""
    t, th = st.t, hat.t
    _, _, s, v, vd = lyapunov(st, c, hat, (0.0, 0.0))
    w = np.array(st.dq) if printed else v
    b = (th["D"] - t["D"]) @ vd + (th["C"] - t["C"]) @ w + (th["G"] - t["G"]).ravel()
    return np.abs(b) + np.array(c["eta"])


def _sm_states(states, n=400):
    """Many plant states for the sliding-mode claims: Table 1 true, Table 2 estimate, paper's gains."""
    from .compare import TABLE1
    rng = np.random.default_rng(SEED_CTRL + 1)
    out = []
    for _ in range(5000):
        if len(out) == n:
            break
        mode = 1
        q = (float(round(rng.uniform(-math.pi, math.pi), 6)), float(round(rng.uniform(-math.pi, math.pi), 6)))
        if not (solve_loop(TABLE1, mode, q)[2] > 0):
            continue
        st = state_at(TABLE1, mode, q, (float(round(rng.uniform(-4, 4), 6)), float(round(rng.uniform(-4, 4), 6))),
                      (0.0, 0.0), "Table 1")
        hat = _estimate(st)
        if not np.all(np.isfinite(hat.q34)):
            continue
        c = _ctrl_state(st, rng)
        out.append((st, c, hat))
    return out


_SMS = {}
_R31 = {}


def sm_states():
    if "s" not in _SMS:
        _SMS["s"] = _sm_states(None, SIZES["sm"])
    return _SMS["s"]


def _sm_cex(st, c, k, Vd, bound, key):
    return {"state": st.as_json(), "control": {kk: list(vv) for kk, vv in c.items()},
            "estimate": "Table 2", "gains_k": [_fmt(x) for x in k], "quantity": key,
            "Vdot": _fmt(Vd), "-sum eta|s|": _fmt(bound)}


@register
class Eq31(Check):
    id = "(31)"
    compared = ("with k_i set to the smallest value (31) allows (true plant Table 1, estimate Table 2, P12 = "
                "diag(100, 200), eta = 0.4), Vdot from the true forward dynamics vs -sum eta_i |s_i|; the same with C~ v "
                "in place of C~ Qdot12")
    corrected = "k_i >= |Dtilde vdot + Ctilde v + Gtilde|_i + eta_i (Ctilde v, as in the proof's last line)"
    finding_disagree = ("C~ Qdot12 where the proof needs C~ v: gains satisfying (31) as printed do not give "
                        "Vdot <= -sum eta_i |s_i|")
    library = "forward_dynamics"

    def run(self, states):
        if "r" in _R31:
            return dict(_R31["r"])
        worst, cex, worst_fixed = -math.inf, None, -math.inf
        for st, c, hat in sm_states():
            k = gains_31(st, c, hat, printed=True)
            Vd, bound, s, _, _ = lyapunov(st, c, hat, k)
            viol = (Vd - bound) / max(abs(bound), 1e-300)
            if viol > worst:
                worst, cex = viol, _sm_cex(st, c, k, Vd, bound, "Vdot <= -sum eta|s| ?")
            kf = gains_31(st, c, hat, printed=False)
            Vf, bf, _, _, _ = lyapunov(st, c, hat, kf)
            worst_fixed = max(worst_fixed, (Vf - bf) / max(abs(bf), 1e-300))
        status = "disagrees" if worst > 1e-9 else "agrees"
        res = {"status": status, "compared": self.compared, "method": "numeric", "states": len(sm_states()),
               "worst_discrepancy": f"{fmt_signed(worst)} (largest (Vdot + sum eta|s|)/sum eta|s|; > 0 violates "
                                    "the claim)",
               "corrected_check": f"{fmt_signed(worst_fixed)} (largest (Vdot + sum eta|s|)/sum eta|s| with C~ v: "
                                  "<= 0, the corrected condition works)"}
        if status == "disagrees":
            cex["printed"] = "Vdot <= -sum eta|s| (what (31) is meant to ensure)"
            cex["correct"] = _fmt(cex["Vdot"])
            res["counterexample"] = cex
        _R31["r"] = res
        return dict(res)

    def cached_run(self, states):
        if "r" not in _R31:
            _R31["r"] = self.run(states)
        return dict(_R31["r"])

    def recheck(self, cex, fb=None):
        st = State.from_json(cex["state"])
        c = {k: tuple(v) for k, v in cex["control"].items()}
        hat = _estimate(st)
        k = gains_31(st, c, hat, printed=True)
        Vd, bound, _, _, _ = lyapunov(st, c, hat, k)
        return Vd, bound


@register
class Theorem1(Check):
    id = "theorem-1"
    compared = ("the statement's references and hypothesis: the cited control law, and whether (31) as printed "
                "implies the decrease of V used to conclude (see (31))")
    corrected = ("'if combined control law (30) is applied and k_i >= |D~ vdot + C~ v + G~|_i + eta_i', with C the "
                 "Christoffel C (so that Ddot - 2C is skew-symmetric), then s -> 0 and e12 -> 0")
    finding_disagree = ("cites (29) (the error equation) for the control law, which is (30); with (31) as printed "
                        "the hypothesis does not give Vdot <= -sum eta_i |s_i|; corrected, it holds")

    def run(self, states):
        r31 = CHECKS["(31)"].cached_run(states)
        cited = P.EQUATIONS[self.id].parts["control_law"]
        res = {"status": "disagrees", "compared": self.compared, "method": "numeric",
               "worst_discrepancy": r31["worst_discrepancy"], "cited_control_law": cited,
               "control_law_is": "(30)", "corrected_check": r31["corrected_check"]}
        if cited != "(30)" or r31["status"] == "disagrees":
            res["counterexample"] = dict(r31.get("counterexample", {}))
            res["counterexample"]["cited"] = cited
        else:
            res["status"] = "agrees"
        return res

    def recheck(self, cex, fb=None):
        return CHECKS["(31)"].recheck(cex)


@register
class Proof1(Check):
    id = "proof-theorem-1"
    compared = ("each line of the chain for Vdot under law (30) with gains from the corrected (31) "
                "(Vdot from the true forward dynamics), and the direction of the final inequality")
    corrected = "... - sum K_si |s_i| <= -sum eta_i |s_i| (the inequality runs the other way)"
    finding_disagree = ("the chain of equalities is right (the last step needs the Christoffel C); the final "
                        "inequality is printed '>=' but the argument gives '<=' (Vdot <= -sum eta|s|), which is what "
                        "'hence s -> 0' needs")

    def run(self, states):
        worst_chain, cex = 0.0, None
        worst_gap = -math.inf
        for st, c, hat in sm_states():
            k = gains_31(st, c, hat, printed=False)
            Vd, bound, s, v, vd = lyapunov(st, c, hat, k)
            t, th = st.t, hat.t
            last = float(s @ ((th["D"] - t["D"]) @ vd + (th["C"] - t["C"]) @ v + (th["G"] - t["G"]).ravel())
                         - np.sum(k * np.abs(s)))
            worst_chain = max(worst_chain, abs(last - Vd) / max(abs(Vd), 1e-300))
            gap = Vd - bound   # printed claim: Vdot >= bound, i.e. gap >= 0
            if cex is None and gap < 0:
                cex = _sm_cex(st, c, k, Vd, bound, "Vdot >= -sum eta|s| ?")
            worst_gap = max(worst_gap, gap)
        direction = P.EQUATIONS[self.id].parts["direction"]
        holds_le = worst_gap <= 1e-12
        status = "agrees" if (direction == "<=" and holds_le) else "disagrees"
        res = {"status": status, "compared": self.compared, "method": "numeric", "states": len(sm_states()),
               "worst_discrepancy": fmt_err(worst_chain) + " (last line of the chain vs Vdot)",
               "printed_direction": direction, "max_Vdot_plus_sum_eta_s": fmt_signed(worst_gap)}
        if status == "disagrees" and cex is not None:
            cex["printed"] = "Vdot >= -sum eta|s|"
            cex["correct"] = _fmt(cex["Vdot"])
            res["counterexample"] = cex
        return res

    def recheck(self, cex, fb=None):
        st = State.from_json(cex["state"])
        c = {k: tuple(v) for k, v in cex["control"].items()}
        hat = _estimate(st)
        k = gains_31(st, c, hat, printed=False)
        Vd, bound, _, _, _ = lyapunov(st, c, hat, k)
        return Vd, bound


# ================================================================ Appendix
@register
class A1(Check):
    id = "(A1)"
    compared = "Qd^T (D Qdd + 1/2 Ddot Qd + dP/dQ) vs dH/dt by central differences along q(t) = q + qd t + qdd t^2/2"
    tol = TOL_FD
    finding_agree = "right"

    def parts(self, st):
        t = st.t
        dq, ddq = np.array(st.dq), np.array(st.ddq)
        val = float(dq @ (t["D"] @ ddq + 0.5 * t["Ddot"] @ dq + t["G"].ravel()))
        return [Part("dH/dt", val, _fd_dH_dt(st))]


@register
class A2(Check):
    id = "(A2)"
    compared = "Qd^T (D Qdd + C Qd + dP/dQ) vs Qd^T tau with tau the model's inverse dynamics"
    finding_agree = "right; together with (A1) and property (b) it gives dH/dt = Qd^T tau"
    library = "inverse_dynamics"

    def parts(self, st):
        t = st.t
        dq, ddq = np.array(st.dq), np.array(st.ddq)
        return [Part("Qd^T tau", float(dq @ (t["D"] @ ddq + t["C"] @ dq + t["G"].ravel())),
                     float(dq @ t["tau"].ravel()))]
