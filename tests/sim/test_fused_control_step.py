"""The C loop runs a control period as one fused library call
(<p>_control_step_<law>) only where the plant is exactly the controller's
model, and there it gives the separate calls' trajectory to round-off."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from hmgen.sim.cloop import Loop
from hmgen.sim.scenario import parse_scenario
from tests.scenario_text import paper_doc

HORIZON = 0.3


@pytest.fixture(scope="module")
def loop(env):
    return Loop(env.paths.hmsim, env.paths.generated)


def _scenario(tmp_path, model: str):
    """paper.toml cut to HORIZON, with one sampled case per law on ``model``."""
    doc = paper_doc()
    doc["simulation"]["horizon"] = HORIZON
    by = {c["name"]: c for c in doc["case"]}
    cases = []
    for law, src in (("ct", "ct_estimated"), ("smc", "smc_estimated_boundary_layer"), ("smcsgn", "smc_estimated"),
                     ("sl", "adaptive_estimated")):
        c = copy.deepcopy(by[src])
        c["name"], c["model"] = f"{law}_{model}", model
        cases.append(c)
    doc["case"] = cases
    return parse_scenario(doc, tmp_path, f"fused-{model}")


def _runs(loop, sc, name):
    case = sc.case(name)
    return loop.run_case(sc, case, integrator="rk4"), loop.run_case(sc, case, integrator="rk4-separate")


@pytest.mark.parametrize("name", ["ct_true", "smc_true", "smcsgn_true", "sl_true"])
def test_fused_period_equals_the_separate_calls_to_roundoff(loop, tmp_path, name):
    fused, separate = _runs(loop, _scenario(tmp_path, "true"), name)
    assert fused.complete and separate.complete
    scale = np.max(np.abs(separate.x), axis=0)
    err = np.max(np.abs(fused.x - separate.x), axis=0) / scale
    # 3000 periods of a stable closed loop: round-off, not a method error
    assert np.all(err <= 1e-10), err
    tau_scale = np.max(np.abs(separate.tau))
    assert np.max(np.abs(fused.tau - separate.tau)) <= 1e-8 * tau_scale
    # the fused calls ran: the two paths round differently somewhere
    assert not np.array_equal(fused.x, separate.x), "the fused path was not taken for a matched model"


@pytest.mark.parametrize("name", ["ct_estimated", "smc_estimated"])
def test_a_model_that_is_not_the_plant_takes_the_separate_calls(loop, tmp_path, name):
    fused, separate = _runs(loop, _scenario(tmp_path, "estimated"), name)
    assert np.array_equal(fused.x, separate.x) and np.array_equal(fused.tau, separate.tau)


def test_substeps_take_the_separate_calls(loop, tmp_path):
    sc = dataclasses.replace(_scenario(tmp_path, "true"), substeps=2)
    fused, separate = _runs(loop, sc, "ct_true")
    assert np.array_equal(fused.x, separate.x)
