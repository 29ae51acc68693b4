"""Round-off of the double-precision C against a 40-digit evaluation.

The yardstick is the reference's analytic route (closed-form first- and
second-order kinematics, Christoffel symbols from dD/dq_k = Ddot(q, e_k))
run in mpmath at 40 significant digits on the *same* double inputs, so its
own error (~1e-38 relative, times the conditioning) is negligible and the
difference is the C's round-off.

Expected size: every output is a smooth function of (q3, q4) whose
sensitivity grows like 1/sigma^k, sigma = |sin(q3 - q4)| (k = 1 for the
angles, 2 for D and G, 3 for C, Ddot and the dynamics).  A backward-stable
evaluation therefore errs by <~ n eps / sigma^3 with n ~ the operation count
of the longest path (~1e2..1e3).  The assertion uses 1e3 eps / sigma^3 and
the report prints the achieved worst relative error and where.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from tests import fivebar_analytic as R
from hmgen.verify.sampling import wrap
from hmgen.runtime.errors import SingularConfigurationError

EPS = np.finfo(float).eps
BOUND_K = 1e3


def _mp_state(p, mode, q, dq, ddq, tau):
    """Outputs at 40 digits, rounded to double at the end: dict name -> (value, scale)."""
    with mpmath.workdps(40):
        ops = R.MpOps()
        D, C, G, Dd = R.analytic_state(p, mode, list(q), list(dq), ops)
        pm = [ops.num(x) for x in p]
        q3, q4 = R.dependent_angles(pm, mode, ops.num(q[0]), ops.num(q[1]), ops)
        Dm, Cm = mpmath.matrix(D), mpmath.matrix(C)
        Gm = mpmath.matrix([G[0], G[1]])
        dqm = mpmath.matrix([ops.num(dq[0]), ops.num(dq[1])])
        ddqm = mpmath.matrix([ops.num(ddq[0]), ops.num(ddq[1])])
        taum = mpmath.matrix([ops.num(tau[0]), ops.num(tau[1])])
        ID = Dm * ddqm + Cm * dqm + Gm
        FD = mpmath.lu_solve(Dm, taum - Cm * dqm - Gm)
        dD = [R.analytic(pm, mode, [ops.num(q[0]), ops.num(q[1])], (ops.num(1), ops.num(0)), ops)[1],
              R.analytic(pm, mode, [ops.num(q[0]), ops.num(q[1])], (ops.num(0), ops.num(1)), ops)[1]]
        f = lambda X: np.array([[float(X[i, j]) for j in range(X.cols)] for i in range(X.rows)])  # noqa: E731
        out = {
            "q34": np.array([float(q3), float(q4)]),
            "D": f(Dm), "C": f(Cm), "G": f(Gm).ravel(), "Ddot": np.array(Dd, dtype=float),
            "ID": f(ID).ravel(), "FD": f(FD).ravel(),
        }
        dDs = max(abs(float(x)) for M in dD for row in M for x in row)
    nd, na = np.sum(np.abs(dq)), np.sum(np.abs(ddq))
    Ds = np.max(np.abs(out["D"]))
    Gs = np.max(np.abs(out["G"])) + 1e-3 * p[17] * np.sum(p[9:13]) * np.min(p[:5])
    Dinv = np.max(np.sum(np.abs(np.linalg.inv(out["D"])), 1))
    scales = {"q34": 1.0, "D": Ds, "C": dDs * nd, "G": Gs, "Ddot": dDs * nd,
              "ID": Ds * na + dDs * nd ** 2 + Gs, "FD": Dinv * (np.sum(np.abs(tau)) + dDs * nd ** 2 + Gs)}
    return out, scales


def _c_state(fb, p, mode, q, dq, ddq, tau):
    return {
        "q34": fb.dependent_angles(p, mode, q), "D": fb.mass_matrix(p, mode, q),
        "C": fb.coriolis_matrix(p, mode, q, dq), "G": fb.gravity_vector(p, mode, q),
        "Ddot": fb.mass_matrix_dot(p, mode, q, dq), "ID": fb.inverse_dynamics(p, mode, q, dq, ddq),
        "FD": fb.forward_dynamics(p, mode, q, dq, tau),
    }


def _near_boundary_states(p, deltas, n_q1=6):
    """q with |P1P2| = (L3 + L4)(1 - delta): links 3, 4 nearly aligned."""
    L = p[:5]
    target_r = lambda d: (L[2] + L[3]) * (1 - d)  # noqa: E731

    def r(q1, q2):
        return math.hypot(L[0] * math.cos(q1) - L[4] - L[1] * math.cos(q2), L[0] * math.sin(q1) - L[1] * math.sin(q2))

    out = []
    for q1 in np.linspace(-math.pi, math.pi, n_q1, endpoint=False):
        grid = np.linspace(-math.pi, math.pi, 361)
        for d in deltas:
            t = target_r(d)
            vals = [r(q1, b) - t for b in grid]
            for i in range(len(grid) - 1):
                if vals[i] < 0 <= vals[i + 1] or vals[i] >= 0 > vals[i + 1]:
                    a, b = grid[i], grid[i + 1]
                    fa = vals[i]
                    for _ in range(200):  # bisection to the last bit
                        m = 0.5 * (a + b)
                        fm = r(q1, m) - t
                        if (fm < 0) == (fa < 0):
                            a, fa = m, fm
                        else:
                            b = m
                        if b - a <= 4 * EPS:
                            break
                    if r(q1, a) - (L[2] + L[3]) < 0:
                        out.append((np.array([q1, a]), d))
                    break
    return out


def _sweep(fb, cases, rng):
    worst = {}
    for label, p, mode, q in cases:
        dq = rng.uniform(-5, 5, 2)
        ddq = rng.uniform(-30, 30, 2)
        tau = rng.uniform(-1, 1, 2)
        try:
            c = _c_state(fb, p, mode, q, dq, ddq, tau)
        except SingularConfigurationError:
            continue  # refused by the library's own threshold, which is fine
        ref, scales = _mp_state(p, mode, q, dq, ddq, tau)
        sigma = abs(math.sin(ref["q34"][0] - ref["q34"][1]))
        for k in ref:
            diff = wrap(c[k] - ref[k]) if k == "q34" else c[k] - ref[k]
            rel = float(np.max(np.abs(diff))) / scales[k]
            bound = BOUND_K * EPS / min(1.0, sigma) ** 3
            assert rel <= bound, (f"{k} at {label} mode={mode} q={q.tolist()} sigma={sigma:.3e}: "
                                  f"relative round-off {rel:.3e} > {bound:.3e}\nC   = {c[k]}\nref = {ref[k]}")
            if rel >= worst.get(k, (0.0,))[0]:
                worst[k] = (rel, label, mode, q.copy(), sigma)
            if sigma >= 0.1 and rel >= worst.get(k + "*", (0.0,))[0]:
                worst[k + "*"] = (rel, label, mode, q.copy(), sigma)
    return worst


def _report(worst, title, capsys):
    with capsys.disabled():
        print(f"\n{title}: worst relative round-off of the C vs 40-digit mpmath "
              f"(name* = only states with |sin(q3-q4)| >= 0.1)")
        for k, (rel, label, mode, q, sigma) in worst.items():
            print(f"  {k:5s} {rel:.3e} ({rel / EPS:8.1f} eps) at {label} mode={mode:+d} "
                  f"q=({q[0]:.6f}, {q[1]:.6f}) |sin(q3-q4)|={sigma:.2e}")


def _torus_cases(p, label, n):
    cases = []
    for mode in (1, -1):
        for a in np.linspace(-math.pi, math.pi, n, endpoint=False):
            for b in np.linspace(-math.pi, math.pi, n, endpoint=False):
                if R.assembles(p, a, b):
                    cases.append((label, p, mode, np.array([a + 1e-3, b + 2e-3])))
    return cases


def _boundary_set():
    # L3 + L4 = 0.4 < L1 + L2 + L5 = 0.43: the outer assembly boundary is reachable
    p = R.TABLE1.copy()
    p[2], p[3] = 0.19, 0.21
    p[7], p[8] = 0.095, 0.105
    return p


def test_roundoff_against_mpmath_over_the_torus(fb, capsys):
    rng = np.random.default_rng(31)
    cases = _torus_cases(R.TABLE1, "table1", 8) + _torus_cases(_boundary_set(), "boundary", 6)
    pb = _boundary_set()
    cases += [("near-singular d=%g" % d, pb, mode, q) for q, d in _near_boundary_states(pb, [1e-2, 1e-4, 1e-6], 3)
              for mode in (1, -1)]
    _report(_sweep(fb, cases, rng), f"{len(cases)} states (torus grid + near-singular)", capsys)


@pytest.mark.slow
def test_roundoff_against_mpmath_fine_grid_and_random_sets(fb, capsys):
    rng = np.random.default_rng(32)
    cases = _torus_cases(R.TABLE1, "table1", 24) + _torus_cases(R.TABLE2, "table2", 16)
    for i in range(3):
        pr = R.random_parameters(rng, reachable_boundary=True)
        cases += _torus_cases(pr, f"random{i}", 10)
        cases += [(f"random{i} near-singular d={d:g}", pr, mode, q)
                  for q, d in _near_boundary_states(pr, [1e-2, 1e-4, 1e-6, 1e-8, 1e-10], 6) for mode in (1, -1)]
    _report(_sweep(fb, cases, rng), f"{len(cases)} states (fine grid, random sets, near-singular)", capsys)
