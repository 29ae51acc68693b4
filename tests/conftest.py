"""Shared fixtures: the compiled library and consistent states of the chain.

Every state handed to a dynamics test satisfies the loop closure: the fixture
solves the loop (with the library when it is the object under test, else with
the reference) and asserts the residual is at round-off before returning.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from tests.reference import numeric as R
from tests.reference.sampling import assert_approx, closure_residual_of, parameter_sets, sample_states

REPO = Path(__file__).resolve().parent.parent
LIB = Path(os.environ.get("HMGEN_LIB", REPO / "build" / "libfivebar.so"))
META = REPO / "generated" / "fivebar_meta.json"
EPS = np.finfo(float).eps


def pytest_report_header(config):
    return f"hmgen library under test: {LIB} ({'present' if LIB.exists() else 'missing'})"


@pytest.fixture(scope="session")
def fb():
    """The compiled library through sim.binding.FiveBar (skip if not built)."""
    if not (LIB.exists() and META.exists()):
        pytest.skip(f"{LIB} or {META} missing: run `make lib`")
    from sim.binding import FiveBar

    return FiveBar(LIB, META)


@pytest.fixture(scope="session")
def param_sets():
    """[(label, p)]: Table 1, Table 2, two random, one with reachable boundary."""
    return parameter_sets(np.random.default_rng(12345), n_random=2, n_boundary=1)


def closure_bound(p, sin34):
    """Round-off bound of the loop-closure residual [m].

    q34 carries ~eps/|sin(q3-q4)| relative error; the residual sums eight
    terms of size <= max L: 64 ulp of sum(L) over |sin| is a generous bound.
    """
    return 64 * EPS * float(np.sum(np.asarray(p)[:5])) / sin34


@pytest.fixture(scope="session")
def ref_states(param_sets):
    """Consistent states (reference-solved), 10 per mode per parameter set."""
    rng = np.random.default_rng(777)
    out = []
    for label, p in param_sets:
        for s in sample_states(rng, p, 10, label, min_sin=0.1):
            q34 = R.dependent(s.p, s.mode, s.q)
            res = closure_residual_of(s.p, s.q, q34)
            assert res <= closure_bound(s.p, s.sin34), f"reference closure residual {res:.3e} m at {label} {s.q}"
            out.append(s)
    return out


@pytest.fixture(scope="session")
def states(fb, param_sets):
    """Consistent states checked with the library's own dependent angles."""
    rng = np.random.default_rng(4242)
    out = []
    for label, p in param_sets:
        for s in sample_states(rng, p, 10, label, min_sin=0.1):
            q34 = fb.dependent_angles(s.p, s.mode, s.q)
            res = closure_residual_of(s.p, s.q, q34)
            assert res <= closure_bound(s.p, s.sin34), (
                f"library closure residual {res:.3e} m at {label} mode={s.mode} q={s.q}")
            out.append(s)
    return out


@pytest.fixture
def approx():
    return assert_approx
