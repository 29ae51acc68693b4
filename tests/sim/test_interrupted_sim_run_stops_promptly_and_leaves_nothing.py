"""Ctrl-C during ``hmgen sim run`` stops it within a second even in the
middle of a long case (the C loop runs one case per ctypes call), exits 130
with one line on stderr and no traceback, and leaves no --out and no
``.OUT.partial-*`` folder; SIGTERM likewise (exit 143).  Running the case
so that it can be interrupted changes none of its numbers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from hmgen.sim.cloop import REPO, Loop
from hmgen.sim.scenario import load_scenario
from tests.scenario_text import paper_text


def long_scenario(tmp_path, horizon: float = 60.0, substeps: int = 200):
    """paper.toml's first case alone, at 1 kHz with 200 RK4 substeps: one
    ctypes call of several seconds (about 0.17 s of wall time per second of
    horizon here), with little memory."""
    text = paper_text()
    text = text[: text.index("\n[study]")]
    head, rest = text.split("\n[[case]]", 1)
    text = head + "\n[[case]]" + rest.split("\n[[case]]")[0]
    for old, new in (("horizon = 10.0 ", f"horizon = {horizon!r} "), ("dt = 1.0e-4 ", "dt = 1.0e-3 "),
                     ("substeps = 1 ", f"substeps = {substeps} ")):
        assert old in text, f"paper.toml layout changed: {old!r}"
        text = text.replace(old, new)
    path = tmp_path / "long.toml"
    path.write_text(text)
    return path


def _start(env, scenario, out):
    p = env.paths
    cmd = [sys.executable, "-u", "-m", "hmgen.sim", "run", str(scenario), "--out", str(out), "--no-figures",
           "--lib", str(p.lib), "--hmsim", str(p.hmsim), "--generated", str(p.generated), "--stamp", str(p.stamp)]
    # A pytest-xdist worker runs with SIGINT ignored, and an ignored signal is
    # inherited: give the child the default disposition a terminal gives it.
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for_the_case(proc):
    """Read stdout up to the line printed just before the cases run."""
    line = ""
    deadline = time.monotonic() + 120
    while "steps of" not in line:
        line = proc.stdout.readline()
        assert line or proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline
    return line


@pytest.mark.parametrize("sig, code, word", [(signal.SIGINT, 130, "interrupted"),
                                             (signal.SIGTERM, 143, "terminated")])
def test_a_signal_mid_case_stops_within_a_second_and_leaves_nothing(env, tmp_path, sig, code, word):
    out = tmp_path / "run"
    proc = _start(env, long_scenario(tmp_path), out)
    try:
        _wait_for_the_case(proc)
        time.sleep(1.0)  # well inside the case (about 10 s)
        assert proc.poll() is None, "the case ended before the signal: lengthen the scenario"
        sent = time.monotonic()
        proc.send_signal(sig)
        rest, err = proc.communicate(timeout=30)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    assert took < 1.0, f"stopped {took:.2f} s after the signal"
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and word in lines[0], err
    assert "Traceback" not in err
    assert "wrote" not in rest
    assert not out.exists()
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".run.")], list(tmp_path.iterdir())


def test_the_case_is_bit_identical_whether_it_can_be_interrupted_or_not(env, tmp_path):
    """On the main thread the case runs in a worker thread (interruptible);
    on any other thread it is a plain call: the two give the same bits."""
    sc = load_scenario(long_scenario(tmp_path, horizon=2.0, substeps=2))
    loop = Loop(env.paths.hmsim, env.paths.generated)
    case = sc.cases[0]
    main = loop.run_case(sc, case)
    box = {}
    th = threading.Thread(target=lambda: box.setdefault("run", loop.run_case(sc, case)))
    th.start()
    th.join()
    other = box["run"]
    for k in ("t", "x", "xdes", "tau"):
        a, b = getattr(main, k), getattr(other, k)
        assert a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64)), k
