"""Structural identities of the compiled model (C through runtime.binding).

Each test is named after the identity it checks.  States come from the
``states`` fixture (consistent, closure residual asserted).  Tolerances are
normwise relative to the sum of magnitudes of the terms forming each output,
with the bound stated next to each one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests import fivebar_analytic as R
from tests.approx import assert_approx
from hmgen.verify.sampling import TOLERANCE_REL, base_parameter_count, sample_states

EPS = np.finfo(float).eps


def _scales(fb, s):
    """(|D|, |dD| estimate, G scale) from the library at state s."""
    D = fb.mass_matrix(s.p, s.mode, s.q)
    # |dD/dq| ~ |Ddot(e_k)|: exact evaluation of the derivative the C has
    dD = max(np.max(np.abs(fb.mass_matrix_dot(s.p, s.mode, s.q, np.eye(2)[k]))) for k in range(2))
    G = fb.gravity_vector(s.p, s.mode, s.q)
    L, Lc, m, I, g = R.unpack(s.p)
    Gs = max(np.max(np.abs(G)), g * sum(m) * min(L) * 1e-3)
    return float(np.max(np.abs(D))), float(dD), float(Gs)


# ----------------------------------------------------------------------------- mass matrix
def test_mass_matrix_symmetric_positive_definite(fb, capsys):
    """D = D^T > 0 over a 72 x 72 grid of the torus, both modes, Tables 1, 2.

    Reports the eigenvalue bounds d_m <= lambda(D) <= d_M (Table 1)."""
    grid = np.linspace(-math.pi, math.pi, 72, endpoint=False)
    for label, p in (("Table 1", R.TABLE1), ("Table 2", R.TABLE2)):
        lo, hi, where_lo, where_hi = math.inf, 0.0, None, None
        for mode in (1, -1):
            for a in grid:
                for b in grid:
                    q = np.array([a, b])
                    D = fb.mass_matrix(p, mode, q)
                    assert D[0, 1] == pytest.approx(D[1, 0], rel=1e-14, abs=1e-18), (D, mode, q)
                    ev = np.linalg.eigvalsh(D)
                    assert ev[0] > 0, (ev, mode, q)
                    if ev[0] < lo:
                        lo, where_lo = ev[0], (mode, a, b)
                    if ev[1] > hi:
                        hi, where_hi = ev[1], (mode, a, b)
        with capsys.disabled():
            print(f"\n{label}: d_m = {lo:.6e} kg m^2 at mode,q1,q2 = {np.round(where_lo, 4)}; "
                  f"d_M = {hi:.6e} kg m^2 at {np.round(where_hi, 4)}")


# ----------------------------------------------------------------------------- Coriolis
def test_coriolis_vanishes_at_zero_velocity(fb, states):
    for s in states:
        C = fb.coriolis_matrix(s.p, s.mode, s.q, np.zeros(2))
        assert np.all(C == 0.0), C


def test_coriolis_times_dq_plus_gravity_is_inverse_dynamics_at_zero_acceleration(fb, states):
    for s in states:
        D, dD, Gs = _scales(fb, s)
        C = fb.coriolis_matrix(s.p, s.mode, s.q, s.dq)
        G = fb.gravity_vector(s.p, s.mode, s.q)
        tau0 = fb.inverse_dynamics(s.p, s.mode, s.q, s.dq, np.zeros(2))
        assert_approx(C @ s.dq + G, tau0, scale=dD * np.sum(np.abs(s.dq)) ** 2 + Gs, what="C dq + G")


def test_inverse_dynamics_is_d_ddq_plus_c_dq_plus_g(fb, states):
    for s in states:
        D = fb.mass_matrix(s.p, s.mode, s.q)
        C = fb.coriolis_matrix(s.p, s.mode, s.q, s.dq)
        G = fb.gravity_vector(s.p, s.mode, s.q)
        tau = fb.inverse_dynamics(s.p, s.mode, s.q, s.dq, s.ddq)
        Dn, dD, Gs = _scales(fb, s)
        assert_approx(tau, D @ s.ddq + C @ s.dq + G,
                      scale=Dn * np.sum(np.abs(s.ddq)) + dD * np.sum(np.abs(s.dq)) ** 2 + Gs, what="tau")


def test_mass_matrix_dot_is_time_derivative_of_mass_matrix(fb, states):
    """Ddot vs Richardson-extrapolated central differences of D along dq.

    Near an assembly boundary sigma = |sin(q3-q4)| ~ sqrt(2 delta), with delta
    the distance to the boundary in q, so D varies on the angular scale
    sigma^2 (each derivative grows by ~c/sigma^2, c = O(1..10)); the step is
    h |dq|_max = 1e-3 sigma^2 rad.  Round-off of a central difference:
    ~10 eps |D| / (h |dq|) <= 2e-10 |D| per unit |dq| (sigma >= 0.1), and
    |dD| >~ |D| there.  Richardson (4 F(h) - F(2h)) / 3 removes the h^2 term,
    leaving ~(c h |dq| / sigma^2)^4 = (1e-3 c)^4 <= 1e-8 of |dD| |dq| for
    c <= 10.  Tolerance 1e-8 of (|D| + |dD|) |dq|_1; a wrong Ddot is off by O(1).
    """
    for s in states:
        h = 1e-3 * s.measure ** 2 / np.max(np.abs(s.dq))
        F = lambda hh: (fb.mass_matrix(s.p, s.mode, s.q + hh * s.dq)  # noqa: E731
                        - fb.mass_matrix(s.p, s.mode, s.q - hh * s.dq)) / (2 * hh)
        fd = (4 * F(h) - F(2 * h)) / 3
        Dn, dD, _ = _scales(fb, s)
        Dd = fb.mass_matrix_dot(s.p, s.mode, s.q, s.dq)
        assert_approx(Dd, fd, rtol=1e-8, scale=(Dn + dD) * np.sum(np.abs(s.dq)), what="Ddot vs FD")


def test_ddot_minus_2c_is_skew_symmetric(fb, states):
    """x^T (Ddot - 2C) x = 0 for random x (not just x = dq)."""
    rng = np.random.default_rng(11)
    for s in states:
        Dd = fb.mass_matrix_dot(s.p, s.mode, s.q, s.dq)
        C = fb.coriolis_matrix(s.p, s.mode, s.q, s.dq)
        N = Dd - 2 * C
        _, dD, _ = _scales(fb, s)
        for _ in range(3):
            x = rng.normal(size=2)
            # each of the 4 products carries ~eps*3*|dD||dq|: 1e-9 normwise
            assert abs(x @ N @ x) <= TOLERANCE_REL * 3 * dD * np.sum(np.abs(s.dq)) * np.sum(np.abs(x)) ** 2, (N, x)
        # equivalently N + N^T = 0, i.e. Ddot = C + C^T
        assert_approx(Dd, C + C.T, scale=3 * dD * np.sum(np.abs(s.dq)), what="Ddot = C + C^T")


# ----------------------------------------------------------------------------- gravity and energy
def test_gravity_is_gradient_of_potential(fb, states):
    """G vs Richardson central differences of the potential from fivebar_energy.

    h = 1e-3 sigma^2 rad (sigma = |sin(q3-q4)|, see the Ddot test): round-off
    10 eps |V| / h <= 2e-10 |V|, Richardson truncation (1e-3 c)^4 <= 1e-8;
    tolerance 1e-8 of (|G| + V scale) with V scale = g sum(m) sum(L).
    """
    for s in states:
        h = 1e-3 * s.measure ** 2
        V = lambda q: fb.energy(s.p, s.mode, q, np.zeros(2))[1]  # noqa: E731
        G = fb.gravity_vector(s.p, s.mode, s.q)
        L, Lc, m, I, g = R.unpack(s.p)
        Vs = g * sum(m) * sum(L)
        for k in range(2):
            e = np.zeros(2)
            e[k] = 1.0
            F = lambda hh: (V(s.q + hh * e) - V(s.q - hh * e)) / (2 * hh)  # noqa: E731
            fd = (4 * F(h) - F(2 * h)) / 3
            assert_approx(G[k], fd, rtol=1e-8, scale=np.max(np.abs(G)) + Vs, what=f"G[{k}] vs dV/dq")


def test_kinetic_energy_is_half_dq_d_dq(fb, states):
    for s in states:
        D = fb.mass_matrix(s.p, s.mode, s.q)
        K = fb.energy(s.p, s.mode, s.q, s.dq)[0]
        assert_approx(K, 0.5 * s.dq @ D @ s.dq, scale=np.max(np.abs(D)) * np.sum(np.abs(s.dq)) ** 2, what="K")


# ----------------------------------------------------------------------------- forward/inverse
def test_forward_dynamics_inverts_inverse_dynamics(fb, states):
    for s in states:
        tau = fb.inverse_dynamics(s.p, s.mode, s.q, s.dq, s.ddq)
        ddq = fb.forward_dynamics(s.p, s.mode, s.q, s.dq, tau)
        D = fb.mass_matrix(s.p, s.mode, s.q)
        # error ~ cond(D) * eps * (|ddq| + |D^-1|(|C dq| + |G|)): use cond(D) * 1e-9
        cond = np.linalg.cond(D)
        Dinv = np.linalg.inv(D)
        Dn, dD, Gs = _scales(fb, s)
        scale = np.max(np.sum(np.abs(Dinv), 1)) * (Dn * np.sum(np.abs(s.ddq)) + dD * np.sum(np.abs(s.dq)) ** 2 + Gs)
        assert_approx(ddq, s.ddq, rtol=TOLERANCE_REL * max(1.0, cond / 100), scale=scale, what="FD(ID)")
        tau2 = fb.inverse_dynamics(s.p, s.mode, s.q, s.dq, fb.forward_dynamics(s.p, s.mode, s.q, s.dq, s.tau))
        assert_approx(tau2, s.tau, scale=Dn * np.sum(np.abs(Dinv)) * np.sum(np.abs(s.tau)) + dD * 4 * np.sum(np.abs(s.dq)) ** 2 + Gs,
                      what="ID(FD)")


# ----------------------------------------------------------------------------- loop closure
@pytest.mark.parametrize("label,p", [("table1", R.TABLE1), ("table2", R.TABLE2)])
def test_dependent_angles_close_the_loop_over_full_turns_of_q1(fb, ref, label, p, capsys):
    """Closure residual at round-off over q1 in [-2pi, 2pi] (two full turns)
    and q2 in [-pi, pi], both modes; the branch sign follows the mode."""
    worst = 0.0
    for mode in (1, -1):
        for a in np.linspace(-2 * math.pi, 2 * math.pi, 145):
            for b in np.linspace(-math.pi, math.pi, 37):
                q = np.array([a, b])
                q34 = fb.dependent_angles(p, mode, q)
                res = ref.closure_residual(p, q, q34)
                s34 = abs(math.sin(q34[0] - q34[1]))
                assert res <= 64 * EPS * np.sum(p[:5]) / s34, (res, mode, q)
                worst = max(worst, res)
                L = p[:5]
                P1 = L[0] * np.array([math.cos(a), math.sin(a)])
                P2 = np.array([L[4] + L[1] * math.cos(b), L[1] * math.sin(b)])
                d, r = P2 - P1, L[2] * np.array([math.cos(q34[0]), math.sin(q34[0])])
                assert mode * (d[0] * r[1] - d[1] * r[0]) > 0, (mode, q, q34)
    with capsys.disabled():
        print(f"\n{label}: worst loop-closure residual {worst:.3e} m")


def test_dependent_angles_are_periodic_in_q1(fb):
    for q2 in (-3.0, -1.0, 0.0, 2.0):
        for q1 in (0.1, 1.5, -2.7):
            a = fb.dependent_angles(R.TABLE1, 1, np.array([q1, q2]))
            b = fb.dependent_angles(R.TABLE1, 1, np.array([q1 + 2 * math.pi, q2]))
            d = np.arctan2(np.sin(a - b), np.cos(a - b))
            assert np.max(np.abs(d)) < 1e-13


# ----------------------------------------------------------------------------- regressor
def test_regressor_reproduces_inverse_dynamics(fb, ref):
    rng = np.random.default_rng(5)
    for i in range(8):
        p = R.random_parameters(rng)
        for s in sample_states(ref, rng, p, 4, f"random{i}"):
            Y = fb.regressor(s.p, s.mode, s.q, s.dq, s.ddq)
            theta = fb.base_parameters(s.p)
            tau = fb.inverse_dynamics(s.p, s.mode, s.q, s.dq, s.ddq)
            Dn, dD, Gs = _scales(fb, s)
            assert_approx(Y @ theta, tau, scale=Dn * np.sum(np.abs(s.ddq)) + dD * np.sum(np.abs(s.dq)) ** 2 + Gs,
                          what="Y theta")


def test_regressor_has_full_column_rank_and_ntheta_is_minimal(fb, ref, capsys):
    rng = np.random.default_rng(9)
    for label, p in (("table1", R.TABLE1), ("table2", R.TABLE2), ("random", R.random_parameters(rng))):
        Y = np.vstack([fb.regressor(s.p, s.mode, s.q, s.dq, s.ddq)
                       for s in sample_states(ref, rng, p, 15, label, min_measure=0.2)])
        n = np.linalg.norm(Y, axis=0)
        assert np.all(n > 0), n
        sv = np.linalg.svd(Y / n, compute_uv=False)
        sv = sv / sv[0]
        assert Y.shape[1] == fb.ntheta
        assert sv[-1] > 1e-6, sv  # full column rank with a wide gap to round-off (1e-15)
        ref_rank, _ = base_parameter_count(ref, p, rng, nstates=15)
        assert fb.ntheta == ref_rank
        with capsys.disabled():
            print(f"\n{label}: regressor {Y.shape}, smallest scaled singular value {sv[-1]:.3e}; "
                  f"reference identifiable count {ref_rank}")


# ----------------------------------------------------------------------------- controllers
def test_computed_torque_is_inverse_dynamics_of_the_corrected_acceleration(fb, states):
    rng = np.random.default_rng(21)
    for s in states:
        Kp, Kv = rng.uniform(10, 400, 2), rng.uniform(2, 40, 2)
        q_des, dq_des, ddq_des = s.q + rng.normal(0, .1, 2), s.dq + rng.normal(0, 1, 2), rng.normal(0, 20, 2)
        a = ddq_des - Kv * (s.dq - dq_des) - Kp * (s.q - q_des)
        tau = fb.computed_torque(s.p, s.mode, Kp, Kv, s.q, s.dq, q_des, dq_des, ddq_des)
        Dn, dD, Gs = _scales(fb, s)
        assert_approx(tau, fb.inverse_dynamics(s.p, s.mode, s.q, s.dq, a),
                      scale=Dn * np.sum(np.abs(a)) + dD * np.sum(np.abs(s.dq)) ** 2 + Gs, what="computed torque")


def test_sliding_mode_is_d_dv_plus_c_v_plus_g_minus_switching(fb, states):
    rng = np.random.default_rng(22)
    for s in states:
        P, Ks = rng.uniform(1, 30, 2), rng.uniform(0.01, 1, 2)
        q_des, dq_des, ddq_des = s.q + rng.normal(0, .1, 2), s.dq + rng.normal(0, 1, 2), rng.normal(0, 20, 2)
        e, de = s.q - q_des, s.dq - dq_des
        v, dv, sv = dq_des - P * e, ddq_des - P * de, de + P * e
        D = fb.mass_matrix(s.p, s.mode, s.q)
        C = fb.coriolis_matrix(s.p, s.mode, s.q, s.dq)
        G = fb.gravity_vector(s.p, s.mode, s.q)
        Dn, dD, Gs = _scales(fb, s)
        scale = Dn * np.sum(np.abs(dv)) + dD * np.sum(np.abs(s.dq)) * np.sum(np.abs(v)) + Gs + np.sum(Ks)
        for phi in (0.0, 0.02, 10.0):
            sw = np.sign(sv) if phi == 0 else np.clip(sv / phi, -1, 1)
            tau = fb.sliding_mode(s.p, s.mode, P, Ks, phi, s.q, s.dq, q_des, dq_des, ddq_des)
            assert_approx(tau, D @ dv + C @ v + G - Ks * sw, scale=scale, what=f"sliding mode phi={phi}")
