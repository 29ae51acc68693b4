"""``python -m hmgen.sim run``: outputs, determinism, refusal of an unverified library, faults."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from tests.scenario_text import PARAMS, paper_text
from hmgen.sim.cloop import REPO
from hmgen.runtime.errors import UnverifiedLibraryError
from hmgen.sim.run import Paths, run
from hmgen.runtime.stamp import require_verified


def _cli(env_paths, scenario, out, *extra, stamp=None):
    p = env_paths
    cmd = [sys.executable, "-m", "hmgen.sim", "run", str(scenario), "--out", str(out), "--lib", str(p.lib),
           "--hmsim", str(p.hmsim), "--generated", str(p.generated), "--stamp", str(stamp or p.stamp), *extra]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)


@pytest.fixture(scope="module")
def short_scenario(tmp_path_factory):
    p = tmp_path_factory.mktemp("scn") / "short.toml"
    p.write_text(paper_text(horizon=0.5).replace("phi_sweep = [0.0, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0]",
                                                 "phi_sweep = [0.0, 0.2]"))
    return p


def test_run_writes_every_output_and_is_bit_identical(env, short_scenario, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    ra = _cli(env.paths, short_scenario, a)
    assert ra.returncode == 0, ra.stdout + ra.stderr
    rb = _cli(env.paths, short_scenario, b, "--no-figures")
    assert rb.returncode == 0, rb.stdout + rb.stderr
    assert (a / "metrics.json").read_bytes() == (b / "metrics.json").read_bytes()
    assert (a / "metrics.csv").read_bytes() == (b / "metrics.csv").read_bytes()
    assert (a / "report.md").read_bytes() == (b / "report.md").read_bytes()
    for f in ("fig3_desired_joints.png", "fig4_computed_torque.png", "fig5_sliding_mode.png", "fig_torques.png",
              "fig_mechanism.png", "trajectories.npz", "report.md", "metrics.csv"):
        assert (a / f).stat().st_size > 0, f
    m = json.loads((a / "metrics.json").read_text())
    assert m["library_sha256"] and m["discretisation"]["dt"] == 1e-4 and m["complete"]
    for name in ("ct_exact", "ct_estimated", "smc_estimated", "smc_estimated_boundary_layer"):
        c = m["cases"][name]
        for k in ("rms_error", "max_error", "rms_torque", "max_torque", "chattering"):
            assert len(c[k]) == 2 and all(np.isfinite(c[k]))
        assert c["dt"] == 1e-4 and c["complete"]
    with np.load(a / "trajectories.npz") as z:
        n = z["ct_exact.time"].shape[0]
        for k in ("time", "q", "dq", "q_des", "tau", "q3", "q4"):
            assert z[f"smc_estimated.{k}"].shape[0] == n
        assert bool(z["ct_exact.complete"])
    assert not list(a.glob(".*.tmp")), "temporary files left behind"


def test_unverified_library_is_refused(env, short_scenario, tmp_path):
    bad = tmp_path / "verified.json"
    bad.write_text(json.dumps({"generated_sha256": "0" * 64}))
    r = _cli(env.paths, short_scenario, tmp_path / "out", stamp=bad)
    assert r.returncode == 2
    assert "unverified" in r.stderr and "make verify" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()
    with pytest.raises(UnverifiedLibraryError, match="no verification stamp"):
        require_verified(env.paths.generated, tmp_path / "missing.json")
    p = env.paths
    with pytest.raises(UnverifiedLibraryError):
        run(short_scenario, tmp_path / "out2", Paths(p.lib, p.hmsim, p.generated, bad), figs=False, log=lambda *a: None)


def test_invalid_scenario_exits_nonzero_naming_the_key(env, tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(paper_text().replace('controller = "sliding_mode"', 'controller = "fuzzy"', 1))
    r = _cli(env.paths, p, tmp_path / "out")
    assert r.returncode == 2 and "case[2].controller" in r.stderr and "unknown controller" in r.stderr
    assert r.stderr.count("\n") == 1, r.stderr


def short_coupler_params(tmp_path):
    """Table 1 with both couplers shortened to 0.2 m: at q2 = 0 the crank tips
    P1 = L1 (cos q1, sin q1) and P2 = (L5 + L2, 0) get up to L1 + L5 + L2 = 0.43 m
    apart, more than L3 + L4 = 0.4 m, so the loop cannot close there."""
    text = (PARAMS / "table1.toml").read_text()
    short = re.sub(r"(?m)^L([34]) = 0\.25\b", r"L\1 = 0.2", text)
    short = re.sub(r"(?m)^Lc([34]) = 0\.125\b", r"Lc\1 = 0.1", short)
    assert short != text, "table1.toml layout changed; update this edit"
    pf = tmp_path / "short_couplers.toml"
    pf.write_text(short)
    return pf


def test_faulting_case_writes_partial_trajectory_marked_incomplete(env, tmp_path):
    pf = short_coupler_params(tmp_path)
    text = paper_text().replace("horizon = 10.0 ", "horizon = 2.0 ").replace("dt = 1.0e-4", "dt = 1.0e-3")
    text = text.replace(f'plant = "{PARAMS}/table1.toml"', f'plant = "{pf}"')
    text = text.replace("amplitude = [0.6, 0.3, 0.1]", "amplitude = [0.0, 0.0, 0.0]")
    text = text[: text.index("\n[study]")]
    sc = tmp_path / "fault.toml"
    sc.write_text(text)
    out = tmp_path / "out"
    r = _cli(env.paths, sc, out, "--no-figures")
    assert r.returncode == 3, r.stdout + r.stderr
    assert "INCOMPLETE" in r.stdout and "simulation stopped at t=" in r.stdout
    assert "incomplete case(s)" in r.stderr
    # the desired path was found to leave the workspace before any case ran
    assert "warning: the desired trajectory leaves the plant's workspace" in r.stderr
    assert all(line.startswith(("warning: ", "error: ")) for line in r.stderr.splitlines()), r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["complete"] is False
    c = m["cases"]["ct_exact"]
    assert c["complete"] is False and 0.5 < c["fault"]["time"] < 1.3 and c["fault"]["status"] < 0
    with np.load(out / "trajectories.npz") as z:
        assert not bool(z["ct_exact.complete"])
        assert z["ct_exact.time"][-1] < 1.3
        assert np.all(np.isfinite(z["ct_exact.q"]))


def test_model_outside_an_adaptive_box_exits_2_naming_the_estimate(env, tmp_path):
    """An identified model can lie outside a scenario's projection box; that
    is the user's input, so one line on stderr and exit 2, no traceback."""
    text = (PARAMS / "table1.toml").read_text()
    big = re.sub(r"(?m)^I4 = 0\.004002\b", "I4 = 0.005002", text)  # J4 = I4 + m4 Lc4 (Lc4 - L4) rises by 1e-3
    assert big != text, "table1.toml layout changed; update this edit"
    pf = tmp_path / "heavy_link4.toml"
    pf.write_text(big)
    scn = tmp_path / "short.toml"
    scn.write_text(paper_text(horizon=0.01))
    assert "theta_min" in scn.read_text(), "the paper scenario no longer has a projected case"
    r = _cli(env.paths, scn, tmp_path / "out", "--params", f"estimated={pf}")
    assert r.returncode == 2, r.stderr
    assert "theta_hat0[6]" in r.stderr and "projection box" in r.stderr and "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1, r.stderr
