"""A case that faults ends as a case (exit 3, partial output marked incomplete)
on every mechanism, one-joint ones included (issue 26, item 1)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hmgen.codegen import cbuild
from hmgen.runtime.errors import SimulationFault
from tests.sim.scenario_copy import REPO, SCENARIO_OF, gated, scenario_text

MECHANISMS = sorted(cbuild.mechanisms())


def _hmgen(*args):
    return subprocess.run([sys.executable, "-m", "hmgen", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, timeout=300)


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_faulting_case_exits_3_with_partial_output_marked_incomplete(mechanism, sim_env, tmp_path):
    # An initial velocity offset of 1e6 rad/s drives every plant off its
    # workspace (or to a non-finite state) within a few steps.
    scenario = SCENARIO_OF[mechanism]
    text = scenario_text(scenario, horizon="0.01")
    nq = len(text.split("q_offset = [", 1)[1].split("]", 1)[0].split(","))
    text = text.replace("dq_offset = [" + text.split("dq_offset = [", 1)[1].split("]", 1)[0] + "]",
                        "dq_offset = [" + ", ".join(["1e6"] * nq) + "]", 1)
    path = tmp_path / f"{scenario}.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    p = gated(sim_env, mechanism)
    r = _hmgen("sim", "run", path, "--out", out, "--no-figures", "--lib", p.lib, "--hmsim", p.hmsim,
               "--generated", p.generated, "--stamp", p.stamp)
    assert r.returncode == 3, r.stdout + r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    err = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(err) == 1 and "incomplete" in err[0], r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["complete"] is False
    assert any(c["complete"] is False for c in m["cases"].values())
    assert (out / "trajectories.npz").stat().st_size > 0


@pytest.mark.parametrize("state", [[], [0.1, 2.0], [0.1, 0.2, 3.0, 4.0], [1, 2, 3, 4, 5, 6, 7, 8]])
def test_simulation_fault_message_formats_a_state_of_any_length(state):
    f = SimulationFault(-4, "non-finite state", 0.5, 5000, state)
    text = str(f)
    assert "t=0.5 s" in text and "step 5000" in text
    for x in state:
        assert f"{float(x):.6g}" in text
    assert ("q=(" in text) == bool(state)


def test_simulation_fault_names_the_unit_of_a_slider():
    text = str(SimulationFault(-4, "x", 0.1, 1, [0.2, 0.003, 1.0, 0.5], units=["rad", "m"]))
    assert "0.003 m" in text and "0.5 m/s" in text and "0.2 rad" in text


def test_rms_of_a_run_that_blew_up_is_finite_not_an_overflow():
    import numpy as np

    from hmgen.sim.metrics import rms

    a = np.array([[1e200, 3.0], [-1e200, 4.0]])
    with np.errstate(over="raise"):
        got = rms(a)
    assert got[0] == pytest.approx(1e200) and got[1] == pytest.approx(np.sqrt(12.5))
