"""The compiled C agrees with the two symbolic paths it was generated from.

Three evaluations of the same derivation must agree to round-off: the C
library (through ctypes), the CasADi functions it was generated from, and
SymPy's ``lambdify`` of the derived expressions.  Disagreement localises a
bug to the converter (C and CasADi agree, lambdify differs), to the code
generator or the thin C layer (CasADi and lambdify agree, C differs).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from hmgen.codegen import declarations
from hmgen.codegen.sympy_to_casadi import Converter, UnsupportedExpression
from hmgen.derive.mechanism import GroundPoint, Link, Mechanism, MechanismError, RRRDyad
from hmgen.derive.mechanisms.fivebar import FIVEBAR
from hmgen.derive.model import fivebar_model
from tests import fivebar_analytic as R
from hmgen.runtime.errors import NotAssembledError, SingularConfigurationError

TABLE1, TABLE2 = R.TABLE1, R.TABLE2
# Relative agreement expected between three evaluations of one expression in
# double precision: each loses a few hundred ulps at most on well-conditioned
# states (the sampler keeps |sin(q4 - q3)| > 0.05).
RTOL = 1e-9


def assert_close(actual, expected, rtol=RTOL, what=""):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = max(1.0, float(np.max(np.abs(expected))))
    err = float(np.max(np.abs(actual - expected))) / scale
    assert err <= rtol, f"{what}: relative error {err:.3e} > {rtol:.1e}\n actual   {actual!r}\n expected {expected!r}"


@pytest.fixture(scope="module")
def lib(fb):
    return fb


@pytest.fixture(scope="module")
def model():
    return fivebar_model()


def random_parameters(rng):
    """A random parameter set that assembles over a large part of the torus."""
    L1, L2 = rng.uniform(0.05, 0.12, 2)
    L5 = rng.uniform(0.2, 0.3)
    L3, L4 = rng.uniform(0.2, 0.3, 2)
    Lc = rng.uniform(-0.3, 1.0, 4) * np.array([L1, L2, L3, L4])
    m = rng.uniform(0.1, 1.0, 4)
    inertia = rng.uniform(1e-4, 5e-3, 4)
    return np.concatenate([[L1, L2, L3, L4, L5], Lc, m, inertia, [9.81]])


def consistent_states(lib, p, rng, n, mode):
    """Sample states whose loop closes away from singularity."""
    out = []
    while len(out) < n:
        q = rng.uniform(-math.pi, math.pi, 2)
        try:
            q34 = lib.dependent_angles(p, mode, q)
        except (NotAssembledError, SingularConfigurationError):
            continue
        if abs(math.sin(q34[1] - q34[0])) < 0.05:
            continue
        out.append((q, rng.normal(0, 3, 2), rng.normal(0, 10, 2)))
    return out


PARAM_SETS = {"table1": TABLE1, "table2": TABLE2, "random": None}


@pytest.fixture(scope="module")
def exported(model):
    return {e.name: e for e in declarations.build(model, "fivebar")}


@pytest.mark.parametrize("mode", [1, -1])
@pytest.mark.parametrize("pset", sorted(PARAM_SETS))
def test_compiled_c_matches_casadi_functions(lib, exported, pset, mode):
    rng = np.random.default_rng(hash((pset, mode)) % 2**32)
    p = PARAM_SETS[pset] if PARAM_SETS[pset] is not None else random_parameters(rng)
    for q, dq, ddq in consistent_states(lib, p, rng, 20, mode):
        ins = {"p": p, "sigma": float(mode), "q": q, "dq": dq, "ddq": ddq, "tau": ddq}
        cases = {
            "fivebar_dependent_angles": lib.dependent_angles(p, mode, q),
            "fivebar_mass_matrix": lib.mass_matrix(p, mode, q).ravel(order="F"),
            "fivebar_coriolis_matrix": lib.coriolis_matrix(p, mode, q, dq).ravel(order="F"),
            "fivebar_gravity_vector": lib.gravity_vector(p, mode, q),
            "fivebar_mass_matrix_dot": lib.mass_matrix_dot(p, mode, q, dq).ravel(order="F"),
            "fivebar_inverse_dynamics": lib.inverse_dynamics(p, mode, q, dq, ddq),
            "fivebar_forward_dynamics": lib.forward_dynamics(p, mode, q, dq, ddq),
            "fivebar_energy": lib.energy(p, mode, q, dq),
            "fivebar_regressor": lib.regressor(p, mode, q, dq, ddq).ravel(order="F"),
        }
        for name, c_value in cases.items():
            f = exported[name].casadi
            args = [ins[k] for k in f.name_in()]
            ref = np.array(f(*args)[0] if f.n_out() > 1 else f(*args)).ravel(order="F")
            assert_close(c_value, ref, what=f"{name} at q={q}, mode={mode}, {pset}")


@pytest.mark.parametrize("mode", [1, -1])
@pytest.mark.parametrize("pset", ["table1", "table2"])
def test_compiled_c_matches_sympy_lambdify(lib, model, pset, mode):
    rng = np.random.default_rng(7 + mode)
    p = PARAM_SETS[pset]
    dyn = model.dynamics
    fns = {
        "q34": (model.lambdify(model.kinematics.q_dep_solution), lambda q, dq, ddq: lib.dependent_angles(p, mode, q)),
        "D": (model.lambdify(dyn.mass_matrix), lambda q, dq, ddq: lib.mass_matrix(p, mode, q)),
        "C": (model.lambdify(dyn.coriolis_matrix), lambda q, dq, ddq: lib.coriolis_matrix(p, mode, q, dq)),
        "G": (model.lambdify(dyn.gravity_vector), lambda q, dq, ddq: lib.gravity_vector(p, mode, q)),
        "tau": (model.lambdify(dyn.inverse_dynamics),
                lambda q, dq, ddq: lib.inverse_dynamics(p, mode, q, dq, ddq)),
    }
    for q, dq, ddq in consistent_states(lib, p, rng, 15, mode):
        for name, (sym_f, c_f) in fns.items():
            ref = np.array(sym_f(p, mode, q, dq, ddq), dtype=float).reshape(-1)
            got = np.asarray(c_f(q, dq, ddq)).reshape(-1)
            assert_close(got, ref, what=f"{name} at q={q}, mode={mode}, {pset}")


@pytest.mark.parametrize("pset", sorted(PARAM_SETS))
def test_inverse_dynamics_equals_regressor_times_base_parameters(lib, pset):
    rng = np.random.default_rng(11)
    for trial in range(3):
        p = PARAM_SETS[pset] if PARAM_SETS[pset] is not None else random_parameters(rng)
        theta = lib.base_parameters(p)
        for mode in (1, -1):
            for q, dq, ddq in consistent_states(lib, p, rng, 10, mode):
                Y = lib.regressor(p, mode, q, dq, ddq)
                assert_close(Y @ theta, lib.inverse_dynamics(p, mode, q, dq, ddq), rtol=1e-11,
                             what=f"Y theta vs tau at q={q}")


def test_base_parameters_are_minimal(lib, model):
    """Full column rank of the stacked base regressor: no combination of the
    NTHETA base parameters is invisible in the dynamics.  And the standard
    regressor (all 12 link parameters) has the same rank: the grouping lost
    nothing identifiable."""
    rng = np.random.default_rng(3)
    p = random_parameters(rng)
    rows, rows_std = [], []
    retained = model.base.retained
    std_syms = [s for s in model.standard_values]
    tau_std = model.dynamics.inverse_dynamics
    f_std = model.lambdify(tau_std.jacobian(std_syms))
    for q, dq, ddq in consistent_states(lib, p, rng, 40, 1):
        rows.append(lib.regressor(p, 1, q, dq, ddq))
        rows_std.append(np.array(f_std(p, 1, q, dq, ddq), dtype=float))
    W = np.vstack(rows)
    W_std = np.vstack(rows_std)
    s = np.linalg.svd(W, compute_uv=False)
    s_std = np.linalg.svd(W_std, compute_uv=False)
    rank = int(np.sum(s > s[0] * 1e-10))
    rank_std = int(np.sum(s_std > s_std[0] * 1e-10))
    assert W.shape[1] == lib.ntheta == len(retained)
    assert rank == lib.ntheta, f"singular values {s}"
    assert rank_std == lib.ntheta, f"standard regressor rank {rank_std}, singular values {s_std}"


@pytest.mark.parametrize("mode", [1, -1])
def test_closed_form_closes_loop_over_full_turns_of_q1(lib, mode):
    p = TABLE1
    L1, L2, L3, L4, L5 = p[:5]
    worst = 0.0
    for q1 in np.linspace(-3 * math.pi, 3 * math.pi, 721):
        for q2 in (-0.9, 0.0, 0.7):
            q3, q4 = lib.dependent_angles(p, mode, [q1, q2])
            P3 = np.array([L1 * math.cos(q1) + L3 * math.cos(q3), L1 * math.sin(q1) + L3 * math.sin(q3)])
            P3b = np.array([L5 + L2 * math.cos(q2) + L4 * math.cos(q4), L2 * math.sin(q2) + L4 * math.sin(q4)])
            worst = max(worst, float(np.max(np.abs(P3 - P3b))))
            P1 = L1 * np.array([math.cos(q1), math.sin(q1)])
            P2 = np.array([L5 + L2 * math.cos(q2), L2 * math.sin(q2)])
            d, r = P2 - P1, P3 - P1
            assert np.sign(d[0] * r[1] - d[1] * r[0]) == mode, f"branch at q1={q1}, q2={q2}"
    assert worst < 1e-15, worst


def test_paper_branch_is_mode_plus_one(lib):
    q3, _ = lib.dependent_angles(TABLE1, 1, [math.pi / 8, 0.0])
    y3 = TABLE1[0] * math.sin(math.pi / 8) + TABLE1[2] * math.sin(q3)
    assert y3 > 0


def test_converter_rejects_unknown_nodes():
    x = sp.Symbol("x", real=True)
    import casadi as ca

    cv = Converter({x: ca.SX.sym("x")})
    for bad in (sp.besselj(0, x), sp.floor(x), x ** sp.Rational(1, 3), sp.Symbol("y")):
        with pytest.raises(UnsupportedExpression):
            cv(bad)


def test_mechanism_description_is_validated():
    q = sp.symbols("a b", real=True)
    good = FIVEBAR
    with pytest.raises(MechanismError, match="neither a ground point"):
        Mechanism("bad", good.parameters, good.ground,
                  (Link("l1", q[0], "nowhere", "X", 1, 0, 1, 1),), (), (q[0],), (), (), good.gravity, good.mode)
    with pytest.raises(MechanismError, match="constraints"):
        Mechanism("bad", good.parameters, good.ground, good.links, (), good.q_ind, good.q_dep,
                  (RRRDyad("link3", "link4"),), good.gravity, good.mode)
    with pytest.raises(MechanismError, match="not unique"):
        Mechanism("bad", good.parameters, good.ground + (GroundPoint("O1", 0, 0),), good.links, good.loops,
                  good.q_ind, good.q_dep, good.solvers, good.gravity, good.mode)
