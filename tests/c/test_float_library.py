"""The single-precision library (<p>_f32) agrees with the double library to
within the conditioning of each output, accepts what double accepts above
its own singularity threshold, and refuses below it.

Bounds, K and the sampling: tests/float/compare.py.  The full table (more
states) is docs/float.md, written by ``python tests/float/report.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "float"))

import compare as C  # noqa: E402
import harness  # noqa: E402


@pytest.fixture(scope="module", params=harness.mechanisms())
def h(request):
    if not harness.is_generated(request.param):
        pytest.skip(f"{request.param} is registered but not generated: run `make derive`")
    return harness.Harness(request.param)


@pytest.fixture(scope="module")
def sts(h):
    sts = C.verification_states(h.meta, np.random.default_rng(2024), n_valid=3, n_near=2, n_random=2, n_boundary=2)
    kinds = {s.kind for s in sts}
    assert kinds == {"accept", "refuse"}, f"{h.prefix}: sampled only {kinds}"
    assert min(s.measure for s in sts if s.kind == "accept") < 3 * h.meta["precisions"]["float"]["singularity_tol"], (
        "no state near the float threshold: the bound was not exercised where it grows")
    return sts


@pytest.fixture(scope="module")
def points(h, sts):
    return C.run(h, sts, np.random.default_rng(7))


def test_float_matches_double_within_the_conditioning_bound(h, points):
    ok = [pt for pt in points if pt.both_ok]
    assert len(ok) >= len(points) // 3
    bad = C.bound_problems(h, ok)
    assert not bad, f"{len(bad)} of {len(ok)} comparisons exceed their bound:\n" + "\n".join(bad[:20])


def test_float_accepts_what_double_accepts_above_its_threshold(h, points):
    bad = C.status_disagreements(h, points)
    assert not bad, "\n".join(bad[:20])


def test_float_refuses_below_its_singularity_threshold(h, points):
    refused = [pt for pt in points if pt.state.kind == "refuse" and pt.guarded]
    assert refused, "no state between the double and the float thresholds"
    bad = C.refusal_problems(h, points)
    assert not bad, "\n".join(bad[:20])
    # ERR_SINGULAR, not only "some refusal", is seen where the margin is resolved.
    resolved = [pt for pt in refused if pt.state.measure >= C.MEASURE_RESOLVED]
    assert resolved and all(pt.st32 == h.status["ERR_SINGULAR"] for pt in resolved)


def test_the_bound_catches_a_float_result_off_by_1e_minus_3(h, sts):
    """The check can fail: the float library given one length 1e-3 too
    long (~8000 eps_f, the size of an error in a generated constant) must
    break the bound at most accepted states."""
    i = next(k for k, s in enumerate(h.meta["parameters"]) if s["role"] == "length")

    def longer(p):
        q = np.array(p, float)
        q[i] *= 1 + 1e-3
        return q

    few = [s for s in sts if s.kind == "accept"][:6]
    pts = [pt for pt in C.run(h, few, np.random.default_rng(7), perturb=longer) if pt.both_ok]
    flagged = len(C.bound_problems(h, pts))
    assert flagged >= 0.5 * len(pts), f"only {flagged} of {len(pts)} comparisons flagged"


# ----------------------------------------------------------------------------- closed loop
# Issue 11's target: the float controller tracks within 5 % of the double
# controller's RMS error, per joint, for every sampled case of the paper.
CLOSED_LOOP_TOLERANCE = 0.05


@pytest.fixture(scope="module")
def loop():
    import closed_loop

    return closed_loop.Loop()


def _closed_loop_failures(rows):
    return [f"{r.case.name} ({r.variant}): rms e double {r.rms_double * 1e3} mrad, float {r.rms_float * 1e3} mrad, "
            f"relative difference {r.rel_diff}" for r in rows if np.any(r.rel_diff > CLOSED_LOOP_TOLERANCE)]


def test_float_controller_tracks_like_the_double_one_over_2_s(loop):
    import closed_loop

    cases = closed_loop.paper_cases()
    assert {c.law for c in cases} == {"computed_torque", "sliding_mode"}
    assert {c.phi > 0 for c in cases if c.law == "sliding_mode"} == {True, False}, "need sgn and boundary layer"
    rows = closed_loop.compare_cases(loop, horizon=2.0, variants=((False, "float"),))
    assert not _closed_loop_failures(rows), "\n".join(_closed_loop_failures(rows))


@pytest.mark.slow
def test_float_controller_tracks_like_the_double_one_over_the_paper_s_10_s(loop):
    import closed_loop

    rows = closed_loop.compare_cases(loop)
    assert not _closed_loop_failures(rows), "\n".join(_closed_loop_failures(rows))
