"""The CV motor (sim/cv_motor.py, hmsim_run_cv): the flywheel is the CV
link's inertia parameter (checked with the library's mass matrix and
energy), the motor law reaches the plant, the closed loop conserves the
energy it is given, the servo alone is controlled, and a bad [cv_motor]
table is refused by key."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from hmgen.runtime.binding import Library
from hmgen.sim.cloop import REPO, Loop
from hmgen.sim.cv_motor import cv_struct, flywheel_parameter
from hmgen.runtime.errors import InvalidScenarioError
from hmgen.sim.scenario import load_scenario, parse_scenario

SCENARIO = REPO / "sim" / "scenarios" / "cv_motor.toml"


def _doc(path=SCENARIO):
    with open(path, "rb") as fh:
        return tomllib.load(fh)


@pytest.fixture(scope="module")
def fivebar(sim_env):
    e = sim_env("fivebar")
    return Library(e.paths.lib, e.verified.meta), Loop(e.paths.hmsim, e.paths.generated, name="fivebar")


@pytest.mark.parametrize("name,scenario", [("fivebar", "cv_motor.toml"), ("sevenbar", "sevenbar.toml")])
@pytest.mark.parametrize("joint", [0, 1])
def test_flywheel_adds_j_to_the_cv_joints_mass_matrix_entry_only(verified, name, scenario, joint):
    # The claim of sim/cv_motor.py: adding J to the named parameter adds
    # J e e^T to D and J dq_cv^2 / 2 to the kinetic energy, and leaves C and
    # G alone, at any consistent state - i.e. it is a disc on the CV pivot.
    v = verified(name)
    lib = Library(v.lib, v.meta)
    sc = load_scenario(REPO / "sim" / "scenarios" / scenario)
    pname, idx = flywheel_parameter(lib.meta, lib.q_names[joint])
    assert lib.param_names[idx] == pname
    J = 0.37
    p = sc.p_plant
    pf = p.copy()
    pf[idx] += J
    e = np.zeros(lib.nq)
    e[joint] = 1.0
    rng = np.random.default_rng(4)
    ts = rng.uniform(0, sc.horizon, 12)
    q, dq, _ = sc.trajectory.evaluate(ts)
    dq = dq + rng.normal(0, 1.0, dq.shape)
    for qi, dqi in zip(q, dq):
        D, Df = lib.mass_matrix(p, sc.mode, qi), lib.mass_matrix(pf, sc.mode, qi)
        np.testing.assert_allclose(Df - D, J * np.outer(e, e), rtol=0, atol=1e-13 * np.abs(Df).max())
        (k, u), (kf, uf) = lib.energy(p, sc.mode, qi, dqi), lib.energy(pf, sc.mode, qi, dqi)
        assert kf - k == pytest.approx(0.5 * J * dqi[joint] ** 2, rel=1e-12)
        assert uf == u
        np.testing.assert_allclose(lib.coriolis_matrix(pf, sc.mode, qi, dqi), lib.coriolis_matrix(p, sc.mode, qi, dqi),
                                   rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(lib.gravity_vector(pf, sc.mode, qi), lib.gravity_vector(p, sc.mode, qi),
                                   rtol=1e-13, atol=1e-15)


def test_fivebar_flywheel_on_q1_is_link_1s_inertia(fivebar):
    lib, _ = fivebar
    assert flywheel_parameter(lib.meta, "q1")[0] == "I1"
    assert flywheel_parameter(lib.meta, "q2")[0] == "I2"


def test_flywheel_on_a_joint_that_is_not_hinged_to_ground_is_refused(fivebar):
    lib, _ = fivebar
    with pytest.raises(InvalidScenarioError, match="cv_motor.joint.*not a link hinged to the ground"):
        flywheel_parameter(lib.meta, "q3")


def test_motor_torque_is_linear_slip_clipped_at_breakdown(fivebar):
    _, loop = fivebar
    sc = load_scenario(SCENARIO)
    for tb in (0.0, 0.3):
        cv = cv_struct(dataclasses.replace(sc.cv_motor, tau_breakdown=tb))
        for w in (-2.0, 0.0, 1.2, 1.5, 1.8, 4.0):
            want = sc.cv_motor.k * (sc.cv_motor.omega_sync - w)
            if tb:
                want = min(max(want, -tb), tb)
            assert loop.lib.hmsim_cv_torque(cv, w) == pytest.approx(want, rel=1e-15, abs=1e-15)


def _short(sc, horizon=1.0):
    return dataclasses.replace(sc, horizon=horizon, nsteps=int(round(horizon / sc.dt)))


def test_closed_loop_energy_balance_includes_the_flywheel(fivebar):
    # Work done by both joints = change of K + P of the plant *with* the
    # flywheel; a loop that forgot J (or applied it to the wrong joint) is
    # off by J d(dq_cv^2)/2, here ~1e-2 J, against a balance kept to ~1e-7 J.
    lib, loop = fivebar
    sc = _short(load_scenario(SCENARIO))
    cv = sc.cv_motor
    run = loop.run_case(sc, sc.case("ct_exact"))
    pf = sc.p_plant.copy()
    pf[cv.inertia_index] += cv.J
    E = np.array([sum(lib.energy(pf, sc.mode, q, dq)) for q, dq in zip(run.q, run.dq)])
    c, s = cv.index, 1 - cv.index
    dqc = run.dq[:, c]
    tau_m = np.clip(cv.k * (cv.omega_sync - dqc), -cv.tau_breakdown, cv.tau_breakdown)
    np.testing.assert_allclose(run.tau[:, c], tau_m, rtol=1e-14, atol=1e-14)
    # the servo's torque is held over each period, so its work is exact; the
    # motor's follows the state, so the trapezoid rule (error O(dt^2))
    w_servo = np.sum(run.tau[:-1, s] * np.diff(run.q[:, s]))
    w_motor = np.sum(0.5 * (tau_m[1:] * dqc[1:] + tau_m[:-1] * dqc[:-1]) * np.diff(run.t))
    miss = abs(E[-1] - E[0] - w_servo - w_motor)
    wrong = 0.5 * cv.J * abs(dqc[-1] ** 2 - dqc[0] ** 2)
    assert miss < 1e-6, (miss, E[-1] - E[0], w_servo, w_motor)
    assert wrong > 1e3 * miss


def test_only_the_servo_is_controlled_and_it_follows_the_cv_phase(fivebar):
    _, loop = fivebar
    sc = _short(load_scenario(SCENARIO), 2.0)
    cv = sc.cv_motor
    run = loop.run_case(sc, sc.case("smc_estimated_boundary_layer"))
    # the CV joint's speed is the motor's business: it fluctuates visibly
    assert np.ptp(run.dq[:, cv.index]) > 1e-2
    # its reference is its own measured state (phase lock), and the servo's
    # reference is the cam law at the CV angle
    np.testing.assert_allclose(run.q_des[:, cv.index], run.q[:, cv.index], rtol=0, atol=1e-12)
    tprime = (run.q[:, cv.index] - sc.trajectory.offset[cv.index]) / sc.trajectory.rate[cv.index]
    want = sc.trajectory.evaluate(tprime)[0][:, 1 - cv.index]
    np.testing.assert_allclose(run.q_des[:, 1 - cv.index], want, rtol=0, atol=1e-12)
    assert np.max(np.abs(run.error[len(run.t) // 2:, 1 - cv.index])) < 1e-4


def test_without_a_cv_motor_table_nothing_changes(fivebar):
    _, loop = fivebar
    doc = _doc()
    del doc["cv_motor"]
    sc = _short(parse_scenario(doc, SCENARIO.parent, "x"), 0.2)
    assert sc.cv_motor is None
    run = loop.run_case(sc, sc.case("ct_exact"))
    # both joints on the controller: the CV joint is held on its nominal rate
    assert np.max(np.abs(run.dq[:, 0] - 1.5)) < 1e-3


@pytest.mark.parametrize("change,key", [
    ({"joint": "q9"}, "cv_motor.joint"),
    ({"joint": 1}, "cv_motor.joint"),
    ({"J": -1.0}, "cv_motor.J"),
    ({"k": 0.0}, "cv_motor.k"),
    ({"omega_sync": "fast"}, "cv_motor.omega_sync"),
    ({"tau_breakdown": -1.0}, "cv_motor.tau_breakdown"),
    ({"slip": 0.1}, "cv_motor.slip"),
    ({"phase_lock": 1}, "cv_motor.phase_lock"),
    ({"joint": "q2"}, "cv_motor.phase_lock"),  # q2's nominal motion is sines
])
def test_bad_cv_motor_table_is_refused_naming_the_key(change, key):
    doc = _doc()
    doc["cv_motor"].update(change)
    with pytest.raises(InvalidScenarioError, match=key.replace(".", r"\.")):
        parse_scenario(doc, SCENARIO.parent, "x")


def test_cli_unknown_cv_joint_exits_2_naming_the_key(env, tmp_path):
    bad = tmp_path / "bad.toml"
    text = SCENARIO.read_text().replace('joint = "q1"', 'joint = "q7"')
    bad.write_text(text.replace('"../../params/', f'"{REPO / "params"}/'))
    p = env.paths
    r = subprocess.run([sys.executable, "-m", "hmgen.sim", "run", str(bad), "--out", str(tmp_path / "out"), "--lib",
                        str(p.lib), "--hmsim", str(p.hmsim), "--generated", str(p.generated), "--stamp",
                        str(p.stamp)], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "cv_motor.joint" in r.stderr and "q7" in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "out").exists()
