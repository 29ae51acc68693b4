"""Plant FMU + controller FMU in FMPy's low-level API against hmgen's C loop.

The paper scenario's sampled cases (the projected adaptive case included:
its controller FMU carries the estimate's box) through two FMUs and
hmgen.fmi.master, against
``hmsim`` (hmgen's own C loop, sim/csrc/hmsim.c) and against the metrics
``hmgen sim run paper`` writes.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("fmpy")

import hmgen  # noqa: E402
from hmgen.fmi.master import closed_loop  # noqa: E402
from hmgen.sim.cloop import Run  # noqa: E402
from hmgen.sim.metrics import run_statistics  # noqa: E402
from tests.approx import assert_approx  # noqa: E402

SCENARIO = hmgen.load_scenario(hmgen.scenario_path("paper"))
CASES = [c for c in SCENARIO.cases if c.control == "sampled"]
METRICS = ("rms_error", "rms_torque", "chattering", "max_error")


def through_fmus(fmu, case, horizon):
    plant = fmu("fivebar", scenario="paper")
    ctrl = fmu("fivebar", scenario="paper", controller=case.controller, case=case.name)
    n = int(round(horizon / SCENARIO.dt))
    return closed_loop(plant, ctrl, SCENARIO.q_names, SCENARIO.trajectory.evaluate, SCENARIO.dt, n)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_fmu_loop_reproduces_the_c_loop_sample_by_sample(fmu, case):
    horizon = 0.5
    trace = through_fmus(fmu, case, horizon)
    assert trace.complete, trace.message
    short = dataclasses.replace(SCENARIO, horizon=horizon, nsteps=int(round(horizon / SCENARIO.dt)))
    run = hmgen.open_loop(mechanism="fivebar").run_case(short, case)
    assert_approx(trace.x, run.x, rtol=0.0, atol=1e-12, what=f"{case.name}: q, dq")
    assert_approx(trace.tau, run.tau, rtol=0.0, atol=1e-9, scale=1.0, what=f"{case.name}: tau [N m]")
    if case.controller == "adaptive":
        assert_approx(trace.theta_hat, run.theta_hat, rtol=0.0, atol=1e-12, scale=1.0,
                      what=f"{case.name}: theta_hat")
    if case.gains.get("theta_min") is not None:
        # The box is reached within the horizon, so the projection is exercised.
        lo, hi = np.asarray(case.gains["theta_min"]), np.asarray(case.gains["theta_max"])
        assert np.all((lo <= trace.theta_hat) & (trace.theta_hat <= hi))
        assert np.any((trace.theta_hat == lo) | (trace.theta_hat == hi))


@pytest.fixture(scope="module")
def paper_metrics(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    r = subprocess.run([sys.executable, "-m", "hmgen", "sim", "run", "paper", "--out", str(out), "--no-figures"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads((out / "metrics.json").read_text())["cases"]


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_fmu_loop_reproduces_the_paper_metrics_within_one_percent(fmu, paper_metrics, case):
    trace = through_fmus(fmu, case, SCENARIO.horizon)
    assert trace.complete, trace.message
    nq = len(SCENARIO.q_names)
    run = Run(case=case.name, t=trace.t, x=trace.x, xdes=trace.xdes, tau=trace.tau,
              qdep=np.full((len(trace.t), SCENARIO.ndep), np.nan), complete=True)
    ours = run_statistics(run)
    theirs = paper_metrics[case.name]
    for m in METRICS:
        a, b = np.asarray(ours[m]), np.asarray(theirs[m])
        assert a.shape == (nq,)
        rel = np.abs(a - b) / np.abs(b)
        assert np.all(rel <= 0.01), f"{case.name} {m}: FMUs {a}, hmgen sim run paper {b}, relative {rel}"
