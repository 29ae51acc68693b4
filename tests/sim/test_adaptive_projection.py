"""Projection of the adaptive law's estimate onto [theta_min, theta_max]
(applied by hmsim, not by the generated law): the estimate never leaves
the box, the Lyapunov function still does not rise in continuous time while
the plant's theta is inside, and the box is what keeps the sampled law
alive when it starts off the path."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from hmgen.runtime.binding import Library
from hmgen.sim.cloop import Loop
from hmgen.runtime.errors import InvalidScenarioError
from hmgen.sim.scenario import parse_scenario
from tests.scenario_text import paper_doc


@pytest.fixture(scope="module")
def five(env):
    v = env.verified
    return Library(v.lib, v.meta), Loop(env.paths.hmsim, env.paths.generated)


def _off_path(tmp_path, horizon, dt=1e-4):
    doc = paper_doc()
    doc["simulation"]["horizon"] = horizon
    doc["simulation"]["dt"] = dt
    doc["initial"]["q_offset"] = [0.02, -0.03]
    doc["initial"]["dq_offset"] = [0.1, 0.2]
    return parse_scenario(doc, tmp_path, "off-path")


def _boxed(case, lo, hi):
    return replace(case, gains={**case.gains, "theta_min": tuple(lo), "theta_max": tuple(hi)})


def _box(theta0, width):
    a, b = theta0 * (1 - width), theta0 * (1 + width)
    return np.minimum(a, b), np.maximum(a, b)


def test_box_keeps_the_sampled_law_from_diverging_off_the_path(five, tmp_path):
    fb, loop = five
    s = _off_path(tmp_path, 1.0)
    case = s.case("adaptive_estimated")
    free = loop.run_case(s, case, raise_on_fault=False)
    assert not free.complete  # the unbounded per-sample update overshoots (see paper.toml)
    lo, hi = _box(fb.base_parameters(case.p_model), 0.5)
    r = loop.run_case(s, _boxed(case, lo, hi))
    assert r.complete
    assert np.all(r.theta_hat >= lo) and np.all(r.theta_hat <= hi)
    assert np.any(r.theta_hat == lo) or np.any(r.theta_hat == hi)  # the box was used
    last = np.sqrt(np.mean(r.error[r.t >= 0.9] ** 2, axis=0))
    assert np.all(last < 1e-3), last  # rad: within 1 mrad a second after a 20-30 mrad start


def test_projected_lyapunov_function_is_non_increasing_in_continuous_mode(five, tmp_path):
    fb, loop = five
    s = _off_path(tmp_path, 0.1, dt=2e-5)
    case = s.case("adaptive_estimated_continuous")
    theta = fb.base_parameters(s.p_plant)
    lo, hi = _box(fb.base_parameters(case.p_model), 0.5)
    assert np.all((lo < theta) & (theta < hi))
    r = loop.run_case(s, _boxed(case, lo, hi))
    assert np.all(r.theta_hat >= lo) and np.all(r.theta_hat <= hi)
    assert np.any(r.theta_hat == lo) or np.any(r.theta_hat == hi)
    g = case.gains
    nq = r.nq
    sv = (r.dq - r.xdes[:, nq:2 * nq]) + np.asarray(g["P"]) * (r.q - r.q_des)
    V = np.array([0.5 * sv[k] @ fb.mass_matrix(s.p_plant, s.mode, r.q[k]) @ sv[k] for k in range(len(r.t))])
    V += 0.5 * np.sum((r.theta_hat - theta) ** 2 / np.asarray(g["Gamma"]), axis=1)
    assert np.max(np.diff(V)) <= 1e-9 * V[0], (np.max(np.diff(V)), V[0])
    assert V[-1] < V[0]


def test_initial_estimate_outside_the_box_is_refused_naming_it(five, tmp_path):
    fb, loop = five
    s = _off_path(tmp_path, 0.01)
    case = s.case("adaptive_estimated")
    th0 = fb.base_parameters(case.p_model)
    lo, hi = _box(th0, 0.1)
    lo[3] = th0[3] * 1.01
    with pytest.raises(ValueError, match=r"theta_hat0\[3\].*outside its projection box"):
        loop.run_case(s, _boxed(case, lo, np.maximum(hi, lo)))


@pytest.mark.parametrize("edit, key", [
    (lambda a, c: a.pop("theta_max"), "controller.adaptive.theta_max: missing"),
    (lambda a, c: a.__setitem__("theta_max", [-2.0] * 7), r"controller.adaptive.theta_max\[0\]: must be >="),
    (lambda a, c: a.__setitem__("theta_min", [0.0] * 3), "controller.adaptive.theta_min: wrong length"),
    (lambda a, c: c[0].__setitem__("theta_min", [0.0] * 7), r"case\[0\].theta_min: only an adaptive case"),
])
def test_box_keys_are_checked(tmp_path, edit, key):
    doc = copy.deepcopy(paper_doc())
    a = doc["controller"]["adaptive"]
    a["theta_min"], a["theta_max"] = [-1.0] * 7, [1.0] * 7
    edit(a, doc["case"])
    with pytest.raises(InvalidScenarioError, match=key):
        parse_scenario(doc, tmp_path)
