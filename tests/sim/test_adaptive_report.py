"""What the outputs say about an adaptive case: the per-tenth rms error, the
path's excitation (a joint turning at constant speed cannot teach its own
inertia), the metrics, figures and report section - and nothing of it for a
scenario without an adaptive case."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from hmgen.sim import adaptive
from hmgen.runtime.binding import Library
from hmgen.sim.run import run
from hmgen.sim.scenario import Trajectory, load_scenario
from tests.scenario_text import paper_text

QUIET = {"log": lambda *a, **k: None}


def test_windowed_rms_of_a_step_signal():
    t = np.arange(0, 1000) * 1e-3          # 0 .. 0.999 s
    e = np.where(t < 0.5, 2.0, 0.5)[:, None] * np.array([1.0, -3.0])
    w = adaptive.windowed_rms(t, e, 1.0, windows=4)
    np.testing.assert_allclose(w, [[2.0, 6.0], [2.0, 6.0], [0.5, 1.5], [0.5, 1.5]], rtol=1e-15)
    assert adaptive.windowed_rms(t[:100], e[:100], 1.0, windows=4)[1:] == [None, None, None]


def test_a_joint_turning_at_constant_speed_does_not_excite_its_own_inertia(env, tmp_path):
    p = tmp_path / "paper.toml"
    p.write_text(paper_text(horizon=0.01))
    s = load_scenario(p)
    fb = Library(env.verified.lib, env.verified.meta)
    case = s.case("adaptive_estimated")
    ex = adaptive.excitation(fb, s, case, n=201)
    # q1_des = pi/8 + 1.5 t: ddq1_des = 0, and J1 multiplies only ddq1 in the torque.
    assert ex["not_excited"] == ["J1_grouped"]
    assert ex["diagonal_rates"][0] == 0.0 and min(ex["diagonal_rates"][1:]) > 0.0
    assert ex["path_period"] == pytest.approx(2 * np.pi / 1.5)
    W = np.array(ex["W"])
    np.testing.assert_allclose(W, W.T, rtol=0, atol=1e-12 * np.max(np.abs(W)))
    assert np.min(np.linalg.eigvalsh(W)) > -1e-12 * np.max(np.abs(W))
    tr = s.trajectory
    wobble = Trajectory(tr.offset, tr.rate, ((0.2,), *tr.amplitude[1:]), ((3.0,), *tr.omega[1:]),
                        ((0.0,), *tr.phase[1:]))
    ex2 = adaptive.excitation(fb, replace(s, trajectory=wobble), case, n=201)
    assert ex2["not_excited"] == [] and ex2["diagonal_rates"][0] > 0.0


@pytest.mark.slow  # a whole paper run with figures
def test_outputs_of_a_short_paper_run_describe_the_adaptive_cases(env, tmp_path):
    p = tmp_path / "paper.toml"
    text = paper_text(horizon=0.2)
    p.write_text(text[: text.index("\n[study]")] + text[text.index("\n[report]"):])
    out = tmp_path / "out"
    res = run(p, out, env.paths, **QUIET)
    doc = json.loads((out / "metrics.json").read_text())
    ad = {n for n, m in doc["cases"].items() if "adaptive" in m}
    assert ad == {c.name for c in res.scenario.cases if c.controller == "adaptive"} and ad
    fb = Library(env.verified.lib, env.verified.meta)
    truth = fb.base_parameters(res.scenario.p_plant)
    rec = doc["cases"]["adaptive_estimated"]["adaptive"]
    np.testing.assert_allclose(rec["theta_true"], truth, rtol=1e-11)
    r = res.runs["adaptive_estimated"]
    np.testing.assert_allclose(rec["theta_hat_final"], r.theta_hat[-1], rtol=1e-11)
    np.testing.assert_allclose(rec["relative_error_final"], (r.theta_hat[-1] - truth) / np.abs(truth), rtol=1e-10)
    frozen = doc["cases"]["sl_estimated_frozen"]["adaptive"]
    assert frozen["theta_hat_final"] == frozen["theta_hat0"]
    with np.load(out / "trajectories.npz") as z:
        every = int(z["output_every"])
        np.testing.assert_array_equal(z["adaptive_estimated.theta_hat"], r.theta_hat[::every])
        assert "ct_exact.theta_hat" not in z.files
    for f in ("fig6_adaptive.png", "fig7_theta_hat.png"):
        assert (out / f).stat().st_size > 10_000
    text = (out / "report.md").read_text()
    section = text[text.index("## Adaptive control (Slotine-Li)"):]
    assert "**Persistent excitation.**" in section and "J1_grouped is zero at every point" in section
    assert "**What adaptation adds**" in section and "`sl_estimated_frozen`" in section


def test_a_scenario_without_adaptive_cases_has_no_adaptive_outputs(env, tmp_path):
    p = tmp_path / "paper.toml"
    text = paper_text(horizon=0.02)
    head, rest = text.split('[[case]]\nname = "sl_estimated_frozen"', 1)
    p.write_text(head + rest[rest.index("\n[study]"):])
    out = tmp_path / "out"
    res = run(p, out, env.paths, figs=True, **QUIET)
    assert all(c.controller != "adaptive" for c in res.scenario.cases)
    doc = json.loads((out / "metrics.json").read_text())
    assert not any("adaptive" in m for m in doc["cases"].values())
    assert "Adaptive" not in (out / "report.md").read_text()
    assert not (out / "fig6_adaptive.png").exists() and not (out / "fig7_theta_hat.png").exists()
