"""The closed-loop benchmark reads its two cases from sim/scenarios/paper.toml
without sim (bench sits below it): that reading must be sim.scenario's, field
by field, and give the same run of the C loop, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hmgen.bench import closedloop as bench
from hmgen.sim.scenario import load_scenario


@pytest.fixture(scope="module")
def both():
    return bench.read_workload(), load_scenario(bench.SCENARIO)


def test_timing_plant_and_trajectory_are_the_scenarios(both):
    ours, sim = both
    for f in ("horizon", "dt", "substeps", "nsteps", "mode", "output_every", "q_offset", "dq_offset"):
        assert getattr(ours, f) == getattr(sim, f), f
    np.testing.assert_array_equal(ours.p_plant, sim.p_plant)
    for f in ("offset", "rate", "amplitude", "omega", "phase"):
        assert getattr(ours.trajectory, f) == getattr(sim.trajectory, f), f
    np.testing.assert_array_equal(ours.initial_state(), sim.initial_state())


@pytest.mark.parametrize("name", [bench.CASE, bench.SMOOTH_CASE])
def test_each_timed_case_is_the_scenarios(both, name):
    ours, sim = both[0].case(name), both[1].case(name)
    assert (ours.controller, ours.control) == (sim.controller, sim.control)
    assert ours.gains.keys() == sim.gains.keys()
    for k in ours.gains:
        np.testing.assert_array_equal(ours.gains[k], sim.gains[k], err_msg=k)
    np.testing.assert_array_equal(ours.p_model, sim.p_model)


def test_a_scenario_without_the_timed_case_is_refused_naming_it(tmp_path):
    text = bench.SCENARIO.read_text(encoding="utf-8").replace('name = "smc_estimated"\n', 'name = "renamed"\n')
    bad = tmp_path / "paper.toml"
    bad.write_text(text.replace('"../../params/', f'"{bench.REPO / "params"}/'), encoding="utf-8")
    with pytest.raises(bench.InvalidScenarioError, match="case 'smc_estimated'"):
        bench.read_workload(bad)


@pytest.mark.needs_cc
def test_the_benchmarks_run_is_sims_run_bit_for_bit(both):
    ours, sim = both
    short = 0.05
    ours = dataclasses.replace(ours, horizon=short, nsteps=int(round(short / ours.dt)))
    sim = dataclasses.replace(sim, horizon=short, nsteps=int(round(short / sim.dt)))
    loop = bench._loop()
    for name in (bench.CASE, bench.SMOOTH_CASE):
        a, b = loop.run_case(ours, ours.case(name)), loop.run_case(sim, sim.case(name))
        assert a.complete and b.complete
        for f in ("t", "x", "xdes", "tau"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f"{name}: {f}")
