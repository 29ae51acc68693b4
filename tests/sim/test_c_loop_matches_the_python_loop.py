"""The fast C loop: the validated-model calls give the flat calls' results bit
for bit (and their faults), q_dep follows output_every by default, and the
RK2 option is a second-order method whose error against RK4 is measured."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hmgen.runtime.errors import LibraryStatusError, SimulationFault

from tests.sim.test_sim_loop import _scenario, five  # noqa: F401  (the module fixture)


def _flat_loop(fb, s, case, xdes, integrator="rk4"):
    """The sampled loop in numpy over the flat library calls, one at a time,
    with the C loop's operation order (so a bit-level difference in the C
    calls shows), reading the desired motion the C loop recorded."""
    n, nq, h = s.nsteps, fb.nq, s.dt
    g = case.gains
    x = s.initial_state()
    xs, us = [], []

    def f(x, u):
        return np.concatenate([x[nq:], fb.forward_dynamics(s.p_plant, s.mode, x[:nq], x[nq:], u)])

    for k in range(n + 1):
        d = xdes[k]
        qd, dqd, ddqd = d[:nq], d[nq:2 * nq], d[2 * nq:]
        if case.controller == "computed_torque":
            u = fb.computed_torque(case.p_model, s.mode, g["Kp"], g["Kv"], x[:nq], x[nq:], qd, dqd, ddqd)
        else:
            u = fb.sliding_mode(case.p_model, s.mode, g["P"], g["Ks"], g["phi"], x[:nq], x[nq:], qd, dqd, ddqd)
        xs.append(x.copy())
        us.append(u)
        if k == n:
            break
        k1 = f(x, u)
        if integrator == "rk2":
            x = x + h * f(x + 0.5 * h * k1, u)
            continue
        k2 = f(x + 0.5 * h * k1, u)
        k3 = f(x + 0.5 * h * k2, u)
        k4 = f(x + h * k3, u)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return np.array(xs), np.array(us)


@pytest.mark.parametrize("case,integrator", [("ct_estimated", "rk4"), ("smc_estimated", "rk4"),
                                             ("smc_estimated_boundary_layer", "rk4"), ("ct_estimated", "rk2")])
def test_model_api_loop_is_bit_identical_to_flat_calls(five, case, integrator):  # noqa: F811
    fb, loop = five
    s = _scenario(horizon=0.02)
    c = s.case(case)
    r = loop.run_case(s, c, integrator=integrator)
    x, tau = _flat_loop(fb, s, c, r.xdes, integrator)
    # sgn(s) included: equal bits, so no switch can flip.
    assert np.array_equal(r.x, x) and np.array_equal(r.tau, tau)


def _fault(loop, s, c):
    with pytest.raises(SimulationFault) as exc:
        loop.run_case(s, c)
    return exc.value


def _flat_status(call):
    with pytest.raises(LibraryStatusError) as exc:
        call()
    return exc.value.status


def test_a_bad_model_fails_where_and_as_the_flat_controller_call_did(five):  # noqa: F811
    fb, loop = five
    s = _scenario(horizon=0.01)
    c = s.case("smc_estimated")
    bad = np.array(c.p_model, float)
    bad[0] = -bad[0]  # a negative link length
    f = _fault(loop, s, dataclasses.replace(c, p_model=bad))
    g = c.gains
    x0 = s.initial_state()
    qd, dqd, ddqd = s.trajectory.evaluate(0.0)
    flat = _flat_status(lambda: fb.sliding_mode(bad, s.mode, g["P"], g["Ks"], g["phi"], x0[:2], x0[2:], qd, dqd, ddqd))
    assert (f.status, f.source, f.step, f.nrows) == (flat, "controller", 0, 0)


def test_a_bad_plant_fails_where_and_as_the_flat_kinematics_call_did(five):  # noqa: F811
    fb, loop = five
    s = _scenario(horizon=0.01)
    bad = np.array(s.p_plant, float)
    bad[1] = -bad[1]
    f = _fault(loop, dataclasses.replace(s, p_plant=bad), s.case("ct_exact"))
    flat = _flat_status(lambda: fb.dependent_angles(bad, s.mode, s.initial_state()[:2]))
    # The controller's model is fine, so sample 0's q_dep is the first plant call.
    assert (f.status, f.source, f.step, f.nrows) == (flat, "kinematics (dependent coordinates)", 0, 0)


def test_a_bad_mode_fails_as_the_flat_call_did(five):  # noqa: F811
    fb, loop = five
    s = dataclasses.replace(_scenario(horizon=0.01), mode=3)
    f = _fault(loop, s, s.case("ct_exact"))
    flat = _flat_status(lambda: fb.dependent_angles(s.p_plant, 3, s.initial_state()[:2]))
    assert (f.status, f.source, f.step) == (flat, "controller", 0)


def test_q_dep_is_recorded_at_output_every_by_default(five):  # noqa: F811
    _, loop = five
    s = _scenario(horizon=0.0503, output_every=10)
    c = s.case("ct_estimated")
    r = loop.run_case(s, c)
    full = loop.run_case(s, c, qdep_every=1)
    assert list(np.flatnonzero(r.qdep_recorded)) == sorted(set(range(0, s.nsteps + 1, 10)) | {s.nsteps})
    assert np.array_equal(r.qdep[r.qdep_recorded], full.qdep[r.qdep_recorded])
    assert np.array_equal(r.x, full.x) and np.array_equal(r.tau, full.tau)


def test_rk2_error_against_rk4_falls_as_h_squared(five):  # noqa: F811
    _, loop = five
    c = "ct_estimated"  # a smooth law, so the order shows (sgn(s) would not)
    errs = []
    for sub in (1, 2, 4):
        s = _scenario(horizon=0.05, dt=4e-4, substeps=sub)
        ref = loop.run_case(s, s.case(c))
        rk2 = loop.run_case(s, s.case(c), integrator="rk2")
        errs.append(float(np.max(np.abs(rk2.x[:, :2] - ref.x[:, :2]))))
    assert errs[2] > 0.0
    for a, b in zip(errs, errs[1:]):
        assert 3.0 < a / b < 5.0, errs


def test_unknown_integrator_is_refused(five):  # noqa: F811
    _, loop = five
    s = _scenario(horizon=0.01)
    with pytest.raises(ValueError, match="integrator"):
        loop.run_case(s, s.case("ct_exact"), integrator="euler")
