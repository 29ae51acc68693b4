"""The equations of Yu (2006), transcribed *as printed* - typos included.

Source: H. Yu, "Modeling and Control of Hybrid Machine Systems - a Five-bar
Mechanism Case", Int. J. Automation and Computing 3 (2006) 235-243
(``/work/shared/paper/yu-2006-five-bar-hybrid-machine.md``).

Every entry of :data:`EQUATIONS` cites the equation it transcribes.  Nothing
here is corrected: a wrong index, sign or factor in the paper is a wrong
index, sign or factor here, because finding them is the point
(:mod:`crosscheck.compare` does the comparing).  Do not "fix" an entry to
make the report agree - ``tests/crosscheck/test_crosscheck.py`` recomputes every
status from this module and fails if it drifts from the committed report.

Quantities an equation *uses* but that another equation defines (the
partial derivatives dq3/dq1, the entries of D and their derivatives, the
time derivatives of the A-matrices, D, C, G in the control laws...) are
placeholder symbols; the comparison fills them with correct values, so each
equation is judged on its own and an error is never blamed on the equation
that inherits it.

Symbols are those of :mod:`derive.mechanisms.fivebar` (same names and
assumptions, so they are the same SymPy objects).  Angles are absolute, from
+x; ``dqi`` is dq_i/dt, ``ddqi`` its second derivative.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from hmgen.derive.mechanisms.fivebar import (I1, I2, I3, I4, L1, L2, L3, L4, L5, Lc1, Lc2, Lc3, Lc4, g, m1, m2, m3,
                                       m4, q1, q2, q3, q4)

dq1, dq2, dq3, dq4 = sp.symbols("dq1:5", real=True)
ddq1, ddq2 = sp.symbols("ddq1:3", real=True)

C1, C2, C3, C4 = (sp.cos(q) for q in (q1, q2, q3, q4))
S1, S2, S3, S4 = (sp.sin(q) for q in (q1, q2, q3, q4))
C13, C24 = sp.cos(q1 - q3), sp.cos(q2 - q4)  # the paper's C_{1-3}, C_{2-4}
S13, S24 = sp.sin(q1 - q3), sp.sin(q2 - q4)

Q12d = sp.Matrix([dq1, dq2])      # \dot Q_12
Q34d = sp.Matrix([dq3, dq4])      # \dot Q_34
Q12dd = sp.Matrix([ddq1, ddq2])   # \ddot Q_12


def _symmat(stem: str, rows: int = 2, cols: int = 2, symmetric: bool = False) -> sp.Matrix:
    def entry(i, j):
        if symmetric and i > j:
            i, j = j, i
        return sp.Symbol(f"{stem}{i + 1}{j + 1}" if cols > 1 else f"{stem}{i + 1}", real=True)
    return sp.Matrix(rows, cols, entry)


# --- placeholders: quantities defined elsewhere, filled in by the comparison
# dq_i/dq_j along the loop (i = 3, 4; j = 1, 2)
P31, P41, P32, P42 = sp.symbols("P31 P41 P32 P42", real=True)
# D = [d11 d12; d12 d22] and dd_ij/dq_k (total derivatives)
d11, d12, d22 = sp.symbols("d11 d12 d22", real=True)
d11_1, d11_2, d12_1, d12_2, d22_1, d22_2 = sp.symbols("d11_1 d11_2 d12_1 d12_2 d22_1 d22_2", real=True)
# time derivatives of the A-matrices, as used in the Ddot expression
Ad12, Ad34, Ads, Adc, Ads34, Adc34 = (_symmat(s) for s in ("Ad12_", "Ad34_", "Ads_", "Adc_", "Ads34_", "Adc34_"))
# mass-centre velocities, as used in the matrix form of K
Xd1, Xd2, Xd3, Xd4, Yd1, Yd2, Yd3, Yd4 = sp.symbols("Xd1:5 Yd1:5", real=True)
# model matrices in the control laws: true and estimated (hat)
Dm, Cm, Gm = _symmat("Dm", symmetric=True), _symmat("Cm"), _symmat("Gm", cols=1)
Dh, Ch, Gh = _symmat("Dh", symmetric=True), _symmat("Ch"), _symmat("Gh", cols=1)
# desired trajectory and gains (Sec. 3, diagonal gains as in Sec. 4)
qd1, qd2, dqd1, dqd2, ddqd1, ddqd2 = sp.symbols("qd1 qd2 dqd1 dqd2 ddqd1 ddqd2", real=True)
Kv1, Kv2, Kp1, Kp2, Pg1, Pg2, ks1, ks2 = sp.symbols("Kv1 Kv2 Kp1 Kp2 Pg1 Pg2 ks1 ks2", real=True)

PLACEHOLDERS = tuple([P31, P41, P32, P42, d11, d12, d22, d11_1, d11_2, d12_1, d12_2, d22_1, d22_2]
                     + [s for M in (Ad12, Ad34, Ads, Adc, Ads34, Adc34) for s in M]
                     + [Xd1, Xd2, Xd3, Xd4, Yd1, Yd2, Yd3, Yd4]
                     + sorted({s for M in (Dm, Cm, Gm, Dh, Ch, Gh) for s in M}, key=str)
                     + [qd1, qd2, dqd1, dqd2, ddqd1, ddqd2, Kv1, Kv2, Kp1, Kp2, Pg1, Pg2, ks1, ks2])


@dataclass(frozen=True)
class Printed:
    """One transcription.

    Attributes
    ----------
    cite : str
        Where it is printed (equation number or the text around it).
    printed : str
        The printed form, in plain text.
    parts : dict
        Named SymPy objects (expressions, matrices), or plain data for a
        claim that is not an expression (an inequality direction, a cited
        equation number).
    reading : str
        How an ambiguous or truncated print was read, if it had to be.
    """

    cite: str
    printed: str
    parts: dict = field(default_factory=dict)
    reading: str = ""


EQUATIONS: dict[str, Printed] = {}


def _add(id_: str, cite: str, printed: str, reading: str = "", **parts) -> None:
    assert id_ not in EQUATIONS, id_
    EQUATIONS[id_] = Printed(cite, printed, parts, reading)


# ----------------------------------------------------------------- Sec. 2.1
# (1), (2), (3), (4): statements about L, K, P; the parts record what the
# check evaluates.
_add("(1)", "eq. (1), Sec. 2.1", "d/dt (dL/d qdot_i) - dL/dq_i = tau_i,  L = K - P",
     reading="i = 1, 2: the independent coordinates (only they carry a torque)")

_xc = [Lc1 * C1, Lc2 * C2, Lc3 * C3 + L1 * C1, Lc4 * C4 + L2 * C2]        # (12), as printed
_yc = [Lc1 * S1, Lc2 * S2, Lc3 * S3 + L1 * S1, Lc4 * S4 + L2 * S2]
_qd_all = [dq1, dq2, dq3, dq4]
_x_dot_true_form = None  # (2) uses the mass-centre velocities; see compare

_add("(2)", "eq. (2), Sec. 2.1", "K = 1/2 sum_i [I_i qdot_i^2 + m_i (xdot_i^2 + ydot_i^2)] = 1/2 Qdot12^T D Qdot12",
     reading="x_i, y_i: mass centre of link i; I_i about the mass centre",
     I=(I1, I2, I3, I4), m=(m1, m2, m3, m4))
_add("(3)", "eq. (3), Sec. 2.1", "P = sum_i m_i g y_i = g M^T Y",
     P=g * sum(mi * yi for mi, yi in zip((m1, m2, m3, m4), _yc)))
_add("(4)", "eq. (4), Sec. 2.1",
     "D Qddot + Ddot Qdot - dK/dQ12 + dP/dQ12 = D Qddot + C Qdot + G = tau12,  C Qdot = Ddot Qdot - dK/dQ12")

# ----------------------------------------------------------------- Sec. 2.2
_add("(5)", "eq. (5), Sec. 2.2", "L1 C1 + L3 C3 - L2 C2 - L4 C4 - L5 = 0",
     lhs=L1 * C1 + L3 * C3 - L2 * C2 - L4 * C4 - L5)
_add("(6)", "eq. (6), Sec. 2.2", "L1 S1 + L3 S3 - L2 S2 - L4 S4 = 0",
     lhs=L1 * S1 + L3 * S3 - L2 * S2 - L4 * S4)

_a = L1 * C1 - L5 - L2 * C2
_b = L1 * S1 - L2 * S2
_A = L4**2 - (_a**2 + _b**2 + L3**2)
_C = 2 * L3 * sp.sqrt(_a**2 + _b**2)
_beta1 = sp.atan(_a / _b)
_add("(7)", "eq. (7), Sec. 2.2.1",
     "q3 = arctan(A/C) - beta1, a = L1C1 - L5 - L2C2, b = L1S1 - L2S2, A = L4^2 - (a^2 + b^2 + L3^2), "
     "C = 2 L3 sqrt(a^2 + b^2), beta1 = arctan(a/b)",
     q3=sp.atan(_A / _C) - _beta1, a=_a, b=_b, A=_A, C=_C, beta1=_beta1)
_add("(8)", "eq. (8), Sec. 2.2.1", "q4 = arctan((b + L3 S3)/(a + L3 C3))",
     reading="q3 on the right-hand side is the true q3 (so (8) is judged apart from (7))",
     q4=sp.atan((_b + L3 * S3) / (_a + L3 * C3)))

A34 = sp.Matrix([[-L3 * S3, L4 * S4], [-L3 * C3, L4 * C4]])
A12 = sp.Matrix([[L1 * S1, -L2 * S2], [L1 * C1, -L2 * C2]])
Sc1, Sc2 = sp.Matrix([S1, C1]), sp.Matrix([S2, C2])
A34inv = A34.adjugate() / A34.det()
B1, B2 = sp.Matrix([1, 0]), sp.Matrix([0, 1])   # used in (17)-(20), (27) but never defined

_add("(9)", "eq. (9) and the two equations before it, Sec. 2.2.2",
     "L1S1 + L3S3 dq3/dq1 - L4S4 dq4/dq1 = 0; L1C1 + L3C3 dq3/dq1 - L4C4 dq4/dq1 = 0; "
     "[dq3/dq1; dq4/dq1] = L1 A34^-1 Sc1, A34 = [-L3S3 L4S4; -L3C3 L4C4], Sc1 = [S1 C1]^T",
     pre=sp.Matrix([L1 * S1 + L3 * S3 * P31 - L4 * S4 * P41, L1 * C1 + L3 * C3 * P31 - L4 * C4 * P41]),
     rhs=L1 * A34inv * Sc1)
_add("(10)", "eq. (10), Sec. 2.2.2", "[dq3/dq2; dq4/dq2] = -L2 A34^-1 Sc2, Sc2 = [S2 C2]^T",
     rhs=-L2 * A34inv * Sc2)
_add("loop-velocity-x", "first unnumbered equation of Sec. 2.2.3 (time derivative of (5))",
     "L1 S1 q1dot = L2 S2 q2dot + L3 S3 q3dot - L4 S4 q4dot = 0",
     reading="a chain a = b = 0: both a = b and b = 0 are claimed",
     chain=(L1 * S1 * dq1, L2 * S2 * dq2 + L3 * S3 * dq3 - L4 * S4 * dq4, sp.Integer(0)))
_add("loop-velocity-y", "second unnumbered equation of Sec. 2.2.3 (time derivative of (6))",
     "L1 C1 q1dot - L2 C2 q2dot + L3 C3 q3dot - L4 C4 q4dot = 0",
     lhs=L1 * C1 * dq1 - L2 * C2 * dq2 + L3 * C3 * dq3 - L4 * C4 * dq4)
_add("(11)", "eq. (11) and the matrix equation before it, Sec. 2.2.3",
     "Qdot34 = A34^-1 A12 Qdot12, A12 = [L1S1 -L2S2; L1C1 -L2C2]", rhs=A34inv * A12 * Q12d)
_add("singularity-remark", "text after (11), Sec. 2.2.3",
     "In system design, it is necessary to avoid singular values of A34 ... We can set q3 != q4 to avoid the "
     "singular value issue", det=A34.det(), claim="q3 != q4  =>  A34 invertible")

_add("(12)", "eq. (12), Sec. 2.2.4",
     "x1 = Lc1C1, y1 = Lc1S1; x2 = Lc2C2, y2 = Lc2S2; x3 = Lc3C3 + L1C1, y3 = Lc3S3 + L1S1; "
     "x4 = Lc4C4 + L2C2, y4 = Lc4S4 + L2S2",
     x=sp.Matrix(_xc), y=sp.Matrix(_yc))
_add("mass-centre-velocities", "unnumbered list after (12), Sec. 2.2.4",
     "x1dot = -Lc1S1q1dot, y1dot = Lc1C1q1dot; x2dot = -Lc2S2q2dot, y2dot = Lc2C2q2dot; "
     "x3dot = -Lc3S3q3dot - L1S1q1dot, y3dot = Lc3C3q3dot + L1C1q1dot; "
     "x4dot = -Lc3S4q4dot - L2S2q2dot, y4dot = Lc4C4q4dot + L2C2q2dot",
     xdot=sp.Matrix([-Lc1 * S1 * dq1, -Lc2 * S2 * dq2, -Lc3 * S3 * dq3 - L1 * S1 * dq1,
                     -Lc3 * S4 * dq4 - L2 * S2 * dq2]),
     ydot=sp.Matrix([Lc1 * C1 * dq1, Lc2 * C2 * dq2, Lc3 * C3 * dq3 + L1 * C1 * dq1,
                     Lc4 * C4 * dq4 + L2 * C2 * dq2]))

As = sp.diag(Lc1 * S1, Lc2 * S2)
Ac = sp.diag(Lc1 * C1, Lc2 * C2)
As34 = sp.diag(Lc3 * S3, Lc4 * S4)
Ac34 = sp.diag(Lc3 * C3, Lc4 * C4)
_add("(13)", "eq. (13), Sec. 2.2.4", "Xdot12 = -[Lc1S1 0; 0 Lc2S2] Qdot12 = -As Qdot12", rhs=-As * Q12d)
_add("(14)", "eq. (14), Sec. 2.2.4", "Ydot12 = [Lc1C1 0; 0 Lc2C2] Qdot12 = Ac Qdot12", rhs=Ac * Q12d)
_add("(15)", "eq. (15), Sec. 2.2.4", "Xdot34 = -(As34 A34^-1 A12 + As) Qdot12",
     rhs=-(As34 * A34inv * A12 + As) * Q12d)
_add("(16)", "eq. (16), Sec. 2.2.4", "Ydot34 = (Ac34 A34^-1 A12 + Ac) Qdot12",
     rhs=(Ac34 * A34inv * A12 + Ac) * Q12d)
_add("A-matrices", "definitions after (16), Sec. 2.2.4",
     "As = diag(Lc1S1, Lc2S2), Ac = diag(Lc1C1, Lc2C2), As34 = diag(Lc3S3, Lc4S4), Ac34 = diag(Lc3C3, Lc4C4)",
     As=As, Ac=Ac, As34=As34, Ac34=Ac34)

_add("dy-list", "unnumbered list of Sec. 2.2.5",
     "dy1/dq1 = Lc1C1, dy1/dq2 = 0; dy2/dq1 = 0, dy2/dq2 = Lc2C2; dy3/dq1 = Lc3C3 dq3/dq1 + L1C1, "
     "dy3/dq2 = Lc3C3 dq3/dq2; dy4/dq1 = Lc4C4 dq4/dq1, dy4/dq2 = Lc4C4 dq4/dq2 + L2C2",
     dy=sp.Matrix([[Lc1 * C1, 0], [0, Lc2 * C2], [Lc3 * C3 * P31 + L1 * C1, Lc3 * C3 * P32],
                   [Lc4 * C4 * P41, Lc4 * C4 * P42 + L2 * C2]]))
_add("(17)", "eq. (17), Sec. 2.2.5", "dY12/dq1 = [Lc1C1; 0] = Lc1 C1 B1",
     reading="B1 = [1 0]^T (B1, B2 are not defined in the paper)", rhs=Lc1 * C1 * B1)
_add("(18)", "eq. (18), Sec. 2.2.5", "dY12/dq2 = [0; Lc2C2] = Lc2 C2 B2",
     reading="B2 = [0 1]^T", rhs=Lc2 * C2 * B2)
_add("(19)", "eq. (19), Sec. 2.2.5",
     "dY34/dq1 = [Lc3C3 0; 0 Lc4C4] = [dq3/dq1; dq4/dq1] + [L1C1; 0] = L1 Ac34 A34^-1 Sc1 + L1 C1 B1",
     chain=(Ac34, sp.Matrix([P31, P41]) + sp.Matrix([L1 * C1, 0]), L1 * Ac34 * A34inv * Sc1 + L1 * C1 * B1))
_add("(20)", "eq. (20), Sec. 2.2.5",
     "dY34/dq2 = [Lc3C3 0; 0 Lc4C4] = [dq3/dq2; dq4/dq2] + [0; L2C2] = -L2 Ac34 A34^-1 Sc2 + L2 C2 B2",
     chain=(Ac34, sp.Matrix([P32, P42]) + sp.Matrix([0, L2 * C2]), -L2 * Ac34 * A34inv * Sc2 + L2 * C2 * B2))

# ----------------------------------------------------------------- Sec. 2.3.1
I12, I34 = sp.diag(I1, I2), sp.diag(I3, I4)
M12, M34 = sp.diag(m1, m2), sp.diag(m3, m4)   # "M12 = diag[M1 M2]": M_i read as the masses m_i
_Xd12, _Xd34, _Yd12, _Yd34 = (sp.Matrix([Xd1, Xd2]), sp.Matrix([Xd3, Xd4]), sp.Matrix([Yd1, Yd2]),
                              sp.Matrix([Yd3, Yd4]))
_half = sp.Rational(1, 2)


def _quad(v, M, w=None):
    return (v.T * M * (v if w is None else w))[0, 0]


_add("kinetic-energy-matrix-form", "unnumbered matrix form of K at the start of Sec. 2.3.1",
     "K = 1/2 Qdot12^T I12 Qdot12 + 1/2 Qdot34^T I34 Qdot34 + 1/2 Xdot12^T M12 Xdot12 + 1/2 Xdot34^T M34 Xdot34 "
     "+ 1/2 Ydot12^T M12 Ydot12 + 1/2 Ydot34^T M34 Ydot34",
     reading="M12 = diag[M1 M2] read as diag(m1, m2) (M is the mass vector of (3))",
     K=_half * (_quad(Q12d, I12) + _quad(Q34d, I34) + _quad(_Xd12, M12) + _quad(_Xd34, M34)
                + _quad(_Yd12, M12) + _quad(_Yd34, M34)))

_V = A34inv * A12
_Ks = As34 * _V + As
_Kc = Ac34 * _V + Ac
_add("(21)", "eq. (21), Sec. 2.3.1",
     "K = 1/2 Qd^T I12 Qd + 1/2 Qd^T A12^T A34^-T I34 A34^-1 A12 Qd + 1/2 Qd^T As^T M12 As Qd "
     "+ 1/2 Qd^T (As34 A34^-1 A12 + As)^T M34 (As34 A34^-1 A12 + As) Qd + 1/2 Qd^T Ac^T M12 Ac Qd "
     "+ 1/2 Qd^T (Ac34 A34^-1 A12 + Ac)^T M34 (Ac34 A34^-1 A12 + Ac) Qd = 1/2 Qd^T D Qd",
     K=_half * (_quad(Q12d, I12) + _quad(Q12d, _V.T * I34 * _V) + _quad(Q12d, As.T * M12 * As)
                + _quad(Q12d, _Ks.T * M34 * _Ks) + _quad(Q12d, Ac.T * M12 * Ac) + _quad(Q12d, _Kc.T * M34 * _Kc)))
_add("(22)", "eq. (22), Sec. 2.3.1",
     "K = 1/2[(I1 + m1Lc1^2 + m3L1^2) q1dot^2 + (I2 + m3Lc2^2 + m4L2^2) q2dot^2 + 2 m3 L2 Lc4 C_{1-3} q1dot q3dot "
     "+ (I3 + m3Lc3^2) q3dot^2 + 2 m4 L2 Lc4 C_{2-4} q2dot q4dot + (I4 + m4Lc4^2) q4dot^2]",
     K=_half * ((I1 + m1 * Lc1**2 + m3 * L1**2) * dq1**2 + (I2 + m3 * Lc2**2 + m4 * L2**2) * dq2**2
                + 2 * m3 * L2 * Lc4 * C13 * dq1 * dq3 + (I3 + m3 * Lc3**2) * dq3**2
                + 2 * m4 * L2 * Lc4 * C24 * dq2 * dq4 + (I4 + m4 * Lc4**2) * dq4**2))

Cs34 = sp.diag(-2 * m3 * L1 * Lc3 * S13 * dq1, -2 * m4 * L2 * Lc4 * S24 * dq2)
_W = sp.diag(2 * m3 * L1 * Lc3 * S13 * dq1, 2 * m4 * L2 * Lc4 * S24 * dq2)
C34_partials = sp.Matrix.vstack(sp.Matrix([[P31, P41]]) * _W, sp.Matrix([[P32, P42]]) * _W)
C34_where = sp.Matrix.vstack((L1 * A34inv * Sc1).T * _W, (L1 * A34inv * Sc2).T * _W)
CKQ = (Cs34 + C34_partials) * A34inv * A12
_add("(23)", "eq. (23) and its 'where' block, Sec. 2.3.1",
     "dK/dQ12 = [-2m3L1Lc3S_{1-3}q1dot 0; 0 -2m4L2Lc4S_{2-4}q2dot] Qdot34 + [[dq3/dq1 dq4/dq1] W; "
     "[dq3/dq2 dq4/dq2] W] Qdot34 = Cs34 Qdot34 + C34 Qdot34 = (Cs34 + C34) A34^-1 A12 Qdot12 = CKQ Qdot12, "
     "W = diag(2m3L1Lc3S_{1-3}q1dot, 2m4L2Lc4S_{2-4}q2dot); where C34 is also written with rows "
     "(L1 A34^-1 Sc1)^T W and (L1 A34^-1 Sc2)^T W",
     partials_form=Cs34 * Q34d + C34_partials * Q34d,
     reduced_form=CKQ * Q12d,
     where_form=Cs34 * Q34d + C34_where * Q34d,
     CKQ=CKQ)

D24 = I12 + _V.T * I34 * _V + As.T * M12 * As + _Ks.T * M34 * _Ks + Ac.T * M12 * Ac + _Kc.T * M34 * _Kc
_add("(24)", "eq. (24), Sec. 2.3.1",
     "D = I12 + (A34^-1 A12)^T I34 A34^-1 A12 + As^T M12 As + (As34 A34^-1 A12 + As)^T M34 (As34 A34^-1 A12 + As) "
     "+ Ac^T M12 Ac + (Ac34 A34^-1 A12 + Ac)^T M34 (Ac34 A34^-1 A12 + Ac)", D=D24)

_Vd = A34inv * (Ad12 - Ad34 * A34inv * A12)
Ddot_printed = (2 * _V.T * I34 * _Vd + 2 * As.T * M12 * Ads
                + 2 * _Ks.T * M34 * ((Ads34 - As34 * A34inv * Ad34) * A34inv * A12 + As34 * A34inv * Ad12 + Ads)
                + 2 * Ac.T * M12 * Adc
                + 2 * _Kc.T * M34 * ((Adc34 - Ac34 * A34inv * Ad34) * A34inv * A12 + Ac34 * A34inv * Ad12 + Adc))
_add("Ddot", "unnumbered expression for Ddot after (24), Sec. 2.3.1",
     "Ddot = 2(A34^-1A12)^T I34 A34^-1 (A12dot - A34dot A34^-1 A12) + 2As^T M12 Asdot + 2(As34A34^-1A12 + As)^T M34 "
     "((As34dot - As34 A34^-1 A34dot) A34^-1 A12 + As34 A34^-1 A12dot + Asdot) + 2Ac^T M12 Acdot + "
     "2(Ac34A34^-1A12 + Ac)^T M34 ((Ac34dot - Ac34 A34^-1 A34dot) A34^-1 A12 + Ac34 A34^-1 A12dot + Acdot)",
     reading="the A-matrix derivatives are filled with their true values (they are checked on their own)",
     Ddot=Ddot_printed)
_add("Adot12", "unnumbered, after the Ddot expression, Sec. 2.3.1",
     "A12dot = [L1C1q1dot -L2C2q2dot; -L1S1q2dot L2S2q2dot]",
     Adot=sp.Matrix([[L1 * C1 * dq1, -L2 * C2 * dq2], [-L1 * S1 * dq2, L2 * S2 * dq2]]), of=A12)
_add("Adot-s", "unnumbered, after the Ddot expression, Sec. 2.3.1", "Asdot = diag(-Lc1C1q1dot, -Lc2C2q2dot)",
     Adot=sp.diag(-Lc1 * C1 * dq1, -Lc2 * C2 * dq2), of=As)
_add("Adot-c", "unnumbered, after the Ddot expression, Sec. 2.3.1", "Acdot = diag(-Lc1S1q1dot, -Lc2S2q2dot)",
     Adot=sp.diag(-Lc1 * S1 * dq1, -Lc2 * S2 * dq2), of=Ac)
_add("Adot-s34", "unnumbered, after the Ddot expression, Sec. 2.3.1", "As34dot = diag(Lc3C3q3dot, Lc4C4q4dot)",
     Adot=sp.diag(Lc3 * C3 * dq3, Lc4 * C4 * dq4), of=As34)
_add("Adot-c34", "unnumbered, after the Ddot expression, Sec. 2.3.1", "Ac34dot = -diag(Lc3S3q3dot, Lc4S4q4dot)",
     Adot=-sp.diag(Lc3 * S3 * dq3, Lc4 * S4 * dq4), of=Ac34)
_add("Adot34", "unnumbered, after the Ddot expression, Sec. 2.3.1",
     "A34dot = [-L3C3q3dot L4C4q4dot; L3S3q3dot -L4S4q4dot] = [Qdot34^T A_{-34}; Qdot34^T A_{3-4}]",
     reading="A_{-34} and A_{3-4} are not defined; only the explicit matrix is checked",
     Adot=sp.Matrix([[-L3 * C3 * dq3, L4 * C4 * dq4], [L3 * S3 * dq3, -L4 * S4 * dq4]]), of=A34)

_gd11, _gd12, _gd22 = sp.Matrix([d11_1, d11_2]), sp.Matrix([d12_1, d12_2]), sp.Matrix([d22_1, d22_2])
_row = lambda v: (Q12d.T * v)[0, 0]  # noqa: E731  Qdot12^T [column]
Ddot25 = sp.Matrix([[_row(_gd11), _row(_gd12)], [_row(_gd12), _row(_gd22)]])
_add("(25)", "eq. (25), Sec. 2.3.1", "Ddot = [Qd^T [dd11/dq1; dd11/dq2]  Qd^T [dd12/dq1; dd12/dq2]; "
     "Qd^T [dd12/dq1; dd12/dq2]  Qd^T [dd22/dq1; dd22/dq2]]", Ddot=Ddot25)

_N1 = sp.Matrix([[d11_1, d12_1], [d11_2, d12_2]])
_N2 = sp.Matrix([[d12_1, d22_1], [d12_2, d22_2]])
_add("Ddot-dq", "unnumbered expression for Ddot Qdot12 after (25), Sec. 2.3.1",
     "Ddot Qd = [..(25)..] Qd = [Qd^T [dd11/dq1 dd12/dq1; dd11/dq2 dd12/dq2] Qd; "
     "Qd^T [dd12/dq1 dd22/dq1; dd12/dq2 dd22/dq2] Qd]",
     chain=(Ddot25 * Q12d, sp.Matrix([_quad(Q12d, _N1), _quad(Q12d, _N2)])))

_form2 = _half * sp.Matrix([[_row(sp.Matrix([d11_1, d12_1])), _row(sp.Matrix([d12_1, d22_1]))],
                            [_row(sp.Matrix([d11_2, d12_2])), _row(sp.Matrix([d12_2, d22_2]))]]) * Q12d
C26 = _half * sp.Matrix([[_row(sp.Matrix([d11_1, 2 * d11_2 - d12_1])), _row(sp.Matrix([d12_1, 2 * d12_2 - d22_1]))],
                         [_row(sp.Matrix([2 * d12_1 - d11_2, d12_2])), _row(sp.Matrix([2 * d22_1 - d12_2, d22_2]))]])
_Dsym = sp.Matrix([[d11, d12], [d12, d22]])
_add("dK-dQ", "unnumbered expressions for dK/dQ12 and 'Ddot Qd - dK/dQd12' after (25), Sec. 2.3.1",
     "dK/dQ12 = 1/2 [Qd^T [dd11/dq1 dd12/dq1; dd11/dq2 dd12/dq2] Qd; Qd^T [dd12/dq1 dd22/dq1; dd12/dq2 dd22/dq2] Qd]"
     " = 1/2 [Qd^T [dd11/dq1; dd12/dq1]  Qd^T [dd12/dq1; dd22/dq1]; Qd^T [dd11/dq2; dd12/dq2]  "
     "Qd^T [dd12/dq2; dd22/dq2]] Qd;  Ddot Qd - dK/dQdot12 = 1/2 [..C of (26)..] Qd",
     reading="dK/dQdot12 is read as printed, = D Qdot12",
     form1=_half * sp.Matrix([_quad(Q12d, _N1), _quad(Q12d, _N2)]),
     form2=_form2,
     line_lhs=Ddot25 * Q12d - _Dsym * Q12d,
     line_rhs=C26 * Q12d)
_add("(26)", "eq. (26), Sec. 2.3.1", "C = 1/2 [Qd^T [dd11/dq1; 2dd11/dq2 - dd12/dq1]  Qd^T [dd12/dq1; 2dd12/dq2 - "
     "dd22/dq1]; Qd^T [2dd12/dq1 - dd11/dq2; dd12/dq2]  Qd^T [2dd22/dq1 - dd12/dq2; dd22/dq2]] = Ddot - C_K Q",
     reading="C_K Q read as C_KQ of (23)",
     C=C26, tail=Ddot25 - CKQ)

Mg12, Mg34 = sp.Matrix([[m1, m2]]), sp.Matrix([[m3, m4]])
_add("(27)", "eq. (27), Sec. 2.3.1",
     "G = [g(Mg12 dY12/dq1 + Mg34 dY34/dq1); g(Mg12 dY12/dq2 + Mg34 dY34/dq2)] = "
     "[g Lc1C1 Mg12 B1 + g L1 Mg34 (Ac34 A34^-1 Sc1 + C1 B1); g Lc2C2 Mg12 B2 + g L2C2 Mg34 B - g L2 Mg34 Ac34 A]",
     reading="the second row is truncated in print: 'B' read as B2 and 'A' as A34^-1 Sc2",
     first=sp.Matrix([g * ((Mg12 * sp.Matrix([Lc1 * C1, 0]))[0] + (Mg34 * sp.Matrix([Lc3 * C3 * P31 + L1 * C1,
                                                                                   Lc4 * C4 * P41]))[0]),
                      g * ((Mg12 * sp.Matrix([0, Lc2 * C2]))[0] + (Mg34 * sp.Matrix([Lc3 * C3 * P32,
                                                                                   Lc4 * C4 * P42 + L2 * C2]))[0])]),
     final=sp.Matrix([(g * Lc1 * C1 * Mg12 * B1 + g * L1 * Mg34 * (Ac34 * A34inv * Sc1 + C1 * B1))[0],
                      (g * Lc2 * C2 * Mg12 * B2 + g * L2 * C2 * Mg34 * B2 - g * L2 * Mg34 * Ac34 * A34inv * Sc2)[0]]))

_add("procedure", "the computation procedure 1)-2f) after (27), Sec. 2.3.1",
     "1) input L_i, Lc_i, m_i, I_i, i = 1..4; 2a) input q, qdot, qddot; b) q3, q4 by (7), (8); c) D by (24); "
     "d) C by (26); e) G by (27); f) tau12 by (4)",
     inputs=("L_i", "Lc_i", "m_i", "I_i", "i = 1..4"),   # as printed: neither L5 nor g
     steps={"q3": "(7)", "q4": "(8)", "D": "(24)", "C": "(26)", "G": "(27)", "tau": "(4)"})

# ----------------------------------------------------------------- Sec. 2.3.2
_add("property-a", "property (a), Sec. 2.3.2, and its proof in the Appendix",
     "D^T = D, X^T D X > 0, d_m I <= D <= d_M I (the Appendix: bounded because 'all elements of the matrices in "
     "(23) are sine or cosine functions')")
_add("property-b", "property (b), Sec. 2.3.2", "Qdot12^T (Ddot - 2C) Qdot12 = 0",
     form=lambda Ddot, C, x: (x.T * (Ddot - 2 * C) * x))
_add("property-c", "property (c), Sec. 2.3.2", "||C Qdot12|| <= d ||Qdot12||^2")
_add("property-d", "property (d), Sec. 2.3.2", "||G|| <= d_g")
_add("property-e", "property (e), Sec. 2.3.2", "int_0^t Qdot12^T(u) tau12(u) du >= 0", bound=0.0)
_add("property-f", "property (f), Sec. 2.3.2", "tau12 = D Qddot12 + C Qdot12 + G = Theta W + W0")

# ----------------------------------------------------------------- Sec. 3
_e = sp.Matrix([q1 - qd1, q2 - qd2])
_ed = sp.Matrix([dq1 - dqd1, dq2 - dqd2])
_Kv, _Kp, _P = sp.diag(Kv1, Kv2), sp.diag(Kp1, Kp2), sp.diag(Pg1, Pg2)
_Qr = sp.Matrix([ddqd1, ddqd2]) - _Kv * _ed - _Kp * _e
_add("(28)", "eq. (28), Sec. 3.1", "tau12 = D Qr + C Qdot12 + G, Qr = Qddot_d12 - Kv edot12 - Kp e12, "
     "e12 = Q12 - Qd12 ('Kp and Kd are linear control parameters')", tau=Dm * _Qr + Cm * Q12d + Gm)
_add("(29)", "eq. (29) and the equation before it, Sec. 3.1",
     "D(Qddot12 - Qddot_d12 + Kv edot12 + Kp e12) = 0;  eddot12 + Kv edot12 + Kp e12 = 0",
     residual=sp.Matrix([ddq1 - ddqd1, ddq2 - ddqd2]) + _Kv * _ed + _Kp * _e)
_v = sp.Matrix([dqd1, dqd2]) - _P * _e
_vd = sp.Matrix([ddqd1, ddqd2]) - _P * _ed
_s = _ed + _P * _e
_add("(30)", "eq. (30), Sec. 3.2", "tau12 = tau_hat12 + tau_s = Dhat vdot + Chat v + Ghat - Ks sgn(s), "
     "v = Qdot_d12 - P12 e12, s = edot12 + P12 e12",
     reading="vdot = Qddot_d12 - P12 edot12 (the time derivative of v)",
     model_part=Dh * _vd + Ch * _v + Gh, v=_v, vdot=_vd, s=_s)
_add("(31)", "eq. (31), Sec. 3.2", "k_i >= |Dtilde(Q12) vdot + Ctilde(Q12, Qdot12) Qdot12 + Gtilde(Q12)|_i + eta_i",
     bound=(Dh - Dm) * _vd + (Ch - Cm) * Q12d + (Gh - Gm))
_add("theorem-1", "Theorem 1, Sec. 3.2",
     "For HM (4), if combined control law (29) is applied and (31) holds ... tracking error e12 tends to zero",
     control_law="(29)", condition="(31)")
_add("proof-theorem-1", "proof of Theorem 1, Sec. 3.2",
     "V = 1/2 s^T D s; Vdot = s^T D sdot + 1/2 s^T Ddot s = s^T(tau12 - C Qd - G - D Qdd_d + D P12 edot + 1/2 Ddot s) "
     "= s^T(Dhat vdot + Chat v + Ghat - Ks sgn(s) - Cv - Cs - G - D vdot + 1/2 Ddot s) "
     "= s^T(Dtilde vdot + Ctilde v + Gtilde) - sum Ks_i |s_i| >= -sum eta_i |s_i|",
     direction=">=")

# ----------------------------------------------------------------- Appendix
_add("(A1)", "eq. (A1), Appendix",
     "dH/dt = Qd^T D Qdd + 1/2 Qd^T Ddot Qd + Qd^T dP/dQ12 = Qd^T (D Qdd + 1/2 Ddot Qd + dP/dQ12), H = K + P")
_add("(A2)", "eq. (A2), Appendix", "Qd^T tau12 = Qd^T (D Qdd + C Qd + dP/dQ12)")

# ----------------------------------------------------------------- which motor drives which joint
# Sec. 2.1 (after (2); line 78 of the paper's markdown) gives q1 to the
# servo and q2 to the CV motor; Sec. 4 (line 364) prescribes the simulated
# motion, Table 1 (lines 366-374) the links.  The parts record the roles as named and the motion as printed.
t_sym = sp.Symbol("t", real=True)
_add("motor-roles", "Sec. 2.1 (after eq. (2)) against Sec. 4 (the simulated motion) and Table 1",
     "Sec. 2.1: Q12 = [q1 q2]^T, q1 the servo's input, q2 the CV motor's; "
     "Sec. 4: q_d1 = pi/8 + 1.5 t, q_d2 = 0.6 sin(0.5 pi t) + 0.3 sin(1.5 pi t) + 0.1 sin(3 pi t)",
     reading="a CV motor turns its joint at a constant speed; the servo's joint carries the programmed motion",
     roles={"q1": "servo", "q2": "CV motor"},
     motion={"q1": sp.pi / 8 + sp.Rational(3, 2) * t_sym,
             "q2": (sp.Rational(3, 5) * sp.sin(sp.pi / 2 * t_sym) + sp.Rational(3, 10) * sp.sin(3 * sp.pi / 2 * t_sym)
                    + sp.Rational(1, 10) * sp.sin(3 * sp.pi * t_sym))},
     period=4)

IDS = tuple(EQUATIONS)
