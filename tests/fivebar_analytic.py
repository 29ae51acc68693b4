"""Five-bar-only analytic reference, for the round-off yardstick (test helper).

Why this stays, beside the generic reference in verify/: the gate's
reference (verify/reference.py) is written for any description and uses the
complex step, which needs complex arithmetic and so cannot run in mpmath.
test_roundoff.py needs a 40-digit evaluation of the five-bar's D, C, G and
the dynamics; the closed-form first- and second-order kinematics below are
written over a pluggable scalar backend (double or mpmath) for exactly that.
It transcribes five-bar formulas on purpose, so it is a test helper and the
gate never uses it; tests/gate/test_reference_numeric.py checks it against the
generic reference, which makes the two independent routes check each other.

Conventions (SI units), as in ``generated/fivebar/fivebar.h``:

* ``p`` has shape (18,): L1 L2 L3 L4 L5 [m], Lc1..Lc4 [m], m1..m4 [kg],
  I1..I4 [kg m^2] (about the mass centre), g [m/s^2].
* O1 = (0, 0), O2 = (L5, 0); P1 = L1 e(q1), P2 = O2 + L2 e(q2),
  P3 = P1 + L3 e(q3) = P2 + L4 e(q4), e(a) = (cos a, sin a); angles absolute.
* mode +1: P3 left of the directed line P1 -> P2; mode -1 the other branch.
* 2x2 matrices are returned as numpy (2, 2) arrays (row i, column j).
"""

from __future__ import annotations

import cmath
import math

import numpy as np

NP = 18
PARAM_NAMES = ("L1", "L2", "L3", "L4", "L5", "Lc1", "Lc2", "Lc3", "Lc4",
               "m1", "m2", "m3", "m4", "I1", "I2", "I3", "I4", "g")



def _table(name: str) -> np.ndarray:
    # The paper's tables live in params/ only; read them in this module's order.
    import tomllib
    from pathlib import Path

    doc = tomllib.loads((Path(__file__).resolve().parent.parent / "params" / name).read_text(encoding="utf-8"))
    return np.array([float(doc[n]) for n in PARAM_NAMES])


TABLE1 = _table("table1.toml")
TABLE2 = _table("table2.toml")

# Complex-step increment [rad]; see the module docstring.
CS_STEP = 1e-30


class NotAssembled(ValueError):
    """|P1P2| is outside [|L3 - L4|, L3 + L4]: the loop cannot close."""


class Singular(ValueError):
    """Links 3 and 4 are aligned: the loop-closure Jacobian is singular."""


# --------------------------------------------------------------------------- backends
class FloatOps:
    """Double precision; complex arguments (complex step) go through cmath."""

    @staticmethod
    def cos(x):
        return cmath.cos(x) if isinstance(x, complex) else math.cos(x)

    @staticmethod
    def sin(x):
        return cmath.sin(x) if isinstance(x, complex) else math.sin(x)

    sqrt = staticmethod(math.sqrt)
    atan2 = staticmethod(math.atan2)
    newton_iterations = 3
    # Newton stops at |step| below this [rad]: the seed is already within a
    # few ulp * condition of the root, so this only guards against a bad seed.
    newton_tol = 1e-13

    @staticmethod
    def real(x):
        return x.real

    @staticmethod
    def num(x):
        return float(x)


class MpOps:
    """mpmath at the working precision set by the caller (mpmath.mp.dps)."""

    def __init__(self):
        import mpmath

        self.mp = mpmath
        self.cos = mpmath.cos
        self.sin = mpmath.sin
        self.sqrt = mpmath.sqrt
        self.atan2 = mpmath.atan2
        # Quadratic convergence from a double-accurate seed: 1e-16 -> 1e-32 ->
        # 1e-64, so 4 steps exceed any dps <= 60.
        self.newton_iterations = 4
        self.newton_tol = mpmath.mpf(10) ** (-(mpmath.mp.dps + 5))

    @staticmethod
    def real(x):
        return x.real

    def num(self, x):
        return self.mp.mpf(x)


FLOAT = FloatOps()


# --------------------------------------------------------------------------- parameters
def unpack(p):
    """Split p (18,) into (L[5], Lc[4], m[4], I[4], g) as plain Python lists."""
    p = list(p)
    if len(p) != NP:
        raise ValueError(f"p must have {NP} entries, got {len(p)}")
    return p[0:5], p[5:9], p[9:13], p[13:17], p[17]


def valid_parameters(p) -> bool:
    L, Lc, m, I, g = unpack(np.asarray(p, dtype=float))
    a = np.asarray(p, dtype=float)
    return bool(np.all(np.isfinite(a)) and min(L) > 0 and min(m) >= 0 and min(I) >= 0 and g >= 0)


def random_parameters(rng: np.random.Generator, reachable_boundary: bool = False) -> np.ndarray:
    """A random physically valid parameter set (18,).

    Lengths 0.05..0.4 m, Lc_i inside the link, masses 0.1..2 kg, inertias a
    random fraction of a slender rod's m L^2 / 12 plus a floor.  With
    ``reachable_boundary`` the loop is made too short to close everywhere on
    the torus, so assembly boundaries and near-singular configurations exist.
    """
    while True:
        L = rng.uniform(0.05, 0.4, 5)
        if reachable_boundary:
            span = L[0] + L[1] + L[4]
            s = rng.uniform(0.6, 0.95) * span
            f = rng.uniform(0.35, 0.65)
            L[2], L[3] = f * s, (1 - f) * s
        Lc = rng.uniform(0.0, 1.0, 4) * L[:4]
        m = rng.uniform(0.1, 2.0, 4)
        I = m * L[:4] ** 2 / 12 * rng.uniform(0.2, 1.5, 4) + 1e-6
        p = np.concatenate([L, Lc, m, I, [9.81]])
        # At least a decent part of the torus must assemble.
        grid = np.linspace(-np.pi, np.pi, 9)
        ok = sum(assembles(p, a, b) for a in grid for b in grid)
        if ok >= 20:
            return p


# --------------------------------------------------------------------------- kinematics
def _e(ops, a):
    return (ops.cos(a), ops.sin(a))


def _de(ops, a):
    return (-ops.sin(a), ops.cos(a))


def closure_residual(p, q1, q2, q3, q4, ops=FLOAT):
    """Loop-closure residual P1 + L3 e(q3) - P2 - L4 e(q4), shape (2,) [m]."""
    L, *_ = unpack(p)
    c1, s1 = _e(ops, q1)
    c2, s2 = _e(ops, q2)
    c3, s3 = _e(ops, q3)
    c4, s4 = _e(ops, q4)
    return (L[0] * c1 + L[2] * c3 - L[4] - L[1] * c2 - L[3] * c4,
            L[0] * s1 + L[2] * s3 - L[1] * s2 - L[3] * s4)


def assembles(p, q1, q2) -> bool:
    L, *_ = unpack(p)
    x = L[0] * math.cos(q1) - L[4] - L[1] * math.cos(q2)
    y = L[0] * math.sin(q1) - L[1] * math.sin(q2)
    r = math.hypot(x, y)
    return abs(L[2] - L[3]) < r < L[2] + L[3]


def geometric_seed(p, mode, q1, q2, ops=FLOAT):
    """(q3, q4) from intersecting the circle of radius L3 about P1 with the
    circle of radius L4 about P2 (real arithmetic)."""
    L, *_ = unpack(p)
    q1, q2 = ops.real(q1), ops.real(q2)
    P1 = (L[0] * ops.cos(q1), L[0] * ops.sin(q1))
    P2 = (L[4] + L[1] * ops.cos(q2), L[1] * ops.sin(q2))
    d = (P2[0] - P1[0], P2[1] - P1[1])
    r = ops.sqrt(d[0] ** 2 + d[1] ** 2)
    if not (abs(L[2] - L[3]) < r < L[2] + L[3]):
        raise NotAssembled(f"|P1P2| = {float(r):.6g} m outside ({abs(L[2]-L[3]):.6g}, {L[2]+L[3]:.6g})")
    u = (d[0] / r, d[1] / r)
    a = (L[2] ** 2 - L[3] ** 2 + r ** 2) / (2 * r)       # along u from P1 to the chord
    h = ops.sqrt(max(L[2] ** 2 - a ** 2, 0 * a))         # half-chord
    left = (-u[1], u[0])                                 # u rotated +90 deg
    P3 = (P1[0] + a * u[0] + mode * h * left[0], P1[1] + a * u[1] + mode * h * left[1])
    q3 = ops.atan2(P3[1] - P1[1], P3[0] - P1[0])
    q4 = ops.atan2(P3[1] - P2[1], P3[0] - P2[0])
    return q3, q4


def dependent_angles(p, mode, q1, q2, ops=FLOAT):
    """(q3, q4) [rad] on branch ``mode`` by Newton on the loop closure.

    q1, q2 may be complex (complex step) or mpmath numbers.
    """
    if mode not in (1, -1):
        raise ValueError("mode must be +1 or -1")
    L, *_ = unpack(p)
    q3, q4 = geometric_seed(p, mode, q1, q2, ops)
    for _ in range(ops.newton_iterations):
        f = closure_residual(p, q1, q2, q3, q4, ops)
        s3, c3 = ops.sin(q3), ops.cos(q3)
        s4, c4 = ops.sin(q4), ops.cos(q4)
        # d f / d(q3, q4) = [[-L3 s3, L4 s4], [L3 c3, -L4 c4]], det = L3 L4 sin(q3 - q4)
        a11, a12, a21, a22 = -L[2] * s3, L[3] * s4, L[2] * c3, -L[3] * c4
        det = a11 * a22 - a12 * a21
        d3 = (a22 * f[0] - a12 * f[1]) / det
        d4 = (-a21 * f[0] + a11 * f[1]) / det
        q3, q4 = q3 - d3, q4 - d4
        if abs(ops.real(d3)) + abs(ops.real(d4)) < ops.newton_tol and not isinstance(d3, complex):
            break
    return q3, q4


def singularity_measure(p, mode, q1, q2) -> float:
    """|sin(q3 - q4)|: 1 when links 3 and 4 are perpendicular, 0 when aligned."""
    q3, q4 = dependent_angles(p, mode, q1, q2)
    return abs(math.sin(q3 - q4))


def _kin(p, mode, q1, q2, ops):
    """Positions and Jacobians w.r.t. the independent coordinates.

    Returns a dict: q3, q4; w[i] (2,) = d q_i / d(q1, q2) for links 1..4;
    JP[i] (2x2 as row tuples) = d(proximal joint of link i)/d(q1, q2);
    e[i], de[i] for each link angle.
    """
    L, *_ = unpack(p)
    q3, q4 = dependent_angles(p, mode, q1, q2, ops)
    ang = (q1, q2, q3, q4)
    e = [_e(ops, a) for a in ang]
    de = [_de(ops, a) for a in ang]
    # Phi(q_ind, q_dep) = L1 e1 + L3 e3 - O2 - L2 e2 - L4 e4 = 0
    # Phi_dep = [L3 de3, -L4 de4] (columns), Phi_ind = [L1 de1, -L2 de2].
    A = ((L[2] * de[2][0], -L[3] * de[3][0]), (L[2] * de[2][1], -L[3] * de[3][1]))
    B = ((L[0] * de[0][0], -L[1] * de[1][0]), (L[0] * de[0][1], -L[1] * de[1][1]))
    det = A[0][0] * A[1][1] - A[0][1] * A[1][0]
    Ainv = ((A[1][1] / det, -A[0][1] / det), (-A[1][0] / det, A[0][0] / det))
    Jdep = _mm(Ainv, B)
    Jdep = ((-Jdep[0][0], -Jdep[0][1]), (-Jdep[1][0], -Jdep[1][1]))
    one, zero = ops.num(1), ops.num(0)
    w = [(one, zero), (zero, one), Jdep[0], Jdep[1]]
    # proximal joints: O1 (fixed), O2 (fixed), P1 = L1 e1, P2 = O2 + L2 e2
    Z = ((zero, zero), (zero, zero))
    JP = [Z, Z, _outer(_scale(L[0], de[0]), w[0]), _outer(_scale(L[1], de[1]), w[1])]
    return dict(q3=q3, q4=q4, e=e, de=de, w=w, JP=JP, A=A, Ainv=Ainv, Jdep=Jdep, det=det)


def _mm(X, Y):
    return tuple(tuple(sum(X[i][k] * Y[k][j] for k in range(2)) for j in range(2)) for i in range(2))


def _outer(a, b):
    return ((a[0] * b[0], a[0] * b[1]), (a[1] * b[0], a[1] * b[1]))


def _scale(s, v):
    return (s * v[0], s * v[1])


def _add(X, Y):
    return tuple(tuple(X[i][j] + Y[i][j] for j in range(2)) for i in range(2))


def _smul(s, X):
    return tuple(tuple(s * X[i][j] for j in range(2)) for i in range(2))


def _T(X):
    return ((X[0][0], X[1][0]), (X[0][1], X[1][1]))


def _mass_centre_jacobians(p, k, ops):
    L, Lc, m, I, g = unpack(p)
    return [_add(k["JP"][i], _outer(_scale(Lc[i], k["de"][i]), k["w"][i])) for i in range(4)]


def _mass_matrix_from_kin(p, k, ops):
    L, Lc, m, I, g = unpack(p)
    Jc = _mass_centre_jacobians(p, k, ops)
    D = ((ops.num(0), ops.num(0)), (ops.num(0), ops.num(0)))
    for i in range(4):
        D = _add(D, _smul(m[i], _mm(_T(Jc[i]), Jc[i])))
        D = _add(D, _smul(I[i], _outer(k["w"][i], k["w"][i])))
    return D


def _potential_from_kin(p, k, ops):
    L, Lc, m, I, g = unpack(p)
    e = k["e"]
    y = (Lc[0] * e[0][1],
         Lc[1] * e[1][1],
         L[0] * e[0][1] + Lc[2] * e[2][1],
         L[1] * e[1][1] + Lc[3] * e[3][1])
    return g * sum(m[i] * y[i] for i in range(4))


def _np2(X):
    return np.array([[float(X[0][0]), float(X[0][1])], [float(X[1][0]), float(X[1][1])]])


# --------------------------------------------------------------------------- public double API
def dependent(p, mode, q):
    """(q3, q4) [rad], shape (2,)."""
    q3, q4 = dependent_angles(p, mode, float(q[0]), float(q[1]))
    return np.array([q3, q4])


def mass_matrix(p, mode, q):
    """D(q), shape (2, 2) [kg m^2]."""
    return _np2(_mass_matrix_from_kin(p, _kin(p, mode, float(q[0]), float(q[1]), FLOAT), FLOAT))


def potential(p, mode, q):
    """Potential energy [J]."""
    return float(_potential_from_kin(p, _kin(p, mode, float(q[0]), float(q[1]), FLOAT), FLOAT))


def mass_matrix_derivatives(p, mode, q):
    """dD/dq_k by complex step, shape (2, 2, 2): [k] -> dD/dq_k [kg m^2/rad]."""
    out = np.empty((2, 2, 2))
    for kk in range(2):
        qc = [complex(float(q[0])), complex(float(q[1]))]
        qc[kk] += 1j * CS_STEP
        Dc = _mass_matrix_from_kin(p, _kin(p, mode, qc[0], qc[1], FLOAT), FLOAT)
        out[kk] = [[Dc[i][j].imag / CS_STEP for j in range(2)] for i in range(2)]
    return out


def gravity_vector(p, mode, q):
    """G = dP/dq by complex step, shape (2,) [N m]."""
    G = np.empty(2)
    for kk in range(2):
        qc = [complex(float(q[0])), complex(float(q[1]))]
        qc[kk] += 1j * CS_STEP
        V = _potential_from_kin(p, _kin(p, mode, qc[0], qc[1], FLOAT), FLOAT)
        G[kk] = V.imag / CS_STEP
    return G


def christoffel(dD):
    """c[i, j, k] = 1/2 (dD_kj/dq_i + dD_ki/dq_j - dD_ij/dq_k), dD as above."""
    c = np.empty((2, 2, 2))
    for i in range(2):
        for j in range(2):
            for k in range(2):
                c[i, j, k] = 0.5 * (dD[i][k, j] + dD[j][k, i] - dD[k][i, j])
    return c


def coriolis_from_derivatives(dD, dq):
    c = christoffel(dD)
    return np.einsum("ijk,i->kj", c, np.asarray(dq, float))


def coriolis_matrix(p, mode, q, dq):
    """C(q, dq), shape (2, 2) [N m s]: C_kj = sum_i c_ijk dq_i."""
    return coriolis_from_derivatives(mass_matrix_derivatives(p, mode, q), dq)


def mass_matrix_dot(p, mode, q, dq):
    """Ddot = sum_k dD/dq_k dq_k, shape (2, 2)."""
    dD = mass_matrix_derivatives(p, mode, q)
    return dD[0] * dq[0] + dD[1] * dq[1]


class State:
    """Everything the reference knows at one (p, mode, q, dq): D, dD, C, G."""

    def __init__(self, p, mode, q, dq):
        self.p, self.mode = np.asarray(p, float), int(mode)
        self.q, self.dq = np.asarray(q, float), np.asarray(dq, float)
        q0, q1 = float(self.q[0]), float(self.q[1])
        k = _kin(self.p, mode, q0, q1, FLOAT)
        self.q34 = np.array([k["q3"], k["q4"]])
        self.D = _np2(_mass_matrix_from_kin(self.p, k, FLOAT))
        self.V = float(_potential_from_kin(self.p, k, FLOAT))
        # One complex-step kinematics per direction gives dD/dq_k and dP/dq_k.
        self.dD = np.empty((2, 2, 2))
        self.G = np.empty(2)
        for kk in range(2):
            qc = [complex(q0), complex(q1)]
            qc[kk] += 1j * CS_STEP
            kc = _kin(self.p, mode, qc[0], qc[1], FLOAT)
            Dc = _mass_matrix_from_kin(self.p, kc, FLOAT)
            self.dD[kk] = [[Dc[i][j].imag / CS_STEP for j in range(2)] for i in range(2)]
            self.G[kk] = _potential_from_kin(self.p, kc, FLOAT).imag / CS_STEP
        self.C = coriolis_from_derivatives(self.dD, self.dq)
        self.Ddot = self.dD[0] * self.dq[0] + self.dD[1] * self.dq[1]
        self.K = 0.5 * self.dq @ self.D @ self.dq
        # Scales for normwise error bounds: the sum of magnitudes of the terms
        # that add up to each output (round-off is relative to those, not to
        # the possibly cancelling sum).
        L, Lc, m, I, g = unpack(self.p)
        Jc = _mass_centre_jacobians(self.p, k, FLOAT)
        self.G_scale = g * sum(m[i] * (abs(Jc[i][1][0]) + abs(Jc[i][1][1])) for i in range(4))
        self.D_scale = float(np.max(np.abs(self.D)))
        self.dD_scale = float(np.max(np.abs(self.dD)))
        self.V_scale = g * sum(m[i] for i in range(4)) * (L[0] + L[1] + L[2] + L[3] + L[4])
        self.sin34 = abs(math.sin(k["q3"] - k["q4"]))

    def coriolis(self, v):
        return coriolis_from_derivatives(self.dD, v)

    def inverse_dynamics(self, ddq):
        return self.D @ np.asarray(ddq, float) + self.C @ self.dq + self.G

    def forward_dynamics(self, tau):
        return np.linalg.solve(self.D, np.asarray(tau, float) - self.C @ self.dq - self.G)

    def computed_torque(self, Kp, Kv, q_des, dq_des, ddq_des):
        e = self.q - q_des
        de = self.dq - dq_des
        return self.D @ (ddq_des - Kv * de - Kp * e) + self.C @ self.dq + self.G

    def sliding_mode(self, P, Ks, phi, q_des, dq_des, ddq_des):
        e = self.q - q_des
        de = self.dq - dq_des
        v = dq_des - P * e
        dv = ddq_des - P * de
        s = de + P * e
        sw = np.sign(s) if phi == 0 else np.clip(s / phi, -1.0, 1.0)
        return self.D @ dv + self.C @ v + self.G - Ks * sw


def inverse_dynamics(p, mode, q, dq, ddq):
    return State(p, mode, q, dq).inverse_dynamics(ddq)


def forward_dynamics(p, mode, q, dq, tau):
    return State(p, mode, q, dq).forward_dynamics(tau)


def energy(p, mode, q, dq):
    """[kinetic, potential] [J]."""
    D = mass_matrix(p, mode, q)
    dq = np.asarray(dq, float)
    return np.array([0.5 * dq @ D @ dq, potential(p, mode, q)])


# --------------------------------------------------------------------------- analytic route
def analytic(p, mode, q, dq, ops=FLOAT):
    """D, Ddot, G by closed-form first- and second-order kinematics.

    Written on the scalar backend ``ops`` (FLOAT or MpOps()) so it also runs
    in high precision.  Ddot uses dJ/dt from the time derivative of
    A J_dep + B = 0:  J_dep_dot = -A^{-1} (A_dot J_dep + B_dot).
    Returns (D, Ddot, G) as nested tuples of backend numbers.
    """
    if not isinstance(ops, FloatOps):
        p = [ops.num(x) for x in p]
        q = [ops.num(x) for x in q]
        dq = [ops.num(x) for x in dq]
    L, Lc, m, I, g = unpack(p)
    q1, q2 = q
    k = _kin(p, mode, q1, q2, ops)
    w, e, de = k["w"], k["e"], k["de"]
    dq = (dq[0], dq[1])
    dang = [dq[0], dq[1], w[2][0] * dq[0] + w[2][1] * dq[1], w[3][0] * dq[0] + w[3][1] * dq[1]]
    # d/dt de(a) = -e(a) da/dt
    dde = [_scale(-dang[i], e[i]) for i in range(4)]
    Adot = ((L[2] * dde[2][0], -L[3] * dde[3][0]), (L[2] * dde[2][1], -L[3] * dde[3][1]))
    Bdot = ((L[0] * dde[0][0], -L[1] * dde[1][0]), (L[0] * dde[0][1], -L[1] * dde[1][1]))
    Jdep_dot = _smul(-1, _mm(k["Ainv"], _add(_mm(Adot, k["Jdep"]), Bdot)))
    zero = ops.num(0)
    wdot = [(zero, zero), (zero, zero), Jdep_dot[0], Jdep_dot[1]]
    Z = ((zero, zero), (zero, zero))
    JPdot = [Z, Z, _outer(_scale(L[0], dde[0]), w[0]), _outer(_scale(L[1], dde[1]), w[1])]
    Jc = _mass_centre_jacobians(p, k, ops)
    Jcdot = [_add(JPdot[i], _add(_outer(_scale(Lc[i], dde[i]), w[i]), _outer(_scale(Lc[i], de[i]), wdot[i])))
             for i in range(4)]
    D = _mass_matrix_from_kin(p, k, ops)
    Dd = Z
    for i in range(4):
        X = _mm(_T(Jcdot[i]), Jc[i])
        Dd = _add(Dd, _smul(m[i], _add(X, _T(X))))
        Y = _outer(wdot[i], w[i])
        Dd = _add(Dd, _smul(I[i], _add(Y, _T(Y))))
    # G_k = g sum_i m_i d y_ci / d q_k  (row 1 of the mass-centre Jacobians)
    G = tuple(g * sum(m[i] * Jc[i][1][kk] for i in range(4)) for kk in range(2))
    return D, Dd, G


def analytic_state(p, mode, q, dq, ops=FLOAT):
    """(D, C, G, Ddot) from the analytic route, with dD/dq_k = Ddot(q, e_k).

    Returned as nested tuples of backend numbers (C_kj as C[k][j]).
    """
    one, zero = ops.num(1), ops.num(0)
    if not isinstance(ops, FloatOps):
        p = [ops.num(x) for x in p]
        q = [ops.num(x) for x in q]
        dq = [ops.num(x) for x in dq]
    D, Dd, G = analytic(p, mode, q, dq, ops)
    dD = [analytic(p, mode, q, (one, zero), ops)[1], analytic(p, mode, q, (zero, one), ops)[1]]
    C = [[zero, zero], [zero, zero]]
    for k in range(2):
        for j in range(2):
            C[k][j] = sum(ops.num(0.5) * (dD[i][k][j] + dD[j][k][i] - dD[k][i][j]) * dq[i] for i in range(2))
    return D, C, G, Dd


# --------------------------------------------------------------------------- base-parameter rank
def standard_regressor(p, mode, q, dq, ddq):
    """Y_std (2 x 12) with tau = Y_std @ phi for the standard inertial
    parameters phi = (m_i, m_i Lc_i, I_i + m_i Lc_i^2) for i = 1..4.

    The dynamics are linear in phi, so each column is the inverse dynamics of
    a link set whose only nonzero standard parameter is that one.  Inverse
    dynamics is written on the proximal-joint form of the kinetic energy
    (1/2 m |v_P|^2 + h v_P . de w dq + 1/2 J (w dq)^2), which accepts any phi,
    with dD/dq and G by complex step.
    """
    Y = np.empty((2, 12))
    for col in range(12):
        phi = np.zeros(12)
        phi[col] = 1.0
        Y[:, col] = _std_inverse_dynamics(p, phi, mode, q, dq, ddq)
    return Y


def standard_parameters(p):
    L, Lc, m, I, g = unpack(p)
    phi = []
    for i in range(4):
        phi += [m[i], m[i] * Lc[i], I[i] + m[i] * Lc[i] ** 2]
    return np.array(phi)


def _std_D_V(p, phi, mode, q1, q2):
    L, Lc, m, I, g = unpack(p)
    ops = FLOAT
    k = _kin(p, mode, q1, q2, ops)
    D = ((0.0, 0.0), (0.0, 0.0))
    e, de, w, JP = k["e"], k["de"], k["w"], k["JP"]
    for i in range(4):
        mi, hi, Ji = phi[3 * i:3 * i + 3]
        D = _add(D, _smul(mi, _mm(_T(JP[i]), JP[i])))
        X = _mm(_T(JP[i]), _outer(de[i], w[i]))
        D = _add(D, _smul(hi, _add(X, _T(X))))
        D = _add(D, _smul(Ji, _outer(w[i], w[i])))
    yP = (0.0, 0.0, L[0] * e[0][1], L[1] * e[1][1])
    V = g * sum(phi[3 * i] * yP[i] + phi[3 * i + 1] * e[i][1] for i in range(4))
    return D, V


def _std_inverse_dynamics(p, phi, mode, q, dq, ddq):
    q = [float(q[0]), float(q[1])]
    D, _ = _std_D_V(p, phi, mode, q[0], q[1])
    dD = np.empty((2, 2, 2))
    G = np.empty(2)
    for kk in range(2):
        qc = [complex(q[0]), complex(q[1])]
        qc[kk] += 1j * CS_STEP
        Dc, Vc = _std_D_V(p, phi, mode, qc[0], qc[1])
        dD[kk] = [[Dc[i][j].imag / CS_STEP for j in range(2)] for i in range(2)]
        G[kk] = Vc.imag / CS_STEP
    C = coriolis_from_derivatives(dD, dq)
    return _np2(D) @ np.asarray(ddq, float) + C @ np.asarray(dq, float) + G


def std_inverse_dynamics(p, phi, mode, q, dq, ddq):
    """Inverse dynamics from standard parameters phi (12,); geometry and g from p."""
    return _std_inverse_dynamics(p, np.asarray(phi, float), mode, q, dq, ddq)


def base_parameter_count(p, rng: np.random.Generator, nstates: int = 40):
    """Numerical rank of the standard regressor stacked over random states.

    Returns (rank, singular values scaled by the largest).  The rank gap is
    judged relative to the round-off floor ~1e-13 of complex-step columns.
    """
    rows = []
    for _ in range(nstates):
        mode = int(rng.choice([-1, 1]))
        while True:
            q = rng.uniform(-np.pi, np.pi, 2)
            if assembles(p, *q) and singularity_measure(p, mode, *q) > 0.2:
                break
        rows.append(standard_regressor(p, mode, q, rng.normal(0, 3, 2), rng.normal(0, 10, 2)))
    Y = np.vstack(rows)
    # Column scaling so that rank does not depend on the units of phi; the
    # columns of m1 and m2 are identically zero (their mass sits on a fixed
    # pivot) and stay zero.
    n = np.linalg.norm(Y, axis=0)
    Y = Y / np.where(n > 0, n, 1.0)
    s = np.linalg.svd(Y, compute_uv=False)
    s = s / s[0]
    return int(np.sum(s > 1e-8)), s
