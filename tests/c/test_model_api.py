"""The validated-model API: <p>_model_init checks p and mode once, and every
<p>_model_<f> - and its bounded-stack twin <p>_ws_<f>, which keeps every
intermediate value in the caller's workspace - then equals the flat <p>_<f>
bit for bit.

For every generated mechanism and both precisions.  The expected statuses
of model_init follow from the parameter roles of docs/contract.md (length >
0, mass and inertia >= 0, offset and gravity finite), written out here, not
taken from the C.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "float"))

import harness  # noqa: E402
import states as S  # noqa: E402
from hmgen.verify.reference import Reference  # noqa: E402


@pytest.fixture(scope="module", params=harness.mechanisms())
def h(request):
    if not harness.is_generated(request.param):
        pytest.skip(f"{request.param} is registered but not generated: run `make derive`")
    return harness.Harness(request.param)


@pytest.fixture(scope="module")
def some_states(h):
    rng = np.random.default_rng(21)
    ref = Reference(h.meta)
    out = []
    for label, p in S.parameter_sets(h.meta, rng, n_random=1, n_boundary=1):
        out += S.valid_states(ref, rng, p, label, 4)
        out += S.boundary_states(ref, rng, p, label, 1)
    return out


def _bits(x):
    # Widening float -> double is exact and injective, so equal double bits
    # mean equal float bits too.
    return np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("form", ["model", "ws"])
def test_model_and_workspace_forms_equal_flat_form_bit_for_bit(h, some_states, precision, form):
    # The workspace form runs its own copy of each body (every value through
    # memory), so its equality is not implied by the model form's.
    rng = np.random.default_rng(8)
    checked, diffs = 0, []
    for short in h.functions():
        flat, model = (short, precision, "flat"), (short, precision, form)
        entry = h.entries[flat]
        for s in some_states:
            x = h.pack(flat, S.input_values(entry, s, rng))
            st_f, out_f, _ = h.call(flat, s.p, s.mode, x)
            st_m, out_m, _ = h.call(model, s.p, s.mode, x)
            if st_f != st_m or not np.array_equal(_bits(out_f), _bits(out_m)):
                diffs.append(f"{entry.symbol} at {s.kind} {s.label} mode {s.mode:+d} q={s.q}: "
                             f"flat {st_f} {out_f}, model {st_m} {out_m}")
            checked += st_f == h.status["OK"]
    assert not diffs, "\n".join(diffs[:20])
    # Most sampled states are valid ones: the equality was checked on real outputs.
    assert checked >= len(h.functions()) * len(some_states) // 2


def _expected_init_status(h, p):
    """OK or ERR_INVALID_PARAMETERS from the roles alone."""
    for s, v in zip(h.meta["parameters"], p):
        ok = np.isfinite(v) and {"length": v > 0, "mass": v >= 0, "inertia": v >= 0}.get(s["role"], True)
        if not ok:
            return h.status["ERR_INVALID_PARAMETERS"]
    return h.status["OK"]


def _edited_parameters(h, p0):
    """(label, p): one entry of p0 at an edge of its role, valid or not."""
    out = []
    for i, s in enumerate(h.meta["parameters"]):
        values = [np.nan, np.inf, -np.inf]
        values += {"length": [0.0, -0.0, -p0[i], 1e-3 * p0[i]],
                   "offset": [0.0, -abs(p0[i]) - 0.01, 2 * abs(p0[i])],
                   "mass": [0.0, -1e-3, -1.0, 3 * p0[i]],
                   "inertia": [0.0, -1e-6, 3 * p0[i]],
                   "gravity": [0.0, -p0[i]]}[s["role"]]
        for v in values:
            p = p0.copy()
            p[i] = v
            out.append((f"{s['name']} ({s['role']}) = {v!r}", p))
    return out


@pytest.mark.parametrize("precision", ["double", "float"])
def test_model_init_rejects_bad_parameters_with_invalid_parameters(h, some_states, precision):
    p0 = S.first_set(h.meta)
    wrong = []
    for label, p in _edited_parameters(h, p0):
        want = _expected_init_status(h, p)
        for mode in S.mode_values(h.meta):
            st, _ = h.model_init(precision, p, mode)
            if st != want:
                wrong.append(f"{label}, mode {mode:+d}: model_init returned {h.status_name.get(st, st)}, "
                             f"expected {h.status_name[want]}")
    assert not wrong, "\n".join(wrong)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_flat_and_model_forms_refuse_the_same_parameters(h, some_states, precision):
    """A flat call with bad p fails exactly as model_init does, so the
    model form loses no check."""
    p0 = S.first_set(h.meta)
    s = next(s for s in some_states if s.kind == "valid")
    rng = np.random.default_rng(4)
    for label, p in _edited_parameters(h, p0):
        want = _expected_init_status(h, p)
        if want == h.status["OK"]:
            continue
        for short in h.functions():
            key = (short, precision, "flat")
            x = h.pack(key, S.input_values(h.entries[key], s, rng))
            st, out, _ = h.call(key, p, s.mode, x)
            assert st == want, f"{h.entries[key].symbol} with {label}: {h.status_name.get(st, st)}"
            assert np.all(out == harness.SENTINEL), f"{h.entries[key].symbol} wrote an output on failure"


@pytest.mark.parametrize("precision", ["double", "float"])
def test_model_init_rejects_a_mode_the_mechanism_does_not_have(h, precision):
    p0 = S.first_set(h.meta)
    bad_p = p0.copy()
    bad_p[0] = np.nan
    for mode in S.bad_modes(h.meta):
        st, _ = h.model_init(precision, p0, mode)
        assert st == h.status["ERR_INVALID_MODE"], (mode, st)
        # The header lists INVALID_MODE before INVALID_PARAMETERS.
        st, _ = h.model_init(precision, bad_p, mode)
        assert st == h.status["ERR_INVALID_MODE"], (mode, st)
    for mode in S.mode_values(h.meta):
        assert h.model_init(precision, p0, mode)[0] == h.status["OK"]


@pytest.mark.parametrize("precision", ["double", "float"])
def test_model_init_rejects_null_pointers(h, precision):
    p0 = S.first_set(h.meta)
    for null_arg in (0, 1):  # the model, then p
        assert h.model_init(precision, p0, S.mode_values(h.meta)[0], null_arg)[0] == h.status["ERR_NULL_POINTER"]


@pytest.mark.parametrize("precision", ["double", "float"])
def test_model_form_refuses_null_pointers_and_writes_nothing(h, some_states, precision):
    s = next(s for s in some_states if s.kind == "valid")
    rng = np.random.default_rng(9)
    for short in h.functions():
        key = (short, precision, "model")
        e = h.entries[key]
        x = h.pack(key, S.input_values(e, s, rng))
        for j, a in enumerate(e.args):
            if a.pointer and a.role != "out":
                st, out, _ = h.call(key, s.p, s.mode, x, null_arg=j)
                assert st == h.status["ERR_NULL_POINTER"], (e.symbol, a.name, st)
                assert np.all(out == harness.SENTINEL), (e.symbol, a.name)
