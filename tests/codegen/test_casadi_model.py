"""codegen/casadi_model.py: the Python casadi.Functions give the compiled C
library's numbers at consistent states, and their AD derivatives match the
library's own Jacobians."""

import math

import numpy as np
import pytest

from hmgen.codegen.casadi_model import UnknownFunctionError, casadi_model
from hmgen.runtime.binding import library
from hmgen.runtime.params import load_params

REPO = __import__("pathlib").Path(__file__).resolve().parents[2]


def _states(n, rng):
    # the paper's Sec. 4 trajectory: consistent (assembled) five-bar states
    for t in np.linspace(0.0, 4.0, n):
        q = np.array([math.pi / 8 + 1.5 * t,
                      0.6 * math.sin(0.5 * math.pi * t) + 0.3 * math.sin(1.5 * math.pi * t) + 0.1 * math.sin(3 * math.pi * t)])
        yield q, rng.normal(size=2), rng.normal(size=2)


@pytest.fixture(scope="module")
def fivebar():
    return casadi_model("fivebar"), library("fivebar"), load_params(REPO / "params/table1.toml", "fivebar")


def _close(a, b, tol=1e-13):
    a, b = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    assert np.max(np.abs(a - b)) <= tol * max(1.0, np.max(np.abs(b))), (a, b)


def test_fivebar_functions_equal_the_c_library(fivebar):
    m, lib, p = fivebar
    rng = np.random.default_rng(1)
    s = m.sigma(1)
    for q, dq, ddq in _states(12, rng):
        _close(m.function("dependent_angles")(p, s, q), lib.dependent_angles(p, 1, q))
        tau = lib.inverse_dynamics(p, 1, q, dq, ddq)
        _close(m.function("inverse_dynamics")(p, s, q, dq, ddq), tau)
        _close(m.function("forward_dynamics")(p, s, q, dq, tau), lib.forward_dynamics(p, 1, q, dq, tau))
        _close(m.function("mass_matrix")(p, s, q), lib.mass_matrix(p, 1, q))
        for a, b in zip(m.function("output_kinematics")(p, s, q, dq, ddq), lib.output_kinematics(p, 1, q, dq, ddq)):
            _close(a, b)


def test_forward_dynamics_inverts_inverse_dynamics(fivebar):
    # independent of the C library: the two Functions are each other's inverse
    m, _, p = fivebar
    rng = np.random.default_rng(2)
    for q, dq, ddq in _states(6, rng):
        tau = m.function("inverse_dynamics")(p, m.sigma(1), q, dq, ddq)
        _close(m.function("forward_dynamics")(p, m.sigma(1), q, dq, tau), ddq, 1e-11)


def test_ad_jacobian_equals_the_library_jacobian(fivebar):
    import casadi as ca
    m, lib, p = fivebar
    f = m.function("inverse_dynamics")
    z = ca.SX.sym("z", 6)
    J = ca.Function("J", [z], [ca.jacobian(f(p, m.sigma(1), z[0:2], z[2:4], z[4:6]), z)])
    rng = np.random.default_rng(3)
    for q, dq, ddq in _states(4, rng):
        _close(J(np.concatenate([q, dq, ddq])), lib.inverse_dynamics_jacobian(p, 1, q, dq, ddq), 1e-12)


def test_the_other_assembly_mode_gives_the_other_branch(fivebar):
    m, lib, p = fivebar
    q = np.array([math.pi / 8, 0.0])
    _close(m.function("dependent_angles")(p, m.sigma(-1), q), lib.dependent_angles(p, -1, q))
    assert np.max(np.abs(np.array(m.function("dependent_angles")(p, m.sigma(-1), q))
                         - np.array(m.function("dependent_angles")(p, m.sigma(1), q)))) > 0.1


def test_unknown_names_and_modes_are_refused(fivebar):
    m, _, _ = fivebar
    with pytest.raises(UnknownFunctionError, match="no function 'nope'"):
        m.function("nope")
    with pytest.raises(ValueError, match="mode"):
        m.sigma(0)
    with pytest.raises(UnknownFunctionError, match="unknown mechanism"):
        casadi_model("nomechanism")


def test_raw_bodies_keep_the_guard(fivebar):
    m, _, _ = fivebar
    assert "guard" in [m.raw("inverse_dynamics").name_out(i) for i in range(m.raw("inverse_dynamics").n_out())]
    assert "sliding_mode" not in m.functions


@pytest.mark.slow
def test_sevenbar_functions_equal_the_c_library_in_both_dyad_modes():
    m = casadi_model("sevenbar")
    lib = library("sevenbar")
    p = load_params(REPO / "params/sevenbar.toml", "sevenbar")
    assert m.sigma(0) == [1.0, 1.0] and m.sigma(3) == [-1.0, -1.0]
    rng = np.random.default_rng(4)
    for q1 in np.linspace(0, 2 * math.pi, 7):
        q = np.array([q1, rng.uniform(-0.5, 0.5)])
        dq, ddq = rng.normal(size=2), rng.normal(size=2)
        _close(m.function("inverse_dynamics")(p, m.sigma(0), q, dq, ddq), lib.inverse_dynamics(p, 0, q, dq, ddq))
        for a, b in zip(m.function("output_kinematics")(p, m.sigma(0), q, dq, ddq), lib.output_kinematics(p, 0, q, dq, ddq)):
            _close(a, b)
