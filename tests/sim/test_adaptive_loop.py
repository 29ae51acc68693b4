"""The adaptive (Slotine-Li) law in the C loop: it tracks the paper's path
better over time, keeps its estimate bounded, decreases its Lyapunov
function in continuous time, reduces to the Slotine-Li law of the
independent reference at the true parameters, and integrates its estimate
the way hmsim.h says (explicit Euler per sample, RK4 stages when
continuous) - checked against a numpy loop written here."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.runtime.binding import Library
from hmgen.sim.cloop import Loop
from hmgen.sim.scenario import load_scenario, parse_scenario
from tests.approx import assert_approx
from tests.scenario_text import paper_doc, paper_text

SCENARIOS = cbuild.REPO / "sim" / "scenarios"


@pytest.fixture(scope="module")
def five(env):
    v = env.verified
    return Library(v.lib, v.meta), Loop(env.paths.hmsim, env.paths.generated)


def _paper(tmp_path, horizon=None, **edits):
    """paper.toml (absolute paths) with edits applied to its parsed document."""
    doc = paper_doc()
    if horizon is not None:
        doc["simulation"]["horizon"] = horizon
    for key, value in edits.items():
        section, name = key.split("__")
        doc[section][name] = value
    return parse_scenario(doc, tmp_path, "paper-edited")


def _case(scenario, name, **changes):
    c = scenario.case(name)
    if "gains" in changes:
        changes["gains"] = {**c.gains, **changes["gains"]}
    from dataclasses import replace

    return replace(c, **changes)


def _sl(state_D_C_G, q, dq, qd, dqd, ddqd, P, KD):
    """The Slotine-Li law with known parameters: D dv + C(q, dq) v + G - KD s."""
    D, C, G = state_D_C_G
    e, de = q - qd, dq - dqd
    v, dv, s = dqd - P * e, ddqd - P * de, de + P * e
    return D @ dv + C @ v + G - KD * s


def _surface(run, P):
    nq = run.nq
    e = run.q - run.q_des
    de = run.dq - run.xdes[:, nq:2 * nq]
    return de + np.asarray(P) * e


def _lyapunov(fb, scenario, run, P, Gamma, theta):
    s = _surface(run, P)
    kin = np.array([0.5 * s[k] @ fb.mass_matrix(scenario.p_plant, scenario.mode, run.q[k]) @ s[k]
                    for k in range(len(run.t))])
    err = run.theta_hat - theta
    return kin + 0.5 * np.sum(err**2 / np.asarray(Gamma), axis=1), s


# ------------------------------------------------------------------ the paper's path
def test_adaptive_tracking_error_decreases_over_the_paper_path(five):
    fb, loop = five
    s = load_scenario(SCENARIOS / "paper.toml")
    r = loop.run_case(s, s.case("adaptive_estimated"))
    frozen = loop.run_case(s, s.case("sl_estimated_frozen"))
    assert r.complete and frozen.complete

    def rms(run, a, b):
        m = (run.t >= a) & (run.t < b)
        return np.sqrt(np.mean(run.error[m] ** 2, axis=0))

    seconds = [rms(r, k, k + 1) for k in range(10)]
    # Each later stretch of 2 s is better than the one before it, and the
    # last second at least 30x better than the first.
    pairs = [np.sqrt(np.mean(np.square(seconds[k:k + 2]), axis=0)) for k in range(0, 10, 2)]
    for a, b in zip(pairs, pairs[1:]):
        assert np.all(b < a), (a, b)
    assert np.all(seconds[-1] < seconds[0] / 30), (seconds[0], seconds[-1])
    # The same law with its estimate frozen does not improve like that.
    f_first, f_last = rms(frozen, 0, 1), rms(frozen, 9, 10)
    assert np.all(f_last > f_first / 3), (f_first, f_last)
    assert np.all(seconds[-1] < f_last / 30)


def test_theta_hat_approaches_the_plant_along_excited_directions_and_stays_bounded(five):
    fb, loop = five
    s = load_scenario(SCENARIOS / "paper.toml")
    case = s.case("adaptive_estimated_continuous")
    r = loop.run_case(s, case)
    theta = fb.base_parameters(s.p_plant)
    theta0 = fb.base_parameters(case.p_model)
    np.testing.assert_array_equal(r.theta_hat[0], theta0)
    Gamma = np.asarray(case.gains["Gamma"])
    # V(t) <= V(0) bounds every component: |theta~_i| <= sqrt(2 V(0) Gamma_i)
    # (s(0) = 0: the run starts on the path, so V(0) is the estimate's part).
    V0 = 0.5 * np.sum((theta0 - theta) ** 2 / Gamma)
    bound = np.sqrt(2 * V0 * Gamma)
    worst = np.max(np.abs(r.theta_hat - theta), axis=0)
    assert np.all(worst <= bound * (1 + 1e-6)), (worst, bound)
    # The estimate's error shrinks overall, by more than 30x in the Gamma^-1 norm.
    V_end = 0.5 * np.sum((r.theta_hat[-1] - theta) ** 2 / Gamma)
    assert V_end < V0 / 30**2, (V0, V_end)


def test_lyapunov_function_is_non_increasing_in_continuous_mode(five, tmp_path):
    """V = s^T D s / 2 + theta~^T Gamma^-1 theta~ / 2 with the plant's D and
    theta; dV/dt = -s^T KD s, so V must not rise (up to RK4's error) and
    V(t) + int_0^t s^T KD s must stay V(0).  The start off the path makes
    s large, and the estimate soaks up most of V within about a millisecond;
    dt = 2e-5 s resolves that (at 1e-4 s RK4's error there is ~6 % of V(0))."""
    fb, loop = five
    s = _paper(tmp_path, horizon=0.2, simulation__dt=2e-5, initial__q_offset=[0.02, -0.03],
               initial__dq_offset=[0.1, 0.2])
    case = s.case("adaptive_estimated_continuous")
    r = loop.run_case(s, case)
    theta = fb.base_parameters(s.p_plant)
    g = case.gains
    V, sv = _lyapunov(fb, s, r, g["P"], g["Gamma"], theta)
    assert V[0] > 0
    rise = np.max(np.diff(V))
    assert rise <= 1e-10 * V[0], (rise, V[0])
    assert V[-1] < 0.7 * V[0]
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(r.t) * (
        np.sum(np.asarray(g["KD"]) * sv[1:] ** 2, axis=1) + np.sum(np.asarray(g["KD"]) * sv[:-1] ** 2, axis=1)))])
    # RK4's and the trapezoid rule's errors in the fast initial transient set the tolerance.
    assert_approx(V + dissipated, np.full_like(V, V[0]), rtol=1e-3, what="V + dissipation")


def test_sampled_lyapunov_function_rises_only_by_the_zero_order_hold(five, tmp_path):
    """The sampled law is not continuous: V may rise a little between samples,
    but by under 1 % of what it falls.  (From 20 mrad off the path the sampled law
    with paper.toml's Gamma diverges within milliseconds - the per-sample
    update overshoots while s is large - so it starts 10x closer.)"""
    fb, loop = five
    s = _paper(tmp_path, horizon=1.0, initial__q_offset=[0.002, -0.003], initial__dq_offset=[0.01, 0.02])
    case = s.case("adaptive_estimated")
    r = loop.run_case(s, case)
    V, _ = _lyapunov(fb, s, r, case.gains["P"], case.gains["Gamma"], fb.base_parameters(s.p_plant))
    d = np.diff(V)
    assert np.sum(d[d > 0]) < 1e-2 * (V[0] - V[-1])


# ------------------------------------------------------------------ the law at the true parameters
def test_adaptive_law_at_true_theta_and_zero_gamma_is_slotine_li_from_reference_d_c_g(fb, ref, ref_states):
    """The generated law, fed the plant's theta, equals D dv + C(q, dq) v + G - KD s
    with D, C (Christoffel) and G from the independent reference."""
    rng = np.random.default_rng(2024)
    nq = fb.nq
    P, KD = np.array([100.0, 200.0])[:nq], np.array([0.5, 1.0])[:nq]
    zero = np.zeros(fb.ntheta)
    for st in ref_states[::4]:
        theta = fb.base_parameters(st.p)
        qd = st.q + rng.normal(0, 0.02, nq)
        dqd, ddqd = st.dq + rng.normal(0, 0.3, nq), rng.normal(0, 5.0, nq)
        tau, rate = fb.adaptive(st.p, st.mode, P, KD, zero, theta, st.q, st.dq, qd, dqd, ddqd)
        rs = ref.state(st.p, st.mode, st.q, st.dq)
        want = _sl((rs.D, rs.C, rs.G), st.q, st.dq, qd, dqd, ddqd, P, KD)
        scale = np.max(np.abs(rs.D)) * (np.max(np.abs(ddqd)) + 300 * np.max(np.abs(st.dq))) + np.max(np.abs(rs.G))
        assert_approx(tau, want, rtol=1e-9, scale=scale, what=f"adaptive law at {st.label} q={st.q}")
        np.testing.assert_array_equal(rate, zero)


def test_loop_with_true_theta_and_zero_gamma_applies_the_slotine_li_torque(five, ref, tmp_path):
    fb, loop = five
    s = _paper(tmp_path, horizon=0.05, initial__q_offset=[0.01, -0.02])
    case = _case(s, "sl_estimated_frozen", model="true", p_model=s.case("ct_exact").p_model)
    r = loop.run_case(s, case)
    theta = fb.base_parameters(s.p_plant)
    assert np.all(r.theta_hat == theta)
    g = case.gains
    nq = r.nq
    for k in range(0, len(r.t), 50):
        rs = ref.state(s.p_plant, s.mode, r.q[k], r.dq[k])
        want = _sl((rs.D, rs.C, rs.G), r.q[k], r.dq[k], r.xdes[k, :nq], r.xdes[k, nq:2 * nq], r.xdes[k, 2 * nq:],
                   np.asarray(g["P"]), np.asarray(g["KD"]))
        assert_approx(r.tau[k], want, rtol=1e-9, what=f"tau at t = {r.t[k]}")


# ------------------------------------------------------------------ integration of the estimate
def _numpy_loop(fb, s, case, nsteps):
    """The adaptive closed loop in numpy: ZOH torque and explicit-Euler
    estimate per sample, or both integrated by RK4 when continuous."""
    nq, nth = fb.nq, fb.ntheta
    g = case.gains
    p_law = case.p_geometry
    theta = fb.base_parameters(case.p_model)
    x = s.initial_state()
    h = s.dt / s.substeps
    cont = case.control == "continuous"

    def law(t, x, th):
        qd, dqd, ddqd = s.trajectory.evaluate(t)
        return fb.adaptive(p_law, s.mode, g["P"], g["KD"], g["Gamma"], th, x[:nq], x[nq:], qd, dqd, ddqd)

    def f(t, z, u):
        x, th = z[:2 * nq], z[2 * nq:]
        rate = np.zeros(nth)
        if cont:
            u, rate = law(t, x, th)
        ddq = fb.forward_dynamics(s.p_plant, s.mode, x[:nq], x[nq:], u)
        return np.concatenate([x[nq:], ddq, rate])

    xs, ths, us = [], [], []
    for k in range(nsteps + 1):
        tk = k * s.dt
        u, rate = law(tk, x, theta)
        xs.append(x.copy())
        ths.append(theta.copy())
        us.append(u)
        if k == nsteps:
            break
        z = np.concatenate([x, theta])
        for j in range(s.substeps):
            t0 = tk + j * h
            k1 = f(t0, z, u)
            k2 = f(t0 + 0.5 * h, z + 0.5 * h * k1, u)
            k3 = f(t0 + 0.5 * h, z + 0.5 * h * k2, u)
            k4 = f(t0 + h, z + h * k3, u)
            z = z + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        x = z[:2 * nq]
        theta = z[2 * nq:] if cont else theta + s.dt * rate
    return np.array(xs), np.array(ths), np.array(us)


@pytest.mark.parametrize("name", ["adaptive_estimated", "adaptive_estimated_continuous"])
def test_c_loop_integrates_the_estimate_like_a_numpy_loop(five, tmp_path, name):
    fb, loop = five
    s = _paper(tmp_path, horizon=0.02, initial__q_offset=[0.002, -0.003], simulation__substeps=2)
    case = s.case(name)
    r = loop.run_case(s, case)
    x, th, u = _numpy_loop(fb, s, case, s.nsteps)
    assert_approx(r.x, x, rtol=1e-11, what=f"{name} state")
    assert_approx(r.theta_hat, th, rtol=1e-11, what=f"{name} estimate")
    assert_approx(r.tau, u, rtol=1e-10, what=f"{name} torque")
    assert np.max(np.abs(r.theta_hat[-1] - r.theta_hat[0])) > 1e-6 * np.max(np.abs(r.theta_hat[0]))


# ------------------------------------------------------------------ every mechanism
def _mechanism_scenario(name, tmp_path):
    path = SCENARIOS / f"{name}.toml"
    with open(path, "rb") as fh:
        doc = tomllib.load(fh)
    doc = copy.deepcopy(doc)
    doc["models"] = {k: str((path.parent / v).resolve()) for k, v in doc["models"].items()}
    doc["simulation"]["horizon"] = 20 * doc["simulation"]["dt"]
    doc.pop("study", None)
    from hmgen.sim.scenario import mechanism_meta

    _, meta, _ = mechanism_meta(doc.get("mechanism"))
    nq, nth = meta["dimensions"]["nq"], meta["dimensions"]["ntheta"]
    doc["controller"]["adaptive"] = {"P": [20.0] * nq, "KD": [1.0] * nq, "Gamma": [0.0] * nth}
    doc["case"] = [{"name": "ad", "controller": "adaptive", "model": "plant", "control": "sampled"},
                   {"name": "ad_c", "controller": "adaptive", "model": "plant", "control": "continuous",
                    "Gamma": [1e-3] * nth}]
    doc.pop("load", None)
    return parse_scenario(doc, tmp_path, str(path)), nq, nth


@pytest.mark.slow  # builds and gates every other mechanism's loop (about a minute)
@pytest.mark.parametrize("name", [m for m in cbuild.mechanisms() if m != cbuild.default_mechanism()])
def test_adaptive_law_runs_for_every_mechanism(sim_env, name, tmp_path):
    env = sim_env(name)
    v = env.verified
    fb = Library(v.lib, v.meta)
    loop = Loop(env.paths.hmsim, env.paths.generated)
    s, nq, nth = _mechanism_scenario(name, tmp_path)
    from hmgen.verify.reference import Reference
    from hmgen.verify.library import load_meta

    ref = Reference(load_meta(v.meta))
    theta = fb.base_parameters(s.p_plant)
    r = loop.run_case(s, s.case("ad"))
    assert r.complete and r.theta_hat.shape == (len(r.t), nth)
    assert np.all(r.theta_hat == theta)
    g = s.case("ad").gains
    for k in (0, len(r.t) // 2, len(r.t) - 1):
        rs = ref.state(s.p_plant, s.mode, r.q[k], r.dq[k])
        want = _sl((rs.D, rs.C, rs.G), r.q[k], r.dq[k], r.xdes[k, :nq], r.xdes[k, nq:2 * nq], r.xdes[k, 2 * nq:],
                   np.asarray(g["P"]), np.asarray(g["KD"]))
        assert_approx(r.tau[k], want, rtol=1e-8, what=f"{name} tau at t = {r.t[k]}")
    rc = loop.run_case(s, s.case("ad_c"))
    assert rc.complete and np.all(np.isfinite(rc.theta_hat))


# ------------------------------------------------------------------ the scenario keys
def test_adaptive_gains_are_checked_by_key(tmp_path):
    from hmgen.runtime.errors import InvalidScenarioError

    doc = paper_doc()
    bad = copy.deepcopy(doc)
    bad["controller"]["adaptive"]["Gamma"] = [0.1] * 3
    with pytest.raises(InvalidScenarioError, match=r"controller\.adaptive\.Gamma: wrong length: must have 7"):
        parse_scenario(bad, tmp_path)
    bad = copy.deepcopy(doc)
    bad["controller"]["adaptive"]["KD"] = [0.5, -1.0]
    with pytest.raises(InvalidScenarioError, match=r"controller\.adaptive\.KD\[1\]: negative gain"):
        parse_scenario(bad, tmp_path)
    bad = copy.deepcopy(doc)
    bad["case"][0]["geometry"] = "true"
    with pytest.raises(InvalidScenarioError, match=r"case\[0\]\.geometry: only an adaptive case"):
        parse_scenario(bad, tmp_path)
    bad = copy.deepcopy(doc)
    j = next(i for i, c in enumerate(bad["case"]) if c["controller"] == "adaptive")
    bad["case"][j]["geometry"] = "nope"
    with pytest.raises(InvalidScenarioError, match=rf"case\[{j}\]\.geometry: unknown model 'nope'"):
        parse_scenario(bad, tmp_path)
    bad = copy.deepcopy(doc)
    bad["case"][0]["KD"] = [1.0, 1.0]
    with pytest.raises(InvalidScenarioError, match=r"case\[0\]\.KD: only an adaptive case takes KD"):
        parse_scenario(bad, tmp_path)


def test_paper_text_helper_still_parses_with_the_adaptive_cases(tmp_path):
    p = tmp_path / "paper.toml"
    p.write_text(paper_text(horizon=0.01))
    s = load_scenario(p)
    ad = [c for c in s.cases if c.controller == "adaptive"]
    assert ad and all(c.geometry == "true" for c in ad)
    assert all(np.array_equal(c.p_geometry, s.p_plant) for c in ad)
