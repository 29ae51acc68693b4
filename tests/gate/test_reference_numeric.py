"""The independent reference (verify/reference.py) checked against itself
and against a second, five-bar-only route (no library needed).

If the reference were wrong the gate would compare against garbage, so its
own identities are tested here: the branch convention of every dyad type,
closure, symmetry, complex step vs finite differences, the Lagrange form of
C dq, the standard regressor, the count of base parameters worked out by
hand, and (five-bar) agreement with the closed-form analytic route in double
and 40-digit mpmath.  Also the small pieces the gate stands on: the safe
expression evaluator, the schema checks, the parameter reader, the
eigenvalue bounds, and the gate's plumbing on a reference stand-in.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from tests import fivebar_analytic as A
from tests.approx import assert_approx
from tests.reference_stand_in import RefLibrary
from hmgen.verify import gate, parameters as VP
from hmgen.verify.expressions import ExpressionError, evaluate
from hmgen.verify.inertia_bounds import inertia_bounds
from hmgen.verify.machine import MechanismSchemaError, build
from hmgen.verify.reference import NotAssembled, Reference
from hmgen.verify.sampling import base_parameter_count, sample_states

EPS = np.finfo(float).eps


def _points(ref, p, mode, q):
    """Every named point's position at the reference's solution."""
    from hmgen.verify.reference import kinematics, solve

    M = ref.machine(p)
    qf, _, _ = solve(M, mode, np.asarray(q, float))
    return {k: v[0] for k, v in kinematics(M, qf).points.items()}, qf


def _cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


# ----------------------------------------------------------------------------- branch conventions
def test_fivebar_mode_plus_one_puts_p3_above_axis_at_table1_example(ref, tables):
    for mode in (1, -1):
        P, _ = _points(ref, tables["table1"], mode, [math.pi / 8, 0.0])
        assert_approx(P["P3"], P["P3b"], rtol=0, atol=1e-16, what="P3")
        assert mode * _cross(P["P2"] - P["P1"], P["P3"] - P["P1"]) > 0 and mode * P["P3"][1] > 0


def test_rrr_branch_follows_mode_everywhere(ref, ref_states):
    # docs/contract.md: +1 puts the meeting joint left of the line from link a's hinge to link b's hinge
    for s in ref_states:
        P, _ = _points(ref, s.p, s.mode, s.q)
        assert s.mode * _cross(P["P2"] - P["P1"], P["P3"] - P["P1"]) > 0


def test_rrp_and_fourbar_branches_follow_mode(machine):
    if machine.name not in ("slidercrank", "fourbar"):
        pytest.skip("branch test written for the one-dof descriptions")
    ref, p = machine.ref, machine.p
    for q1 in np.linspace(-math.pi, math.pi, 13):
        for mode in (1, -1):
            P, qf = _points(ref, p, mode, [q1])
            if machine.name == "slidercrank":
                # +1: the rod points along the slider's direction (+x): cos(u2) > 0
                assert mode * math.cos(qf[1]) > 0 and abs(P["P2"][1] - P["S"][1]) < 1e-16
            else:
                assert mode * _cross(P["B"] - P["P1"], P["P3"] - P["P1"]) > 0
                assert np.max(np.abs(P["P3"] - P["P2"])) < 1e-15


def test_reference_refuses_a_loop_that_cannot_close(machine):
    p = machine.p.copy()
    names = [s["name"] for s in machine.meta["parameters"]]
    roles = VP.roles(machine.meta)
    # every link length huge but one: at most one long arm, so some dyad cannot reach
    for i, r in enumerate(roles):
        if r == "length":
            p[i] *= 50.0 if i == roles.index("length") else 1.0
    with pytest.raises(NotAssembled, match="dyad 0"):
        machine.ref.dependent(p, 1, np.zeros(machine.ref.nq) + 0.3)
    assert names  # the message names the dyad's bodies, checked by match above


# ----------------------------------------------------------------------------- identities
def test_reference_mass_matrix_symmetric_positive_definite(ref, ref_states):
    for s in ref_states:
        D = ref.mass_matrix(s.p, s.mode, s.q)
        assert np.max(np.abs(D - D.T)) <= 4 * EPS * np.max(np.abs(D))
        assert np.linalg.eigvalsh(D)[0] > 0


def test_reference_complex_step_matches_central_differences(machine):
    # Richardson-extrapolated central differences (4 F(h) - F(2h)) / 3 with
    # h = 1e-3 measure^2 (D varies on the angular scale measure^2 near a
    # boundary): truncation ~(1e-3 c)^4 <= 1e-8, round-off ~10 eps / h.
    ref, nq = machine.ref, machine.ref.nq
    for s in sample_states(ref, np.random.default_rng(2), machine.p, 6, min_measure=0.1):
        S = ref.state(s.p, s.mode, s.q, s.dq)
        h = 1e-3 * s.measure ** 2
        for k in range(nq):
            e = np.eye(nq)[k]
            F = lambda f, hh: (f(s.p, s.mode, s.q + hh * e) - f(s.p, s.mode, s.q - hh * e)) / (2 * hh)  # noqa: E731
            fd = (4 * F(ref.mass_matrix, h) - F(ref.mass_matrix, 2 * h)) / 3
            assert_approx(fd, S.dD[k], rtol=1e-8, scale=S.dD_scale + S.D_scale, what=f"dD/dq{k}")
            fdV = (4 * F(ref.potential, h) - F(ref.potential, 2 * h)) / 3
            assert_approx(fdV, S.G[k], rtol=1e-8, scale=S.G_scale + S.V_scale, what=f"dV/dq{k}")


def test_reference_coriolis_is_lagrange_form_and_ddot_minus_2c_is_skew(machine):
    # C dq = Ddot dq - 1/2 d/dq (dq' D dq): the Lagrange form, independent of
    # the Christoffel bookkeeping; and x'(Ddot - 2C)x = 0 for any x.
    ref, nq = machine.ref, machine.ref.nq
    rng = np.random.default_rng(3)
    for s in sample_states(ref, rng, machine.p, 10, min_measure=0.1):
        S = ref.state(s.p, s.mode, s.q, s.dq)
        dKdq = np.array([0.5 * s.dq @ S.dD[k] @ s.dq for k in range(nq)])
        sc = S.dD_scale * np.sum(np.abs(s.dq)) ** 2
        assert_approx(S.C @ s.dq, S.Ddot @ s.dq - dKdq, rtol=1e3 * EPS, scale=sc, what="C dq")
        x = rng.normal(size=nq)
        assert abs(x @ (S.Ddot - 2 * S.C) @ x) <= 1e3 * EPS * 3 * sc * np.sum(np.abs(x)) ** 2


def test_reference_standard_regressor_reproduces_inverse_dynamics(machine):
    ref = machine.ref
    for s in sample_states(ref, np.random.default_rng(4), machine.p, 5):
        Y = ref.standard_regressor(s.p, s.mode, s.q, s.dq, s.ddq)
        S = ref.state(s.p, s.mode, s.q, s.dq)
        assert_approx(Y @ ref.standard_parameters(s.p), S.inverse_dynamics(s.ddq), rtol=1e4 * EPS,
                      scale=S.D_scale * np.sum(np.abs(s.ddq)) + S.dD_scale * np.sum(np.abs(s.dq)) ** 2 + S.G_scale,
                      what="Y_std phi")


# Identifiable combinations of the standard parameters, counted by hand:
# five-bar: 12 (m, MX, J of 4 links) - m1, m2 (masses on fixed pivots) - m3, m4
#   (point masses at the crank tips merge into links 1, 2) - 1 (a point mass
#   at P3 may belong to link 3 or 4) = 7;
# slider-crank: 7 (m, MX, J of crank and rod, m of the block) - m1 (pivot)
#   - m2 (at the crank pin, merges into the crank) - m_s (a point mass at the
#   rod's tip, merges into the rod) = 4;
# four-bar: 9 - n1, n2 (pivots) - n3 (at the crank tip) - 1 (a point mass at
#   the coupler-rocker joint P3) = 5.
HAND_COUNT = {"fivebar": (12, 7), "slidercrank": (7, 4), "fourbar": (9, 5)}


def test_reference_base_parameter_count_matches_hand_count(machine):
    if machine.name not in HAND_COUNT:
        pytest.skip(f"no hand count for {machine.name}")
    nphi, want = HAND_COUNT[machine.name]
    assert len(machine.ref.standard_parameters(machine.p)) == nphi
    rank, s = base_parameter_count(machine.ref, machine.p, np.random.default_rng(0), nstates=25)
    assert rank == want, s
    assert s[want - 1] > 1e-4 and (want == nphi or s[want] < 1e-12), s


# ----------------------------------------------------------------------------- five-bar: second route
def test_reference_matches_fivebar_analytic_route(ref, ref_states):
    # Both are exact formulas evaluated in double: agreement to a few hundred
    # ulp of the normwise scale (amplification <= 1/0.1^3 = 1e3).
    for s in ref_states:
        S = ref.state(s.p, s.mode, s.q, s.dq)
        D, C, G, Dd = A.analytic_state(s.p, s.mode, s.q, s.dq)
        nd = np.sum(np.abs(s.dq))
        assert_approx(np.array(D), S.D, rtol=1e3 * EPS, scale=S.D_scale, what="D")
        assert_approx(np.array(C), S.C, rtol=1e3 * EPS, scale=S.dD_scale * nd, what="C")
        assert_approx(np.array(Dd), S.Ddot, rtol=1e3 * EPS, scale=S.dD_scale * nd, what="Ddot")
        assert_approx(np.array(G), S.G, rtol=1e3 * EPS, scale=S.G_scale, what="G")


def test_reference_double_matches_mpmath(ref, ref_states):
    import mpmath

    with mpmath.workdps(40):
        ops = A.MpOps()
        for s in ref_states[::4]:
            S = ref.state(s.p, s.mode, s.q, s.dq)
            D, C, G, Dd = A.analytic_state(s.p, s.mode, s.q, s.dq, ops)
            nd = np.sum(np.abs(s.dq))
            f = lambda X: np.array(X, dtype=float)  # noqa: E731
            assert_approx(S.D, f(D), rtol=1e3 * EPS, scale=S.D_scale, what="D vs mp")
            assert_approx(S.C, f(C), rtol=1e3 * EPS, scale=S.dD_scale * nd, what="C vs mp")
            assert_approx(S.G, f(G), rtol=1e3 * EPS, scale=S.G_scale, what="G vs mp")


def _rk4(f, x, dt):
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_reference_free_motion_conserves_energy(machine):
    # RK4 energy error ~ (omega dt)^4 * T; omega ~ 10 rad/s, dt = 1e-3 s over
    # 0.1 s: ~1e-9 -> assert 1e-7 relative (the reference is slow, so short).
    ref, nq = machine.ref, machine.ref.nq
    s = sample_states(ref, np.random.default_rng(5), machine.p, 1, min_measure=0.3)[0]
    f = lambda x: np.concatenate([x[nq:], ref.forward_dynamics(s.p, 1, x[:nq], x[nq:], np.zeros(nq))])  # noqa: E731
    x = np.concatenate([s.q, np.full(nq, 3.0)])
    E0 = np.sum(ref.energy(s.p, 1, x[:nq], x[nq:]))
    scale = abs(ref.energy(s.p, 1, x[:nq], x[nq:])[0]) + ref.state(s.p, 1, s.q, s.dq).V_scale
    for _ in range(100):
        x = _rk4(f, x, 1e-3)
    assert abs(np.sum(ref.energy(s.p, 1, x[:nq], x[nq:])) - E0) / scale < 1e-7


# ----------------------------------------------------------------------------- the pieces under the gate
@pytest.mark.parametrize("text", ["__import__('os')", "L1 ** 2", "abs(L1)", "L1.real", "L1 if g else L2",
                                  "[L1]", "L1 // 2", "nope + 1"])
def test_expression_evaluator_refuses_anything_outside_the_schema(text):
    with pytest.raises(ExpressionError):
        evaluate(text, {"L1": 0.1, "L2": 0.2, "g": 9.81}, "mechanism.test")


def test_expression_evaluator_computes_the_schema():
    v = {"L1": 0.1, "L2": 0.3, "m": 2.0}
    assert evaluate("-(L1 + L2) * m / 4 - 1.0/2.0", v) == pytest.approx(-(0.4 * 2.0) / 4 - 0.5, abs=0)
    assert evaluate("0", {}) == 0.0


def test_schema_errors_name_the_field(meta, tables):
    bad = copy.deepcopy(meta)
    bad["mechanism"]["bodies"][2]["proximal"] = "nowhere"
    with pytest.raises(MechanismSchemaError, match=r"bodies\[2\].*nowhere"):
        build(bad, tables["table1"])
    bad = copy.deepcopy(meta)
    bad["mechanism"]["bodies"][0]["mass"] = "m1 ** 2"
    with pytest.raises(ExpressionError, match=r"bodies\[0\]\.mass"):
        build(bad, tables["table1"])
    bad = copy.deepcopy(meta)
    bad["mechanism"]["loops"] = []
    with pytest.raises(MechanismSchemaError, match="loops"):
        build(bad, tables["table1"])


def test_parameter_file_errors_name_file_and_key(meta, tmp_path):
    names = [s["name"] for s in meta["parameters"]]
    f = tmp_path / "p.toml"
    f.write_text("\n".join(f"{n} = 1.0" for n in names[1:]) + "\nbogus = 2\n")
    with pytest.raises(VP.ParameterFileError, match="bogus"):
        VP.load(f, meta)
    f.write_text("\n".join(f"{n} = 1.0" for n in names[1:]) + "\n")
    with pytest.raises(VP.ParameterFileError, match=f"missing parameter.*{names[0]}"):
        VP.load(f, meta)
    f.write_text('mechanism = "other"\n')
    with pytest.raises(VP.ParameterFileError, match="mechanism"):
        VP.load(f, meta)


def test_inertia_bounds_of_a_known_matrix_and_skipped_states():
    # D(q) = diag(2 + cos q1, 3 + sin q2): on the 8 x 8 grid of [-pi, pi)
    # min eigenvalue 2 + cos(pi) = 1 at q1 = -pi, max 3 + sin(pi/2) = 4.
    # States with q1 > 2 are "not assembled" and are left out.
    def D(mode, q):
        if q[0] > 2:
            raise NotAssembled("outside")
        return np.diag([2 + math.cos(q[0]), 3 + math.sin(q[1])])

    b = inertia_bounds(D, 2, grid=8, skip=(NotAssembled,))
    assert b["d_m"] == pytest.approx(1.0, abs=1e-15) and b["d_M"] == pytest.approx(4.0, abs=1e-15)
    axis = np.linspace(-math.pi, math.pi, 8, endpoint=False)
    assert b["n_states"] == 2 * 8 * int(np.sum(axis <= 2)) and b["n_grid"] == 128
    assert "8^2 grid" in b["sampling"] and "both" not in b["sampling"]


def test_gate_passes_on_reference_and_fails_on_perturbed_model(meta, tables):
    given = [("table1", tables["table1"])]
    ok, report, tally = gate.run(RefLibrary(meta), given, n_per_mode=2, out=lambda *a: None, n_random=1,
                                 n_boundary=1, inertia_grid=0)
    assert ok, tally.failures[:3]
    assert report["gate"]["worst_rel"] < 1e-12
    bad = RefLibrary(meta, perturb={"coriolis_matrix": lambda C: C * (1 + 1e-6)})
    ok, report, tally = gate.run(bad, given, n_per_mode=1, out=lambda *a: None, n_random=0, n_boundary=0,
                                 inertia_grid=0)
    assert not ok and any("coriolis_matrix" in f for f in tally.failures)


def test_gate_fails_on_an_exported_function_it_cannot_check(meta, tables):
    lib = RefLibrary(meta)
    lib.functions = {**lib.functions, "mystery": {"name": "x_mystery", "args": []}}
    ok, _, tally = gate.run(lib, [("t", tables["table1"])], n_per_mode=1, out=lambda *a: None, n_random=0,
                            n_boundary=0, inertia_grid=0)
    assert not ok and any("no reference check for mystery" in f for f in tally.failures)


def test_gate_table_keeps_errors_apart_from_figures(meta, tables):
    lines = []
    gate.run(RefLibrary(meta), [("t", tables["table1"])], n_per_mode=1, out=lines.append, n_random=0,
             n_boundary=0, inertia_grid=0)
    text = lines[0]
    errors, rest = text.split("Properties and error paths")
    checks, figures = rest.split("Figures (not errors)")
    assert "regressor smallest scaled singular value" in figures
    assert "singular value" not in errors and "singular value" not in checks
    assert "mass_matrix" in errors and "prop: regressor full column rank" in checks
