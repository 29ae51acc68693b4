"""Outputs that survive faults: refusals before simulating, write failures, umask, CSV, hashes."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import stat
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

import hmgen.sim.run as simrun
from tests.scenario_text import paper_text
from hmgen.sim.cloop import REPO
from hmgen.runtime.errors import InsufficientMemoryError, OutputDirectoryError, OutputWriteError
from hmgen.sim.run import check_memory, memory_needed, run
from hmgen.sim.scenario import load_scenario

QUIET = dict(log=lambda *a: None)


def _scenario(tmp_path, horizon=0.05, **edits):
    text = paper_text(horizon=horizon)
    text = text[: text.index("\n[study]")]  # no sweep: fast
    for old, new in edits.items():
        text = text.replace(old, new)
    p = tmp_path / "scn.toml"
    p.write_text(text)
    return p


def _one_case(tmp_path):
    """The paper scenario cut to its first case (figures for one case are quick)."""
    p = _scenario(tmp_path)
    text = p.read_text()
    first = text.index("\n[[case]]\n")
    p.write_text(text[: text.index("\n[[case]]\n", first + 1)])
    return p


def _cli(env, scenario, out, *extra):
    p = env.paths
    cmd = [sys.executable, "-m", "hmgen.sim", "run", str(scenario), "--out", str(out), "--lib", str(p.lib),
           "--hmsim", str(p.hmsim), "--generated", str(p.generated), "--stamp", str(p.stamp), *extra]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)


def _one_error_line(r, *words):
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("error: "), r.stderr
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout
    for w in words:
        assert w in r.stderr, r.stderr
    # refused before simulating: no case was run
    assert "ms  ok" not in r.stdout, r.stdout


def test_blocked_out_is_refused_before_simulating(env, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    r = _cli(env, _scenario(tmp_path), blocker / "out")
    assert r.returncode == 2
    _one_error_line(r, "--out", str(blocker))


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_out_is_refused_before_simulating(env, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        r = _cli(env, _scenario(tmp_path), ro / "out")
    finally:
        ro.chmod(0o755)
    assert r.returncode == 2
    _one_error_line(r, "--out", "cannot write")


def test_unwritable_out_is_refused_before_any_case_runs(env, tmp_path, monkeypatch):
    """A permission error on the staging folder (what a read-only --out gives a
    non-root user) stops the run before the loop is even loaded."""
    def refuse(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied")

    def must_not_run(*a, **k):
        raise AssertionError("simulated although --out is unwritable")

    monkeypatch.setattr("hmgen.sim.output.tempfile.mkdtemp", refuse)
    monkeypatch.setattr(simrun, "simulate", must_not_run)
    with pytest.raises(OutputDirectoryError, match="Permission denied"):
        run(_scenario(tmp_path), tmp_path / "out", env.paths, figs=False, **QUIET)
    assert not (tmp_path / "out").exists()


def test_full_disk_keeps_the_previous_run_and_claims_nothing(env, tmp_path, monkeypatch):
    out = tmp_path / "out"
    scn = _scenario(tmp_path)
    run(scn, out, env.paths, figs=False, **QUIET)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert json.loads(before["metrics.json"])["complete"] is True

    real = simrun.write_text

    def full_disk(path, text):
        if str(path).endswith("report.md"):
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, text)

    monkeypatch.setattr(simrun, "write_text", full_disk)
    scn2 = _scenario(tmp_path, horizon=0.02)
    with pytest.raises(OutputWriteError, match="No space left on device") as ei:
        run(scn2, out, env.paths, figs=False, **QUIET)
    assert "report.md" in str(ei.value)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before, "the previous run was touched"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "scn.toml"], "staging folder left behind"
    # A first run that fails leaves no folder at all.
    with pytest.raises(OutputWriteError):
        run(scn2, tmp_path / "fresh", env.paths, figs=False, **QUIET)
    assert not (tmp_path / "fresh").exists()


def test_full_disk_exits_4_with_one_line_on_stderr(env, tmp_path, monkeypatch, capsys):
    from hmgen.sim.__main__ import main

    def full_disk(path, obj):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(simrun, "write_json", full_disk)
    p = env.paths
    code = main(["run", str(_scenario(tmp_path)), "--out", str(tmp_path / "out"), "--no-figures", "--lib", str(p.lib),
                 "--hmsim", str(p.hmsim), "--generated", str(p.generated), "--stamp", str(p.stamp)])
    err = capsys.readouterr().err
    assert code == 4
    assert err.count("\n") == 1 and err.startswith("error: ") and "No space left" in err, err
    assert not (tmp_path / "out").exists()


def test_huge_horizon_is_refused_with_its_size_and_output_every(env, tmp_path):
    scn = _scenario(tmp_path, horizon=1e6)
    r = _cli(env, scn, tmp_path / "out")
    assert r.returncode == 2
    _one_error_line(r, "simulation.horizon", "output_every", "TB")
    assert not (tmp_path / "out").exists()


def test_memory_estimate_covers_what_the_loop_allocates(env, tmp_path):
    """tracemalloc sees numpy's buffers: one case's peak must be within the
    per-run share of the estimate (and not far below it)."""
    sc = load_scenario(_scenario(tmp_path, horizon=0.5))
    loop = simrun.Loop(env.paths.hmsim, env.paths.generated)
    tracemalloc.start()
    loop.run_case(sc, sc.cases[0])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    per_run = memory_needed(sc) / len(sc.cases)
    assert 0.8 * per_run < peak < 1.25 * per_run, (peak, per_run)
    with pytest.raises(InsufficientMemoryError, match="simulation.horizon"):
        check_memory(sc, available=int(memory_needed(sc) / 2))


def test_no_figures_into_a_previous_run_leaves_no_stale_figure(env, tmp_path):
    out = tmp_path / "out"
    scn = _one_case(tmp_path)
    run(scn, out, env.paths, figs=True, **QUIET)
    assert list(out.glob("*.png"))
    run(scn, out, env.paths, figs=False, **QUIET)
    assert not list(out.glob("*.png")), sorted(p.name for p in out.iterdir())


def test_foreign_out_needs_force(env, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    r = _cli(env, _scenario(tmp_path), out, "--no-figures")
    assert r.returncode == 2
    _one_error_line(r, "--force")
    assert (out / "notes.txt").read_text() == "keep me"
    r = _cli(env, _scenario(tmp_path), out, "--no-figures", "--force")
    assert r.returncode == 0, r.stderr
    assert not (out / "notes.txt").exists() and (out / "metrics.json").exists()


@pytest.mark.parametrize("mask", [0o022, 0o002])
def test_output_files_honour_the_umask(env, tmp_path, mask):
    old = os.umask(mask)
    try:
        out = tmp_path / "out"
        run(_scenario(tmp_path), out, env.paths, figs=False, csv_out=True, **QUIET)
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~mask
    for f in [*out.iterdir(), *(out / "trajectories").iterdir()]:
        want = (0o777 if f.is_dir() else 0o666) & ~mask
        assert stat.S_IMODE(f.stat().st_mode) == want, (f.name, oct(f.stat().st_mode))


def test_csv_trajectories_match_the_npz(env, tmp_path):
    out = tmp_path / "out"
    run(_scenario(tmp_path), out, env.paths, figs=False, csv_out=True, **QUIET)
    with np.load(out / "trajectories.npz") as z:
        for name in ("ct_exact", "smc_estimated"):
            path = out / "trajectories" / f"{name}.csv"
            head = path.read_text().splitlines()[0].split(",")
            assert head == ["t", "q1", "q2", "dq1", "dq2", "q1_des", "q2_des", "tau_q1", "tau_q2", "q3", "q4"]
            a = np.loadtxt(path, delimiter=",", skiprows=1)
            # 0.05 s at 1e-4 s is 501 samples; every 10th is kept
            assert a.shape == (51, 11)
            np.testing.assert_array_equal(a[:, 0], z[f"{name}.time"])
            np.testing.assert_array_equal(a[:, 1:3], z[f"{name}.q"])
            np.testing.assert_array_equal(a[:, 7:9], z[f"{name}.tau"])
            np.testing.assert_array_equal(a[:, 9], z[f"{name}.q3"])


def test_metrics_record_each_parameter_file_path_and_sha256(env, tmp_path):
    out = tmp_path / "out"
    run(_scenario(tmp_path), out, env.paths, figs=False, **QUIET)
    doc = json.loads((out / "metrics.json").read_text())
    files = doc["parameter_files"]
    assert set(files) == {"plant", "true", "estimated"}
    for f in files.values():
        assert f["sha256"] == hashlib.sha256(open(f["path"], "rb").read()).hexdigest()
    assert files["estimated"]["path"].endswith("table2.toml")


def test_unreachable_desired_path_is_reported_before_the_first_case(env, tmp_path):
    from tests.sim.test_sim_cli import short_coupler_params

    pf = short_coupler_params(tmp_path)
    scn = _scenario(tmp_path, horizon=2.0)
    text = scn.read_text().replace("dt = 1.0e-4", "dt = 1.0e-3")
    text = text.replace("amplitude = [0.6, 0.3, 0.1]", "amplitude = [0.0, 0.0, 0.0]")
    plant = next(line for line in text.splitlines() if line.startswith("plant = "))
    scn.write_text(text.replace(plant, f'plant = "{pf}"'))
    from hmgen.runtime.params import GeometryWarning

    events = []
    with pytest.warns(GeometryWarning, match="cannot close"):
        res = run(scn, tmp_path / "out", env.paths, figs=False, log=lambda s: events.append(("log", s)),
                  warn=lambda s: events.append(("warn", s)))
    first_case = next(i for i, (kind, s) in enumerate(events) if kind == "log" and "ms " in s)
    warns = [i for i, (kind, s) in enumerate(events) if kind == "warn" and "leaves the plant's workspace" in s]
    assert warns and warns[0] < first_case, events
    assert not res.complete
