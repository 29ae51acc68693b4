"""modelDescription.xml: valid for FMPy, and every name, unit and order the meta's."""

from __future__ import annotations

import json

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.validation import validate_fmu  # noqa: E402

import hmgen  # noqa: E402
from hmgen.fmi.variables import LAWS  # noqa: E402

MECHANISMS = list(hmgen.mechanisms())
FMI3 = ("fivebar", "sevenbar")

CASES = ([(m, 2, None) for m in MECHANISMS] + [(m, 2, law) for m in MECHANISMS for law in LAWS]
         + [(m, 3, None) for m in FMI3] + [(m, 3, law) for m in FMI3 for law in LAWS])


def meta(name):
    return json.loads(hmgen.paths(name).meta.read_text())


def law_options(mechanism, law):
    """Only the paper's scenario has an adaptive case; elsewhere the test gives the gains."""
    if law != "adaptive" or mechanism == "fivebar":
        return {"controller": law}
    m = meta(mechanism)
    nq, nth = len(m["q_ind"]), len(m["theta"])
    return {"controller": law, "gains": {"P": [10.0] * nq, "KD": [0.1] * nq, "Gamma": [0.01] * nth}}


@pytest.mark.parametrize("mechanism,version,law", CASES)
def test_fmpy_validates_every_fmu(fmu, mechanism, version, law):
    path = fmu(mechanism, fmi_version=version, **(law_options(mechanism, law) if law else {}))
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion.startswith(str(version))
    assert (md.modelExchange is not None) == (law is None)
    assert md.coSimulation is not None


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_plant_variables_are_the_meta_s_in_its_order(fmu, mechanism):
    m = meta(mechanism)
    md = fmpy.read_model_description(str(fmu(mechanism)))
    var = {v.name: v for v in md.modelVariables}
    # Parameters: the meta's names, order, units and descriptions.
    params = [v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"]
    assert [v.name for v in params[:len(m["parameters"])]] == [p["name"] for p in m["parameters"]]
    for v, p in zip(params, m["parameters"]):
        assert (v.unit, v.description) == (p["unit"], p["description"])
    units = {c["name"]: c["unit"] for c in m["coordinates"]}
    derivs = [d.variable for d in md.derivatives]
    assert [d.derivative.name for d in derivs] == m["q_ind"] + [f"{q}_dot" for q in m["q_ind"]]
    for q in m["q_ind"]:
        assert var[q].unit == units[q] and var[f"tau_{q}"].causality == "input"
    for q in m["q_dep"]:
        assert var[q].causality == "output" and var[q].unit == units[q]
    point = m["output"]["point"]
    for name in (f"{point}_x", f"{point}_y", f"{point}_vx", f"{point}_vy", "singularity_measure",
                 "kinetic_energy", "potential_energy"):
        assert var[name].causality == "output"
    assert var[f"F_{point}_x"].causality == "input"
    assert var["mode"].type in ("Integer", "Int32")


@pytest.mark.parametrize("law", LAWS)
def test_controller_gains_are_the_law_s_arguments(fmu, law):
    m = meta("fivebar")
    md = fmpy.read_model_description(str(fmu("fivebar", **law_options("fivebar", law))))
    names = [v.name for v in md.modelVariables]
    fn = next(f for f in m["functions"] if f["name"] == f"fivebar_{law}")
    for a in fn["args"]:
        if a["role"] == "gain":
            labels = m["q_ind"] if a["length"] == len(m["q_ind"]) else [t["name"] for t in m["theta"]]
            assert [f"{a['name']}_{x}" for x in labels] == [n for n in names if n.startswith(a["name"] + "_")
                                                           and n.removeprefix(a["name"] + "_") in labels]
        if a["role"] == "phi":
            assert a["name"] in names
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs[:len(m["q_ind"])] == [f"tau_{q}" for q in m["q_ind"]]
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert len(inputs) == 5 * len(m["q_ind"])


def test_same_inputs_give_the_same_fmu_bytes(tmp_path, object_cache):
    from hmgen.fmi import build_fmu
    a = build_fmu("slidercrank", tmp_path / "a.fmu", cache_dir=object_cache)
    b = build_fmu("slidercrank", tmp_path / "b.fmu", cache_dir=object_cache)
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("version", [2, 3])
def test_projected_adaptive_controller_has_both_bounds_per_base_parameter(fmu, version):
    """The paper's projected case: theta_min_<theta>, theta_max_<theta> in
    the meta's base-parameter order, with the case's values; FMPy validates
    it.  The unprojected adaptive FMU has neither."""
    m = meta("fivebar")
    theta = [t["name"] for t in m["theta"]]
    case = hmgen.load_scenario(hmgen.scenario_path("paper")).case("adaptive_estimated_projected")
    path = fmu("fivebar", scenario="paper", controller="adaptive", case=case.name, fmi_version=version)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    var = {v.name: v for v in md.modelVariables}
    names = [v.name for v in md.modelVariables]
    for key in ("theta_min", "theta_max"):
        assert [n for n in names if n.startswith(f"{key}_")] == [f"{key}_{t}" for t in theta]
        for t, value in zip(theta, case.gains[key]):
            v = var[f"{key}_{t}"]
            assert (v.causality, v.variability) == ("parameter", "fixed")
            assert float(v.start) == value
    plain = fmpy.read_model_description(str(fmu("fivebar", controller="adaptive", fmi_version=version)))
    assert not any(v.name.startswith(("theta_min_", "theta_max_")) for v in plain.modelVariables)
