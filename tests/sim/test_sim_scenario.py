"""Scenario validation: the paper scenario loads; each broken rule names its key."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from tests.scenario_text import SCENARIO, paper_doc
from hmgen.runtime.errors import InvalidParametersError, InvalidScenarioError
from hmgen.sim.scenario import load_scenario, parse_scenario


def test_paper_scenario_matches_section_4():
    s = load_scenario(SCENARIO)
    assert s.nsteps == 100_000 and s.dt == 1e-4 and s.horizon == 10.0 and s.mode == 1
    names = [c.name for c in s.cases]
    for n in ("ct_exact", "ct_estimated", "smc_estimated", "smc_estimated_boundary_layer"):
        assert n in names
    assert s.case("ct_estimated").gains == {"Kp": (50.0, 100.0), "Kv": (10.0, 40.0)}
    smc = s.case("smc_estimated").gains
    assert smc["P"] == (100.0, 200.0) and smc["Ks"] == (2.0, 8.0) and smc["phi"] == 0.0
    assert s.case("smc_estimated_boundary_layer").gains["phi"] > 0.0
    assert s.case("ct_exact").model_path.name == "table1.toml"
    assert s.case("ct_estimated").model_path.name == "table2.toml"
    t = np.array([0.0, 0.37, 2.9])
    q, dq, ddq = s.trajectory.evaluate(t)
    pi = math.pi
    np.testing.assert_allclose(q[:, 0], pi / 8 + 1.5 * t, rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        q[:, 1], 0.6 * np.sin(0.5 * pi * t) + 0.3 * np.sin(1.5 * pi * t) + 0.1 * np.sin(3 * pi * t), atol=1e-15)
    # analytic derivatives against central differences
    h = 1e-5
    qp, dqp, _ = s.trajectory.evaluate(t + h)
    qm, dqm, _ = s.trajectory.evaluate(t - h)
    np.testing.assert_allclose(dq, (qp - qm) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(ddq, (dqp - dqm) / (2 * h), atol=1e-6)
    # start on the desired trajectory
    np.testing.assert_array_equal(s.initial_state(), np.concatenate([q[0], dq[0]]))


def _bad(edit, *words):
    doc = paper_doc()
    edit(doc)
    with pytest.raises(InvalidScenarioError) as ei:
        parse_scenario(doc, SCENARIO.parent)
    msg = str(ei.value)
    for w in words:
        assert w in msg, msg
    return msg


def test_missing_key():
    _bad(lambda d: d["simulation"].pop("dt"), "simulation.dt", "missing")


def test_missing_table():
    _bad(lambda d: d.pop("trajectory"), "trajectory", "missing")


def test_wrong_type():
    _bad(lambda d: d["simulation"].__setitem__("horizon", "10"), "simulation.horizon", "wrong type")


def test_wrong_length():
    _bad(lambda d: d["controller"]["computed_torque"].__setitem__("Kp", [50.0]),
         "controller.computed_torque.Kp", "wrong length")


def test_wrong_length_of_sine_terms():
    _bad(lambda d: d["trajectory"]["q2"].__setitem__("omega", [1.0, 2.0]), "trajectory.q2.omega", "wrong length")


def test_non_finite():
    _bad(lambda d: d["trajectory"]["q1"].__setitem__("rate", math.inf), "trajectory.q1.rate", "non-finite")


def test_non_finite_element():
    _bad(lambda d: d["controller"]["sliding_mode"].__setitem__("Ks", [2.0, math.nan]),
         "controller.sliding_mode.Ks[1]", "non-finite")


def test_negative_gain():
    _bad(lambda d: d["controller"]["computed_torque"].__setitem__("Kv", [10.0, -40.0]),
         "controller.computed_torque.Kv[1]", "negative gain")


def test_negative_boundary_layer():
    _bad(lambda d: d["controller"]["sliding_mode"].__setitem__("phi", -0.1), "controller.sliding_mode.phi", "negative")


def test_dt_not_positive():
    _bad(lambda d: d["simulation"].__setitem__("dt", 0.0), "simulation.dt", "> 0")


def test_horizon_not_positive():
    _bad(lambda d: d["simulation"].__setitem__("horizon", -1.0), "simulation.horizon", "> 0")


def test_horizon_not_a_multiple_of_dt():
    _bad(lambda d: d["simulation"].__setitem__("horizon", 1.00005), "simulation.horizon", "whole number")


def test_unknown_controller():
    _bad(lambda d: d["case"][1].__setitem__("controller", "pid"), "case[1].controller", "unknown controller")


def test_unknown_model():
    _bad(lambda d: d["case"][0].__setitem__("model", "guess"), "case[0].model", "unknown model")


def test_unknown_key():
    _bad(lambda d: d["simulation"].__setitem__("stepsize", 1e-3), "simulation.stepsize", "unknown key")


def test_bad_mode():
    _bad(lambda d: d["simulation"].__setitem__("mode", 0), "simulation.mode")


def test_boundary_layer_only_for_sliding_mode():
    _bad(lambda d: d["case"][0].__setitem__("boundary_layer", True), "case[0].boundary_layer")


def test_bad_parameter_file_is_reported_with_its_name(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("g = 9.81\n")
    doc = paper_doc()
    doc["models"]["estimated"] = str(bad)
    with pytest.raises(InvalidParametersError, match="broken.toml"):
        parse_scenario(doc, SCENARIO.parent)


def test_load_scenario_prefixes_the_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SCENARIO.read_text().replace("dt = 1.0e-4", "dt = -1.0e-4"))
    with pytest.raises(InvalidScenarioError, match=r"s\.toml: simulation\.dt"):
        load_scenario(p)


def test_parse_does_not_mutate_input():
    doc = paper_doc()
    before = copy.deepcopy(doc)
    parse_scenario(doc, SCENARIO.parent)
    assert doc == before


def test_parameter_files_can_be_overridden_per_model_key():
    """The same experiment with another parameter file: the override replaces
    exactly the named [models] entry; a key the scenario lacks is refused
    by name."""
    from pathlib import Path

    from hmgen.sim.scenario import load_scenario

    repo = Path(__file__).resolve().parents[2]
    paper = repo / "sim" / "scenarios" / "paper.toml"
    base = load_scenario(paper)
    swapped = load_scenario(paper, {"estimated": repo / "params" / "table1.toml"})
    est = [c for c in base.cases if c.model == "estimated"]
    assert est and all(not np.array_equal(c.p_model, base.p_plant) for c in est)
    for c in swapped.cases:
        if c.model == "estimated":
            assert np.array_equal(c.p_model, base.p_plant), c.name
    assert np.array_equal(swapped.p_plant, base.p_plant)
    with pytest.raises(InvalidScenarioError, match="models.estimatd"):
        load_scenario(paper, {"estimatd": repo / "params" / "table1.toml"})


def test_mechanism_and_nq_come_from_the_generated_meta():
    s = load_scenario(SCENARIO)
    assert s.mechanism == "fivebar" and s.nq == 2 and s.q_names == ("q1", "q2") and s.ndep == 2
    assert s.initial_state().shape == (2 * s.nq,)


def _meta_with(nq_names):
    import json

    from hmgen.codegen import cbuild

    meta = json.loads(cbuild.paths("fivebar").meta.read_text())
    meta["q_ind"] = list(nq_names)
    meta.setdefault("dimensions", {})["nq"] = len(nq_names)
    meta["nq"] = len(nq_names)
    return meta


def test_every_per_joint_vector_is_sized_by_the_meta_nq():
    doc = paper_doc()
    doc["trajectory"]["q5"] = {"offset": 0.0, "rate": 0.0}
    meta = _meta_with(["q1", "q2", "q5"])
    with pytest.raises(InvalidScenarioError, match=r"initial\.q_offset: wrong length: must have 3 elements, got 2"):
        parse_scenario(doc, SCENARIO.parent, meta=meta)
    doc["initial"] = {"q_offset": [0.0] * 3, "dq_offset": [0.0] * 3}
    with pytest.raises(InvalidScenarioError, match=r"controller\.computed_torque\.Kp: wrong length: must have 3"):
        parse_scenario(doc, SCENARIO.parent, meta=meta)


def test_trajectory_tables_are_named_after_the_meta_coordinates():
    with pytest.raises(InvalidScenarioError, match=r"trajectory\.q1: unknown key \(expected one of a, b\)"):
        parse_scenario(paper_doc(), SCENARIO.parent, meta=_meta_with(["a", "b"]))


def test_unknown_mechanism_is_refused_by_name():
    _bad(lambda d: d.__setitem__("mechanism", "no_such_linkage"), "mechanism", "unknown mechanism 'no_such_linkage'",
         "fivebar")


def test_case_label_and_own_gains():
    s = load_scenario(SCENARIO)
    m = s.case("ct_estimated_matched")
    P = s.case("smc_estimated").gains["P"]
    assert m.gains == {"Kp": tuple(p * p for p in P), "Kv": tuple(2 * p for p in P)}
    assert s.case("ct_estimated").gains == {"Kp": (50.0, 100.0), "Kv": (10.0, 40.0)}  # table unchanged
    assert m.label == "CT, Table 2 model, gains matched to SMC"
    assert s.eta == (0.4, 0.4)
    assert s.reproduces_paper == "yu2006"


def test_a_gain_of_the_other_controller_is_refused():
    _bad(lambda d: d["case"][0].__setitem__("P", [1.0, 1.0]), "case[0].P", "only a sliding_mode case takes P")


def test_default_label_is_the_name():
    doc = paper_doc()
    doc["case"][0].pop("label")
    assert parse_scenario(doc, SCENARIO.parent).cases[0].label == doc["case"][0]["name"]


def test_missing_parameter_file_names_its_key_and_the_folder_it_resolves_against(tmp_path):
    moved = tmp_path / "copy.toml"
    moved.write_text(SCENARIO.read_text())
    with pytest.raises(InvalidScenarioError) as ei:
        load_scenario(moved)
    msg = str(ei.value)
    assert "models.plant" in msg and "does not exist" in msg
    assert f"relative paths resolve against the scenario's folder {tmp_path.resolve()}" in msg


def test_a_replaced_parameter_file_drops_the_paper_claim_and_its_note():
    from tests.scenario_text import PARAMS

    s = load_scenario(SCENARIO, {"estimated": PARAMS / "table1.toml"})
    assert s.reproduces_paper is None and s.paper == "yu2006"
    assert "estimated" not in s.model_notes and s.model_notes["plant"] == "Table 1"
    assert s.models["estimated"].overridden and not s.models["plant"].overridden
    import hashlib

    assert s.models["estimated"].sha256 == hashlib.sha256((PARAMS / "table1.toml").read_bytes()).hexdigest()
