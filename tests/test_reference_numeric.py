"""The independent reference checked against itself (no library needed).

If the reference were wrong the gate would be comparing against garbage, so
its own identities are tested here: closure, branch convention, symmetry,
complex step vs finite differences vs the analytic route vs 40-digit mpmath,
energy conservation, and the count of base parameters.
"""

from __future__ import annotations

import math

import numpy as np

from tests.reference import gate, numeric as R
from tests.reference.fake import RefFiveBar
from tests.reference.sampling import assert_approx

EPS = np.finfo(float).eps


def test_reference_mode_plus_one_puts_p3_above_axis_at_table1_example():
    q = np.array([math.pi / 8, 0.0])
    for mode, sign in ((1, 1), (-1, -1)):
        q3, q4 = R.dependent(R.TABLE1, mode, q)
        L = R.TABLE1[:5]
        P1 = L[0] * np.array([math.cos(q[0]), math.sin(q[0])])
        P2 = np.array([L[4] + L[1] * math.cos(q[1]), L[1] * math.sin(q[1])])
        P3 = P1 + L[2] * np.array([math.cos(q3), math.sin(q3)])
        assert_approx(P3, P2 + L[3] * np.array([math.cos(q4), math.sin(q4)]), rtol=0, atol=1e-16, what="P3")
        cross = (P2 - P1)[0] * (P3 - P1)[1] - (P2 - P1)[1] * (P3 - P1)[0]
        assert sign * cross > 0 and sign * P3[1] > 0


def test_reference_closure_residual_at_round_off(ref_states):
    # asserted inside the fixture; here also check the branch sign everywhere
    for s in ref_states:
        q3, q4 = R.dependent(s.p, s.mode, s.q)
        L = s.p[:5]
        P1 = L[0] * np.array([math.cos(s.q[0]), math.sin(s.q[0])])
        P2 = np.array([L[4] + L[1] * math.cos(s.q[1]), L[1] * math.sin(s.q[1])])
        P3 = P1 + L[2] * np.array([math.cos(q3), math.sin(q3)])
        cross = (P2 - P1)[0] * (P3 - P1)[1] - (P2 - P1)[1] * (P3 - P1)[0]
        assert s.mode * cross > 0


def test_reference_mass_matrix_symmetric_positive_definite(ref_states):
    for s in ref_states:
        D = R.mass_matrix(s.p, s.mode, s.q)
        assert D[0, 1] == D[1, 0]
        assert np.linalg.eigvalsh(D)[0] > 0


def test_reference_complex_step_matches_central_differences(ref_states):
    # Richardson-extrapolated central differences, (4 F(h) - F(2h)) / 3.  D
    # varies on the angular scale sigma^2 (sigma = |sin(q3-q4)| >= 0.1 here,
    # sigma ~ sqrt(distance to the assembly boundary)), each derivative growing
    # by ~c/sigma^2 with c = O(1..10), so h = 1e-3 sigma^2 rad: truncation
    # ~(1e-3 c)^4 <= 1e-8 of |dD|, round-off ~10 eps |D| / h <= 2e-10 |D|.
    # rtol 1e-8 of max|dD| + |D|.
    for s in ref_states[::3]:
        h = 1e-3 * s.sin34 ** 2
        dD = R.mass_matrix_derivatives(s.p, s.mode, s.q)
        G = R.gravity_vector(s.p, s.mode, s.q)
        for k in range(2):
            e = np.zeros(2)
            e[k] = 1.0
            F = lambda f, hh: (f(s.p, s.mode, s.q + hh * e) - f(s.p, s.mode, s.q - hh * e)) / (2 * hh)  # noqa: E731
            fd = (4 * F(R.mass_matrix, h) - F(R.mass_matrix, 2 * h)) / 3
            scale = np.max(np.abs(dD)) + np.max(np.abs(R.mass_matrix(s.p, s.mode, s.q)))
            assert_approx(fd, dD[k], rtol=1e-8, scale=scale, what=f"dD/dq{k + 1}")
            fdV = (4 * F(R.potential, h) - F(R.potential, 2 * h)) / 3
            L, Lc, m, I, g = R.unpack(s.p)
            assert_approx(fdV, G[k], rtol=1e-8, scale=np.max(np.abs(G)) + g * sum(m) * sum(L), what=f"dV/dq{k + 1}")


def test_reference_analytic_route_matches_complex_step(ref_states):
    # Both are exact formulas evaluated in double: agreement to a few hundred
    # ulp of the normwise scale (amplification <= 1/0.1^3 = 1e3).
    for s in ref_states:
        S = R.State(s.p, s.mode, s.q, s.dq)
        D, C, G, Dd = R.analytic_state(s.p, s.mode, s.q, s.dq)
        nd = np.sum(np.abs(s.dq))
        assert_approx(np.array(D), S.D, rtol=1e3 * EPS, scale=S.D_scale, what="D")
        assert_approx(np.array(C), S.C, rtol=1e3 * EPS, scale=S.dD_scale * nd, what="C")
        assert_approx(np.array(Dd), S.Ddot, rtol=1e3 * EPS, scale=S.dD_scale * nd, what="Ddot")
        assert_approx(np.array(G), S.G, rtol=1e3 * EPS, scale=S.G_scale, what="G")


def test_reference_double_matches_mpmath(ref_states):
    import mpmath

    with mpmath.workdps(40):
        ops = R.MpOps()
        for s in ref_states[::4]:
            S = R.State(s.p, s.mode, s.q, s.dq)
            D, C, G, Dd = R.analytic_state(s.p, s.mode, s.q, s.dq, ops)
            nd = np.sum(np.abs(s.dq))
            f = lambda X: np.array(X, dtype=float)  # noqa: E731
            assert_approx(S.D, f(D), rtol=1e3 * EPS, scale=S.D_scale, what="D vs mp")
            assert_approx(S.C, f(C), rtol=1e3 * EPS, scale=S.dD_scale * nd, what="C vs mp")
            assert_approx(S.G, f(G), rtol=1e3 * EPS, scale=S.G_scale, what="G vs mp")


def test_reference_ddot_minus_2c_is_skew_symmetric(ref_states):
    rng = np.random.default_rng(3)
    for s in ref_states:
        S = R.State(s.p, s.mode, s.q, s.dq)
        x = rng.normal(size=2)
        val = x @ (S.Ddot - 2 * S.C) @ x
        assert abs(val) <= 1e3 * EPS * 3 * S.dD_scale * np.sum(np.abs(s.dq)) * np.sum(np.abs(x)) ** 2


def test_reference_coriolis_identity_from_lagrange(ref_states):
    # C dq = Ddot dq - 1/2 d/dq (dq' D dq): the Lagrange form, independent of
    # the Christoffel bookkeeping.
    for s in ref_states:
        S = R.State(s.p, s.mode, s.q, s.dq)
        dKdq = np.array([0.5 * s.dq @ S.dD[k] @ s.dq for k in range(2)])
        assert_approx(S.C @ s.dq, S.Ddot @ s.dq - dKdq, rtol=1e3 * EPS,
                      scale=S.dD_scale * np.sum(np.abs(s.dq)) ** 2, what="C dq")


def test_reference_regressor_count_is_seven():
    # 12 standard parameters (m, m Lc, I + m Lc^2 per link); m1, m2 act at
    # fixed pivots (2 zero columns), m3, m4 merge into links 1, 2, and one
    # point mass at P3 can be assigned to link 3 or link 4 (one more null
    # direction): 12 - 2 - 2 - 1 = 7.
    rank, s = R.base_parameter_count(R.TABLE1, np.random.default_rng(0), nstates=25)
    assert rank == 7, s
    assert s[6] > 1e-3 and s[7] < 1e-12, s


def test_reference_standard_regressor_reproduces_inverse_dynamics(ref_states):
    for s in ref_states[::5]:
        Y = R.standard_regressor(s.p, s.mode, s.q, s.dq, s.ddq)
        S = R.State(s.p, s.mode, s.q, s.dq)
        assert_approx(Y @ R.standard_parameters(s.p), S.inverse_dynamics(s.ddq), rtol=1e3 * EPS,
                      scale=S.D_scale * np.sum(np.abs(s.ddq)) + S.dD_scale * np.sum(np.abs(s.dq)) ** 2 + S.G_scale,
                      what="Y_std phi")


def _rk4(f, x, dt):
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_reference_free_motion_conserves_energy():
    # RK4 global energy error ~ (omega dt)^4 * T; with omega ~ 10 rad/s and
    # dt = 1e-3 s over 0.2 s: ~1e-8 * 0.2 -> assert 1e-7 relative (the
    # reference is slow, so this is shorter and coarser than the C test).
    p, mode = R.TABLE1, 1
    f = lambda x: np.concatenate([x[2:], R.forward_dynamics(p, mode, x[:2], x[2:], np.zeros(2))])  # noqa: E731
    x = np.array([math.pi / 8, 0.0, 5.0, -3.0])
    E0 = np.sum(R.energy(p, mode, x[:2], x[2:]))
    for _ in range(200):
        x = _rk4(f, x, 1e-3)
    E1 = np.sum(R.energy(p, mode, x[:2], x[2:]))
    assert abs(E1 - E0) / abs(E0) < 1e-7


def test_gate_passes_on_reference_and_fails_on_perturbed_model():
    ok, report, tally = gate.run(RefFiveBar(), n_per_mode=2, out=lambda *a: None, n_random=1, n_boundary=1)
    assert ok, tally.failures[:3]
    assert report["gate"]["worst_rel"] < 1e-12
    bad = RefFiveBar(perturb={"coriolis_matrix": lambda C: C * (1 + 1e-6)})
    ok, report, tally = gate.run(bad, n_per_mode=1, out=lambda *a: None, n_random=0, n_boundary=1)
    assert not ok and any("coriolis_matrix" in f for f in tally.failures)
