"""derive/ is general code fed a description.  Every description in the
registry goes through the same derivation and agrees with the independent
reference of verify/ (closed form, D, G at consistent states); the four-bar
and the slider-crank also pass hand-written checks that know nothing of how
they were derived - kinetic energy from finite-difference velocities of the
mass centres, gravity from the potential, a minimal regressor."""

from __future__ import annotations

import importlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from hmgen.codegen import cbuild
from tests import drivertable
from hmgen.verify import parameters as vparams
from hmgen.verify.reference import Reference
from hmgen.verify.sampling import sample_states, wrap

from hmgen.derive.mechanisms.fourbar import FOURBAR, t1, t2, t3
from hmgen.derive.mechanisms.slidercrank import SLIDER_CRANK, u1
from hmgen.derive.model import derive_model

REPO = Path(__file__).resolve().parents[2]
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


# ---------------------------------------------------------------------- every registered description
def _signs(mode: int, meta: dict):
    """The derivation's per-solver signs of an API mode: +-1 itself for one
    dyad; for a bit mask, bit j set means sign j is -1 (meta "modes")."""
    modes = meta.get("modes", {"encoding": "sign"})
    if modes["encoding"] == "sign":
        return mode
    return tuple(-1 if (mode >> j) & 1 else 1 for j in range(modes["count"]))


@pytest.mark.parametrize("name", list(cbuild.mechanisms()))
def test_derivation_agrees_with_the_independent_reference(name):
    """For every description in the registry: the derived closed form of the
    dependent coordinates, D and G at consistent states (sampled by verify/,
    in every assembly mode) equal the numerical reference, which rebuilds the
    machine from meta.json's geometry and shares no code with derive/."""
    spec = cbuild.mechanisms()[name]
    mod, _, attr = spec.partition(":")
    mech = getattr(importlib.import_module(mod), attr)
    model = derive_model(mech)
    meta = json.loads(cbuild.paths(name).meta.read_text(encoding="utf-8"))
    ref = Reference(meta)
    files = vparams.files_for(REPO / "params", name)
    p = vparams.load(files[0], meta) if files else np.array(drivertable.role_parameter_sets(meta)[0])
    dep = [sp.lambdify((*model.params, *model.modes, *model.q_ind), e, modules="math")
           for e in model.kinematics.q_dep_solution]
    D = model.lambdify(model.dynamics.mass_matrix)
    G = model.lambdify(model.dynamics.gravity_vector)
    kinds = ref.dependent_kinds(p)
    for s in sample_states(ref, np.random.default_rng(3), p, 3, name):
        S = ref.state(s.p, s.mode, s.q, s.dq)
        signs = _signs(s.mode, meta)
        sg = signs if isinstance(signs, tuple) else (signs,)
        qd = np.array([f(*s.p, *sg, *s.q) for f in dep], dtype=float)
        diff = np.where(np.array(kinds) == "angle", wrap(qd - S.q_dep), qd - S.q_dep)
        assert np.max(np.abs(diff)) <= 1e-10, (name, s.mode, s.q, qd, S.q_dep)
        Dm = np.array(D(s.p, signs, s.q), dtype=float).reshape(ref.nq, ref.nq)
        Gm = np.array(G(s.p, signs, s.q), dtype=float).ravel()
        assert np.max(np.abs(Dm - S.D)) <= 1e-9 * S.D_scale, (name, s.mode, s.q, Dm, S.D)
        assert np.max(np.abs(Gm - S.G)) <= 1e-9 * S.G_scale, (name, s.mode, s.q, Gm, S.G)
