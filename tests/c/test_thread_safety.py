"""The library is documented as safe to call from several threads at once:
no global mutable state.  Two checks:

* a pthread program (tests/fuzz/threads.c) evaluates every exported function
  from 4 threads and compares bits with a serial pass; built plain and, when
  the compiler has it, under ThreadSanitizer;
* Python threads through runtime.binding (ctypes releases the GIL during the
  call, so the C code runs concurrently) must give bit-identical arrays and
  identical exceptions to serial calls.
"""

from __future__ import annotations

import os
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

from hmgen.runtime import errors
from tests.harness_build import build

REPO = Path(__file__).resolve().parents[2]
THREADS_C = REPO / "tests" / "fuzz" / "threads.c"


# The ThreadSanitizer build costs about 20 s; `make test-slow` runs it.
@pytest.mark.parametrize("variant", ["plain", pytest.param("tsan", marks=pytest.mark.slow)])
def test_pthreads_bit_identical_to_serial(tmp_path, variant):
    flags = ("strict", "tsan") if variant == "tsan" else ("strict",)
    exe = build(THREADS_C, tmp_path / f"threads_{variant}", flags=flags, extra=["-pthread"])
    env = dict(os.environ, TSAN_OPTIONS="halt_on_error=1")
    r = subprocess.run([str(exe), "4", "5" if variant == "tsan" else "20"], capture_output=True, text=True,
                       env=env, timeout=300)
    report = r.stdout + r.stderr
    assert "WARNING: ThreadSanitizer" not in report, report
    assert r.returncode == 0, report
    assert " 0 mismatches" in r.stdout, report


def _workload(fb, seed: int):
    """[(name, args)] over valid, non-assembling and invalid inputs."""
    rng = np.random.default_rng(seed)
    from tests import fivebar_analytic as R

    p_short = R.TABLE1.copy()
    p_short[2] = p_short[3] = 0.2  # loop does not close everywhere
    calls = []
    for k in range(60):
        p = p_short if k % 3 == 0 else R.TABLE1
        mode = 1 if k % 2 else -1
        q, dq, ddq = rng.uniform(-3.2, 3.2, 2), rng.uniform(-8, 8, 2), rng.uniform(-40, 40, 2)
        gains = rng.uniform(0, 50, 2)
        if k % 11 == 5:
            q = np.array([np.nan, 0.0])
        calls += [("dependent_angles", (p, mode, q)), ("mass_matrix", (p, mode, q)),
                  ("coriolis_matrix", (p, mode, q, dq)), ("gravity_vector", (p, mode, q)),
                  ("mass_matrix_dot", (p, mode, q, dq)), ("inverse_dynamics", (p, mode, q, dq, ddq)),
                  ("forward_dynamics", (p, mode, q, dq, ddq)), ("energy", (p, mode, q, dq)),
                  ("base_parameters", (p,)), ("regressor", (p, mode, q, dq, ddq)),
                  ("computed_torque", (p, mode, gains, gains, q, dq, q + 0.1, dq, ddq)),
                  ("sliding_mode", (p, mode, gains, gains, 0.05, q, dq, q + 0.1, dq, ddq))]
    return calls


def _run(fb, calls):
    out = []
    for name, args in calls:
        try:
            out.append(np.asarray(getattr(fb, name)(*args)).tobytes())
        except errors.LibraryStatusError as exc:
            out.append((type(exc).__name__, exc.status))
    return out


def test_python_threads_bit_identical_to_serial(fb):
    calls = _workload(fb, 99)
    serial = _run(fb, calls)
    assert any(isinstance(s, tuple) for s in serial) and any(isinstance(s, bytes) for s in serial)
    results: dict[int, list] = {}
    barrier = threading.Barrier(4)

    def work(i):
        barrier.wait()
        order = list(range(len(calls)))
        mine = [None] * len(calls)
        for _ in range(3):
            for j in (order if i % 2 == 0 else order[::-1]):
                mine[j] = _run(fb, [calls[j]])[0]
        results[i] = mine

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(4):
        bad = [calls[j][0] for j in range(len(calls)) if results[i][j] != serial[j]]
        assert not bad, f"thread {i}: results differ from serial for {bad[:5]}"
