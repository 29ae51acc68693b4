"""The metrics of real simulated cases, recomputed independently.

A short run of the paper's scenario through the C loop; the expected values
come from the raw trajectory with numpy written here (the tracking error
rebuilt from the scenario's desired trajectory, not from the loop's q_des),
and from the physics of the sgn(s) law, not from sim.metrics.
"""

from __future__ import annotations

import numpy as np
import pytest

from hmgen.sim import metrics as M
from tests.scenario_text import SCENARIO, paper_doc
from hmgen.sim.cloop import Loop
from hmgen.sim.scenario import parse_scenario

HORIZON = 0.2  # s: 2001 samples at the paper's dt, long enough for sgn(s) to chatter steadily


@pytest.fixture(scope="module")
def scenario():
    doc = paper_doc()
    doc["simulation"]["horizon"] = HORIZON
    doc.pop("study", None)
    return parse_scenario(doc, SCENARIO.parent)


@pytest.fixture(scope="module")
def runs(scenario, env):
    loop = Loop(env.paths.hmsim, env.paths.generated)
    return {name: loop.run_case(scenario, scenario.case(name))
            for name in ("ct_estimated", "smc_estimated", "smc_estimated_boundary_layer")}


def _independent(scenario, run):
    """rms/max of e and tau, and mean |step| of tau, from the raw arrays."""
    n = len(run.t)
    q_des, _, _ = scenario.trajectory.evaluate(run.t)
    e = run.x[:, :2] - q_des
    tau = run.tau
    out = {"rms_error": np.linalg.norm(e, axis=0) / np.sqrt(n),
           "max_error": np.sort(np.abs(e), axis=0)[-1],
           "rms_torque": np.sqrt(np.einsum("kj,kj->j", tau, tau) / n),
           "max_torque": np.sort(np.abs(tau), axis=0)[-1]}
    steps = [[abs(tau[k + 1, j] - tau[k, j]) for k in range(n - 1)] for j in range(2)]
    out["chattering"] = np.array([sum(s) / len(s) for s in steps])
    return out


@pytest.mark.parametrize("name", ["ct_estimated", "smc_estimated", "smc_estimated_boundary_layer"])
def test_case_metrics_equal_an_independent_recomputation_from_the_trajectory(scenario, runs, name):
    run = runs[name]
    assert run.complete and len(run.t) == round(HORIZON / scenario.dt) + 1
    m = M.case_metrics(scenario, scenario.case(name), run)
    ref = _independent(scenario, run)
    for key, expected in ref.items():
        # The error's q_des is evaluated here in Python and in the loop in C: they agree to ~1e-15 rad.
        assert np.allclose(m[key], expected, rtol=1e-9, atol=1e-13), f"{name} {key}: {m[key]} vs {expected}"


def test_sgn_law_chattering_is_twice_the_switching_gain(scenario, runs):
    # sgn(s) flips nearly every sample, so each step of tau is about 2 Ks plus the
    # much smaller change of the model-based part (~1e-4 N m per step).
    m = M.case_metrics(scenario, scenario.case("smc_estimated"), runs["smc_estimated"])
    two_ks = 2 * np.array(scenario.case("smc_estimated").gains["Ks"])
    assert np.all(m["chattering"] >= 0.95 * two_ks), (m["chattering"], two_ks)
    assert np.all(m["chattering"] <= 1.02 * two_ks), (m["chattering"], two_ks)


def test_boundary_layer_and_computed_torque_do_not_chatter(scenario, runs):
    # A smooth torque changes by ~|dtau/dt| dt: far below 1e-2 N m per 1e-4 s step here.
    for name in ("ct_estimated", "smc_estimated_boundary_layer"):
        m = M.case_metrics(scenario, scenario.case(name), runs[name])
        assert np.all(np.array(m["chattering"]) < 1e-2), (name, m["chattering"])
