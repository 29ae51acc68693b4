"""``python -m hmgen.sim run ... --measured-csv FILE``: the sensors' view of one
case, in the CSV that ``python -m hmgen identify`` reads back.  Checked
against the run's own trajectories: the encoder keeps q within half a count,
on the count grid; the torque channel is the applied torque, delayed and
noisy exactly as [sensors] says."""

from __future__ import annotations

import subprocess
import sys
import tomllib

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.ident.identification.data import read_csv
from hmgen.sim.run import run

EXPERIMENT = cbuild.REPO / "sim" / "scenarios" / "identification_experiment.toml"
QUIET = {"log": lambda *a, **k: None, "figs": False}


def _experiment(tmp_path, horizon=0.6, sensors=None, extra_case=False) -> str:
    """identification_experiment.toml, shortened, with absolute paths and optional [sensors] edits."""
    text = EXPERIMENT.read_text(encoding="utf-8").replace('"../../params/', f'"{cbuild.REPO}/params/')
    text = text.replace("horizon = 20.0 ", f"horizon = {horizon!r} ")
    for key, value in (sensors or {}).items():
        lines = [ln for ln in text.splitlines() if not ln.startswith(f"{key} =")]
        i = lines.index("[sensors]")
        lines.insert(i + 1, f"{key} = {value}")
        text = "\n".join(lines) + "\n"
    if extra_case:
        text += '\n[[case]]\nname = "smc"\ncontroller = "sliding_mode"\nmodel = "true"\ncontrol = "sampled"\n'
    path = tmp_path / "experiment.toml"
    path.write_text(text)
    tomllib.loads(text)
    return path


def _cli(env, *args):
    p = env.paths
    return subprocess.run([sys.executable, "-m", "hmgen.sim", "run", *map(str, args), "--lib", str(p.lib), "--hmsim",
                           str(p.hmsim), "--generated", str(p.generated), "--stamp", str(p.stamp), "--no-figures"],
                          capture_output=True, text=True, cwd=cbuild.REPO)


def test_written_angles_are_the_simulated_ones_on_the_encoder_grid(env, tmp_path):
    scn = _experiment(tmp_path)
    csv = tmp_path / "m.csv"
    res = run(scn, tmp_path / "out", env.paths, measured_csv=csv, **QUIET)
    r = res.runs["ct_exact"]
    m = read_csv(csv, res.scenario.q_names)
    # the units come from the meta's coordinate records
    assert csv.read_text().splitlines()[0] == "t [s],q1 [rad],q2 [rad],tau1 [N m],tau2 [N m]"
    step = 2 * np.pi / 65536
    np.testing.assert_array_equal(m.t, r.t)
    assert m.q_names == ("q1", "q2") and m.tau_names == ("tau1", "tau2")
    # Within half a count of the simulated angle, on the grid, and not simply the angle itself.
    assert np.max(np.abs(m.q - r.q)) <= 0.5 * step * (1 + 1e-9)
    counts = m.q / step
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6
    assert np.max(np.abs(m.q - r.q)) > 0.25 * step
    # Torque noise of the stated sigma per joint, around the applied torque.
    noise = m.tau - r.tau
    assert_sigma = np.std(noise, axis=0) / np.array([0.02, 0.03])
    assert np.all(np.abs(assert_sigma - 1) < 0.15), assert_sigma
    assert np.all(np.abs(np.mean(noise, axis=0)) < 4 * np.array([0.02, 0.03]) / np.sqrt(len(noise)))
    assert abs(np.corrcoef(noise[:, 0], noise[:, 1])[0, 1]) < 0.15


def test_torque_channel_delay_is_whole_samples(env, tmp_path):
    scn = _experiment(tmp_path, sensors={"torque_sigma": "[0.0, 0.0]", "delay_samples": 3, "counts_per_rev": 0})
    csv = tmp_path / "m.csv"
    res = run(scn, tmp_path / "out", env.paths, measured_csv=csv, **QUIET)
    r = res.runs["ct_exact"]
    m = read_csv(csv, res.scenario.q_names)
    np.testing.assert_array_equal(m.q, r.q)
    np.testing.assert_array_equal(m.tau[3:], r.tau[:-3])
    np.testing.assert_array_equal(m.tau[:3], np.repeat(r.tau[:1], 3, axis=0))


def test_cli_writes_the_named_case_and_refuses_an_unknown_one(env, tmp_path):
    scn = _experiment(tmp_path, extra_case=True)
    csv = tmp_path / "m.csv"
    bad = _cli(env, scn, "--out", tmp_path / "o1", "--measured-csv", csv, "--measured-case", "nope")
    assert bad.returncode == 2 and "--measured-case" in bad.stderr and "'nope'" in bad.stderr
    assert "ct_exact, smc" in bad.stderr and bad.stderr.count("\n") == 1, bad.stderr
    assert not csv.exists() and not (tmp_path / "o1").exists()
    unnamed = _cli(env, scn, "--out", tmp_path / "o2", "--measured-csv", csv)
    assert unnamed.returncode == 2 and "name one with --measured-case" in unnamed.stderr
    ok = _cli(env, scn, "--out", tmp_path / "o3", "--measured-csv", csv, "--measured-case", "smc")
    assert ok.returncode == 0, ok.stderr
    m = read_csv(csv, ("q1", "q2"))
    with np.load(tmp_path / "o3" / "trajectories.npz") as z:
        every = int(z["output_every"])
        # The saved trajectory is decimated; the CSV has every sample.
        np.testing.assert_array_equal(m.t[::every], z["smc.time"])
        assert np.max(np.abs(m.q[::every] - z["smc.q"])) <= 0.5 * 2 * np.pi / 65536 * (1 + 1e-9)
        assert np.max(np.abs(m.q[::every] - z["ct_exact.q"])) > 1e-4  # not the other case


def test_measured_case_without_measured_csv_is_refused(env, tmp_path):
    r = _cli(env, _experiment(tmp_path), "--out", tmp_path / "o", "--measured-case", "ct_exact")
    assert r.returncode == 2 and "only with --measured-csv" in r.stderr


@pytest.mark.slow
def test_identify_reads_what_run_writes_and_recovers_theta(env, tmp_path):
    """The whole round trip: a 20 s simulated experiment -> CSV -> identify."""
    import json

    csv = tmp_path / "m.csv"
    scn = _experiment(tmp_path, horizon=20.0)
    res = run(scn, tmp_path / "out", env.paths, measured_csv=csv, **QUIET)
    out = tmp_path / "id"
    from hmgen.ident import identify

    rc = identify.main(["--data", str(csv), "--geometry", str(cbuild.REPO / "params" / "table1.toml"),
                        "--out", str(out)])
    assert rc == 0
    doc = json.loads((out / "identified.json").read_text())
    from hmgen.runtime.binding import Library

    fb = Library(env.verified.lib, env.verified.meta)
    truth = fb.base_parameters(res.scenario.p_plant)
    theta, std = np.array(doc["theta"], float), np.array(doc["theta_std"], float)
    assert np.all(np.abs(theta - truth) <= 5 * std + 1e-3 * np.abs(truth)), (theta, truth, std)
