"""derive/ is general code fed a description: a different linkage (a
four-bar: one actuated crank, rocker and coupler dependent) goes through the
same derivation untouched, and its model passes checks that know nothing of
how it was derived - kinetic energy from finite-difference velocities of the
mass centres, gravity from the potential, a minimal regressor."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from derive.mechanisms.fourbar import FOURBAR, t1, t2, t3
from derive.mechanisms.slidercrank import SLIDER_CRANK, u1
from derive.model import derive_model

P = [0.05, 0.12, 0.15, 0.14, 0.02, 0.07, 0.06, 0.4, 0.7, 0.9, 2e-4, 1.5e-3, 2.2e-3, 9.81]


def _com_and_angles(model, p, s, q1):
    f = sp.lambdify((*model.params, model.mode, *model.q_ind), list(model.kinematics.q_dep_solution))
    qd = f(*p, s, q1)
    subs = dict(zip(model.params, p)) | {t1: q1, t3: qd[0], t2: qd[1]}
    coms = [np.array(model.kinematics.com[f"link{i}"].subs(subs), dtype=float).ravel() for i in (1, 2, 3)]
    return coms, {t1: q1, t3: qd[0], t2: qd[1]}


def test_fourbar_kinetic_energy_matches_finite_difference_velocities():
    model = derive_model(FOURBAR)
    D = model.lambdify(model.dynamics.mass_matrix)
    masses, inertias = P[7:10], P[10:13]
    for s in (1, -1):
        for q1 in np.linspace(0, 2 * math.pi, 7, endpoint=False):
            dq1, h = 1.3, 1e-6
            (cp, ap), (cm, am) = (_com_and_angles(model, P, s, q1 + dq1 * h),
                                  _com_and_angles(model, P, s, q1 - dq1 * h))
            K_fd = 0.0
            for i, sym in enumerate((t1, t2, t3)):
                v = (cp[i] - cm[i]) / (2 * h)
                w = math.remainder(ap[sym] - am[sym], 2 * math.pi) / (2 * h)  # atan2 wraps at +-pi
                K_fd += 0.5 * masses[i] * v @ v + 0.5 * inertias[i] * w * w
            K = 0.5 * float(np.array(D(P, s, [q1], [dq1]), dtype=float).ravel()[0]) * dq1**2
            # central differences with h = 1e-6: truncation ~ h^2 * |v'''| and
            # round-off ~ eps / h, both ~1e-10 relative here.
            assert abs(K - K_fd) <= 1e-8 * max(K, 1e-12), (s, q1, K, K_fd)


def test_fourbar_gravity_is_gradient_of_potential_and_regressor_is_minimal():
    model = derive_model(FOURBAR)
    G = model.lambdify(model.dynamics.gravity_vector)
    Pot = model.lambdify(model.dynamics.potential_energy)
    h = 1e-6
    for q1 in np.linspace(0.1, 6.0, 9):
        g_fd = (Pot(P, 1, [q1 + h]) - Pot(P, 1, [q1 - h])) / (2 * h)
        g = float(np.array(G(P, 1, [q1]), dtype=float).ravel()[0])
        assert abs(g - g_fd) <= 1e-7 * max(1.0, abs(g)), (q1, g, g_fd)
    assert_base_regressor_is_minimal(model, P, np.random.default_rng(0))


def assert_base_regressor_is_minimal(model, p, rng, n_states=30):
    """The stacked base regressor has full column rank (no base parameter is
    invisible) and the standard regressor (every link parameter) has no
    larger rank (the grouping lost nothing identifiable)."""
    Y = model.lambdify(model.base.regressor)
    Ystd = model.lambdify(model.dynamics.inverse_dynamics.jacobian(list(model.standard_values)))
    rows, rows_std = [], []
    for _ in range(n_states):
        args = (p, 1, [rng.uniform(0, 2 * math.pi)], [rng.normal()], [rng.normal()])
        rows.append(np.array(Y(*args), dtype=float))
        rows_std.append(np.array(Ystd(*args), dtype=float))
    sv = np.linalg.svd(np.vstack(rows), compute_uv=False)
    sv_std = np.linalg.svd(np.vstack(rows_std), compute_uv=False)
    n = len(model.base.retained)
    assert int(np.sum(sv > 1e-10 * sv[0])) == n, sv
    assert int(np.sum(sv_std > 1e-10 * sv_std[0])) == n, sv_std
    return Y


PS = [0.04, 0.15, 0.015, 0.05, 0.3, 0.2, 0.5, 1e-4, 6e-4, 9.81]


def test_slider_crank_follows_from_its_description():
    """Closed form closes the loop in both modes; K matches finite-difference
    velocities (including the block's translation); G = dP/dq1; the base
    regressor is full rank and no smaller than the standard one."""
    model = derive_model(SLIDER_CRANK)
    dep = sp.lambdify((*model.params, model.mode, u1), list(model.kinematics.q_dep_solution))
    D = model.lambdify(model.dynamics.mass_matrix)
    Pot = model.lambdify(model.dynamics.potential_energy)
    G = model.lambdify(model.dynamics.gravity_vector)
    a_, b_, c1, c2, m1_, m2_, m3_, j1_, j2_ = PS[:9]

    def coms(s, q1):
        q2, x = dep(*PS, s, q1)
        p1 = np.array([a_ * math.cos(q1), a_ * math.sin(q1)])
        tip = p1 + b_ * np.array([math.cos(q2), math.sin(q2)])
        assert np.max(np.abs(tip - [x, 0.0])) < 1e-15, (s, q1, tip, x)   # loop closes
        assert np.sign(math.cos(q2)) == s                                # the branch asked for
        return [c1 / a_ * p1, p1 + c2 * np.array([math.cos(q2), math.sin(q2)]), np.array([x, 0.0])], (q1, q2)

    h, dq1 = 1e-6, 0.9
    for s in (1, -1):
        for q1 in np.linspace(0, 2 * math.pi, 9, endpoint=False):
            (cp, ap), (cm, am) = coms(s, q1 + dq1 * h), coms(s, q1 - dq1 * h)
            K_fd = 0.0
            for i, mass in enumerate((m1_, m2_, m3_)):
                v = (cp[i] - cm[i]) / (2 * h)
                K_fd += 0.5 * mass * v @ v
            for i, inertia in enumerate((j1_, j2_)):
                w = math.remainder(ap[i] - am[i], 2 * math.pi) / (2 * h)  # atan2 wraps at +-pi
                K_fd += 0.5 * inertia * w * w
            K = 0.5 * float(np.array(D(PS, s, [q1]), dtype=float).ravel()[0]) * dq1**2
            assert abs(K - K_fd) <= 1e-8 * K, (s, q1, K, K_fd)
            g_fd = (Pot(PS, s, [q1 + h]) - Pot(PS, s, [q1 - h])) / (2 * h)
            g = float(np.array(G(PS, s, [q1]), dtype=float).ravel()[0])
            assert abs(g - g_fd) <= 1e-7 * max(1.0, abs(g)), (s, q1, g, g_fd)

    rng = np.random.default_rng(1)
    Y = assert_base_regressor_is_minimal(model, PS, rng)
    # tau = Y theta with theta from the physical parameters
    theta = [float(model.physical(t).subs(dict(zip(model.params, PS)))) for t in model.base.theta_std]
    tau = model.lambdify(model.dynamics.inverse_dynamics)
    for _ in range(5):
        args = (PS, -1, [rng.uniform(0, 2 * math.pi)], [rng.normal()], [rng.normal()])
        lhs = np.array(Y(*args), dtype=float) @ theta
        rhs = np.array(tau(*args), dtype=float).ravel()
        assert np.allclose(lhs, rhs, rtol=1e-10, atol=1e-14), (lhs, rhs)
