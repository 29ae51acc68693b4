"""The batch API (sim/batch.py + sim/csrc/batch.c) against the per-call library."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from sim import errors
from tests.conftest import LIB, REPO


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """libhmbatch.so built next to a copy of the library under test."""
    if not LIB.exists():
        pytest.skip(f"{LIB} missing: run `make lib`")
    from sim.batch import Batch, build_library

    d = tmp_path_factory.mktemp("hmbatch")
    shutil.copy(LIB, d / "libfivebar.so")
    return Batch(build_library(d / "libhmbatch.so", d / "libfivebar.so"))


def _arrays(states, mode):
    rows = [s for s in states if s.mode == mode]
    p = rows[0].p
    rows = [s for s in rows if np.array_equal(s.p, p)]
    return p, *(np.array([getattr(s, k) for s in rows]) for k in ("q", "dq", "ddq", "tau"))


@pytest.mark.parametrize("mode", [1, -1])
def test_batch_equals_per_call_library_bit_for_bit(batch, fb, states, mode):
    p, q, dq, ddq, tau = _arrays(states, mode)
    tau_b = batch.inverse_dynamics(p, mode, q, dq, ddq)
    ddq_b = batch.forward_dynamics(p, mode, q, dq, tau)
    for i in range(len(q)):
        assert np.array_equal(tau_b[i], fb.inverse_dynamics(p, mode, q[i], dq[i], ddq[i]))
        assert np.array_equal(ddq_b[i], fb.forward_dynamics(p, mode, q[i], dq[i], tau[i]))


def test_forward_of_inverse_dynamics_is_identity(batch, states):
    p, q, dq, ddq, _ = _arrays(states, 1)
    back = batch.forward_dynamics(p, 1, q, dq, batch.inverse_dynamics(p, 1, q, dq, ddq))
    np.testing.assert_allclose(back, ddq, rtol=1e-8, atol=1e-8 * np.max(np.abs(ddq)))


def test_batch_stops_at_first_failing_row(batch, states):
    p, q, dq, ddq, _ = _arrays(states, 1)
    dq = dq.copy()
    dq[4, 1] = np.nan
    dq[7, 0] = np.inf
    with pytest.raises(errors.LibraryStatusError) as ei:
        batch.inverse_dynamics(p, 1, q, dq, ddq)
    e = ei.value
    assert e.row == 4 and e.cause is errors.NonFiniteInputError
    assert e.status == batch.fivebar.status_codes["ERR_NONFINITE_INPUT"]
    assert np.all(np.isfinite(e.partial[:4])) and np.all(np.isnan(e.partial[4:]))
    assert "row=4" in str(e)


def test_batch_reports_an_unassembled_row(batch, states):
    p, q, dq, ddq, tau = _arrays(states, 1)
    q = q.copy()
    p_far = p.copy()
    # Links 3 and 4 too short to reach: every row fails, the first is reported.
    p_far[2] = p_far[3] = 0.01
    with pytest.raises(errors.LibraryStatusError) as ei:
        batch.forward_dynamics(p_far, 1, q, dq, tau)
    assert ei.value.row == 0 and ei.value.cause is errors.NotAssembledError


def test_batch_rejects_bad_parameters_with_the_rule_broken(batch, states):
    p, q, dq, ddq, _ = _arrays(states, 1)
    bad = p.copy()
    bad[9] = -1.0
    with pytest.raises(errors.LibraryStatusError, match="m1"):
        batch.inverse_dynamics(bad, 1, q, dq, ddq)


def test_batch_checks_shapes_and_accepts_empty_input(batch, states):
    p, q, dq, ddq, _ = _arrays(states, 1)
    with pytest.raises(ValueError, match="dq must have shape"):
        batch.inverse_dynamics(p, 1, q, dq[:-1], ddq)
    with pytest.raises(ValueError, match="q must have shape"):
        batch.inverse_dynamics(p, 1, q.ravel(), dq, ddq)
    with pytest.raises(ValueError, match="p must have shape"):
        batch.inverse_dynamics(p[:-1], 1, q, dq, ddq)
    out = batch.inverse_dynamics(p, 1, np.empty((0, 2)), np.empty((0, 2)), np.empty((0, 2)))
    assert out.shape == (0, 2)


def test_batch_object_does_not_allocate(tmp_path):
    obj = tmp_path / "batch.o"
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c",
                    f"-I{REPO / 'generated'}", "-o", str(obj), str(REPO / "sim" / "csrc" / "batch.c")], check=True)
    undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout.split()
    assert not {"malloc", "calloc", "realloc", "free"} & set(undefined), undefined
